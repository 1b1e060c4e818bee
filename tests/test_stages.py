"""The stage table is the one declaration: the command line, Make, the keys and the code
trigger all follow it."""

import json
import shutil
import subprocess
import sys

import pytest

from pipeline.cli import _parser
from pipeline.engine.keys import key_documents
from pipeline.engine.runner import Pipeline
from pipeline.engine.runner import stage_function
from pipeline.formats.config import load_config
from pipeline.stages.graph import FRAME_STAGE, STAGES, downstream, stage, upstream

from .conftest import REPO

CONFIG = REPO / "tests" / "configs" / "points-dragon.yaml"


def test_every_stage_names_a_function_and_known_stages():
    names = [s.name for s in STAGES]
    assert len(set(names)) == len(names)
    for s in STAGES:
        assert callable(stage_function(s)), s.run
        assert set(s.after) <= set(names[:names.index(s.name)]), f"{s.name} runs before {s.after}"
        assert s.writes, f"{s.name} writes nothing"
    assert [s.name for s in upstream("scenes")] == ["correspondence", "locus", "path", "points"]
    assert [s.name for s in downstream("points")] == ["scenes", "render", "movie", "report"]


def test_every_config_key_a_stage_reads_exists():
    config = load_config(CONFIG)
    docs = key_documents(config.value)
    assert list(docs) == [s.name for s in STAGES]
    assert docs["render"]["config"]["render.width"] == config.render.width
    # An IFS is keyed by its maps.
    assert docs["correspondence"]["config"]["keyframes"][0]["maps"]


def test_the_command_line_has_one_command_per_stage():
    commands = _parser()._subparsers._group_actions[0].choices
    for s in STAGES:
        assert s.name in commands, s.name
        assert commands[s.name].description == s.doc


def test_make_help_lists_every_stage_goal():
    result = subprocess.run(["make", "help"], cwd=REPO, capture_output=True, text=True,
                            check=True)
    for s in STAGES:
        assert f"  {s.make_goal} " in result.stdout, s.make_goal


def test_the_make_include_has_a_goal_and_a_rule_per_stage(tmp_path):
    include = tmp_path / "plan.mk"
    subprocess.run([sys.executable, "-m", "pipeline", "plan", CONFIG, "--output", tmp_path,
                    "--makefile", include, "--jobs", "2"], check=True)
    text = include.read_text()
    root = tmp_path / "points-dragon"

    def targets(s):
        return " ".join([f"{root}/.stamps/{s.name}.key"]
                        + [str(root / w.format(name=root.name, locus="locus"))
                           for w in s.writes if "{frame}" not in w])
    after_frames = {s.name for s in downstream(FRAME_STAGE)} - {"preview"}
    for s in STAGES:
        assert f"\n{s.make_goal}: " in text, s.make_goal
        if not s.per_frame and s.name not in after_frames:
            # The stamp and the stage's own outputs are the targets of one rule.
            assert f"\n{targets(s)} &: " in text, s.name
    assert text.count("render-frame $(D)") == 2            # a group of frames per job
    # The movie and its report: one rule, one process that runs every stale stage itself.
    film = [stage("movie")] + [s for s in STAGES if s.part_of == "movie"]
    rule = text[text.index(f"\n{' '.join(targets(s) for s in film)} &: "):]
    recipe = rule.splitlines()[2]
    assert recipe == "\t$(PIPE) movie $(CONFIG) --output $(OUTPUT) $(QFLAG)"
    prerequisites = rule.splitlines()[1].split(" &: ")[1]
    assert "frames/frame_0000.png" not in prerequisites      # no frame rule runs first
    assert f"{root}/keys/points.json" in prerequisites and "MOVIE_INPUTS" in prerequisites


def _checkout_copy(tmp_path):
    """The package, styles and configs in a folder of their own, to edit the code safely."""
    copy = tmp_path / "checkout"
    for part in ("pipeline", "scenes", "configs"):
        shutil.copytree(REPO / part, copy / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "tests" / "configs", copy / "tests" / "configs")
    return copy


def _keys(copy, out):
    # Run from the copy: `python -m` puts the working folder first on the path.
    subprocess.run([sys.executable, "-m", "pipeline", "plan", "tests/configs/points-dragon.yaml",
                    "--output", out], cwd=copy, check=True)
    return {s.name: json.loads((out / "points-dragon" / "keys" / f"{s.name}.json").read_text())
            for s in STAGES}


@pytest.mark.parametrize("module, stale", [
    ("maths/pacing.py", {"path", "points", "scenes", "preview"}),
    ("maths/path.py", {"correspondence", "locus", "path", "points", "scenes", "preview",
                       "report"}),
    ("scene/spheres.py", {"scenes"}),
    ("tools/povray.py", {"render"}),
])
def test_editing_a_stages_code_makes_it_and_what_follows_stale(tmp_path, module, stale):
    copy = _checkout_copy(tmp_path)
    before = _keys(copy, tmp_path / "out")
    source = copy / "pipeline" / module
    source.write_text(source.read_text() + "\n# an edit\n")
    after = _keys(copy, tmp_path / "out")
    changed = {name for name in before if before[name] != after[name]}
    # Frames are keyed by the content of their scenes, and the movie by the frames' own stamps
    # at run time: an edit upstream reaches them only if it changes what they are made from.
    assert changed == stale


