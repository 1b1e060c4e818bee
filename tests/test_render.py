"""POV-Ray for real: frames render, failures are reported, and outputs are whole."""

from pathlib import Path

import numpy as np
import pytest

from pipeline.formats.config import load_config
from pipeline.formats.images import read_image
from pipeline.engine.frames import parse_frame_range, shard_frames
from pipeline.tools.povray import RenderError, render_frame
from pipeline.engine.runner import Pipeline
from pipeline.formats.errors import StageFailed

from .conftest import REPO, run_pipeline

pytestmark = pytest.mark.slow
CONFIG = REPO / "tests" / "configs" / "points-dragon.yaml"


def test_render_writes_frames_logs_and_skips_fresh_ones(tmp_path):
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    assert pipeline.update("render", [0, 7]) == 2
    root = tmp_path / "points-dragon"
    image = read_image(root / "frames" / "frame_0007.png")
    assert image.shape == (90, 160, 3)
    assert image.std() > 0.02                    # not a blank frame
    log = (root / "logs" / "frame_0007.log").read_text()
    assert "host" in log and "seconds" in log
    assert pipeline.update("render", [0, 7]) == 0          # identical inputs: nothing to do
    assert not list((root / "frames").glob(".*partial*"))


def test_a_failing_frame_is_named_and_the_others_finish(tmp_path):
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    pipeline.update("scenes")
    root = tmp_path / "points-dragon"
    broken = root / "scenes" / "frame_0002.pov"
    broken.write_text(broken.read_text() + "\nthis is not SDL {\n")
    with pytest.raises(StageFailed, match="frame"):
        pipeline.update("render", [1, 2, 3])
    assert (root / "frames" / "frame_0001.png").is_file()
    assert (root / "frames" / "frame_0003.png").is_file()
    assert not (root / "frames" / "frame_0002.png").exists()
    job = pipeline.frame_jobs([2])[0]
    with pytest.raises(RenderError, match="frame 2: POV-Ray failed on") as info:
        render_frame(job, retries=0)
    assert str(broken) in str(info.value) and "frame 2" in str(info.value)
    assert info.value.tail                       # the end of POV-Ray's own message


def test_render_command_exit_status_on_failure(tmp_path):
    run_pipeline("scenes", CONFIG, "--output", tmp_path, check=True)
    pov = tmp_path / "points-dragon" / "scenes" / "frame_0001.pov"
    pov.write_text("#include \"no-such-file.inc\"\n")
    result = run_pipeline("render", CONFIG, "--output", tmp_path, "--frames", "0-1", "--quiet")
    assert result.returncode == 1
    assert "frame 1" in result.stderr and str(pov) in result.stderr
    assert "Traceback" not in result.stderr
    assert (tmp_path / "points-dragon" / "frames" / "frame_0000.png").is_file()


def test_frame_ranges_and_shards():
    assert parse_frame_range("0-3,7", 10) == [0, 1, 2, 3, 7]
    with pytest.raises(ValueError, match="5-12 is outside 0-9"):
        parse_frame_range("5-12", 10)
    frames = list(range(10))
    shards = [shard_frames(frames, i, 3) for i in range(3)]
    assert sorted(sum(shards, [])) == frames
    assert {len(s) for s in shards} <= {3, 4}
    assert [shard_frames([0, 1], i, 4) for i in range(4)] == [[0], [1], [], []]


def test_cloud_with_real_scattering_media_renders(tmp_path, write):
    text = (REPO / "tests/configs/cloud-small.yaml").read_text()
    text = text.replace("../../configs/", str(REPO / "configs") + "/")
    config = write("scatter.yaml", text + "scene: {cloud_media: scattering}\n")
    pipeline = Pipeline(load_config(config), tmp_path, quiet=True)
    pipeline.update("render", [4])
    root = tmp_path / "cloud-small"
    assert "#declare CloudScattering = 1;" in (root / "scenes/frame_0004.pov").read_text()
    image = read_image(root / "frames/frame_0004.png")
    centre = image[30:60, 60:100].mean(axis=(0, 1))
    corner = image[:10, :10].mean(axis=(0, 1))
    assert centre.mean() > corner.mean() + 0.1          # a bright cloud against the sky
    assert corner[2] > corner[0]                        # the sky is blue


