"""Keyframe sequences and loops through the stages: every rule of a film, measured on the files
the pipeline writes (path.csv, correspondence.json, the loci, the points)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml

from pipeline.engine.keys import key_documents
from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.errors import InputError
from pipeline.formats.ifs_file import load_ifs
from pipeline.formats.ply import read_ply
from pipeline.maths.ifs import fixed_point
from pipeline.maths.pacing import corresponding_points
from pipeline.maths.path import MAX_DETOUR, near_ends

from .conftest import REPO
from .test_sequence import dijkstra_length, same_maps, widest_by_union_find

IFS = REPO / "configs" / "ifs"


def film_config(write, name, keyframes, **overrides):
    doc = {"name": name, "keyframes": [str(IFS / f"{k}.yaml") if isinstance(k, str) else k
                                       for k in keyframes],
           "frames": 48, "seed": 3, "style": "points", "points": {"count": 4000},
           "locus": {"resolution": 32}}
    doc.update(overrides)
    return load_config(write(f"{name}.yaml", yaml.safe_dump(doc)))


def run_points(config, tmp_path):
    run = Pipeline(config, tmp_path, quiet=True)
    run.update("points")
    return run


def path_rows(run):
    with open(run.ws.path_csv, newline="") as handle:
        return list(csv.DictReader(handle))


def point_steps(run, loop=False):
    """The mean distance corresponding points move from each frame to the next (and from the
    last back to the first in a loop), from the points files."""
    frames = [read_ply(run.ws.frame_ply(k)) for k in range(run.frames)]
    xyz = [np.stack([f["x"], f["y"], f["z"]], axis=1) for f in frames]
    pairs = list(zip(xyz[:-1], xyz[1:])) + ([(xyz[-1], xyz[0])] if loop else [])
    return np.array([np.linalg.norm(b - a, axis=1).mean() for a, b in pairs])


def frame_maps(run, k):
    ifs = load_ifs(run.ws.frame_ifs(k))
    return ifs.linear, ifs.translation


def writer(folder):
    """The `write` fixture's function, for a module-wide folder."""
    def write(name, text):
        path = folder / name
        path.write_text(text)
        return path
    return write


@pytest.fixture(scope="module")
def sequence_run(tmp_path_factory):
    """Three keyframes of 3, 4 and 2 maps, eased (the default)."""
    folder = tmp_path_factory.mktemp("sequence")
    config = film_config(writer(folder), "three", ["sierpinski", "tree", "heighway-dragon"])
    return run_points(config, folder)


@pytest.fixture(scope="module")
def loop_run(tmp_path_factory):
    """A loop through three keyframes with a hold."""
    folder = tmp_path_factory.mktemp("loop")
    config = film_config(writer(folder), "ring", ["cloud-cumulus",
                                         {"ifs": str(IFS / "cloud-stratus.yaml"), "hold": 3},
                                         "cloud-puffs"], loop=True, frames=40)
    return run_points(config, folder)


def test_a_sequence_writes_one_locus_per_segment_and_a_segment_column(sequence_run):
    ws = sequence_run.ws
    for k in (0, 1):
        assert ws.root.joinpath(f"locus_{k:02d}.npz").is_file()
        assert ws.root.joinpath(f"locus_{k:02d}.png").is_file()
    assert not ws.root.joinpath("locus.npz").exists()
    rows = path_rows(sequence_run)
    assert list(rows[0]) == ["frame", "segment", "u", "v", "connected", "clearance"]
    segments = [int(r["segment"]) for r in rows]
    assert segments[0] == 0 and segments[-1] == 1 and sorted(segments) == segments
    assert all(r["connected"] == "true" for r in rows)


def test_every_keyframe_is_some_frame_exactly(sequence_run, loop_run):
    for run in (sequence_run, loop_run):
        for keyframe in run.config.keyframes:
            assert any(same_maps(*frame_maps(run, k), keyframe.linear, keyframe.translation)
                       for k in range(run.frames)), (run.config.name, keyframe.name)


