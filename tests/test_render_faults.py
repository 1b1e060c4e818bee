"""Rendering frames when things go wrong: bad images, hung POV-Rays, hostile paths, signals,
concurrent runs, and POV-Ray's leftovers (issue 10)."""

import dataclasses
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import psutil
import pytest

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.errors import StageFailed
from pipeline.formats.images import read_image, write_image
from pipeline.tools import povray
from pipeline.formats.png import png_end, png_problem
from pipeline.tools.povray import RenderError, render_frame

from .conftest import REPO, run_pipeline

pytestmark = pytest.mark.slow
CONFIG = REPO / "tests" / "configs" / "points-dragon.yaml"
NAME = "points-dragon"
REAL_POVRAY = shutil.which("povray") or "/usr/bin/povray"


def fake_povray(path: Path, body: str) -> Path:
    """An executable bash script standing in for POV-Ray; ``$out`` is its +O argument (standard
    output for ``+O-``, where the pipeline has POV-Ray write its PNG)."""
    path.write_text("#!/bin/bash\n"
                    'for a in "$@"; do case "$a" in +O*) out="${a#+O}";; '
                    '+I*) scene="${a#+I}";; esac; done\n'
                    '[ "$out" = - ] && out=/dev/stdout\n' + body)
    path.chmod(0o755)
    return path


def noise_png(path: Path, width: int = 160, height: int = 90) -> Path:
    pixels = np.random.default_rng(0).random((height, width, 3))
    write_image(path, pixels)
    return path


def partials(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if ".partial" in p.name or p.suffix == ".pov-state"]


# --- 1. a frame counts only when it decodes completely at the configured size ----------------

