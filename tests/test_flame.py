"""The density renderer (pipeline/scene/flame.py) and its splat loop (pipeline/maths/splat.py)."""

import dataclasses

import numpy as np
import pytest

from pipeline.formats.ifs_file import load_ifs
from pipeline.maths import splat
from pipeline.maths.ifs import IFS, chaos_game
from pipeline.maths.morph import build_morph
from pipeline.scene.flame import (CHAINS, CHUNK, accumulate_density, film_bounds, picture_box,
                                  piece_colours, projection, render_density, tone_map,
                                  view_rotation)

from .conftest import KERNEL_KINDS, REPO, make_ifs, require_native_kernels

WIDTH, HEIGHT, SPP = 96, 72, 20
# Mean absolute pixel difference (of [0, 1] values) a 1e-9 change of the maps may cause: a few
# points cross a cell boundary (measured: 0).
NUDGE_MEAN_CHANGE = 1e-4
# One morph step of 1/1000 against the whole morph, at 1 sample per pixel where grain shows: the
# step must change the picture by under this fraction of the whole morph's change (measured:
# 0.004; drawn with another seed, as a flickering film would, 0.054).
STEP_SHARE = 0.015
RED, GREEN = np.eye(3)[:2]


@pytest.fixture(scope="module")
def sierpinski():
    return load_ifs(REPO / "configs/ifs/sierpinski.yaml")


def framing(ifs, view=None, width=WIDTH, height=HEIGHT):
    return film_bounds(picture_box(ifs, view=view)[None], width=width, height=height)


def render(ifs, **options):
    options.setdefault("bounds", framing(ifs, options.get("view")))
    return render_density(ifs, width=options.pop("width", WIDTH),
                          height=options.pop("height", HEIGHT),
                          samples_per_pixel=options.pop("samples_per_pixel", SPP),
                          seed=options.pop("seed", 1), **options)


def test_the_picture_is_not_blank_and_the_background_shows(sierpinski):
    image = render(sierpinski)
    assert image.shape == (HEIGHT, WIDTH, 3) and image.dtype == np.float32
    lit = image.max(axis=2) > 0.2
    assert 0.05 < lit.mean() < 0.6                 # the triangle, with its holes
    assert image.min() == 0.0 and image.max() <= 1.0
    assert not lit[0].any() and not lit[:, 0].any()   # the margin is background
    grey = render(sierpinski, background=(0.5, 0.5, 0.5))
    assert np.allclose(grey[0, 0], 0.5, atol=1e-6)


def test_a_seed_gives_the_same_picture_and_another_seed_a_close_one(sierpinski):
    a, b = render(sierpinski, seed=4), render(sierpinski, seed=4)
    assert np.array_equal(a, b)
    c = render(sierpinski, seed=5)
    assert not np.array_equal(a, c)
    assert np.abs(a - c).mean() < 0.02             # the same attractor, other random words


def test_brightness_rises_monotonically_with_density():
    # One pixel per count, ramping from 1 to 2^16 hits of one colour.
    counts = np.unique(np.round(np.geomspace(1, 2 ** 16, 64)))
    cells = np.zeros((1, len(counts), 4), dtype=np.float32)
    cells[0, :, 0] = cells[0, :, 3] = counts
    image = tone_map(cells, samples_per_pixel=50.0, supersample=1, filter_radius=0,
                     brightness=0.2)
    red = image[0, :, 0]
    assert np.all(np.diff(red) >= 0)
    assert np.all(np.diff(red[red < 1.0]) > 0) and red[0] > 0 and red[-1] == 1.0
    assert np.all(image[0, :, 1:] == 0)             # the hue stays that of the points


def test_brightness_and_gamma_act_as_in_flam3():
    cells = np.zeros((1, 1, 4), dtype=np.float32)
    cells[0, 0] = [10.0, 10.0, 10.0, 10.0]
    value = 0.25 * np.log1p(10.0 / 50.0)            # brightness * log(1 + d)
    image = tone_map(cells, samples_per_pixel=50.0, supersample=1, filter_radius=0,
                     brightness=0.25, gamma=2.0)
    np.testing.assert_allclose(image[0, 0], value ** 0.5, rtol=1e-5)