def test_no_flicker_between_frames(tmp_path):
    # Frame-to-frame change follows the motion: no frame jumps away from its neighbours.
    config = load_config(REPO / "tests/configs/tree-grow.yaml")
    pipeline = Pipeline(config, tmp_path, quiet=True)
    pipeline.update("render")
    frames = [read_image(tmp_path / config.name / "frames" / f"frame_{k:04d}.png")
              for k in range(config.frames)]
    steps = np.array([np.abs(b - a).mean() for a, b in zip(frames, frames[1:])])
    assert steps.min() > 0                                  # it moves
    assert steps.max() < 3 * np.median(steps)               # and moves smoothly
    # A frame that is not between its neighbours would show as a step back and forth.
    for a, b, c in zip(frames, frames[1:], frames[2:]):
        assert np.abs(c - a).mean() > 0.5 * max(np.abs(b - a).mean(), np.abs(c - b).mean())


def test_a_relative_output_folder_works_from_anywhere(tmp_path):
    result = run_pipeline("render", CONFIG, "--output", "out", "--frames", "0", "--quiet",
                          cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "points-dragon" / "frames" / "frame_0000.png").is_file()


def test_povray_errors_are_quoted_not_its_statistics(tmp_path):
    run_pipeline("scenes", CONFIG, "--output", tmp_path, check=True)
    pov = tmp_path / "points-dragon" / "scenes" / "frame_0000.pov"
    pov.write_text(pov.read_text().replace('#include "points.inc"', "sphere { <0, 0, 0> }"))
    result = run_pipeline("render", CONFIG, "--output", tmp_path, "--frames", "0", "--quiet")
    assert result.returncode == 1
    message = result.stderr.split("POV-Ray failed on", 1)[1]
    assert "error" in message.lower() and "Render Time" not in message


