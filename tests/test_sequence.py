"""Keyframe sequences and loops in the maths: the map chain, frame placement, clearance and the
roomy route, and the correspondence chosen for connectedness."""

from __future__ import annotations

import heapq
import subprocess
import sys

import numpy as np
import pytest

from pipeline.formats.ifs_file import load_ifs
from pipeline.maths.correspondence import choose_pairing
from pipeline.maths.locus import Locus
from pipeline.maths.pacing import place_frames, ramp_steps
from pipeline.maths.path import (MAX_DETOUR, near_ends, node_clearance, plan_route,
                                 point_clearance, polyline_length, widest_bottleneck)
from pipeline.maths.sequence import (all_pairings, build_sequence, explicit_pairing,
                                     geometric_pairing, padded)

from .conftest import REPO

IFS_DIR = REPO / "configs" / "ifs"


def library(*names):
    return [load_ifs(IFS_DIR / f"{name}.yaml") for name in names]


def same_maps(a_linear, a_translation, b_linear, b_translation, tol=1e-9) -> bool:
    """Whether two IFS have the same set of maps, up to order and duplication."""
    def rows(linear, translation):
        return np.concatenate([linear.reshape(len(linear), -1), translation], axis=1)
    a, b = rows(a_linear, a_translation), rows(b_linear, b_translation)
    covered = lambda x, y: all(np.abs(y - r).max(axis=1).min() <= tol for r in x)  # noqa: E731
    return covered(a, b) and covered(b, a)


# --- the map chain ----------------------------------------------------------------------------

@pytest.mark.parametrize("loop", [False, True])
def test_a_chain_of_different_map_counts_keeps_one_identity_and_passes_every_keyframe(loop):
    keyframes = library("sierpinski", "tree", "heighway-dragon")      # 3, 4 and 2 maps
    sequence = build_sequence(keyframes, [None, None], loop=loop)
    assert sequence.n_maps == 4
    assert len(sequence.families) == (3 if loop else 2)
    assert sequence.chain.index.shape == (3, 4)
    for k, ifs in enumerate(keyframes):
        assert set(sequence.chain.index[k]) == set(range(ifs.n_maps))    # every map used
    for s, (a, b) in enumerate(sequence.segments):
        family = sequence.families[s]
        start, end = family.at(0.0, 0.0), family.at(1.0, 1.0)
        assert same_maps(start.linear, start.translation, keyframes[a].linear,
                         keyframes[a].translation)
        assert same_maps(end.linear, end.translation, keyframes[b].linear,
                         keyframes[b].translation)
    # Where one segment hands over to the next, the IFS is the same map for map, in order.
    for s in range(len(sequence.families) - 1):
        end, start = sequence.families[s].at(1.0, 1.0), sequence.families[s + 1].at(0.0, 0.0)
        np.testing.assert_allclose(end.linear, start.linear, atol=1e-12)
        np.testing.assert_allclose(end.translation, start.translation, atol=1e-12)
    if loop:
        end, start = sequence.families[-1].at(1.0, 1.0), sequence.families[0].at(0.0, 0.0)
        np.testing.assert_allclose(end.linear, start.linear, atol=1e-12)
    np.testing.assert_allclose(sequence.weights.sum(), 1.0)
    assert (sequence.weights > 0).all()


def test_two_keyframes_give_the_original_family_bit_for_bit():
    from pipeline.maths.morph import build_morph
    a, b = library("sierpinski", "tree")
    old = build_morph(a, b)
    new = build_sequence([a, b], [None], loop=False)
    family = new.families[0]
    for field in ("rotation0", "generator", "stretch0", "stretch1", "translation0",
                  "translation1"):
        np.testing.assert_array_equal(getattr(family, field), getattr(old, field), field)
    np.testing.assert_array_equal(new.weights, old.weights(0.5))


def test_a_written_correspondence_is_followed_and_padded_as_before():
    a, b = library("sierpinski", "tree")
    history = np.arange(3)
    pairing = explicit_pairing(a, b, history, [2, 0, 1])
    assert (0, 2) in pairing and (1, 0) in pairing and (2, 1) in pairing
    assert {j for _, j in pairing} == {0, 1, 2, 3}              # the fourth map reached too


def test_all_pairings_are_the_surjections_of_the_larger_side():
    assert len(all_pairings(3, 3)) == 6
    assert len(all_pairings(4, 3)) == 36
    assert len(all_pairings(3, 4)) == 36
    assert len(all_pairings(4, 2)) == 14
    for pairing in all_pairings(4, 2):
        assert {i for i, _ in pairing} == {0, 1, 2, 3} and {j for _, j in pairing} == {0, 1}


