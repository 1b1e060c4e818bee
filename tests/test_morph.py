import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pipeline.formats.ifs_file import load_ifs
from pipeline.maths.ifs import IFS
from pipeline.maths.morph import build_morph, map_cost, match_maps

from .conftest import REPO, make_ifs

ENDPOINT_TOL = 1e-12     # ends rebuilt from polar factors R S: rounding of a few 2x2 products
ROUNDING = 1e-15         # copied or once-scaled entries of size <= 1: a few ulps
MINKOWSKI_SLACK = 1e-9   # relative: |det| is exact in theory, only LU rounding can undercut it
ANGLE_TOL_DEG = 1e-9     # a closed-form half-way angle, in degrees
# Per-step change bounds over u in [0, 1] (measured: 0.5 for both, SIERPINSKI -> TREE).
LINEAR_JUMP_PER_STEP = 3.0
TRANSLATION_JUMP_PER_STEP = 1.0
SIERPINSKI = make_ifs([[0.5, 0, 0, 0.5, 0, 0], [0.5, 0, 0, 0.5, 0.5, 0],
                       [0.5, 0, 0, 0.5, 0.25, 0.433]])
TREE = make_ifs([[0, 0, 0, 0.5, 0, 0], [0.42, -0.42, 0.42, 0.42, 0, 0.2],
                 [0.42, 0.42, -0.42, 0.42, 0, 0.2], [0.1, 0, 0, 0.1, 0, 0.2]])


def random_ifs(rng, n_maps, *, sign):
    rows = []
    for _ in range(n_maps):
        while True:
            m = rng.uniform(-0.7, 0.7, size=(2, 2))
            if np.sign(np.linalg.det(m)) == sign and np.linalg.norm(m, 2) < 0.9 \
                    and abs(np.linalg.det(m)) > 1e-3:
                break
        rows.append([*m.ravel(), *rng.uniform(-1, 1, 2)])
    return make_ifs(rows)


def endpoint_errors(family, initial, final):
    start, end = family.at(0.0, 0.0), family.at(1.0, 1.0)
    e0 = max(np.abs(start.linear - initial.linear[family.initial_index]).max(),
             np.abs(start.translation - initial.translation[family.initial_index]).max())
    e1 = max(np.abs(end.linear - final.linear[family.final_index]).max(),
             np.abs(end.translation - final.translation[family.final_index]).max())
    return e0, e1


@pytest.mark.parametrize("sign0, sign1", [(1, 1), (-1, -1), (1, -1), (-1, 1)])
def test_endpoints_are_reproduced(sign0, sign1):
    rng = np.random.default_rng(abs(sign0 * 3 + sign1))
    a, b = random_ifs(rng, 3, sign=sign0), random_ifs(rng, 3, sign=sign1)
    family = build_morph(a, b)
    assert max(endpoint_errors(family, a, b)) <= ENDPOINT_TOL


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from([1, -1]))
def test_same_orientation_never_singular(seed, sign):
    # Minkowski: |det T(u, v)| >= min(|det T(0,0)|, |det T(1,1)|) for every u.
    rng = np.random.default_rng(seed)
    a, b = random_ifs(rng, 3, sign=sign), random_ifs(rng, 3, sign=sign)
    family = build_morph(a, b)
    u = np.linspace(0, 1, 201)
    dets = np.linalg.det(family.linear(u))                     # (201, N)
    ends = np.minimum(np.abs(dets[0]), np.abs(dets[-1]))
    assert np.all(np.abs(dets) >= ends * (1 - MINKOWSKI_SLACK))
    assert np.all(np.sign(dets) == sign)
    assert not family.orientation_flip.any()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6))
def test_opposite_orientation_changes_sign_once(seed):
    rng = np.random.default_rng(seed)
    a, b = random_ifs(rng, 2, sign=1), random_ifs(rng, 2, sign=-1)
    family = build_morph(a, b)
    assert family.orientation_flip.all()
    dets = np.linalg.det(family.linear(np.linspace(0, 1, 2001)))
    changes = (np.diff(np.sign(dets), axis=0) != 0).sum(axis=0)
    assert np.all(changes == 1)
    assert max(endpoint_errors(family, a, b)) <= ENDPOINT_TOL