def test_each_map_has_its_colour(sierpinski):
    # Colour speed 1: a point has the colour of the map that produced it, and the three
    # corners of the triangle are the pieces of maps 0 (left), 1 (right) and 2 (top).
    image = render(sierpinski, colours=np.eye(3), colour_speed=1.0)
    lit = image.max(axis=2) > 0.2
    rows, columns = np.nonzero(lit)
    corners = {0: (rows.max(), columns.min()), 1: (rows.max(), columns.max()),
               2: (rows.min(), columns[rows == rows.min()].mean())}
    for k, (row, column) in corners.items():
        patch = image[max(row - 3, 0):row + 4, max(int(column) - 3, 0):int(column) + 4]
        patch = patch[patch.max(axis=-1) > 0.2]
        assert np.all(np.argmax(patch, axis=-1) == k), k


def test_colour_blends_along_the_orbit_as_flam3():
    # c_t = (1 - s) c_{t-1} + s colour[k_t], along one chain: red, then green, green.
    cells = np.zeros((1, 3, 4), dtype=np.float32)
    points = np.array([[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]])
    splat.splat_orbits(points, np.array([0, 1, 1], np.uint8), cells, view=np.eye(2),
                       frame=np.array([0.0, 1.0, 1.0, 1.0]), colours=np.eye(3),
                       colour_speed=0.5, chains=1)
    np.testing.assert_allclose(cells[0, :, :3], [RED, 0.5 * RED + 0.5 * GREEN,
                                                 0.25 * RED + 0.75 * GREEN])
    assert cells[..., 3].tolist() == [[1.0, 1.0, 1.0]]


def test_points_outside_the_bounds_are_dropped_not_wrapped(compiled_splat):
    # bounds (0, 0)-(2, 1) on 4 x 2 cells: cell size 0.5.
    frame = np.array([0.0, 2.0, 1.0, 2.0])
    points = np.array([[0.0, 1.0],            # the top-left corner: cell (0, 0)
                       [1.999, 0.001],        # just inside the bottom-right corner
                       [2.0, 0.5],            # on the right edge: outside
                       [2.1, 0.5],            # one cell past it (would wrap into column 0)
                       [4.1, 0.5], [-0.1, 0.5], [1.0, 1.0001], [1.0, -0.2],
                       [np.nan, 0.5], [np.inf, 0.5]])
    for loop in (splat._splat_numpy, compiled_splat):
        cells = np.zeros((2, 4, 4), dtype=np.float32)
        loop(points, np.zeros(len(points), np.uint8), np.eye(2), frame,
             np.ones((1, 3), np.float32), np.float32(1.0), len(points),
             np.zeros((len(points), 3), np.float32), cells)
        expected = np.zeros((2, 4))
        expected[0, 0] = expected[1, 3] = 1
        assert np.array_equal(cells[..., 3], expected)


def test_a_half_frame_keeps_exactly_the_points_inside_it(sierpinski):
    # The left half of the triangle's box: every point left of x = 0.5 counts, no other.
    bounds = (0.0, 0.0, 0.5, 0.75)
    cells = accumulate_density(sierpinski, width=40, height=60, bounds=bounds,
                               samples_per_pixel=10, seed=2, supersample=1)
    points, _ = chaos_game(sierpinski, 40 * 60 * 10, rng=np.random.default_rng(2),
                           chains=CHAINS)
    column, row = (points[:, 0] - 0.0) * (40 / 0.5), (0.75 - points[:, 1]) * (60 / 0.75)
    inside = (column >= 0) & (column < 40) & (row >= 0) & (row < 60)
    assert cells[..., 3].sum() == inside.sum() < len(points)
    assert cells[:, -1, 3].sum() > 0                # the cut edge is not empty, nor wrapped


