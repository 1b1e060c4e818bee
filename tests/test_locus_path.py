import csv

import numpy as np
import pytest

from pipeline.formats.locus_npz import read_locus
from pipeline.formats.config import load_config
from pipeline.maths.connectivity import DEFAULT_TOLERANCE, is_connected
from pipeline.formats.ifs_file import load_ifs
from pipeline.maths.locus import Locus
from pipeline.maths.path import plan_path
from pipeline.engine.runner import Pipeline

from .conftest import REPO, run_pipeline

LOCUS_TOLERANCE = DEFAULT_TOLERANCE   # the config default, which the checks must match
EVEN_SPACING = 1.05         # longest / shortest step of an un-eased path (measured: 1.012)
MAX_TURN_DEG = 30           # heading change between frames round the hole (measured: 27)
EASE_FIRST_STEP = 0.2       # eased first step / middle step (measured: 0.05)
MAX_DISCONNECTED = 0.25     # frames disconnected to cross a 5/33-wide wall (measured: 0.14 of them)


def grid_locus(connected):
    r = connected.shape[0]
    return Locus(u=np.linspace(0, 1, r), v=np.linspace(0, 1, r), connected=connected,
                 tolerance=LOCUS_TOLERANCE)


def test_path_goes_round_an_obstacle_smoothly_and_evenly():
    r = 41
    u, v = np.meshgrid(np.linspace(0, 1, r), np.linspace(0, 1, r))
    connected = np.hypot(u - 0.5, v - 0.5) > 0.25          # a hole on the diagonal
    locus = grid_locus(connected)
    inside = lambda a, b: np.hypot(a - 0.5, b - 0.5) > 0.25
    path = plan_path(locus, frames=60, ease=False, test=inside)
    assert (path.u[0], path.v[0]) == (0.0, 0.0) and (path.u[-1], path.v[-1]) == (1.0, 1.0)
    assert path.connected.all() and path.message is None
    steps = np.hypot(np.diff(path.u), np.diff(path.v))
    assert steps.max() / steps.min() < EVEN_SPACING       # evenly spaced along its length
    # Smooth: the heading turns little between frames (no sharp corner).
    heading = np.unwrap(np.arctan2(np.diff(path.v), np.diff(path.u)))
    assert np.abs(np.diff(heading)).max() < np.radians(MAX_TURN_DEG)
    diagonal = plan_path(locus, frames=60, mode="diagonal", ease=False, test=inside)
    assert not diagonal.connected.all() and diagonal.message


def test_ease_slows_the_ends():
    locus = grid_locus(np.ones((9, 9), bool))
    path = plan_path(locus, frames=30, ease=True)
    steps = np.hypot(np.diff(path.u), np.diff(path.v))
    assert steps[0] < EASE_FIRST_STEP * steps[len(steps) // 2]
    np.testing.assert_allclose(path.u, path.v)


def test_no_connected_route_keeps_the_disconnected_stretch_short():
    r = 33
    connected = np.ones((r, r), bool)
    connected[:, 14:19] = False                            # a wall across the whole square
    path = plan_path(grid_locus(connected), frames=64, ease=False)
    assert not path.route_connected and "no route" in path.message
    bad = ~path.connected
    assert 0 < bad.sum() <= 64 * MAX_DISCONNECTED
    assert np.all(np.diff(np.flatnonzero(bad)) == 1)       # one stretch, crossed once


def test_locus_matches_the_exact_test_and_is_cached(tmp_path):
    config = load_config(REPO / "tests" / "configs" / "points-dragon.yaml")
    pipeline = Pipeline(config, tmp_path, quiet=True)
    pipeline.update("locus")
    locus = read_locus(pipeline.ws.locus_npz())
    with np.load(tmp_path / config.name / "locus.npz") as data:
        assert data["connected"].shape == (16, 16) and data["connected"].dtype == bool
        np.testing.assert_array_equal(data["u"], np.linspace(0, 1, 16))
        np.testing.assert_array_equal(data["connected"], locus.connected)
    family = pipeline.sequence.families[0]
    for vi, ui in [(0, 0), (15, 15), (3, 11), (12, 4)]:
        ifs = family.at(locus.u[ui], locus.v[vi])
        assert locus.connected[vi, ui] == is_connected(ifs.linear, ifs.translation,
                                                       tolerance=LOCUS_TOLERANCE)
    stamp = tmp_path / config.name / ".stamps" / "locus.key"
    before = (tmp_path / config.name / "locus.npz").stat().st_mtime_ns
    Pipeline(config, tmp_path, quiet=True).update("locus")
    assert (tmp_path / config.name / "locus.npz").stat().st_mtime_ns == before
    assert stamp.is_file()


def read_path(root):
    with open(root / "path.csv", newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
def test_sierpinski_tree_path_stays_connected_where_the_diagonal_does_not(tmp_path, write):
    text = f"""name: st
initial: {REPO}/configs/ifs/sierpinski.yaml
final: {REPO}/configs/ifs/tree.yaml
frames: 40
locus: {{resolution: 32}}
correspondence: geometric
"""
    config = write("st.yaml", text)
    result = run_pipeline("path", config, "--output", tmp_path)
    assert result.returncode == 0, result.stderr
    rows = read_path(tmp_path / "st")
    assert list(rows[0]) == ["frame", "segment", "u", "v", "connected", "clearance"]
    assert (float(rows[0]["u"]), float(rows[0]["v"])) == (0.0, 0.0)
    assert (float(rows[-1]["u"]), float(rows[-1]["v"])) == (1.0, 1.0)
    assert all(r["connected"] == "true" for r in rows)
    # every frame's IFS file exists, reads back, and is connected at its exact (u, v)
    for k in (0, 13, 27, 39):
        ifs = load_ifs(tmp_path / "st" / "ifs" / f"frame_{k:04d}.yaml")
        assert is_connected(ifs.linear, ifs.translation, tolerance=LOCUS_TOLERANCE)
    diagonal = write("sd.yaml", text.replace("name: st", "name: sd")
                     + "path: {mode: diagonal}\n")
    result = run_pipeline("path", diagonal, "--output", tmp_path)
    assert result.returncode == 0
    assert "leaves the connected region" in result.stderr
    assert any(r["connected"] == "false" for r in read_path(tmp_path / "sd"))


@pytest.mark.slow
def test_disconnected_end_warns_in_one_line_and_exits_0(tmp_path, write):
    config = write("cd.yaml", f"""name: cd
initial: {REPO}/configs/ifs/cantor-dust.yaml
final: {REPO}/configs/ifs/sierpinski.yaml
frames: 24
locus: {{resolution: 16}}
""")
    result = run_pipeline("path", config, "--output", tmp_path)
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning")]
    assert len(warnings) == 1 and "keyframe 0 (cantor-dust) is itself disconnected" in warnings[0]
    rows = read_path(tmp_path / "cd")
    assert rows[0]["connected"] == "false" and rows[-1]["connected"] == "true"