def test_rotation_takes_the_shorter_arc_and_extra_turns():
    rot = lambda t: [np.cos(t) * 0.5, -np.sin(t) * 0.5, np.sin(t) * 0.5, np.cos(t) * 0.5, 0, 0]
    a, b = make_ifs([rot(np.radians(170))]), make_ifs([rot(np.radians(-170))])
    family = build_morph(a, b)
    # 170 -> -170 degrees is 20 degrees the short way, through 180.
    assert family.generator[0, 1, 0] == pytest.approx(np.radians(20))
    half = family.at(0.5, 0.5).linear[0]
    angle = np.degrees(np.arctan2(half[1, 0], half[0, 0]))
    assert angle == pytest.approx(180, abs=ANGLE_TOL_DEG) or \
        angle == pytest.approx(-180, abs=ANGLE_TOL_DEG)
    turned = build_morph(a, b, extra_turns=1)
    assert turned.generator[0, 1, 0] == pytest.approx(np.radians(20) + 2 * np.pi)
    assert np.abs(turned.at(1, 1).linear - b.linear).max() <= ENDPOINT_TOL


def test_u_moves_linear_parts_and_v_translations():
    family = build_morph(SIERPINSKI, TREE)
    mixed = family.at(0.0, 1.0)
    np.testing.assert_allclose(mixed.linear, SIERPINSKI.linear[family.initial_index],
                               atol=ROUNDING)
    np.testing.assert_allclose(mixed.translation, TREE.translation[family.final_index],
                               atol=ROUNDING)


def test_continuity_is_order_delta():
    family = build_morph(SIERPINSKI, TREE)
    for steps in (100, 1000):
        u = np.linspace(0, 1, steps + 1)
        jump = np.abs(np.diff(family.linear(u), axis=0)).max()
        assert jump <= LINEAR_JUMP_PER_STEP / steps
        assert np.abs(np.diff(family.translation(u), axis=0)).max() \
            <= TRANSLATION_JUMP_PER_STEP / steps


def test_singular_trunk_morph_stays_finite_and_reaches_the_tree():
    family = build_morph(SIERPINSKI, TREE)
    assert family.n_maps == 4
    assert max(endpoint_errors(family, SIERPINSKI, TREE)) <= ENDPOINT_TOL
    # The trunk end is singular; the other end is not: no sign change, so no flip.
    assert not family.orientation_flip.any()


def test_padding_uses_copies_of_the_smaller_ifs():
    index0, index1 = match_maps(SIERPINSKI, TREE)
    assert sorted(index1.tolist()) == [0, 1, 2, 3]
    assert set(index0.tolist()) == {0, 1, 2}          # every initial map is used


def reweighted(ifs, weights):
    return IFS(ifs.name, ifs.linear, ifs.translation, np.asarray(weights, dtype=float))


def assert_weights_split(weights, index, original):
    """Map i of ``original``, used k times by ``index``, gives each copy w_i / k."""
    counts = np.bincount(index, minlength=len(original))
    assert np.all(counts >= 1)                        # every map is used
    for i, w in enumerate(original):
        copies = weights[index == i]
        assert abs(copies.sum() - w) <= ROUNDING      # the copies carry map i's whole weight
        np.testing.assert_allclose(copies, w / counts[i], rtol=0, atol=ROUNDING)


# Unequal weights, so that a split that ignores them, or shares them unevenly, shows.
WEIGHTED_SIERPINSKI = reweighted(SIERPINSKI, [0.5, 0.3, 0.2])
WEIGHTED_TREE = reweighted(TREE, [0.1, 0.4, 0.3, 0.2])
WEIGHTED_PAIR = reweighted(make_ifs([[0.5, 0, 0, 0.5, 0, 0], [0.5, 0, 0, 0.5, 0.5, 0]]),
                           [0.7, 0.3])