def test_the_compiled_loop_matches_numpy_bit_for_bit(compiled_splat):
    ifs = load_ifs(REPO / "configs/ifs/sierpinski-tetrahedron.yaml")
    points, maps = chaos_game(ifs, 30000, rng=np.random.default_rng(3), chains=CHAINS)
    view = view_rotation(30.0, 20.0)[:2].copy()
    frame = np.array([-0.2, 60.0, 0.9, 50.0])
    for speed in (1.0, 0.5, 0.3):
        arguments = (points, maps, view, frame, piece_colours(4).astype(np.float32),
                     np.float32(speed), CHAINS)
        by_numpy = np.zeros((50, 70, 4), dtype=np.float32)
        splat._splat_numpy(*arguments, np.zeros((CHAINS, 3), np.float32), by_numpy)
        compiled = np.zeros_like(by_numpy)
        compiled_splat(*arguments, np.zeros((CHAINS, 3), np.float32), compiled)
        assert by_numpy[..., 3].sum() > 1000
        assert np.array_equal(by_numpy, compiled), speed


def test_chaos_game_chains_are_interleaved_as_the_splat_assumes(sierpinski):
    # Point i + chains continues point i's chain: the colour follows it along.
    points, maps = chaos_game(sierpinski, 5 * CHAINS + 7, rng=np.random.default_rng(0),
                              chains=CHAINS)
    nxt = np.arange(CHAINS, len(points))
    k = maps[nxt]
    mapped = (np.einsum("nij,nj->ni", sierpinski.linear[k], points[nxt - CHAINS])
              + sierpinski.translation[k])
    np.testing.assert_allclose(points[nxt], mapped, atol=1e-12)


def test_a_3d_attractor_is_projected_through_the_view():
    tetrahedron = load_ifs(REPO / "configs/ifs/sierpinski-tetrahedron.yaml")
    front = render(tetrahedron)
    turned_view = view_rotation(90.0, 0.0)
    turned = render(tetrahedron, view=turned_view)
    assert (front.max(axis=2) > 0.2).mean() > 0.05
    assert (turned.max(axis=2) > 0.2).mean() > 0.02
    assert np.abs(front - turned).mean() > 0.02
    # A (2, 3) projection is the same view as the rotation it comes from.
    assert np.array_equal(turned, render(tetrahedron, view=turned_view[:2],
                                         bounds=framing(tetrahedron, turned_view)))


def test_a_flat_3d_attractor_looks_like_its_2d_self(sierpinski):
    linear = np.zeros((3, 3, 3))
    linear[:, :2, :2] = sierpinski.linear
    linear[:, 2, 2] = 0.5
    translation = np.concatenate([sierpinski.translation, np.zeros((3, 1))], axis=1)
    flat = IFS("flat", linear, translation, sierpinski.weights)
    bounds = framing(sierpinski)
    a = render(sierpinski, bounds=bounds)
    b = render(flat, bounds=bounds)
    assert np.abs(a - b).mean() < 1e-3


def test_a_tiny_change_of_the_maps_barely_changes_the_picture(sierpinski):
    # The same random words in every frame: a 1e-9 change moves every point by about 1e-9.
    nudged = IFS("nudged", sierpinski.linear * (1 + 1e-9), sierpinski.translation + 1e-9,
                 sierpinski.weights)
    bounds = framing(sierpinski)
    a, b = render(sierpinski, bounds=bounds), render(nudged, bounds=bounds)
    assert np.abs(a - b).mean() < NUDGE_MEAN_CHANGE


def test_one_morph_step_changes_the_picture_little():
    start = make_ifs([[0.5, 0, 0, 0.5, 0, 0], [0.5, 0, 0, 0.5, 0.5, 0],
                      [0.5, 0, 0, 0.5, 0.25, 0.433]])
    end = make_ifs([[0.45, -0.2, 0.2, 0.45, 0, 0], [0.5, 0, 0, 0.3, 0.5, 0.1],
                    [0.4, 0.1, -0.1, 0.5, 0.2, 0.5]])
    family = build_morph(start, end, correspondence=[0, 1, 2])

    def frame(t):
        # As the path stage's planned_frame_ifs: one set of weights for the whole film.
        return dataclasses.replace(family.at(t, t), weights=family.weights(0.5))
    boxes = np.array([picture_box(frame(t)) for t in np.linspace(0, 1, 5)])
    options = {"bounds": film_bounds(boxes, width=WIDTH, height=HEIGHT), "samples_per_pixel": 1}
    whole = np.abs(render(frame(0.0), **options) - render(frame(1.0), **options)).mean()
    step = render(frame(0.5), **options) - render(frame(0.501), **options)
    assert np.abs(step).mean() < STEP_SHARE * whole
    flicker = render(frame(0.5), **options) - render(frame(0.501), seed=2, **options)
    assert np.abs(flicker).mean() > STEP_SHARE * whole