@pytest.mark.parametrize("maps", [
    "[[0, 0, 0, 0, 0.5, 0.5], [0, 0, 0, 0, 0.5, 0.5]]",          # one point
    "[[0.5, 0, 0, 0, 0, 0], [0.5, 0, 0, 0, 0.5, 0]]",             # a segment, no height
])
@pytest.mark.parametrize("style", ["cloud", "tree"])
def test_a_degenerate_attractor_still_films(tmp_path, write, maps, style):
    # Its framing once divided by a zero side (a traceback in the scenes stage).
    config = write("flat.yaml", f"name: flat\ninitial: {{maps: {maps}}}\nfinal: {{maps: {maps}}}\n"
                   f"frames: 2\nstyle: {style}\nlocus: {{resolution: 4}}\npoints: {{count: 300}}\n"
                   "render: {width: 32, height: 18}\n")
    result = run_pipeline("movie", config, "--output", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    image = read_image(tmp_path / "out" / "flat" / "frames" / "frame_0001.png")
    assert image.shape == (18, 32, 3) and np.isfinite(image).all()


@pytest.mark.parametrize("unbuffered", [True, False])
def test_a_frame_is_done_once_its_image_is_whole_not_when_povray_exits(tmp_path, monkeypatch,
                                                                        unbuffered):
    # POV-Ray 3.7 waits about 0.35 s after its last statistics, idle, before it exits; the
    # frame is done before that.  Without stdbuf its image comes whole only at the exit.
    import time

    import psutil

    from pipeline.formats.png import png_problem
    from pipeline.tools import children, povray
    if not unbuffered:
        monkeypatch.setattr(povray, "_UNBUFFERED", [])
    elif not povray._UNBUFFERED:
        pytest.skip("no stdbuf on this machine")
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    pipeline.update("scenes")
    job = pipeline.frame_jobs([0])[0]
    assert render_frame(job) == "rendered"
    log = open(job.log).read()
    assert png_problem(job.png, 160, 90) is None and "CPU-seconds total" in log
    povrays = lambda: [p for p in psutil.Process().children(recursive=True)  # noqa: E731
                       if "povray" in p.name() and p.status() != psutil.STATUS_ZOMBIE]
    assert ("exit not awaited" in log) == unbuffered
    assert bool(povrays()) == unbuffered            # still in its wait, for a moment
    deadline = time.monotonic() + 10
    while (povrays() or children._children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not povrays() and not children._children   # it ended on its own, and was reaped


# --- several frames in one POV-Ray (its animation mode) -----------------------------------------

def _frames_of(pipeline: Pipeline, frames: list[int]):
    return [read_image(pipeline.ws.frame_png(k), as_bytes=True) for k in frames]


def test_frames_rendered_in_one_povray_match_frames_rendered_alone(tmp_path):
    from pipeline.tools.povray import render_frames
    alone = Pipeline(load_config(CONFIG), tmp_path / "alone", quiet=True)
    alone.update("scenes")
    for job in alone.frame_jobs([0, 3, 4, 5]):
        assert render_frame(job) == "rendered"
    together = Pipeline(load_config(CONFIG), tmp_path / "together", quiet=True)
    together.update("scenes")
    jobs = together.frame_jobs([0, 3, 4, 5])
    # Each frame is told as soon as it is kept: its image in place, the next ones not yet.
    told = []

    def on_frame(job, status):
        later = [j for j in jobs if j.frame > job.frame]
        told.append((job.frame, status, job.is_fresh(),
                     any(Path(j.png).exists() for j in later)))

    assert [status for _, status in render_frames(jobs, on_frame=on_frame)] == ["rendered"] * 4
    assert told == [(k, "rendered", True, False) for k in (0, 3, 4, 5)]
    for a, b in zip(_frames_of(alone, [0, 3, 4, 5]), _frames_of(together, [0, 3, 4, 5])):
        assert np.array_equal(a, b)
    for k, job in enumerate(jobs):
        assert job.is_fresh()
        log = open(job.log).read()
        # Its own statistics only, and how it was rendered.
        assert log.count("Trace Time:") == 1 and log.count("CPU-seconds total") == 3, log
        assert f"run: frame {k + 1} of 4 of one POV-Ray (frames 0 3 4 5)" in log
        assert log.startswith(f"frame {job.frame} host ") and " exit 0 started " in log
    scenes = together.ws.root / "scenes"
    assert not list(scenes.glob(".frames.*")) and not list(scenes.parent.rglob("*partial*"))
    assert [status for _, status in render_frames(jobs)] == ["skipped"] * 4


def test_a_frame_povray_fails_on_in_a_run_is_named_and_the_rest_render(tmp_path):
    import fcntl

    from pipeline.tools.povray import render_frames
    pipeline = Pipeline(load_config(CONFIG), tmp_path, quiet=True)
    pipeline.update("scenes")
    broken = pipeline.ws.root / "scenes" / "frame_0002.pov"
    broken.write_text(broken.read_text() + "\nthis is not SDL {\n")
    jobs = pipeline.frame_jobs(list(range(6)))
    # Frame 5 is another process's (its lock held): left to it, not waited for.
    lock = jobs[5].lock_path()
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        statuses = dict((job.frame, status) for job, status in render_frames(jobs))
    assert [statuses[k] for k in (0, 1, 3, 4)] == ["rendered"] * 4 and statuses[5] == "busy"
    assert isinstance(statuses[2], RenderError) and str(broken) in str(statuses[2])
    assert not pipeline.ws.frame_png(2).exists() and not pipeline.ws.frame_png(5).exists()
    # Frames 0 and 1 came from the run; 2 failed there, alone again, and 3 and 4 alone.
    logs = {k: open(jobs[k].log).read() for k in range(5)}
    assert "run: frame 1 of 5" in logs[0] and "run: frame 2 of 5" in logs[1]
    assert all("run: frame" not in logs[k] for k in (2, 3, 4))
    assert "failed" in logs[2]