def test_one_map_count_and_order_through_the_sequence(sequence_run):
    counts = {load_ifs(sequence_run.ws.frame_ifs(k)).n_maps for k in range(sequence_run.frames)}
    assert counts == {4}
    weights = {tuple(load_ifs(sequence_run.ws.frame_ifs(k)).weights)
               for k in range(sequence_run.frames)}
    assert len(weights) == 1                                   # one set of weights for the film
    document = json.loads(sequence_run.ws.correspondence_json.read_text())
    assert document["maps"] == 4 and len(document["chain"]) == 3


def test_eased_steps_change_gently_and_never_stall_at_a_keyframe(sequence_run):
    steps = point_steps(sequence_run)
    median = np.median(steps)
    assert np.abs(np.diff(steps)).max() <= 0.25 * median
    rows = path_rows(sequence_run)
    segment = np.array([int(r["segment"]) for r in rows])
    handover = int(np.flatnonzero(np.diff(segment))[0]) + 1      # the frame of keyframe 1
    assert steps[handover - 1] >= 0.5 * median and steps[handover] >= 0.5 * median
    assert steps[0] < 0.5 * median                               # the ease at the start


def test_without_ease_every_step_is_near_the_median(write, tmp_path):
    config = film_config(write, "flat", ["sierpinski", "tree", "heighway-dragon"],
                         path={"ease": False})
    steps = point_steps(run_points(config, tmp_path))
    ratio = steps / np.median(steps)
    assert ratio.min() >= 0.6 and ratio.max() <= 1.6, ratio


def test_a_loop_plays_on_repeat(loop_run):
    rows = path_rows(loop_run)
    assert rows[-1]["segment"] == "2"
    first = read_ply(loop_run.ws.frame_ply(0))
    last = read_ply(loop_run.ws.frame_ply(loop_run.frames - 1))
    assert not np.array_equal(first["x"], last["x"])           # the last frame is not the first
    steps = point_steps(loop_run, loop=True)
    moving = steps[steps > 0]
    ratio = moving / np.median(moving)
    assert ratio.min() >= 0.6 and ratio.max() <= 1.6, ratio      # the wrap step included
    assert (steps == 0).sum() == 2                               # the hold: shown 3 times
    assert loop_run.ws.root.joinpath("locus_02.npz").is_file()   # the closing segment's locus


def test_a_segment_that_needs_a_detour_keeps_room_to_spare(write, tmp_path):
    # Paired by geometry, the Sierpinski triangle and the tree have no straight connected way:
    # the route must go round the disconnected region.
    config = film_config(write, "detour", ["sierpinski", "tree", "sierpinski"],
                         correspondence=["geometric", "auto"], locus={"resolution": 48})
    run = run_points(config, tmp_path)
    rows = path_rows(run)
    with np.load(run.ws.locus_npz(0)) as data:
        connected = data["connected"]
    assert not connected.all()
    mine = [r for r in rows if r["segment"] == "0"]
    u = np.array([float(r["u"]) for r in mine])
    v = np.array([float(r["v"]) for r in mine])
    assert np.abs(u - v).max() > 0.05                            # not the diagonal
    clearance = np.array([float(r["clearance"]) for r in mine])
    widest = widest_by_union_find(connected)
    bottleneck = clearance[~near_ends(u, v)].min()
    assert bottleneck >= 0.5 * widest, (bottleneck, widest)
    length = np.hypot(np.diff(np.append(u, 1.0)), np.diff(np.append(v, 1.0))).sum()
    assert length <= MAX_DETOUR * dijkstra_length(connected) / 1.0824
    assert all(r["connected"] == "true" for r in mine)


def test_correspondence_auto_is_explained_in_a_line_and_a_file(write, tmp_path, capsys):
    config = film_config(write, "pairs", ["terdragon", "sierpinski"], frames=12)
    Pipeline(config, tmp_path).update("correspondence")
    line = [x for x in capsys.readouterr().err.splitlines() if "correspondence 0" in x]
    assert len(line) == 1 and "widest connected route" in line[0]
    document = json.loads((tmp_path / "pairs" / "correspondence.json").read_text())
    segment = document["segments"][0]
    assert segment["mode"] == "auto" and len(segment["candidates"]) == 6
    assert segment["chosen"]["width"] >= segment["geometric"]["width"]
    assert segment["chosen"]["pairs"] == document["pairings"][0]