def test_smoothing_softens_a_sparse_picture_and_keeps_its_light(sierpinski):
    bounds = framing(sierpinski)
    cells = accumulate_density(sierpinski, width=WIDTH, height=HEIGHT, bounds=bounds,
                               samples_per_pixel=0.5, seed=1)
    sharp = tone_map(cells, samples_per_pixel=0.5)
    smooth = tone_map(cells, samples_per_pixel=0.5, smoothing=4.0)
    # Isolated points are spread: more pixels lit, less contrast between neighbours.
    assert (smooth.max(axis=2) > 0.05).mean() > (sharp.max(axis=2) > 0.05).mean()
    roughness = lambda image: np.abs(np.diff(image, axis=1)).mean()
    assert roughness(smooth) < roughness(sharp)
    from pipeline.scene.flame import _estimate_density
    weighted = np.moveaxis(cells, 2, 0) * np.float32(2.0)
    spread = _estimate_density(weighted, cells[..., 3], 2, 4.0)
    np.testing.assert_allclose(spread.sum(axis=(1, 2)), weighted.sum(axis=(1, 2)), rtol=1e-4)


def test_the_film_bounds_hold_every_frame_at_the_picture_aspect():
    boxes = np.array([[0.0, 0.0, 1.0, 0.5], [-0.5, 0.2, 0.7, 2.0]])
    bounds = film_bounds(boxes, width=160, height=90, margin=0.05)
    assert bounds[0] < -0.5 and bounds[1] < 0.0 and bounds[2] > 1.0 and bounds[3] > 2.0
    np.testing.assert_allclose((bounds[2] - bounds[0]) / (bounds[3] - bounds[1]), 160 / 90)
    point = film_bounds(np.array([[1.0, 1.0, 1.0, 1.0]]), width=20, height=10)
    assert point[2] > point[0] and point[3] > point[1]


def test_the_chunks_of_a_large_frame_are_whole_chain_steps():
    assert CHUNK % CHAINS == 0


@pytest.mark.parametrize("change, message", [
    ({"bounds": (1.0, 0.0, 0.0, 1.0)}, "x_max > x_min"),
    ({"bounds": (0.0, 0.0, np.nan, 1.0)}, "four finite numbers"),
    ({"view": np.eye(3)}, r"view must be a \(2, 2\)"),
    ({"colours": np.ones((2, 3))}, r"colours must be \(3, 3\)"),
    ({"colour_speed": 0.0}, "colour_speed"),
    ({"samples_per_pixel": 0}, "samples_per_pixel"),
    ({"gamma": -1.0}, "gamma"),
])
def test_bad_arguments_are_refused_with_the_rule(sierpinski, change, message):
    options = {"bounds": (0.0, 0.0, 1.0, 1.0), **change}
    with pytest.raises(ValueError, match=message):
        render(sierpinski, **options)


def test_projection_defaults_to_the_first_two_axes():
    assert projection(None, 2).tolist() == [[1.0, 0.0], [0.0, 1.0]]
    assert projection(view_rotation(10, 20), 3).shape == (2, 3)


@pytest.fixture(params=KERNEL_KINDS)
def compiled_splat(request):
    """The splat loop built ahead of time, and compiled by numba's JIT."""
    if request.param == "native":
        return require_native_kernels().splat_loop
    import numba
    return numba.njit(splat._SIGNATURE, nogil=True)(splat._splat_python)
