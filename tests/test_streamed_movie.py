"""One process for the whole film: POV-Ray starts on the first scene while the others are
written, the path's pictures are written beside the render, and `make movie` is one rule."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.errors import StageFailed
from pipeline.formats.images import read_image
import pipeline.stages.path as path_stage

from .conftest import REPO

pytestmark = pytest.mark.slow
CONFIG = REPO / "tests" / "configs" / "points-dragon.yaml"


def _config(tmp_path, frames=24):
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    path = tmp_path / "points-dragon.yaml"
    path.write_text(text.replace("frames: 9", f"frames: {frames}"))
    return load_config(path)


def _started(log):
    return float(re.search(r"started ([0-9.]+)", log.read_text()).group(1))


def test_the_render_starts_before_the_last_scene_is_written(tmp_path):
    config = _config(tmp_path)
    pipeline = Pipeline(config, tmp_path / "out", quiet=True)
    assert pipeline.update("render") == config.frames
    root = tmp_path / "out" / config.name
    first_frame = min(_started(log) for log in (root / "logs").glob("frame_*.log"))
    last_scene = max(p.stat().st_mtime for p in (root / "scenes").glob("frame_*.pov"))
    assert first_frame < last_scene
    # Every frame is whole, and the scenes stage is stamped as if it had run alone.
    for k in range(config.frames):
        assert read_image(root / "frames" / f"frame_{k:04d}.png").shape == (90, 160, 3)
    assert pipeline.is_fresh("scenes") and pipeline.update("render") == 0


def test_the_path_pictures_are_written_beside_the_render_and_stamped_after(tmp_path):
    config = _config(tmp_path, frames=9)
    pipeline = Pipeline(config, tmp_path / "out", quiet=True)
    pipeline.update("render")
    root = tmp_path / "out" / config.name
    assert (root / "locus.png").is_file() and len(list((root / "ifs").glob("*.yaml"))) == 9
    source = (root / "ifs" / "frame_0004.yaml").read_text().splitlines()[1]
    assert re.fullmatch(r"source: morph points-dragon at u=0\.\d+, v=0\.\d+", source), source
    assert pipeline.is_fresh("path")
    # A fresh path stays fresh: a second run writes nothing of it again.
    stamp = (root / ".stamps" / "path.key").stat().st_mtime_ns
    Pipeline(config, tmp_path / "out", quiet=True).update("render")
    assert (root / ".stamps" / "path.key").stat().st_mtime_ns == stamp


def test_a_failure_in_the_background_fails_the_run_and_leaves_the_stage_unstamped(
        tmp_path, monkeypatch):
    # A disk that fills while the pictures are drawn cannot be arranged for one thread only.
    def no_room(*_):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(path_stage, "_draw_loci", no_room)
    config = _config(tmp_path, frames=9)
    pipeline = Pipeline(config, tmp_path / "out", quiet=True)
    with pytest.raises(StageFailed, match=r"path \(beside the render\): .*No space"):
        pipeline.update("points")
    root = tmp_path / "out" / config.name
    assert (root / "points" / "frame_0008.ply").is_file()        # the points went on
    assert not (root / ".stamps" / "path.key").exists()           # the path is not done
    monkeypatch.undo()
    Pipeline(config, tmp_path / "out", quiet=True).update("points")
    assert (root / "locus.png").is_file() and (root / ".stamps" / "path.key").exists()


def test_the_background_work_takes_only_what_the_render_leaves(tmp_path, monkeypatch):
    # Recorded from inside the forked process: its priority, its session and, where the
    # kernel schedules sessions as groups (autogroup), its group's nice value.
    seen = tmp_path / "seen.txt"

    def record(*_):
        autogroup = Path("/proc/self/autogroup")
        seen.write_text(f"{os.getpriority(os.PRIO_PROCESS, 0)} {os.getsid(0) == os.getpid()} "
                        f"{autogroup.read_text().split()[-1] if autogroup.exists() else 19}")
    monkeypatch.setattr(path_stage, "_draw_loci", record)
    config = _config(tmp_path, frames=9)
    Pipeline(config, tmp_path / "out", quiet=True).update("points")
    assert seen.read_text() == "19 True 19"
    # ... which are the forked process's own: this one runs as it did.
    assert (os.getpriority(os.PRIO_PROCESS, 0), os.getsid(0) == os.getpid()) != (19, True)


DRIVER = ("import sys, time\n"
          "import pipeline.stages.path as path\n"
          "path._draw_loci = lambda *args: time.sleep(60)   # the pictures take their time\n"
          "from pipeline.cli import main\n"
          "sys.exit(main(sys.argv[1:]))\n")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_background_work_too(tmp_path, signum):
    # Only the main process gets the signal (as from `kill` or a timeout), while the path's
    # background work is still running: it is ended at once, and the path is not stamped.
    config = _config(tmp_path, frames=24)
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-c", DRIVER, "movie", str(config.file),
                                "--output", str(out)], cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    logs = out / config.name / "logs"
    deadline = time.monotonic() + 120
    while not list(logs.glob("frame_*.log")) and time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        time.sleep(0.02)
    helpers = psutil.Process(process.pid).children(recursive=True)
    assert any("python" in p.name() for p in helpers)       # the background work
    sent = time.monotonic()
    process.send_signal(signum)
    try:
        _, stderr = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 128 + signum, stderr
    assert time.monotonic() - sent < 5
    assert stderr.strip().splitlines()[-1] == "interrupted" and "Traceback" not in stderr
    assert not (out / config.name / ".stamps" / "path.key").exists()
    deadline = time.monotonic() + 5
    while any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in helpers) \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in helpers)


def test_a_failed_render_keeps_the_finished_path_stamped(tmp_path, monkeypatch):
    import pipeline.tools.povray as povray
    monkeypatch.setattr(povray, "POVRAY", "false")              # every frame fails
    config = _config(tmp_path, frames=9)
    pipeline = Pipeline(config, tmp_path / "out", quiet=True)
    with pytest.raises(StageFailed, match="frame"):
        pipeline.update("render")
    root = tmp_path / "out" / config.name
    assert pipeline.is_fresh("path") and (root / "locus.png").is_file()
    assert pipeline.is_fresh("scenes")


def test_the_background_work_ends_with_a_killed_run(tmp_path):
    # The work runs in a session of its own, out of reach of a kill of the run's process
    # group; it ends when the run's process does, even by SIGKILL, which nothing can catch.
    config = _config(tmp_path, frames=24)
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-c", DRIVER, "movie", str(config.file),
                                "--output", str(out)], cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
    logs = out / config.name / "logs"
    deadline = time.monotonic() + 120
    while not list(logs.glob("frame_*.log")) and time.monotonic() < deadline:
        assert process.poll() is None
        time.sleep(0.02)
    helpers = [p for p in psutil.Process(process.pid).children(recursive=True)
               if "python" in p.name()]
    assert helpers                                            # the background work
    process.kill()
    process.wait()
    gone, alive = psutil.wait_procs(helpers, timeout=5)
    for p in alive:
        p.kill()
    assert not alive
    assert not (out / config.name / ".stamps" / "path.key").exists()


# --- loading what later stages need while the loci are computed -------------------------------

AHEAD = ("import json, os, sys, time\n"
         "import pipeline.stages.locus as locus, pipeline.stages.points as points\n"
         "from pipeline.engine.runner import Pipeline\n"
         "from pipeline.formats.errors import InputError, StageFailed\n"
         "seen, how = sys.argv[1], sys.argv[2]\n"
         "def note(what, **more):\n"
         "    with open(seen, 'a') as f:\n"
         "        f.write(json.dumps(dict(what=what, pid=os.getpid(), t=time.time(), **more)) + '\\n')\n"
         "import pipeline.stages.path as path\n"
         "compute = locus.compute_locus\n"
         "def computed(run):\n"
         "    note('locus started')\n"
         "    if how == 'fails': raise StageFailed('the locus broke')\n"
         "    if how == 'bad input': raise InputError('x.yaml', 'locus', 'the locus broke', 3)\n"
         "    if how == 'slow': time.sleep(60)\n"
         "    compute(run); note('locus done')\n"
         "def noted(load):\n"
         "    def loaded():\n"
         "        note('loading'); return load()\n"
         "    return loaded\n"
         "locus.compute_locus = computed\n"
         "points.load_compiled_chaos_game = noted(points.load_compiled_chaos_game)\n"
         "path.load_route_search = noted(path.load_route_search)\n"
         "if how == 'in turn': Pipeline._load_while_the_loci_are_computed = lambda *a: None\n"
         "note('film')\n"
         "from pipeline.cli import main\n"
         "sys.exit(main(sys.argv[3:]))\n")


def _ahead(tmp_path, how, goal="scenes", out="out"):
    text = (REPO / "tests" / "configs" / "cloud-small.yaml").read_text()
    config = tmp_path / "cloud-small.yaml"
    # Points enough for the compiled chaos game (9 x 120,000): what the film loads meanwhile.
    config.write_text(text.replace("../../configs/", str(REPO / "configs") + "/")
                      .replace("count: 20000", "count: 120000"))
    seen = tmp_path / f"{out}.jsonl"
    process = subprocess.Popen([sys.executable, "-c", AHEAD, str(seen), how, goal, str(config),
                                "--output", str(tmp_path / out)], cwd=REPO,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    return process, seen


def _notes(seen):
    import json
    return [json.loads(line) for line in seen.read_text().splitlines()]


def _first_notes(seen):
    """Each kind of note as it was first written."""
    first = {}
    for n in _notes(seen):
        first.setdefault(n["what"], n)
    return first


def test_the_film_loads_what_it_will_need_while_a_forked_process_computes_the_loci(tmp_path):
    process, seen = _ahead(tmp_path, "ahead")
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    notes = _first_notes(seen)
    film = notes["film"]["pid"]
    assert notes["loading"]["pid"] == film != notes["locus done"]["pid"]
    assert notes["loading"]["t"] < notes["locus done"]["t"]      # while, not after
    assert err.count("locus 16 x 16") == 1 and "Traceback" not in err
    # The same files as a film that computes the loci first and loads after.
    process, seen = _ahead(tmp_path, "in turn", out="in-turn")
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    notes = _first_notes(seen)
    assert notes["locus done"]["pid"] == notes["film"]["pid"]
    a, b = tmp_path / "out" / "cloud-small", tmp_path / "in-turn" / "cloud-small"
    for name in ["correspondence.json", "locus.npz", "path.csv", "points/bounds.npz",
                 "scenes/frame_0004.pov", "scenes/frame_0004.df3"]:
        if name.endswith(".json"):      # it records its own seconds
            strip = lambda p: re.sub(r'"seconds": [0-9.]+', "", p.read_text())  # noqa: E731
            assert strip(a / name) == strip(b / name)
        else:
            assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.parametrize("how, status", [("fails", 1), ("bad input", 2)])
def test_an_error_in_the_forked_loci_is_said_once_by_the_film(tmp_path, how, status):
    process, seen = _ahead(tmp_path, how, goal="movie")
    _, err = process.communicate(timeout=300)
    assert err.count("the locus broke") == 1 and "Traceback" not in err, err
    assert process.returncode == status                 # as if met in the film's process
    if how == "bad input":
        assert "error: x.yaml: locus: the locus broke, got 3" in err
    # Met once, in the forked process, and said by the film's.
    film = next(n["pid"] for n in _notes(seen) if n["what"] == "film")
    assert [n["pid"] != film for n in _notes(seen) if n["what"] == "locus started"] == [True]
    assert not (tmp_path / "out" / "cloud-small" / ".stamps" / "locus.key").exists()


@pytest.mark.parametrize("how", ["SIGTERM to the film", "SIGINT to the group", "SIGKILL"])
def test_a_stop_while_the_loci_are_computed_ends_both_processes(tmp_path, how):
    process, seen = _ahead(tmp_path, "slow", goal="movie")
    deadline = time.monotonic() + 120
    while not (seen.exists() and "locus started" in seen.read_text()) \
            and time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        time.sleep(0.02)
    helpers = psutil.Process(process.pid).children(recursive=True)
    assert helpers
    if how == "SIGINT to the group":        # Ctrl-C: every process of the run gets it
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGTERM if how == "SIGTERM to the film" else signal.SIGKILL)
    try:
        _, err = process.communicate(timeout=20)
    finally:
        process.kill()
    if how != "SIGKILL":
        signum = signal.SIGTERM if how == "SIGTERM to the film" else signal.SIGINT
        assert process.returncode == 128 + signum, err
        assert err.strip().splitlines()[-1] == "interrupted" and "Traceback" not in err
    gone, alive = psutil.wait_procs(helpers, timeout=5)
    for p in alive:
        p.kill()
    assert not alive