def test_geometric_pairing_is_cheapest_for_a_relabelled_copy():
    (a,) = library("sierpinski")
    order = np.array([2, 0, 1])
    shuffled = padded(a, order)
    assert geometric_pairing(a, shuffled) == [(0, 1), (1, 2), (2, 0)]


# --- frame placement --------------------------------------------------------------------------

def steps_of(placement, lengths):
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    s = ends[placement.segment] + placement.position
    return np.diff(s)


def test_frames_are_evenly_spaced_and_land_on_every_keyframe():
    lengths = [1.0, 2.5, 0.7]
    placement = place_frames(lengths, 60, loop=False, ease=False)
    steps = steps_of(placement, lengths)
    median = np.median(steps)
    assert steps.min() >= 0.9 * median and steps.max() <= 1.1 * median
    k = placement.keyframe_frames
    assert k[0] == 0 and k[-1] == 59 and np.all(np.diff(k) > 0)
    assert (placement.position[k[1:-1]] == 0.0).all()          # a keyframe starts its segment
    assert placement.position[-1] == pytest.approx(lengths[-1])


def test_a_loop_steps_back_to_its_start_like_any_other_step():
    lengths = [1.0, 2.0, 1.5]
    placement = place_frames(lengths, 45, loop=True, ease=True)   # ease never applies to loops
    steps = steps_of(placement, lengths)
    wrap = sum(lengths) - (np.concatenate([[0.0], np.cumsum(lengths)])[placement.segment[-1]]
                           + placement.position[-1])
    allsteps = np.append(steps, wrap)
    assert allsteps.min() >= 0.9 * np.median(allsteps) and allsteps.max() <= 1.1 * np.median(allsteps)
    assert placement.segment[-1] == 2 and placement.position[-1] < lengths[-1]  # not frame 0 again


def test_ease_ramps_only_the_ends_and_never_stalls_at_a_keyframe():
    lengths = [1.0, 1.0, 1.0]
    placement = place_frames(lengths, 96, loop=False, ease=True)
    steps = steps_of(placement, lengths)
    median = np.median(steps)
    assert np.abs(np.diff(steps)).max() <= 0.25 * median
    assert steps[0] < 0.1 * median and steps[-1] < 0.1 * median       # it eases in and out
    for k in placement.keyframe_frames[1:-1]:
        assert steps[k - 1] >= 0.5 * median and steps[k] >= 0.5 * median
    assert ramp_steps(96) == 12


def test_holds_repeat_a_keyframe_and_count_towards_the_frames():
    placement = place_frames([1.0, 1.0], 30, loop=False, ease=False, holds=[3, 1, 2])
    assert len(placement.segment) == 30
    k = placement.keyframe_frames
    assert k[0] == 0 and k[1] > 3
    assert (placement.position[:3] == 0).all() and placement.segment[2] == 0
    assert placement.position[3] > 0
    assert placement.position[-1] == placement.position[-2] == 1.0


# --- clearance and the roomy route ------------------------------------------------------------

