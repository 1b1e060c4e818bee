"""Tests for pipeline.connectivity: Hata's criterion on known attractors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.maths import connectivity
from pipeline.maths.connectivity import connected_batch, is_connected, piece_graph


# --- IFS builders: (N, n, n) linear parts and (N, n) translations ------------------------------

def similarities(factors, translations):
    """Complex similarities z -> factor * z + translation as real 2x2 maps."""
    lam = np.asarray(factors, dtype=complex)
    t = np.asarray(translations, dtype=complex)
    linear = np.stack([np.stack([lam.real, -lam.imag], -1),
                       np.stack([lam.imag, lam.real], -1)], -2)
    return linear, np.stack([t.real, t.imag], -1)


def homotheties(ratio, points):
    """Maps x -> ratio * x + (1 - ratio) * p for each point p: fixed points at the p."""
    p = np.asarray(points, dtype=float)
    n_maps, n = p.shape
    return np.tile(ratio * np.eye(n), (n_maps, 1, 1)), (1 - ratio) * p


TRIANGLE = [(0.0, 0.0), (1.0, 0.0), (0.5, np.sqrt(3) / 2)]
SQUARE = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
CUBE = [(x, y, z) for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)]
TETRAHEDRON = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, np.sqrt(3) / 2, 0.0),
               (0.5, np.sqrt(3) / 6, np.sqrt(2 / 3))]


def line_pair(r):
    """{r x, r x + 1 - r} on the x axis of the plane (y is contracted by r too)."""
    return homotheties(r, [(0.0, 0.0), (1.0, 0.0)])


def heighway():
    return similarities([(1 + 1j) / 2, -(1 - 1j) / 2], [0, 1])


def terdragon():
    lam = 0.5 - 0.5j / np.sqrt(3)
    return similarities([lam, 1j / np.sqrt(3), lam], [0, lam, 1 - lam])


def levy_c():
    return similarities([(1 - 1j) / 2, (1 + 1j) / 2], [0, (1 - 1j) / 2])


def koch():
    rot = np.exp(1j * np.pi / 3) / 3
    return similarities([1 / 3, rot, np.conj(rot), 1 / 3],
                        [0, 1 / 3, 0.5 + 1j * np.sqrt(3) / 6, 2 / 3])


def twin_dragon():
    lam = (1 - 1j) / 2
    return similarities([lam, lam], [0, lam])


def rotation(deg, scale):
    a = np.radians(deg)
    return scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def tree(trunk_first=True):
    """A zero-width trunk [[0, 0], [0, 0.5]] under a three-branch crown based at (0, 0.5)."""
    linear = [np.array([[0.0, 0.0], [0.0, 0.5]]), rotation(35, 0.6), rotation(-35, 0.6),
              rotation(0, 0.45)]
    translation = [(0.0, 0.0), (0.0, 0.5), (0.0, 0.5), (0.0, 0.5)]
    if not trunk_first:
        linear, translation = linear[::-1], translation[::-1]
    return np.array(linear), np.array(translation)


def fern():
    """The Barnsley fern (Barnsley 1988): a singular stem map and three leaves."""
    linear = np.array([[[0.0, 0.0], [0.0, 0.16]],
                       [[0.85, 0.04], [-0.04, 0.85]],
                       [[0.2, -0.26], [0.23, 0.22]],
                       [[-0.15, 0.28], [0.26, 0.24]]])
    translation = np.array([[0.0, 0.0], [0.0, 1.6], [0.0, 1.6], [0.0, 0.44]])
    return linear, translation


CONNECTED = {
    "sierpinski": homotheties(0.5, TRIANGLE),
    "heighway": heighway(),
    "terdragon": terdragon(),
    "levy_c": levy_c(),
    "koch": koch(),
    "twin_dragon": twin_dragon(),
    "tree": tree(),
    "tree_trunk_last": tree(trunk_first=False),
    "fern": fern(),
    "tetrahedron": homotheties(0.5, TETRAHEDRON),
    "triangle_0.53": homotheties(0.53, TRIANGLE),
    "triangle_0.55": homotheties(0.55, TRIANGLE),
    "line_0.55": line_pair(0.55),
    "square_0.55": homotheties(0.55, SQUARE),
}

DISCONNECTED = {
    "triangle_0.45": homotheties(0.45, TRIANGLE),
    "triangle_0.47": homotheties(0.47, TRIANGLE),
    "line_0.45": line_pair(0.45),
    "square_0.45": homotheties(0.45, SQUARE),
    "cantor_dust": homotheties(1 / 3, SQUARE),
    "cantor_dust_3d": homotheties(1 / 3, CUBE),
    "pm1_0.45": similarities([0.45, 0.45], [1, -1]),
    "pm1_0.3+0.3i": similarities([0.3 + 0.3j] * 2, [1, -1]),
    "pm1_0.45i": similarities([0.45j] * 2, [1, -1]),
    "pm1_0.2-0.4i": similarities([0.2 - 0.4j] * 2, [1, -1]),
}


@pytest.mark.parametrize("name", sorted(CONNECTED))
def test_connected(name):
    assert is_connected(*CONNECTED[name])


@pytest.mark.parametrize("name", sorted(DISCONNECTED))
def test_disconnected(name):
    assert not is_connected(*DISCONNECTED[name])


def test_single_map_is_a_point():
    assert is_connected(np.array([[[0.5, 0.1], [0.0, 0.3]]]), np.array([[1.0, 2.0]]))


def test_degenerate_attractors():
    # All maps fixing the origin: the attractor is that one point.
    assert is_connected(np.array([0.5 * np.eye(2), 0.3 * np.eye(2)]), np.zeros((2, 2)))
    # Two copies of the same map: the pieces coincide.
    assert is_connected(np.array([0.5 * np.eye(2)] * 2), np.ones((2, 2)))
    # Constant maps: the attractor is their three values.
    assert not is_connected(np.zeros((3, 2, 2)), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))


def test_one_dimensional():
    assert is_connected(np.array([[[0.5]], [[0.5]]]), np.array([[0.0], [0.5]]))
    assert not is_connected(np.array([[[1 / 3]], [[1 / 3]]]), np.array([[0.0], [2 / 3]]))


def test_orientation_reversing_maps():
    # The triangle's symmetry fixing corner 0 (reflection in the line at 30 degrees) leaves the
    # corner piece unchanged as a set, so the attractor is still the Sierpinski triangle.
    linear, translation = homotheties(0.5, TRIANGLE)
    c, s = np.cos(np.pi / 3), np.sin(np.pi / 3)
    linear[0] = 0.5 * np.array([[c, s], [s, -c]])
    assert np.linalg.det(linear[0]) < 0
    assert is_connected(linear, translation)
    # x -> x / 2 and x -> 1 - x / 2 still fill [0, 1].
    assert is_connected(np.array([np.diag([0.5, 0.5]), np.diag([-0.5, 0.5])]),
                        np.array([[0.0, 0.0], [1.0, 0.0]]))
    # {lambda conj(z) +- 1}, |lambda| < 1/2: the pieces lie in disjoint discs.
    linear, translation = similarities([0.45j, 0.45j], [1, -1])
    assert not is_connected(linear @ np.diag([1.0, -1.0]), translation)


def test_piece_graph_koch_is_a_path():
    adj = piece_graph(*koch())
    expected = np.zeros((4, 4), dtype=bool)
    for i in range(3):
        expected[i, i + 1] = expected[i + 1, i] = True
    np.testing.assert_array_equal(adj, expected)


def test_piece_graph_square():
    # At ratio 1/2 the four quarters of the unit square all touch (diagonal ones at the center).
    adj = piece_graph(*homotheties(0.5, SQUARE))
    np.testing.assert_array_equal(adj, ~np.eye(4, dtype=bool))
    assert not piece_graph(*homotheties(0.45, SQUARE)).any()


def _check_batch(cases):
    linear = np.stack([c[0] for c in cases])
    translation = np.stack([c[1] for c in cases])
    batch = connected_batch(linear, translation)
    one = [is_connected(*c) for c in cases]
    assert batch.dtype == bool and batch.shape == (len(cases),)
    np.testing.assert_array_equal(batch, one)
    # Reversed order, to catch any state leaking between members of a batch.
    np.testing.assert_array_equal(connected_batch(linear[::-1], translation[::-1]), one[::-1])
    return one


def test_batch_matches_one_by_one():
    cases = [CONNECTED[k] for k in ("sierpinski", "terdragon")]
    cases += [DISCONNECTED[k] for k in ("triangle_0.45", "triangle_0.47")]
    cases += [homotheties(r, TRIANGLE) for r in (0.49, 0.5, 0.51)]
    assert _check_batch(cases) == [True, True, False, False, False, True, True]
    cases = [CONNECTED[k] for k in ("heighway", "levy_c", "twin_dragon", "line_0.55")]
    cases += [DISCONNECTED[k] for k in ("line_0.45", "pm1_0.45", "pm1_0.3+0.3i", "pm1_0.45i")]
    # Past |lambda| = 1/2 it depends on lambda: 0.6i gives a product of two Cantor sets of ratio
    # 0.36, 0.55 + 0.3i a gap of about 0.07 diameters; |lambda| >= 1/sqrt(2) is connected.
    cases += [similarities([lam] * 2, [1, -1]) for lam in (0.6j, 0.55 + 0.3j, 0.5 + 0.5j, 0.72)]
    assert _check_batch(cases) == [True] * 4 + [False] * 6 + [True] * 2


def test_batch_four_maps_and_3d():
    cases = [CONNECTED["koch"], CONNECTED["fern"], CONNECTED["tree"],
             DISCONNECTED["square_0.45"], DISCONNECTED["cantor_dust"]]
    linear = np.stack([c[0] for c in cases])
    translation = np.stack([c[1] for c in cases])
    np.testing.assert_array_equal(connected_batch(linear, translation),
                                  [True, True, True, False, False])
    cases = [homotheties(0.5, TETRAHEDRON), homotheties(0.4, TETRAHEDRON)]
    linear = np.stack([c[0] for c in cases])
    translation = np.stack([c[1] for c in cases])
    np.testing.assert_array_equal(connected_batch(linear, translation), [True, False])


def test_chunking_and_eviction_do_not_change_verdicts(monkeypatch):
    cases = [homotheties(r, SQUARE) for r in (0.3, 0.45, 0.49, 0.5, 0.52, 0.6)]
    cases += [CONNECTED[k] for k in ("koch", "fern", "tree", "tree_trunk_last")]
    linear = np.stack([c[0] for c in cases])
    translation = np.stack([c[1] for c in cases])
    expected = connected_batch(linear, translation)
    # Tiny chunks, and a memory bound so low that chunks shed IFS to be redone later (a chunk
    # holds IFS whose first children fit the bound: two 4-map IFS at 60).
    monkeypatch.setattr(connectivity, "_CHUNK", 3)
    monkeypatch.setattr(connectivity, "_MAX_LIVE", 60)
    evicted = []
    solve = connectivity._solve_chunk

    def counting(*args):
        result = solve(*args)
        evicted.append(int(result[2].sum()))
        return result
    monkeypatch.setattr(connectivity, "_solve_chunk", counting)
    np.testing.assert_array_equal(connected_batch(linear, translation), expected)
    assert sum(evicted) > 0, "nothing was evicted: the test no longer tests eviction"


def test_candidate_cap_resolves_as_meeting(monkeypatch):
    # The documented fallback: with no room for candidates every pair that is not discarded
    # at once counts as meeting.  The corner cubes at ratio 0.45 are 0.1 apart, but their
    # enclosing balls overlap, so the first test cannot rule them out; the corner squares of
    # Cantor dust are discarded at once by their support polygons.
    cubes = homotheties(0.45, CUBE)
    assert not is_connected(*cubes)
    monkeypatch.setattr(connectivity, "_MAX_CANDIDATES", 0)
    assert is_connected(*cubes)
    assert not is_connected(*homotheties(1 / 3, SQUARE))


def test_empty_batch():
    assert connected_batch(np.zeros((0, 3, 2, 2)), np.zeros((0, 3, 2))).shape == (0,)


@pytest.mark.parametrize("ratio", [1 / 3, 0.45, 0.49])
def test_tolerance_against_known_gap(ratio):
    # {r x, r x + 1 - r}: the attractor spans [0, 1] (diameter 1) and the pieces are [0, r] and
    # [1 - r, 1], with gap g = 1 - 2r.  The edge is certain once tau = tolerance >= g, certainly
    # absent once 1.1 tau < g, and may go either way in between.
    gap = 1 - 2 * ratio
    linear, translation = line_pair(ratio)
    for tolerance in (gap * 1.02, gap * 1.5):
        assert is_connected(linear, translation, tolerance=tolerance)
        assert piece_graph(linear, translation, tolerance=tolerance)[0, 1]
    for tolerance in (gap / 1.12, gap / 2):
        assert not is_connected(linear, translation, tolerance=tolerance)
        assert not piece_graph(linear, translation, tolerance=tolerance)[0, 1]


def test_tolerance_is_scale_invariant():
    linear, translation = homotheties(0.47, TRIANGLE)
    # The gap between corner pieces is 1 - 2 * 0.47 = 0.06 of the side, the diameter.
    assert is_connected(linear, translation, tolerance=0.07)
    assert not is_connected(linear, translation, tolerance=0.05)
    assert is_connected(linear, 1000 * translation, tolerance=0.07)
    assert not is_connected(linear, 1000 * translation, tolerance=0.05)


def test_bad_input():
    linear, translation = CONNECTED["sierpinski"]
    # connected_batch wants a batch: one IFS's (N, n, n) is one axis short.
    with pytest.raises(ValueError,
                       match=r"linear must have shape \(B, N, n, n\), got \(3, 2, 2\)"):
        connected_batch(linear, translation)
    with pytest.raises(ValueError, match=r"tolerance must be positive and finite, got 0\b"):
        is_connected(linear, translation, tolerance=0)
    with pytest.raises(ValueError,
                       match=r"translation must have shape \(1, 3, 2\), got \(1, 3, 1\)"):
        is_connected(linear, translation[:, :1])
    with pytest.raises(ValueError, match=r"every linear part must be a contraction"):
        is_connected(linear * 2.5, translation)


@settings(max_examples=30, deadline=None)
@given(ratio=st.one_of(st.floats(0.3, 0.46), st.floats(0.54, 0.7)),
       angle=st.floats(0, 2 * np.pi), stretch=st.floats(0.5, 2.0),
       shear=st.floats(-1.0, 1.0), offset=st.floats(-100, 100),
       order=st.permutations([0, 1, 2]))
def test_verdict_invariant_under_affine_change_of_coordinates(ratio, angle, stretch, shear,
                                                              offset, order):
    # Conjugating by x -> M x + c moves the attractor to M A + c.  Under the moderate
    # distortions drawn here the triangle family's corner gaps (at least 8% of the diameter, or
    # overlaps) stay far from the 1/200 band, and relabelling the maps changes nothing.
    linear, translation = homotheties(ratio, TRIANGLE)
    m = rotation(np.degrees(angle), 1.0) @ np.array([[stretch, shear], [0.0, 1.0]])
    c = np.array([offset, -offset / 2])
    inv = np.linalg.inv(m)
    conj_linear = m @ linear @ inv
    conj_translation = translation @ m.T + c - (conj_linear @ c[:, None])[..., 0]
    assert is_connected(conj_linear[order], conj_translation[order]) == (ratio > 0.5)