def test_a_stage_knows_what_the_update_goes_on_to(tmp_path, monkeypatch):
    # The path stage loads the compiled chaos game only when the points follow in this process.
    import pipeline.stages.path as path_stage
    seen = []
    original = path_stage.compute_path

    def recording(run):
        seen.append((run.goes_on_to("path"), run.goes_on_to("points"),
                     run.goes_on_to("preview")))
        original(run)
    monkeypatch.setattr(path_stage, "compute_path", recording)
    config = load_config(CONFIG)
    Pipeline(config, tmp_path / "a", quiet=True).update("path")
    Pipeline(config, tmp_path / "b", quiet=True).update("points")
    assert seen == [(True, False, False), (True, True, False)]


@pytest.mark.parametrize("goal, count, loads", [
    ("path", 200_000, False),       # nothing after the path in this process
    ("points", 200_000, True),      # 9 x 200,000 points: the points play the compiled game
    ("points", 6000, False),        # 54,000 points: numpy's loop, no numba
    ("preview", 6000, True),        # the preview renders with the compiled loops
])
def test_the_path_loads_the_compiled_game_only_for_what_follows_it(tmp_path, write, goal,
                                                                   count, loads, monkeypatch):
    import pipeline.stages.path as path_stage
    import pipeline.stages.points as points_stage
    import pipeline.stages.preview as preview_stage
    loaded = []

    class Loaded(Exception):
        pass

    def recording():
        loaded.append(True)
        raise Loaded          # the answer is known: the stages after it need not run
    text = CONFIG.read_text().replace("../../configs/", f"{REPO}/configs/")
    config = load_config(write("c.yaml", text.replace("count: 6000", f"count: {count}")))
    # The loci first, so that the path is what loads (not the film while they are computed).
    Pipeline(config, tmp_path / "out", quiet=True).update("locus")
    for stage_module in (points_stage, preview_stage):
        monkeypatch.setattr(stage_module, "load_compiled_chaos_game", recording)
        monkeypatch.setattr(stage_module, "compiled_chaos_game_loaded", lambda: False)
    planned = []
    monkeypatch.setattr(path_stage, "plan_film", lambda *a, **k: planned.append(1) or 1 / 0)
    try:
        Pipeline(config, tmp_path / "out", quiet=True).update(goal)
    except (Loaded, ZeroDivisionError):
        pass
    assert loaded == ([True] if loads else [])
    assert planned == ([] if loads else [1])    # before the path's planning, when at all


def test_a_pass_checks_each_stage_once_and_the_next_update_looks_again(tmp_path, monkeypatch):
    # The movie and its report are one pass: the report does not read and hash every frame
    # again.  An update after the pass looks at the files again.
    run = Pipeline(load_config(CONFIG), tmp_path / "out", quiet=True)
    checked = []
    original = Pipeline.is_fresh
    monkeypatch.setattr(Pipeline, "is_fresh",
                        lambda self, name: checked.append(name) or original(self, name))
    with run.one_pass():
        run.update("path")
        assert {"correspondence", "locus", "path"} <= set(checked)
        checked.clear()
        run.update("path")
        assert not {"correspondence", "path"} & set(checked)
    path = tmp_path / "out" / "points-dragon" / "path.csv"
    path.unlink()
    checked.clear()
    run.update("path")
    assert "path" in checked and path.is_file()
    checked.clear()
    run.update("path")                          # outside a pass, each update is its own
    assert "path" in checked


@pytest.mark.slow
def test_a_missing_output_makes_its_stage_run_again(tmp_path):
    out = tmp_path / "out"
    run = lambda goal: subprocess.run(["make", goal, f"CONFIG={CONFIG}", f"OUTPUT={out}"],
                                      cwd=REPO, capture_output=True, text=True, check=True)
    run("path")
    (out / "points-dragon" / "locus.png").unlink()
    assert "pipeline path " in run("path").stdout
    assert (out / "points-dragon" / "locus.png").is_file()
    # Through a later goal too, and then nothing is left to do.
    run("scenes")
    (out / "points-dragon" / "locus.png").unlink()
    assert "pipeline path " in run("scenes").stdout
    assert (out / "points-dragon" / "locus.png").is_file()
    assert "Nothing to be done" in run("scenes").stdout


@pytest.mark.slow
def test_a_no_op_make_runs_no_python(tmp_path):
    # The plan is remade only when what it was made from changed: a no-op `make` starts no
    # process of the pipeline (`make bench` times it).
    out = tmp_path / "out"
    subprocess.run(["make", "path", f"CONFIG={CONFIG}", f"OUTPUT={out}"], cwd=REPO,
                   capture_output=True, text=True, check=True)
    again = subprocess.run(["make", "path", f"CONFIG={CONFIG}", f"OUTPUT={out}", "--debug=b"],
                           cwd=REPO, capture_output=True, text=True, check=True)
    assert "pipeline" not in again.stdout.replace("Nothing to be done", "")
    assert "Must remake target '/" not in again.stdout     # no file, the plan included


def test_two_configs_with_one_name_in_one_output_are_refused(tmp_path, write):
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    first, second = write("a/points.yaml", text), write("b/points.yaml", text)
    Pipeline(load_config(first), tmp_path / "out", quiet=True).update("locus")
    result = subprocess.run([sys.executable, "-m", "pipeline", "locus", second, "--output",
                             tmp_path / "out"], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert str(first) in result.stderr and str(second) in result.stderr
    # The first config still runs, and the second does in an OUTPUT of its own.
    Pipeline(load_config(first), tmp_path / "out", quiet=True).update("path")
    Pipeline(load_config(second), tmp_path / "other", quiet=True).update("locus")