def test_pairings_are_scored_no_finer_than_the_films_own_locus(write, tmp_path, capsys):
    # Scoring candidates on a grid finer than the one that plans the path only costs time
    # (seconds per candidate at hundreds of maps); a coarser film locus sets the grid.
    config = film_config(write, "coarse", ["terdragon", "sierpinski"], frames=12,
                         locus={"resolution": 8})
    Pipeline(config, tmp_path).update("correspondence")
    line = [x for x in capsys.readouterr().err.splitlines() if "correspondence 0" in x]
    assert len(line) == 1 and "on a 8 x 8 locus" in line[0]
    finer = film_config(write, "coarse", ["terdragon", "sierpinski"], frames=12,
                        locus={"resolution": 40})
    run = Pipeline(finer, tmp_path, quiet=True)
    assert not run.is_fresh("correspondence")
    run.update("correspondence")
    reason = json.loads(run.ws.correspondence_json.read_text())["segments"][0]["reason"]
    assert "on a 13 x 13 locus" in reason


def test_initial_and_final_are_keyframes_of_two(write):
    a, b = str(IFS / "sierpinski.yaml"), str(IFS / "tree.yaml")
    old = load_config(write("old.yaml", yaml.safe_dump({"name": "x", "initial": a, "final": b})))
    new = load_config(write("new.yaml", yaml.safe_dump({"name": "x", "keyframes": [a, b]})))
    assert key_documents(old.value) == key_documents(new.value)
    assert old.segments == new.segments == 1


def test_a_two_keyframe_film_keeps_locus_npz(write, tmp_path):
    config = film_config(write, "two", ["terdragon", "sierpinski"], frames=12)
    run = Pipeline(config, tmp_path, quiet=True)
    run.update("path")
    assert (tmp_path / "two" / "locus.npz").is_file()
    assert (tmp_path / "two" / "locus.png").is_file()


@pytest.mark.parametrize("overrides, message", [
    ({"keyframes": ["a.yaml"]}, r"keyframes: must be a list of two or more IFS"),
    ({"keyframes": [{"ifs": "a.yaml", "hold": 0}, "b.yaml"]}, r"keyframes: must be a list"),
    ({"initial": "a.yaml"}, r"initial: keyframes replaces initial and final"),
    ({"correspondence": ["auto"]}, r"correspondence: must have one entry per segment \(2\)"),
    ({"correspondence": [[0, 1, 2], [0, 0, 1]]},
     r"correspondence\[1\]: must not repeat an index"),
    ({"frames": 2}, r"frames: must leave at least 3 frames"),
    ({"hold": 20, "frames": 30}, r"frames: must leave at least 3 frames"),
    ({"loop": "yes"}, r"loop: must be true or false"),
    ({"path": {"route": "scenic"}}, r"path\.route: must be one of roomy, shortest"),
])
def test_bad_sequences_name_the_key_and_the_rule(write, overrides, message):
    doc = {"name": "bad", "keyframes": [str(IFS / "sierpinski.yaml"),
                                        str(IFS / "terdragon.yaml"),
                                        str(IFS / "sierpinski.yaml")]}
    doc.update(overrides)
    with pytest.raises(InputError, match=message):
        load_config(write("bad.yaml", yaml.safe_dump(doc)))


def test_a_loops_closing_correspondence_must_follow_from_the_others(write, tmp_path):
    config = film_config(write, "closing", ["sierpinski", "terdragon"], loop=True, frames=12,
                         correspondence=[[0, 1, 2], [1, 2, 0]])
    with pytest.raises(InputError, match=r"correspondence\[1\]: in a loop the closing segment"):
        Pipeline(config, tmp_path, quiet=True).update("correspondence")