@pytest.mark.parametrize("initial, final, correspondence, copies", [
    (WEIGHTED_SIERPINSKI, WEIGHTED_TREE, None, (1, 2)),    # the initial IFS is padded
    (WEIGHTED_TREE, WEIGHTED_SIERPINSKI, None, (1, 2)),    # the final IFS is padded
    (WEIGHTED_TREE, WEIGHTED_PAIR, [0, 0, 0, 1], (1, 3)),  # final map 0 is used three times
], ids=["pad-initial", "pad-final", "three-copies"])
def test_duplicated_maps_share_their_weight(initial, final, correspondence, copies):
    family = build_morph(initial, final, correspondence=correspondence)
    counts0 = np.bincount(family.initial_index, minlength=initial.n_maps)
    counts1 = np.bincount(family.final_index, minlength=final.n_maps)
    padded = counts0 if initial.n_maps < final.n_maps else counts1
    unpadded = counts1 if initial.n_maps < final.n_maps else counts0
    assert (padded.min(), padded.max()) == copies     # some maps kept single, some copied
    assert np.all(unpadded == 1)
    assert_weights_split(family.weights0, family.initial_index, initial.weights)
    assert_weights_split(family.weights1, family.final_index, final.weights)
    # A map used once keeps its own weight, wherever it sits in the family.
    for weights, index, counts, original in [
            (family.weights0, family.initial_index, counts0, initial.weights),
            (family.weights1, family.final_index, counts1, final.weights)]:
        single = counts[index] == 1
        np.testing.assert_allclose(weights[single], original[index[single]],
                                   rtol=0, atol=ROUNDING)
    # The ends of the family draw the maps with these weights.
    for (u, v), weights in [((0.0, 0.0), family.weights0), ((1.0, 1.0), family.weights1)]:
        np.testing.assert_allclose(family.at(u, v).weights, weights, rtol=0, atol=ROUNDING)


def test_automatic_pairing_minimises_the_documented_cost():
    import itertools
    a = make_ifs([[0.5, 0, 0, 0.5, 0, 0], [0.5, 0, 0, 0.5, 1, 0], [0.5, 0, 0, 0.5, 0, 1]])
    # the same maps in another order: the pairing must undo the permutation
    b = make_ifs([[0.5, 0, 0, 0.5, 0, 1], [0.5, 0, 0, 0.5, 0, 0], [0.5, 0, 0, 0.5, 1, 0]])
    index0, index1 = match_maps(a, b)
    assert dict(zip(index0.tolist(), index1.tolist())) == {0: 1, 1: 2, 2: 0}
    cost = map_cost(a, b)
    best = min(itertools.permutations(range(3)), key=lambda p: sum(cost[i, p[i]] for i in range(3)))
    assert [index1[index0 == i][0] for i in range(3)] == list(best)


def test_explicit_correspondence_wins():
    index0, index1 = match_maps(SIERPINSKI, SIERPINSKI, [2, 0, 1])
    assert index0.tolist() == [0, 1, 2] and index1.tolist() == [2, 0, 1]
    # more initial maps than final: an index may repeat
    index0, index1 = match_maps(TREE, SIERPINSKI, [0, 1, 2, 2])
    assert index1.tolist() == [0, 1, 2, 2]


def test_three_dimensional_morph():
    tetra = load_ifs(REPO / "configs/ifs/sierpinski-tetrahedron.yaml")
    rng = np.random.default_rng(5)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    turned = IFS("turned", Q[None] @ tetra.linear, tetra.translation, tetra.weights)
    family = build_morph(tetra, turned)
    assert max(endpoint_errors(family, tetra, turned)) <= ENDPOINT_TOL
    dets = np.linalg.det(family.linear(np.linspace(0, 1, 51)))
    assert np.all(dets > 0)
