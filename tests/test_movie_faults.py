"""Faults around the movie: hostile output paths, damaged frames, a movie short of frames, and
writes that fail (a file-size limit, a full disk)."""

import contextlib
import errno
import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline import cli
from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.errors import StageFailed
from pipeline.formats.images import write_image
from pipeline.stages.movie import compute_movie
from pipeline.tools import ffmpeg as ffmpeg_tool

from .conftest import REPO

CONFIG = REPO / "tests" / "configs" / "points-dragon.yaml"
NAME = "points-dragon"
FRAMES = 9


def movie_frames(movie: Path) -> int:
    """Frames in ``movie`` as ffprobe decodes them (read by a name ffprobe cannot misread)."""
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0",
                            "file:" + movie.name], cwd=movie.parent, capture_output=True,
                           text=True, check=True)
    return int(probe.stdout.strip())


def partial_files(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if ".partial" in p.name]


def copy_workspace(built: Path, output: Path) -> Path:
    """A copy of a finished OUTPUT/NAME under ``output``; every stage in it is fresh."""
    shutil.copytree(built / NAME, output / NAME, symlinks=True)
    return output / NAME


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """An OUTPUT with the small config's every stage done, the movie included."""
    output = tmp_path_factory.mktemp("built")
    Pipeline(load_config(CONFIG), output, quiet=True).update("movie")
    return output


@pytest.fixture(scope="module")
def lossless(tmp_path_factory) -> tuple[Path, Path]:
    """The same config with a one-frame contact sheet and a lossless movie (so the movie is
    the largest file its stage writes), done; returns (config, OUTPUT)."""
    folder = tmp_path_factory.mktemp("lossless")
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = folder / "points-dragon.yaml"
    config.write_text(text + "movie: {contact_frames: 1, crf: 0}\n")
    output = folder / "output"
    Pipeline(load_config(config), output, quiet=True).update("movie")
    return config, output


# --- Paths that ffmpeg could misread ---------------------------------------------------------

@pytest.mark.slow
def test_output_path_with_percent_gives_a_movie_of_every_frame(tmp_path):
    # ffmpeg's image2 demuxer reads '%d' in a frame path as a pattern.  The whole pipeline,
    # POV-Ray included, so the folder holds nothing but '%' that POV-Ray could misread.
    output = tmp_path / "out%d%04d_100%"
    pipeline = Pipeline(load_config(CONFIG), output, quiet=True)
    pipeline.update("movie")
    assert movie_frames(pipeline.ws.movie) == FRAMES


@pytest.mark.slow
@pytest.mark.parametrize("folder", ["100% done", "%d 'single' \"double\"", "#%04d;a=b, c",
                                    "ünïcødé %s ✓", "%%0 $HOME `x` \\ & | * ?"])
def test_movie_in_a_hostile_output_folder_has_every_frame(built, tmp_path, folder):
    # The frames are rendered under a plain name and moved: only the movie stage runs here.
    output = tmp_path / folder
    root = copy_workspace(built, output)
    (root / f"{NAME}.mp4").unlink()
    pipeline = Pipeline(load_config(CONFIG), output, quiet=True)
    compute_movie(pipeline)
    assert movie_frames(pipeline.ws.movie) == FRAMES
    assert pipeline.ws.contact.is_file()
    assert not partial_files(output)


# --- The frame count after encoding ------------------------------------------------------------

@pytest.mark.slow
def test_a_movie_short_of_frames_is_not_put_in_place(built, tmp_path, monkeypatch, capsys):
    # An encoder that writes fewer frames than asked cannot be produced for real; the command
    # is built with two frames fewer.
    root = copy_workspace(built, tmp_path)
    movie, stamp = root / f"{NAME}.mp4", root / ".stamps" / "movie.key"
    movie.unlink()
    stamp.unlink()
    encode_args = ffmpeg_tool._encode_args
    monkeypatch.setattr(ffmpeg_tool, "_encode_args",
                        lambda output, **kw: encode_args(output, **{**kw,
                                                                    "frames": kw["frames"] - 2}))
    status = cli.main(["movie", str(CONFIG), "--output", str(tmp_path)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 1
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert str(movie) in lines[0] and f"wrote {FRAMES - 2} frames" in lines[0]
    assert f"config's {FRAMES}" in lines[0]
    assert not movie.exists() and not stamp.exists()
    assert not partial_files(root)


# --- Every frame checked before encoding -----------------------------------------------------

def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])