def test_each_png_of_a_stream_ends_where_its_iend_chunk_does(tmp_path):
    # A run of several frames gives its PNGs one after another on standard output.
    first = noise_png(tmp_path / "a.png").read_bytes()
    second = noise_png(tmp_path / "b.png", 32, 18).read_bytes()
    stream = first + second
    assert png_end(stream) == len(first)
    assert png_end(stream, len(first)) == len(stream)
    assert png_end(stream[:-1], len(first)) is None        # its IEND's CRC not all there yet
    assert png_end(first[:len(first) // 2]) is None
    assert png_end(stream, 1) is None                      # not the start of a PNG


def test_a_truncated_frame_is_rendered_again_and_only_it(tmp_path):
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    assert pipeline.update("render", [2, 3, 4]) == 3
    root = tmp_path / NAME
    png = root / "frames" / "frame_0003.png"
    whole = read_image(png)
    logs = {k: (root / "logs" / f"frame_{k:04d}.log").read_text() for k in (2, 4)}
    data = png.read_bytes()
    png.write_bytes(data[:len(data) // 2])
    assert pipeline.update("render", [2, 3, 4]) == 1
    assert np.array_equal(read_image(png), whole)
    for k, text in logs.items():                   # the whole frames were left alone
        assert (root / "logs" / f"frame_{k:04d}.log").read_text() == text
    assert pipeline.update("render", [2, 3, 4]) == 0


def test_a_frame_of_another_size_is_rendered_again(tmp_path):
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    assert pipeline.update("render", [3]) == 1
    png = tmp_path / NAME / "frames" / "frame_0003.png"
    noise_png(png, 320, 180)                       # a whole PNG, of the wrong size
    assert read_image(png).shape == (180, 320, 3)
    assert pipeline.update("render", [3]) == 1
    assert read_image(png).shape == (90, 160, 3)


def test_a_povray_that_writes_a_truncated_png_is_retried_then_reported(tmp_path, monkeypatch):
    source = noise_png(tmp_path / "whole.png")
    counter = tmp_path / "attempts"
    fake = fake_povray(tmp_path / "povray", f"""echo "$scene" >> {shlex.quote(str(counter))}
head -c {source.stat().st_size // 2} {shlex.quote(str(source))} > "$out"
exit 0
""")
    monkeypatch.setattr(povray, "POVRAY", str(fake))
    pipeline = Pipeline(load_config(CONFIG), tmp_path / "out", quiet=True)
    with pytest.raises(StageFailed, match=r"1 frame\(s\) failed: 3"):
        pipeline.update("render", [3])
    root = tmp_path / "out" / NAME
    retries = pipeline.config.render.retries
    assert counter.read_text().split() == ["frame_0003.pov"] * (retries + 1)
    assert not (root / "frames" / "frame_0003.png").exists()
    assert not (root / ".stamps" / "frames" / "frame_0003.key").exists()
    log = (root / "logs" / "frame_0003.log").read_text()
    assert f"attempt {retries + 1}" in log and "POV-Ray exited 0 but its image is truncated" in log
    assert not partials(root)


def _oiio_reads(path: Path) -> tuple[int, int] | None:
    """(width, height) when OpenImageIO decodes every pixel of ``path`` without an error."""
    image = oiio.ImageInput.open(str(path))
    if image is None:
        oiio.geterror()
        return None
    try:
        pixels = image.read_image(format="uint8")
        error = image.geterror()
        spec = image.spec()
    finally:
        image.close()
    return None if pixels is None or error else (spec.width, spec.height)


def test_the_png_check_agrees_with_openimageio(tmp_path):
    # The frame check decodes PNGs with zlib, not OpenImageIO (see povray.py): it must refuse
    # every file OpenImageIO cannot decode completely, and read sizes as OpenImageIO does.
    whole = noise_png(tmp_path / "whole.png")
    data = whole.read_bytes()
    assert _oiio_reads(whole) == (160, 90) and png_problem(whole, 160, 90) is None
    cut = tmp_path / "cut.png"
    cuts = sorted(set(range(0, len(data), 97)) | set(range(len(data) - 40, len(data))))
    for length in cuts:
        cut.write_bytes(data[:length])
        ours = png_problem(cut, 160, 90)
        assert ours is not None, length            # every cut is refused...
        if length < len(data) - 12:                # ...and OpenImageIO refuses all but those
            assert _oiio_reads(cut) is None, length   # that lose only the IEND chunk
    assert "truncated" in png_problem(cut, 160, 90)
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF
    cut.write_bytes(bytes(flipped))
    assert _oiio_reads(cut) is None and "damaged" in png_problem(cut, 160, 90)
    large = noise_png(tmp_path / "large.png", 320, 180)
    assert _oiio_reads(large) == (320, 180)
    assert png_problem(large, 320, 180) is None
    assert png_problem(large, 160, 90) == "is 320 x 180, not 160 x 90"
    # Image data that inflates to too few bytes, in a file whose every CRC is right.
    ihdr = data[8:33]
    short = zlib.compress(b"\0" * 100)
    chunk = len(short).to_bytes(4, "big") + b"IDAT" + short + \
        zlib.crc32(b"IDAT" + short).to_bytes(4, "big")
    iend = (0).to_bytes(4, "big") + b"IEND" + zlib.crc32(b"IEND").to_bytes(4, "big")
    cut.write_bytes(data[:8] + ihdr + chunk + iend)
    assert _oiio_reads(cut) is None
    assert "incomplete image data" in png_problem(cut, 160, 90)


# --- 2. a hung POV-Ray is killed after render.timeout ------------------------------------------

def test_a_hung_povray_is_killed_retried_and_reported(tmp_path, monkeypatch):
    pids = tmp_path / "pids"
    fake = fake_povray(tmp_path / "povray",
                       f"echo $$ >> {pids}\nsleep 20 &\necho $! >> {pids}\nwait\n")
    pipeline = Pipeline(load_config(CONFIG), tmp_path / "out", quiet=True)
    pipeline.update("scenes")
    monkeypatch.setattr(povray, "POVRAY", str(fake))
    job = pipeline.frame_jobs([5])[0]
    started = time.monotonic()
    with pytest.raises(RenderError, match=r"frame 5: .*timed out after 0.5 s"):
        render_frame(job, retries=1, timeout=0.5)
    assert time.monotonic() - started < 5
    log = Path(job.log).read_text()
    assert "attempt 2" in log and "failed: timed out after 0.5 s" in log
    started_pids = [int(p) for p in pids.read_text().split()]
    assert len(started_pids) == 4                  # two attempts, each a shell and its sleep
    for pid in started_pids:                       # the whole process group is gone
        assert not psutil.pid_exists(pid) or \
            psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    assert not partials(tmp_path / "out" / NAME)


def test_a_frame_that_keeps_timing_out_is_reported_by_number(tmp_path, write):
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = write("slow.yaml", text.replace("render: {width: 160, height: 90}",
                                             "render: {width: 160, height: 90, timeout: 1, "
                                             "retries: 1}"))
    run_pipeline("scenes", config, "--output", tmp_path / "out", check=True)
    fake = fake_povray(tmp_path / "povray", "exec sleep 20\n")
    started = time.monotonic()
    result = run_pipeline("render", config, "--output", tmp_path / "out", "--frames", "2",
                          "--quiet", env={"POVRAY": str(fake)})
    assert time.monotonic() - started < 10
    assert result.returncode == 1
    assert "frame 2" in result.stderr and "timed out after 1 s" in result.stderr
    assert "1 frame(s) failed: 2" in result.stderr and "Traceback" not in result.stderr


# --- 3. paths POV-Ray cannot parse ------------------------------------------------------------

def _listing(folder: Path, skip: Path | None = None, recursive: bool = False) -> set[str]:
    paths = folder.rglob("*") if recursive else folder.iterdir()
    return {str(p) for p in paths if skip is None or skip not in (p, *p.parents)}


@pytest.mark.parametrize("name", ['out dir "q" \'s ;=#%', "sortie-é-ü-字"])
def test_a_hostile_output_path_renders_inside_it(tmp_path, name):
    # POV-Ray re-splits its options at the first name's characters, and writes the second's
    # frames to a mangled name outside OUTPUT (exit 0).
    plain = Pipeline(load_config(CONFIG), tmp_path / "plain", quiet=True)
    plain.update("render", [0, 4])
    out = tmp_path / name
    work = tmp_path / "work"
    work.mkdir()
    before = (_listing(tmp_path, skip=out, recursive=True), _listing(tmp_path.parent),
              _listing(work))
    result = run_pipeline("render", CONFIG, "--output", out, "--frames", "0,4", "--quiet",
                          cwd=work, env={"PYTHONPATH": str(REPO)})
    assert result.returncode == 0, result.stderr
    after = (_listing(tmp_path, skip=out, recursive=True), _listing(tmp_path.parent),
             _listing(work))
    assert after == before                         # nothing was written outside OUTPUT
    for k in (0, 4):
        png = out / NAME / "frames" / f"frame_{k:04d}.png"
        assert png_problem(png, 160, 90) is None
        assert np.array_equal(read_image(png),
                              read_image(tmp_path / "plain" / NAME / "frames" / png.name))
    assert not partials(out)


def test_a_hostile_checkout_path_for_the_styles(tmp_path):
    pipeline = Pipeline(load_config(CONFIG), tmp_path / "out", quiet=True)
    pipeline.update("render", [4])
    png = tmp_path / "out" / NAME / "frames" / "frame_0004.png"
    reference = read_image(png)
    styles = tmp_path / 'checkout "x" ;=#%é \'q\'' / "scenes"
    shutil.copytree(REPO / "scenes", styles)
    job = dataclasses.replace(pipeline.frame_jobs([4])[0], scenes_dir=str(styles),
                              stage_digest="another checkout")
    assert render_frame(job) == "rendered"
    assert np.array_equal(read_image(png), reference)
    assert '"x"' not in Path(job.log).read_text().split("command: ")[1].splitlines()[0]


# --- 4. signals ---------------------------------------------------------------------------------

SLOW_POVRAY = """sleep 30 &
wait
"""


def _start(command: str, out: Path, fake: Path) -> subprocess.Popen:
    if command == "render":
        args = ["render", str(CONFIG), "--output", str(out), "--frames", "0-3", "--quiet",
                "--workers", "2"]
    else:
        args = ["render-frame", str(out / NAME), "0", "1", "--style", "points", "--width", "160",
                "--height", "90", "--quality", "9", "--antialias", "0", "--threads", "1",
                "--retries", "3", "--timeout", "600", "--workers", "1", "--stage-digest", "test"]
    return subprocess.Popen([sys.executable, "-m", "pipeline", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "POVRAY": str(fake)})


def _povrays(process: subprocess.Popen, count: int, timeout: float = 60) -> list:
    """The running POV-Ray stand-ins under ``process`` once there are ``count`` of them
    (each a shell and its sleep)."""
    parent = psutil.Process(process.pid)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = [p for p in parent.children(recursive=True) if p.name() in ("bash", "sleep")]
        if sum(p.name() == "sleep" for p in found) >= count:
            return found
        assert process.poll() is None, process.communicate()
        time.sleep(0.02)
    raise AssertionError("POV-Ray never started")


def _gone(process: psutil.Process) -> bool:
    try:
        return process.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


@pytest.mark.parametrize("command, signum", [("render", signal.SIGTERM),
                                             ("render", signal.SIGINT),
                                             ("render-frame", signal.SIGTERM)])
def test_a_signal_stops_every_povray_at_once(tmp_path, command, signum):
    out = tmp_path / "out"
    run_pipeline("scenes", CONFIG, "--output", out, check=True)
    fake = fake_povray(tmp_path / "povray", SLOW_POVRAY)
    process = _start(command, out, fake)
    children = _povrays(process, 2 if command == "render" else 1)
    frames = out / NAME / "frames"
    # Mid-render nothing is in the frames folder: the image comes on POV-Ray's standard output.
    assert not partials(frames)
    sent = time.monotonic()
    process.send_signal(signum)
    try:
        _, stderr = process.communicate(timeout=10)
    finally:
        process.kill()
    stopped = time.monotonic() - sent
    assert process.returncode == 128 + signum, stderr
    assert stopped < 2, stopped
    assert stderr.strip().splitlines()[-1] == "interrupted"
    assert "Traceback" not in stderr
    deadline = time.monotonic() + 2
    while not all(_gone(p) for p in children) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert all(_gone(p) for p in children), [p for p in children if not _gone(p)]
    assert time.monotonic() - sent < 2              # every POV-Ray was gone within 2 s
    # No retry after the signal: one attempt per frame that had started.
    for log in (out / NAME / "logs").glob("*.log"):
        assert "attempt 2" not in log.read_text()
    assert not partials(frames)
    result = run_pipeline("render", CONFIG, "--output", out, "--frames", "0-3", "--quiet")
    assert result.returncode == 0, result.stderr
    assert not partials(out)
    assert all(png_problem(frames / f"frame_{k:04d}.png", 160, 90) is None for k in range(4))


def test_the_partials_of_a_killed_run_are_removed_by_the_next(tmp_path):
    out = tmp_path / "out"
    run_pipeline("scenes", CONFIG, "--output", out, check=True)
    fake = fake_povray(tmp_path / "povray", SLOW_POVRAY)
    process = _start("render", out, fake)
    children = _povrays(process, 2)
    process.kill()                                # no chance to clean up
    process.wait()
    for child in children:                        # its orphaned stand-ins, by their pids
        try:
            child.kill()
        except psutil.NoSuchProcess:
            pass
    frames = out / NAME / "frames"
    assert not partials(frames)
    # What a run killed while it wrote an image leaves, and the render state POV-Ray wrote
    # beside its image in earlier versions: both of a dead process on this host.
    dead = [frames / f".frame_000{k}.{povray._host()}.{process.pid}.partial.{suffix}"
            for k, suffix in ((1, "png"), (2, "pov-state"))]
    # And the scene that has one POV-Ray render several frames, of a dead run.
    scenes = out / NAME / "scenes"
    dead.append(scenes / f".frames.{povray._host()}.{process.pid}.1234.pov")
    for path in dead:
        path.write_bytes(b"\x89PNG")
    # A partial of a live process (this one) on this host is never touched.
    live = frames / f".frame_0008.{povray._host()}.{os.getpid()}.partial.png"
    live.write_bytes(b"")
    result = run_pipeline("render", CONFIG, "--output", out, "--frames", "0-3", "--quiet")
    assert result.returncode == 0, result.stderr
    assert partials(out) == [live]
    assert not any(path.exists() for path in dead)


# --- 5. one frame, one render, however many runs -------------------------------------------------

def _counting_povray(tmp_path: Path) -> tuple[Path, Path]:
    # A file per call, not a line appended to one: POV-Ray runs unbuffered (stdbuf -o0), and
    # so does this stand-in's echo, whose line and newline two calls at once would interleave.
    counter = tmp_path / "renders"
    counter.mkdir()
    # A run of several frames reads a driver scene that includes each frame's scene.
    fake = fake_povray(tmp_path / "povray",
                       'scenes="$scene"\n'
                       '[[ "$scene" == .frames.* ]] && scenes=$(grep -o "frame_[0-9]*[.]pov" "$scene")\n'
                       f'for s in $scenes; do mktemp -p {shlex.quote(str(counter))} "$s.XXXXXX" '
                       '>/dev/null; done\n'
                       f'exec {shlex.quote(REAL_POVRAY)} "$@"\n')
    return fake, counter


def _rendered(counter: Path) -> list[str]:
    """The frames' scenes the counting stand-in rendered, one entry per frame a call
    rendered, sorted."""
    return sorted(p.name.rsplit(".", 1)[0] for p in counter.iterdir())


def test_two_concurrent_renders_render_each_frame_once(tmp_path):
    out = tmp_path / "out"
    run_pipeline("scenes", CONFIG, "--output", out, check=True)
    fake, counter = _counting_povray(tmp_path)
    processes = [subprocess.Popen([sys.executable, "-m", "pipeline", "render", str(CONFIG),
                                   "--output", str(out), "--quiet", "--workers", "2"],
                                  cwd=REPO, stderr=subprocess.PIPE, text=True,
                                  env={**os.environ, "POVRAY": str(fake)})
                 for _ in range(2)]
    outputs = [p.communicate(timeout=120)[1] for p in processes]
    assert all(p.returncode == 0 for p in processes), outputs
    assert _rendered(counter) == [f"frame_{k:04d}.pov" for k in range(9)]
    frames = out / NAME / "frames"
    assert all(png_problem(frames / f"frame_{k:04d}.png", 160, 90) is None for k in range(9))


def test_two_render_frame_commands_share_their_frames(tmp_path):
    # Make's per-frame command: two makes of one config run the same groups at once.
    out = tmp_path / "out"
    run_pipeline("scenes", CONFIG, "--output", out, check=True)
    fake, counter = _counting_povray(tmp_path)
    args = [sys.executable, "-m", "pipeline", "render-frame", str(out / NAME), "0", "1", "2",
            "3", "--style", "points", "--width", "160", "--height", "90", "--quality", "9",
            "--antialias", "0", "--threads", "1", "--retries", "3", "--timeout", "600",
            "--workers", "2", "--stage-digest", "test"]
    processes = [subprocess.Popen(args, cwd=REPO, stderr=subprocess.PIPE, text=True,
                                  env={**os.environ, "POVRAY": str(fake)}) for _ in range(2)]
    outputs = [p.communicate(timeout=120)[1] for p in processes]
    assert all(p.returncode == 0 for p in processes), outputs
    assert _rendered(counter) == [f"frame_{k:04d}.pov" for k in range(4)]


# --- 6. POV-Ray's render state files do not pile up -----------------------------------------------

def test_a_crashed_povray_leaves_nothing_behind(tmp_path, monkeypatch):
    fake = fake_povray(tmp_path / "povray", 'head -c 100 /dev/zero > "$out"\n'
                       'echo "Fatal error: out of memory" >&2\nexit 1\n')
    monkeypatch.setattr(povray, "POVRAY", str(fake))
    pipeline = Pipeline(load_config(CONFIG), tmp_path / "out", quiet=True)
    with pytest.raises(StageFailed):
        pipeline.update("render", [1])
    assert not partials(tmp_path / "out" / NAME)
    log = (tmp_path / "out" / NAME / "logs" / "frame_0001.log").read_text()
    assert "Fatal error: out of memory" in log and "\0" not in log


def test_a_povray_stopped_mid_render_leaves_no_render_state(tmp_path):
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    pipeline.update("scenes")
    job = pipeline.frame_jobs([0])[0]
    job = dataclasses.replace(job, settings=dict(job.settings, width=1920, height=1080))
    frames = Path(job.png).parent
    seen, done = [], threading.Event()

    def watch():
        while not done.is_set():
            seen.extend(frames.parent.rglob("*.pov-state"))
            time.sleep(0.02)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        with pytest.raises(RenderError, match="timed out after 1.5 s"):
            render_frame(job, timeout=1.5)
    finally:
        done.set()
        watcher.join()
    # Written to a file, POV-Ray keeps a render state beside it, 5-7% of a frame's CPU;
    # on standard output it keeps none.
    assert not seen
    assert not partials(tmp_path / NAME)