def test_corresponding_points_of_3d_ifs_are_einsums_to_the_bit():
    # The 3-D pacing loop spells einsum's sums out for speed; it must be einsum's arithmetic
    # exactly, or the frames of a 3-D film would move when it changed.
    rng = np.random.default_rng(7)
    m, n, chains, burn_in, steps = 9, 6, 128, 24, 2
    linear = rng.uniform(-0.6, 0.6, (m, n, 3, 3)) * 10.0 ** rng.integers(-2, 1, (m, n, 3, 3))
    translation = rng.uniform(-2, 2, (m, n, 3))
    cumulative = np.cumsum(rng.uniform(0.1, 1, n))
    cumulative /= cumulative[-1]
    got = corresponding_points(linear, translation, cumulative, rng=np.random.default_rng(3),
                               chains=chains, steps=steps, burn_in=burn_in)
    draws = np.random.default_rng(3).random((burn_in + steps, chains))
    choice = np.minimum(np.searchsorted(cumulative, draws, side="right"), n - 1)
    x = np.broadcast_to(fixed_point(linear[:, 0], translation[:, 0])[:, None],
                        (m, chains, 3)).copy()
    expected = []
    for step in range(burn_in + steps):
        k = choice[step]
        x = np.einsum("mcij,mcj->mci", linear[:, k], x) + translation[:, k]
        if step >= burn_in:
            expected.append(x)
    expected = np.stack(expected, axis=1).reshape(m, steps * chains, 3)
    assert got.shape == expected.shape
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))


@pytest.mark.parametrize("n", [2, 3])
def test_the_compiled_pacing_game_is_numpys_to_the_bit(n, monkeypatch):
    # Once a film's process has loaded the chaos game's kernels, its pacing plays them; its
    # frames must not move by a bit for it.  Sizes, zeros, weights (ties, zero weights, more
    # maps than the kernels' linear scan) and scales vary.
    from pipeline.maths import chaos
    from pipeline.maths import ifs as ifs_module
    rng = np.random.default_rng(n)
    cases = []
    for trial in range(14):
        m = int(rng.integers(1, 40))
        maps = int(rng.integers(17, 40)) if trial % 4 == 3 else int(rng.integers(1, 9))
        scale = 10.0 ** rng.integers(-3, 1, (m, maps, n, n))
        linear = rng.uniform(-0.6, 0.6, (m, maps, n, n)) * scale
        linear[..., 0, -1] *= trial % 3 != 0          # exact zeros: their products are +-0
        weights = rng.uniform(0.0, 1.0, maps) * (rng.random(maps) > 0.3 * (trial % 2))
        weights[0] += 0.1
        cumulative = np.cumsum(weights)
        cumulative /= cumulative[-1]
        cumulative[-1] = 1.0
        sizes = dict(chains=int(rng.integers(1, 300)) if trial else 1,
                     steps=int(rng.integers(1, 4)), burn_in=int(rng.integers(0, 30)))
        cases.append((linear, rng.uniform(-2, 2, (m, maps, n)), cumulative, sizes))

    def play():
        return [corresponding_points(linear, translation, cumulative,
                                     rng=np.random.default_rng(i), **sizes)
                for i, (linear, translation, cumulative, sizes) in enumerate(cases)]
    monkeypatch.setattr(ifs_module, "_compiled_loop", None)
    expected = play()
    ifs_module.load_compiled_chaos_game()
    calls = []
    compiled = chaos.run_family
    monkeypatch.setattr(chaos, "run_family", lambda *a, **k: calls.append(1) or compiled(*a, **k))
    got = play()
    assert len(calls) == len(cases)                    # the compiled game played every case
    for g, want in zip(got, expected):
        assert g.shape == want.shape
        assert np.array_equal(g.view(np.int64), want.view(np.int64))


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_the_shape_change_is_norms_mean_to_the_bit(n):
    # mean_displacement spells out numpy.linalg.norm's sums (pipeline/maths/pacing.py): a
    # different order of the squares' sums would move frames by a rounding.
    from pipeline.maths.pacing import mean_displacement
    rng = np.random.default_rng(n)
    for scale in (1e-9, 1.0, 3e7):
        points = rng.standard_normal((17, 2048, n)) * scale
        expected = np.linalg.norm(np.diff(points, axis=0), axis=-1).mean(axis=1)
        assert mean_displacement(points).tobytes() == expected.tobytes()