def two_channels(resolution=41, narrow=2, wide=9):
    """A locus with a wall across it and two gaps: a narrow one near the straight line and a
    wide one a little aside."""
    connected = np.ones((resolution, resolution), dtype=bool)
    r = resolution
    band = slice(r // 2 - 2, r // 2 + 3)                        # a horizontal wall
    connected[band, :] = False
    connected[band, r // 2 - narrow // 2:r // 2 - narrow // 2 + narrow] = True   # narrow gap
    connected[band, r // 8:r // 8 + wide] = True                                # wide gap
    grid = np.linspace(0, 1, r)
    return Locus(u=grid, v=grid, connected=connected, tolerance=0.005)


def widest_by_union_find(connected):
    """The widest route's bottleneck by another method: nodes added in order of falling value
    until the two ends join (Kruskal's maximum spanning tree)."""
    rows, cols = connected.shape
    value = np.where(connected, node_clearance(connected), -1.0)
    vv, uu = np.meshgrid(np.linspace(0, 1, rows), np.linspace(0, 1, cols), indexing="ij")
    value = np.where(connected & near_ends(uu, vv), np.inf, value)
    parent = list(range(rows * cols))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x
    added = np.zeros(rows * cols, dtype=bool)
    for index in np.argsort(-value, axis=None, kind="stable"):
        if value.flat[index] < 0:
            break
        added[index] = True
        r, c = divmod(int(index), cols)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and added[rr * cols + cc]:
                    parent[find(rr * cols + cc)] = find(int(index))
        if find(0) == find(rows * cols - 1):
            return float(value.flat[index])
    return 0.0


def dijkstra_length(connected):
    """The 8-neighbour shortest route's length through connected nodes: at most 1.0824 (1 /
    cos 22.5 degrees) times the Euclidean shortest way through the region."""
    rows, cols = connected.shape
    h = 1.0 / (rows - 1)
    best = {(0, 0): 0.0}
    queue = [(0.0, (0, 0))]
    while queue:
        d, (r, c) = heapq.heappop(queue)
        if (r, c) == (rows - 1, cols - 1):
            return d
        if d > best[(r, c)]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr or dc) and 0 <= rr < rows and 0 <= cc < cols and connected[rr, cc]:
                    nd = d + h * np.hypot(dr, dc)
                    if nd < best.get((rr, cc), np.inf):
                        best[(rr, cc)] = nd
                        heapq.heappush(queue, (nd, (rr, cc)))
    return np.inf


def test_widest_bottleneck_agrees_with_a_union_find():
    for locus in (two_channels(), two_channels(narrow=1, wide=3), two_channels(33, 3, 5)):
        assert widest_bottleneck(locus.connected) == pytest.approx(
            widest_by_union_find(locus.connected))


def test_a_locus_connected_everywhere_needs_no_scipy_ndimage():
    # Its import costs 0.2-0.3 s before the first frame; scoring such a locus needs none of it.
    code = ("import sys, numpy as np\n"
            "from pipeline.maths.path import route_width\n"
            "print(route_width(np.ones((48, 48), dtype=bool)), 'scipy.ndimage' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, check=True)
    assert done.stdout.split() == ["inf", "False"]


def test_the_roomy_route_takes_the_wide_gap_within_the_detour_bound():
    locus = two_channels()
    shortest = plan_route(locus, route="shortest")
    roomy = plan_route(locus, route="roomy")
    widest = widest_by_union_find(locus.connected)
    frames = np.linspace(0, polyline_length(roomy.polyline), 200)
    from pipeline.maths.path import along_polyline

    def bottleneck(route):
        uv = along_polyline(route.polyline, frames)
        c = point_clearance(locus.connected, uv[:, 0], uv[:, 1])
        return c[~near_ends(uv[:, 0], uv[:, 1])].min()
    assert bottleneck(shortest) < 0.5 * widest                 # the shortest squeezes through
    assert bottleneck(roomy) >= 0.5 * widest
    reference = dijkstra_length(locus.connected) / 1.0824     # <= the true shortest length
    assert polyline_length(roomy.polyline) <= MAX_DETOUR * reference
    assert polyline_length(shortest.polyline) <= polyline_length(roomy.polyline)


def test_clearance_is_infinite_without_disconnected_cells():
    connected = np.ones((9, 9), dtype=bool)
    assert np.isinf(node_clearance(connected)).all()
    assert np.isinf(point_clearance(connected, [0.5], [0.5])).all()
    assert widest_bottleneck(connected) == np.inf
    connected[4, 4] = False
    assert point_clearance(connected, [0.5], [0.75])[0] == pytest.approx(0.25)


# --- correspondence for connectedness ---------------------------------------------------------

def test_auto_correspondence_is_at_least_as_wide_as_the_geometric_one():
    keyframes = library("terdragon", "sierpinski")
    history = np.arange(3)[None]
    choice = choose_pairing(keyframes, history, 0, closing=False, tolerance=0.005, workers=1)
    assert choice.considered == 6 and len(choice.scored) == 6
    assert choice.chosen.width >= choice.geometric.width
    assert choice.chosen.width > choice.geometric.width        # here it is strictly wider
    best = max(s.width for s in choice.scored)
    assert choice.chosen.width == best
    ties = [s for s in choice.scored if s.width == best]
    assert choice.chosen.cost == min(s.cost for s in ties)      # ties go to the cheaper


def test_auto_correspondence_stops_at_the_first_pairing_connected_everywhere():
    keyframes = library("cloud-cumulus", "cloud-stratus")
    choice = choose_pairing(keyframes, np.arange(5)[None], 0, closing=False, tolerance=0.005,
                            workers=1)
    assert choice.considered == 120
    assert len(choice.scored) < 120 and choice.chosen.width == np.inf
    assert choice.chosen.pairing == choice.geometric.pairing
