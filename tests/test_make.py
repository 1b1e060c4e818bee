"""Make and the stage commands: incremental runs, staleness, and a killed run."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.formats.images import read_image

from .conftest import REPO

pytestmark = pytest.mark.slow
CASE = "points-dragon"


def make(*goals, output, config, check=True, timeout=600):
    result = subprocess.run(["make", *goals, f"CONFIG={config}", f"OUTPUT={output}"], cwd=REPO,
                            capture_output=True, text=True, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"make {goals} failed:\n{result.stdout}\n{result.stderr}")
    return result


@pytest.fixture
def config(tmp_path):
    """A copy of a small test config that the test may edit."""
    path = tmp_path / f"{CASE}.yaml"
    text = (REPO / "tests" / "configs" / f"{CASE}.yaml").read_text()
    path.write_text(text.replace("../../configs/", str(REPO / "configs") + "/"))
    return path


def mtimes(root):
    return {p.relative_to(root): p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


def test_second_make_does_nothing_and_render_change_skips_upstream(tmp_path, config):
    out = tmp_path / "out"
    first = make("movie", output=out, config=config)
    # From nothing, the plan's process goes on to the film; Make then has nothing to say.
    assert first.stdout.count(" -m pipeline ") == 1 and " --then movie" in first.stdout
    assert "Nothing to be done" not in first.stdout
    root = out / CASE
    movie = root / f"{CASE}.mp4"
    assert movie.is_file()
    assert (root / "report.html").is_file()            # the report is part of `make movie`
    before = mtimes(root)
    again = make("movie", output=out, config=config)   # how fast: `make bench`
    assert "Nothing to be done" in again.stdout
    assert mtimes(root) == before
    # Only render settings change: frames and movie are redone, nothing upstream.
    config.write_text(config.read_text().replace("width: 160", "width: 128"))
    third = make("movie", output=out, config=config)
    # One process plans again and runs the film; a stage it finds fresh says nothing.
    assert third.stdout.count(" -m pipeline ") == 1 and " --then movie" in third.stdout
    for stage in ("correspondence", "locus", "path", "points", "scenes"):
        assert f"{CASE}: {stage}" not in third.stderr
    assert f"{CASE}: render: 9 frames" in third.stderr
    after = mtimes(root)
    for name in ("locus.npz", "path.csv", "points/frame_0000.ply", "scenes/frame_0000.pov"):
        assert after[Path(name)] == before[Path(name)]
    assert read_image(root / "frames" / "frame_0000.png").shape[1] == 128
    # A new seed recomputes the points, not the locus.
    config.write_text(config.read_text().replace("seed: 3", "seed: 4"))
    fourth = make("movie", output=out, config=config)
    assert f"{CASE}: points:" in fourth.stderr and f"{CASE}: locus" not in fourth.stderr
    # Editing an IFS file the config uses recomputes from the locus on.
    ifs = config.parent / "final.yaml"
    ifs.write_text((REPO / "configs/ifs/sierpinski.yaml").read_text())
    config.write_text(config.read_text().replace(str(REPO / "configs/ifs/sierpinski.yaml"),
                                                 str(ifs)))
    make("movie", output=out, config=config)             # same maps: nothing upstream
    ifs.write_text(ifs.read_text().replace("[0.5, 0.0, 0.0, 0.5, 0.0, 0.0]",
                                           "[0.45, 0.0, 0.0, 0.5, 0.0, 0.0]"))
    fifth = make("movie", output=out, config=config)
    assert f"{CASE}: locus" in fifth.stderr and (root / f"{CASE}.mp4").is_file()


def test_a_stage_goal_from_nothing_is_one_process_and_then_up_to_date(tmp_path, config):
    # The path's pictures are written beside the points, here made to end after them, and
    # the path is stamped then: the points must be touched, or Make would run a second process
    # to find them fresh.
    slow, started = tmp_path / "slow_pictures.py", tmp_path / "started"
    slow.write_text("import sys, time\n"
                    f"open({str(started)!r}, 'a').write(' '.join(sys.argv[1:2]) + '\\n')\n"
                    "import pipeline.cli, pipeline.stages.path as path\n"
                    "write = path._write_for_people\n"
                    "path._write_for_people = lambda *a: (time.sleep(1.0), write(*a))\n"
                    "sys.argv = ['pipeline'] + sys.argv[1:]\n"
                    "sys.exit(pipeline.cli.main())\n")
    out = tmp_path / "out"
    command = ["make", "points", f"CONFIG={config}", f"OUTPUT={out}",
               f"PIPE={sys.executable} {slow}"]
    first = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stdout + first.stderr
    assert started.read_text().split() == ["plan"] and " --then points" in first.stdout
    root = out / CASE
    assert (root / "locus.png").stat().st_mtime > (root / "points/frame_0000.ply").stat().st_mtime
    question = subprocess.run(["make", "-q", "points", f"CONFIG={config}", f"OUTPUT={out}"],
                              cwd=REPO, capture_output=True, text=True, timeout=60)
    assert question.returncode == 0, question.stdout + question.stderr


def test_a_dry_run_from_nothing_makes_the_plan_and_runs_nothing(tmp_path, config):
    # Make remakes its plan even with -n; the plan's process must not go on to the film then.
    out = tmp_path / "out"
    result = make("-n", "movie", output=out, config=config)
    assert " -m pipeline movie " in result.stdout and "--then" not in result.stdout
    assert not (out / CASE / "locus.npz").exists() and not (out / CASE / "frames").exists()
    assert "Nothing to be done" not in make("movie", output=out, config=config).stdout
    assert (out / CASE / f"{CASE}.mp4").is_file()


def test_killed_make_leaves_nothing_half_written_and_resumes(tmp_path, config):
    out = tmp_path / "out"
    config.write_text(config.read_text().replace("frames: 9", "frames: 16"))
    process = subprocess.Popen(["make", "movie", f"CONFIG={config}", f"OUTPUT={out}", "-j1"],
                               cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    frames = out / CASE / "frames"
    deadline = time.time() + 300
    while time.time() < deadline:
        if len(list(frames.glob("frame_*.png"))) >= 3:
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done = sorted(frames.glob("frame_*.png"))
    assert 3 <= len(done) < 16
    for png in done:                      # whatever looks finished is a whole image
        assert read_image(png).shape == (90, 160, 3)
    assert not (out / CASE / f"{CASE}.mp4").exists()
    logs = {p.name: p.read_text() for p in (out / CASE / "logs").glob("*.log")}
    make("movie", output=out, config=config)
    assert len(list(frames.glob("frame_*.png"))) == 16
    for png in done:                      # frames finished before the kill were kept
        assert (out / CASE / "logs" / f"{png.stem}.log").read_text() == logs[f"{png.stem}.log"]
    assert (out / CASE / f"{CASE}.mp4").is_file()


def test_clean_removes_the_config_output(tmp_path, config):
    out = tmp_path / "out"
    make("path", output=out, config=config)
    assert (out / CASE / "path.csv").is_file()
    make("clean", output=out, config=config)
    assert not (out / CASE).exists()


def test_bad_config_stops_make_with_one_line(tmp_path, config):
    config.write_text(config.read_text().replace("fps: 8", "fps: zero"))
    result = make("movie", output=tmp_path / "out", config=config, check=False)
    assert result.returncode != 0
    assert f"{config}: fps: must be an integer" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("output", ["out dir", "out$HOME", "out%d", "out#1", "out'q", "out;x"])
def test_make_refuses_a_path_it_cannot_use_in_one_line(tmp_path, config, output):
    result = make("path", output=tmp_path / output, config=config, check=False)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "make cannot use a path" in lines[0]
    assert "python -m pipeline" in lines[0]                 # what to run instead
    assert not any(tmp_path.iterdir()) or set(p.name for p in tmp_path.iterdir()) == \
        {config.name}                                       # nothing was written


def test_make_preview_films_without_povray_and_then_does_nothing(tmp_path, config):
    out = tmp_path / "out"
    make("preview", output=out, config=config)
    root = out / CASE
    assert (root / "preview.mp4").is_file() and not (root / "frames").exists()
    again = make("preview", output=out, config=config)
    assert "Nothing to be done" in again.stdout


def test_a_density_movie_then_does_nothing_and_a_deleted_frame_is_made_again(tmp_path):
    # A density film has no .pov scenes: the movie's one rule must not wait for them.
    ifs = REPO / "configs" / "ifs"
    config = tmp_path / "dens.yaml"
    config.write_text(f"name: dens\nkeyframes: [{ifs / 'terdragon.yaml'}, {ifs / 'sierpinski.yaml'}]\n"
                      "frames: 6\nseed: 3\nstyle: density\nlocus: {resolution: 12}\n"
                      "render: {width: 96, height: 54}\npreview: {samples_per_pixel: 10}\n")
    out = tmp_path / "out"
    make("movie", output=out, config=config)
    assert "Nothing to be done" in make("movie", output=out, config=config).stdout
    (out / "dens" / "frames" / "frame_0002.png").unlink()
    again = make("movie", output=out, config=config)
    assert "dens: render: 1 frames" in again.stderr
    assert "Nothing to be done" in make("movie", output=out, config=config).stdout
