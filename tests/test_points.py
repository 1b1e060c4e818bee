import numpy as np
import plyfile

from pipeline.formats.ifs_file import load_ifs
from pipeline.formats.ply import read_ply, write_ply
from pipeline.stages.points import frame_points

from .conftest import REPO

# Median point move allowed for a 0.1% / 0.0005 nudge of the maps (measured: about 0.002).
NEARBY_MEDIAN_MOVE = 0.01


def test_ply_is_read_by_an_independent_reader(tmp_path):
    ifs = load_ifs(REPO / "configs/ifs/sierpinski-tetrahedron.yaml")
    records = frame_points(ifs, 5000, seed=9)
    path = tmp_path / "f.ply"
    write_ply(path, records)
    data = plyfile.PlyData.read(str(path))
    assert not data.text and data.byte_order == "<"
    vertex = data["vertex"]
    assert [p.name for p in vertex.properties] == ["x", "y", "z", "map"]
    assert vertex.count == 5000
    np.testing.assert_array_equal(vertex["x"], records["x"])
    np.testing.assert_array_equal(vertex["map"], records["map"])
    assert vertex["map"].dtype == np.uint8 and vertex["x"].dtype == np.float32
    assert set(np.unique(vertex["map"])) == {0, 1, 2, 3}
    np.testing.assert_array_equal(read_ply(path), records)


def test_points_are_seeded_and_2d_has_z_zero():
    ifs = load_ifs(REPO / "configs/ifs/heighway-dragon.yaml")
    a, b = frame_points(ifs, 3000, seed=1), frame_points(ifs, 3000, seed=1)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, frame_points(ifs, 3000, seed=2))
    assert np.all(a["z"] == 0)


def test_nearby_ifs_give_nearby_points():
    # The same random words for every frame: a small change of maps moves points a little.
    ifs = load_ifs(REPO / "configs/ifs/sierpinski.yaml")
    from pipeline.maths.ifs import IFS
    nudged = IFS("n", ifs.linear * 1.001, ifs.translation + 0.0005, ifs.weights)
    a, b = frame_points(ifs, 4000, seed=5), frame_points(nudged, 4000, seed=5)
    moved = np.hypot(a["x"] - b["x"], a["y"] - b["y"])
    assert np.median(moved) < NEARBY_MEDIAN_MOVE


def test_points_move_continuously_through_the_whole_morph(tmp_path):
    # Frame to frame, no point jumps to another map: the movie does not sparkle.
    from pipeline.formats.config import load_config
    from pipeline.formats.ply import read_ply
    from pipeline.engine.runner import Pipeline
    pipeline = Pipeline(load_config(REPO / "tests/configs/tree-grow.yaml"), tmp_path, quiet=True)
    pipeline.update("points")
    frames = [read_ply(tmp_path / "tree-grow" / "points" / f"frame_{k:04d}.ply") for k in range(9)]
    for a, b in zip(frames, frames[1:]):
        assert np.array_equal(a["map"], b["map"])