def _corrupt(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF             # inside the image data: its CRC no longer holds
    path.write_bytes(bytes(data))


def _resize(path: Path) -> None:
    path.unlink()
    write_image(path, np.full((45, 80, 3), 0.5))   # a whole PNG, of another size


@pytest.mark.slow
@pytest.mark.parametrize("damage", [_truncate, _corrupt, _resize], ids=lambda f: f.__name__[1:])
def test_a_frame_that_does_not_decode_stops_the_movie(built, tmp_path, damage):
    root = copy_workspace(built, tmp_path)
    (root / f"{NAME}.mp4").unlink()
    (root / "contact.png").unlink()
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    frame = pipeline.ws.frame_png(4)
    damage(frame)
    with pytest.raises(StageFailed) as failed:
        compute_movie(pipeline)
    message = str(failed.value)
    assert "\n" not in message
    assert "frame 4" in message and str(frame) in message
    assert "frame 3" not in message and "frame 5" not in message
    assert not pipeline.ws.movie.exists() and not pipeline.ws.contact.exists()
    assert not partial_files(root)


# --- Writes that fail --------------------------------------------------------------------------

def _file_size_limit(limit: int):
    def apply() -> None:
        # Ignored, SIGXFSZ lets a write past the limit fail with EFBIG instead of killing the
        # process (its children get the default action back, and are killed by it).
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def _run_limited(args: list[str], limit: int) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, preexec_fn=_file_size_limit(limit),
                          env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}, timeout=300)


def _assert_one_line(result: subprocess.CompletedProcess, target: Path, reason: str) -> None:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and str(target) in lines[0] and reason in lines[0], \
        lines[0]


# (stage, the file that cannot be written, the files the stage writes before it), relative to
# OUTPUT/NAME; the limit falls between the target's size and theirs.
FULL_CASES = [
    ("locus", "locus.npz", []),                    # write_npz, through write_atomic
    ("path", "path.csv", []),                      # write_atomic
    ("path", "locus.png", ["path.csv"]),           # write_image
    ("points", "points/frame_0000.ply", []),       # write_ply
    ("movie", "contact.png", []),                  # write_image, the contact sheet
    ("movie", f"{NAME}.mp4", ["contact.png"]),     # ffmpeg
]


@pytest.mark.slow
@pytest.mark.parametrize("stage, target, before", FULL_CASES,
                         ids=[case[1].split("/")[-1] for case in FULL_CASES])
def test_a_write_past_the_file_size_limit_names_the_file(lossless, tmp_path, stage, target,
                                                          before):
    config, built = lossless
    root = copy_workspace(built, tmp_path)
    size = (root / target).stat().st_size
    others = max([(root / name).stat().st_size for name in before], default=0)
    assert size > others + 2, f"{target} is not larger than what its stage writes first"
    (root / target).unlink()
    stamp = root / ".stamps" / f"{stage}.key"
    stamp.unlink()
    result = _run_limited([stage, config, "--output", tmp_path], (size + others) // 2)
    _assert_one_line(result, root / target, os.strerror(errno.EFBIG))   # "File too large"
    assert not (root / target).exists(), "a part of the file was put in place"
    assert not stamp.exists(), "the stage was stamped"
    assert not partial_files(root)


@contextlib.contextmanager
def tiny_disk(folder: Path, size: str = "8k"):
    """A tmpfs of ``size`` mounted at ``folder`` (root only; skips where it cannot mount)."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a small tmpfs needs root")
    folder.mkdir(parents=True, exist_ok=True)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


@pytest.mark.slow
def test_an_image_on_a_full_disk_names_the_file(tmp_path):
    # `inspect --png` writes through write_image; the preview does not fit in 8 KiB.
    with tiny_disk(tmp_path / "tiny") as disk:
        target = disk / "preview.png"
        result = subprocess.run([sys.executable, "-m", "pipeline", "inspect",
                                 REPO / "configs" / "ifs" / "sierpinski.yaml", "--png", target],
                                cwd=REPO, capture_output=True, text=True)
        _assert_one_line(result, target, os.strerror(errno.ENOSPC))   # "No space left on device"
        assert list(disk.iterdir()) == []


@pytest.mark.slow
def test_a_movie_on_a_full_disk_names_the_file(built, tmp_path):
    # ffmpeg exits 0 after failing to write the movie's index: its errors are read.
    with tiny_disk(tmp_path / "tiny") as disk:
        movie = disk / "movie.mp4"
        with pytest.raises(ffmpeg_tool.MovieError) as failed:
            ffmpeg_tool.encode_movie(built / NAME / "frames", movie, fps=8, crf=0, frames=FRAMES)
        message = str(failed.value)
        assert "\n" not in message
        assert message.startswith(f"{movie}: cannot be written: {os.strerror(errno.ENOSPC)}")
        assert list(disk.iterdir()) == []


def test_ffmpeg_failure_message_finds_the_system_reason_among_its_lines():
    lines = ["[libx264 @ 0x1] frame I:1 Avg QP:18.30 size: 1485",
             "Error writing trailer of file:../.m.abc.partial.mp4: No space left on device",
             "[libx264 @ 0x1] kb/s:70.79", "Conversion failed!"]
    message = ffmpeg_tool._system_failure(Path("/out/m.mp4"), lines,
                                          "file:../.m.abc.partial.mp4", 1)
    assert message == ("/out/m.mp4: cannot be written: No space left on device "
                       "(ffmpeg: Error writing trailer of m.mp4: No space left on device)")
    killed = ffmpeg_tool._system_failure(Path("/out/m.mp4"), [], "x", -signal.SIGXFSZ)
    assert killed.startswith("/out/m.mp4: cannot be written: File too large")
    assert ffmpeg_tool._system_failure(Path("/out/m.mp4"), ["Conversion failed!"], "x", 1) is None
