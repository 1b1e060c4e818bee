"""The compiled chaos game (pipeline.maths.chaos) against the numpy reference, bit for bit.

Same generator state in, the same points (every bit, signed zeros included), the same maps and
the same generator state out; whatever the dimension (1-4), the number of maps (scan or binary
search), the count (a multiple of the chains or not), the blocks the draws come in, and whether
the kernels were compiled in this process or loaded from numba's cache.

The compiled loop runs in one child process (``_compiled_results``), which plays every case
both ways and reports; numba never loads into the test process, whose peak memory the child
processes of other tests inherit in their own ``ru_maxrss`` (tests/test_resources.py).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.formats.ifs_file import load_ifs
from pipeline.maths.ifs import IFS, _chaos_game_numpy, chaos_game, default_weights

from .conftest import KERNEL_KINDS, REPO, kernel_environment

LIBRARY = sorted(p.stem for p in (REPO / "configs" / "ifs").glob("*.yaml"))
GOLDEN_CASES = sorted(p.name for p in (REPO / "tests" / "golden").iterdir() if p.is_dir())
# Median point move allowed for a 0.1% / 0.0005 nudge of the maps (as tests/test_points.py).
NEARBY_MEDIAN_MOVE = 0.01


# ---------------------------------------------------------------- the cases, as plain data

def _case(group: str, name: str, ifs: list, n_points: int | None = None, seed: int = 0,
          **options) -> tuple[str, dict]:
    return f"{group}:{name}", {"ifs": ifs, "n_points": n_points, "seed": seed, **options}


CASES = dict(
    # 2-D and 3-D, 2 to 8 maps, the fern's and the tree's singular stems, uneven weights.
    [_case("library", f"{name}-{seed}", ["library", name], 30001, seed)
     for name in LIBRARY for seed in (0, 1, 7)]
    # 1-4 dimensions; 40 maps take the binary search instead of the scan.
    + [_case("random", f"{d}d-{n}maps-{seed}", ["random", d, n, seed, None], 20011, seed)
       for d in (1, 2, 3, 4) for n in (1, 3, 8, 40) for seed in (0, 1, 2)]
    + [_case("count", f"{d}d-{n}", ["random", d, 3, n, None], n, 4)
       for n in (1, 2, 5, 2047, 2048, 2049, 4097, 100_003) for d in (2, 3)]
    + [_case("chains", f"{d}d-{chains}-{burn_in}", ["random", d, 8, chains, None], 9001, 5,
             chains=chains, burn_in=burn_in)
       for chains, burn_in in ((1, 40), (3, 0), (7, 1), (4096, 40), (2048, 200)) for d in (2, 3)]
    + [_case("weights", f"{d}d-{'-'.join(f'{w:g}' for w in weights)}",
             ["random", d, len(weights), 3, weights], 12345, 6)
       for weights in ([0, 1, 1], [1, 0, 1], [1, 1, 0], [0, 0, 1], [1, 0, 0], [0.1] * 10,
                       [1, 2, 3, 0, 0, 4, 5, 0])
       for d in (2, 3)]
    + [_case("singular", f"{d}d-{w}", ["singular", d, w], 20000, 9)
       for d in (1, 2, 3, 4) for w in ("default", "even")]
    + [_case("morph", f"{a}-{b}-{u}-{v}", ["morph", a, b, u, v], 30000, 1)
       for a, b in (("sierpinski", "tree"), ("heighway-dragon", "barnsley-fern"),
                    ("cloud-cumulus", "cloud-stratus"), ("sierpinski-tetrahedron", "turned"))
       for u, v in ((0.0, 0.0), (0.3, 0.7), (1.0, 1.0))]
    # The IFS of the golden frames, on their reference paths, with their configs' count and seed.
    + [_case("golden", f"{case}-{k}", ["golden", case, k]) for case in GOLDEN_CASES
       for k in (0, 4, 8)]
    + [_case("block", f"{d}d-{block}", ["random", d, 3, block % 7, None], 30001, 12,
             block=block)
       for block in (1, 100, 2048, 5000, 1 << 20) for d in (2, 3)]
)


def _ids(group: str) -> list[str]:
    return [name for name in CASES if name.startswith(group + ":")]


def _random_ifs(dimension: int, n_maps: int, seed: int, weights=None) -> IFS:
    r = np.random.default_rng(1000 + seed)
    linear = r.uniform(-1, 1, (n_maps, dimension, dimension)) * (0.6 / dimension)
    translation = r.uniform(-1, 1, (n_maps, dimension))
    weights = default_weights(linear) if weights is None else np.asarray(weights, dtype=float)
    return IFS(f"random-{dimension}d-{n_maps}", linear, translation, weights / weights.sum())


def _singular_ifs(dimension: int, weights: str) -> IFS:
    # A stem that flattens everything onto a line, a map that sends everything to a point,
    # and negative zeros among the coefficients: products and sums that are exactly zero.
    ifs = _random_ifs(dimension, 4, 8)
    linear, translation = ifs.linear.copy(), ifs.translation.copy()
    linear[0] = 0.0
    linear[0, -1, -1] = 0.16
    linear[1] = -0.0
    translation[1] = -0.0
    linear[2, 0] = -0.0
    translation[2, 0] = -0.0
    return IFS("singular", linear, translation,
               ifs.weights if weights == "default" else np.full(4, 0.25))


def _build(spec: dict) -> tuple[IFS, int, int]:
    """The case's IFS, count and seed."""
    kind, *args = spec["ifs"]
    n_points, seed = spec["n_points"], spec["seed"]
    if kind == "library":
        return load_ifs(REPO / f"configs/ifs/{args[0]}.yaml"), n_points, seed
    if kind == "random":
        return _random_ifs(*args), n_points, seed
    if kind == "singular":
        return _singular_ifs(*args), n_points, seed
    from pipeline.maths.morph import build_morph
    if kind == "morph":
        initial, final, u, v = args
        a = load_ifs(REPO / f"configs/ifs/{initial}.yaml")
        if final == "turned":   # the tetrahedron turned: a 3-D family with rotations
            turn = np.linalg.qr(np.random.default_rng(2).standard_normal((3, 3)))[0]
            b = IFS("turned", np.einsum("ij,njk->nik", turn, a.linear), a.translation,
                    a.weights)
        else:
            b = load_ifs(REPO / f"configs/ifs/{final}.yaml")
        return build_morph(a, b).at(u, v), n_points, seed
    if kind == "golden":
        import tempfile
        from pipeline.engine.runner import Pipeline
        from pipeline.formats.config import load_config
        from pipeline.formats.path_csv import read_path
        case, k = args
        config = load_config(REPO / "tests" / "configs" / f"{case}.yaml")
        with tempfile.TemporaryDirectory() as scratch:
            sequence = Pipeline(config, scratch, quiet=True).sequence
        path = read_path(REPO / "tests" / "golden" / case / "path.csv")
        return (sequence.at(0, path.u[k], path.v[k], name=f"{case}-{k}"),
                config.points.count,
                config.seed)
    raise ValueError(kind)


# ------------------------------------------------------- what the child process plays

def _play_case(spec: dict) -> dict:
    """Both loops on one case, compared (run where the compiled loop is loaded)."""
    from pipeline.maths import chaos
    from pipeline.maths import ifs as ifs_module
    ifs, n_points, seed = _build(spec)
    options = {k: spec[k] for k in ("chains", "burn_in") if k in spec}
    saved = chaos._BLOCK_DRAWS
    chaos._BLOCK_DRAWS = spec.get("block", saved)
    try:
        fast_rng, reference_rng = np.random.default_rng(seed), np.random.default_rng(seed)
        cumulative = np.cumsum(ifs.weights)
        cumulative[-1] = 1.0
        compiled = ifs_module._compiled_applies(ifs, n_points, options.get("burn_in", 40),
                                                cumulative, fast_rng)
        points, maps = chaos_game(ifs, n_points, rng=fast_rng, **options)
        expected, expected_maps = _chaos_game_numpy(ifs, n_points, rng=reference_rng, **options)
    finally:
        chaos._BLOCK_DRAWS = saved
    same_shape = points.shape == expected.shape == (n_points, ifs.dimension)
    return {
        "compiled": bool(compiled),
        "same_shape": bool(same_shape and maps.dtype == expected_maps.dtype == np.uint8),
        # Bits, not values: -0.0 and 0.0 are different points in a PLY file.
        "points_differing": int(np.sum(np.any(points.view(np.uint64) != expected.view(np.uint64),
                                              axis=1))) if same_shape else -1,
        "maps_differing": int(np.sum(maps != expected_maps)) if same_shape else -1,
        "same_generator_state": fast_rng.bit_generator.state == reference_rng.bit_generator.state,
        "maps_used": sorted(int(m) for m in np.unique(maps)),
    }


def _play_choices() -> dict:
    # Ties included: a draw equal to a cumulative weight goes to the next map, as
    # searchsorted(side="right") sends it; zero weights repeat a value; 40 maps search.
    from pipeline.maths import chaos
    differing = {}
    for weights in ([0.25] * 4, [0.5, 0, 0, 0.5], [0, 0.5, 0.5], [1.0], [0.1] * 10,
                    [1 / 40] * 40, [0] * 20 + [1 / 20] * 20):
        cumulative = np.cumsum(weights)
        cumulative[-1] = 1.0
        draws = np.concatenate([cumulative[:-1], np.nextafter(cumulative[:-1], 0),
                                np.nextafter(cumulative[:-1], 1), [0.0, np.nextafter(1, 0)],
                                np.random.default_rng(0).random(1000)])
        expected = np.minimum(np.searchsorted(cumulative, draws, side="right"),
                              len(weights) - 1)
        got = np.array([chaos._choose(cumulative, len(weights) - 1, u) for u in draws])
        differing[str(len(weights))] = int(np.sum(got != expected))
    return differing


def _coherence(dimension: int) -> dict:
    ifs = load_ifs(REPO / ("configs/ifs/sierpinski.yaml" if dimension == 2
                           else "configs/ifs/sierpinski-tetrahedron.yaml"))
    nudged = IFS("n", ifs.linear * 1.001, ifs.translation + 0.0005, ifs.weights)
    a, maps_a = chaos_game(ifs, 40000, rng=np.random.default_rng(5))
    b, maps_b = chaos_game(nudged, 40000, rng=np.random.default_rng(5))
    _, maps_c = chaos_game(ifs, 40000, rng=np.random.default_rng(6))
    return {"same_maps": bool(np.array_equal(maps_a, maps_b)),
            "median_move": float(np.median(np.linalg.norm(a - b, axis=1))),
            "same_maps_other_seed": float(np.mean(maps_a == maps_c))}


def _points_of(share, ifs):
    from pipeline.maths import ifs as ifs_module
    inherited = ifs_module._compiled_loop is not None
    return inherited, [chaos_game(ifs, 10007, rng=np.random.default_rng(int(k)))[0]
                       for k in share]


def _forked_workers() -> dict:
    # The parent loaded the compiled loop before forking; its workers use it without
    # compiling or loading it again, and give the reference's points.
    from pipeline.maths.parallel import interleaved_map
    ifs = load_ifs(REPO / "configs/ifs/barnsley-fern.yaml")
    inherited, same = [], []
    for share, (flag, results) in interleaved_map(_points_of, 4, ifs, workers=2):
        inherited.append(flag)
        for k, points in zip(share, results):
            expected, _ = _chaos_game_numpy(ifs, 10007, rng=np.random.default_rng(int(k)))
            same.append(bool(np.array_equal(points.view(np.uint64), expected.view(np.uint64))))
    return {"inherited": inherited, "same": same}


def _child_main(out: str) -> None:
    """Load the compiled loop for every size, play everything, write the report as JSON."""
    from pipeline.maths import chaos
    from pipeline.maths import ifs as ifs_module
    ifs_module.COMPILED_MIN_POINTS = 0
    ifs_module.load_compiled_chaos_game()
    report = {"loaded": "jit" if "numba" in sys.modules else "native",
              "kernel": type(chaos._block_2d).__name__,
              "cases": {name: _play_case(spec) for name, spec in CASES.items()},
              "choices": _play_choices(),
              "coherence": {str(d): _coherence(d) for d in (2, 3)},
              "forked": _forked_workers()}
    Path(out).write_text(json.dumps(report))


@pytest.fixture(scope="module", params=KERNEL_KINDS)
def compiled_results(request, tmp_path_factory) -> dict:
    """Every case played by the loops built ahead of time, and by numba's JIT."""
    out = tmp_path_factory.mktemp("chaos") / "report.json"
    subprocess.run([sys.executable, "-c",
                    f"from tests.test_chaos import _child_main; _child_main({str(out)!r})"],
                   cwd=REPO, check=True, env=kernel_environment(request.param))
    report = json.loads(out.read_text())
    assert report["loaded"] == request.param, report["kernel"]
    return report


def _assert_bit_identical(result: dict) -> None:
    assert result["compiled"], "the compiled loop did not take this case"
    assert result["same_shape"]
    assert result["points_differing"] == 0, f"{result['points_differing']} points differ"
    assert result["maps_differing"] == 0, f"{result['maps_differing']} maps differ"
    assert result["same_generator_state"]


# -------------------------------------------------------------------------------- the tests

@pytest.mark.parametrize("case", _ids("library"))
def test_library_ifs_are_bit_identical(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("random"))
def test_random_ifs_are_bit_identical(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("count"))
def test_counts_that_are_not_a_multiple_of_the_chains(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("chains"))
def test_other_chains_and_burn_in(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("weights"))
def test_weights_with_zeros_and_inexact_sums(case, compiled_results):
    result = compiled_results["cases"][case]
    _assert_bit_identical(result)
    weights = CASES[case]["ifs"][4]
    assert set(result["maps_used"]) <= set(np.flatnonzero(np.asarray(weights) > 0).tolist())


@pytest.mark.parametrize("case", _ids("singular"))
def test_singular_maps_and_signed_zeros(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("morph"))
def test_morph_frames_are_bit_identical(case, compiled_results):
    # The IFS the points stage plays: intermediate maps of a family, 2-D and 3-D.
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("golden"))
def test_the_golden_frames_points_are_bit_identical(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


@pytest.mark.parametrize("case", _ids("block"))
def test_result_does_not_depend_on_the_block_size(case, compiled_results):
    _assert_bit_identical(compiled_results["cases"][case])


def test_the_choice_of_map_is_searchsorted_right_capped(compiled_results):
    assert compiled_results["choices"] == {k: 0 for k in compiled_results["choices"]}
    assert len(compiled_results["choices"]) >= 5


@pytest.mark.parametrize("dimension", ["2", "3"])
def test_nearby_ifs_give_nearby_points_and_the_same_maps(dimension, compiled_results):
    # The same random words for every frame: a small change of the maps moves points a little
    # and leaves the map of every point as it was, while another seed is other words.
    result = compiled_results["coherence"][dimension]
    assert result["same_maps"]
    assert result["median_move"] < NEARBY_MEDIAN_MOVE
    assert result["same_maps_other_seed"] < 0.5


def test_forked_workers_inherit_the_loaded_kernel(compiled_results):
    forked = compiled_results["forked"]
    assert forked["inherited"] == [True, True]
    assert forked["same"] and all(forked["same"])


def test_other_dimensions_generators_and_counts_use_numpy():
    # 5-D has no compiled loop, a legacy RandomState no `out=`, and no points need no loop:
    # all work as before (and this process has not loaded numba).
    for ifs, n_points, rng in ((_random_ifs(5, 3, 0), 5000, lambda: np.random.default_rng(0)),
                               (_random_ifs(2, 3, 0), 5000, lambda: np.random.RandomState(3)),
                               (_random_ifs(2, 3, 0), 0, lambda: np.random.default_rng(0))):
        points, maps = chaos_game(ifs, n_points, rng=rng())
        expected, expected_maps = _chaos_game_numpy(ifs, n_points, rng=rng())
        assert points.shape == expected.shape == (n_points, ifs.dimension)
        np.testing.assert_array_equal(points.view(np.uint64), expected.view(np.uint64))
        np.testing.assert_array_equal(maps, expected_maps)


def test_block_wise_draws_continue_one_stream():
    # The compiled loop fills one block of rows after another: the same doubles, in the same
    # order, as the reference's one big draw, and the generator ends in the same state.
    for bit_generator in (np.random.PCG64, np.random.Philox, np.random.MT19937):
        whole_rng = np.random.Generator(bit_generator(11))
        whole = whole_rng.random((1000, 37))
        blocks_rng = np.random.Generator(bit_generator(11))
        blocks = np.empty_like(whole)
        row = 0
        for rows in (1, 5, 250, 3, 741):
            blocks_rng.random(out=blocks[row:row + rows])
            row += rows
        assert row == len(whole)
        np.testing.assert_array_equal(blocks, whole)
        np.testing.assert_array_equal(blocks_rng.bit_generator.random_raw(16),
                                      whole_rng.bit_generator.random_raw(16))


_DIGEST_SCRIPT = """
import hashlib, json
import numpy as np
from pipeline.formats.ifs_file import load_ifs
from pipeline.maths import chaos
from pipeline.maths.ifs import chaos_game, load_compiled_chaos_game
load_compiled_chaos_game()
digests = []
for name in ("barnsley-fern", "sierpinski-tetrahedron", "cloud-cumulus"):
    ifs = load_ifs("configs/ifs/" + name + ".yaml")
    points, maps = chaos_game(ifs, 50001, rng=np.random.default_rng(3))
    digests.append(hashlib.sha256(points.tobytes() + maps.tobytes()).hexdigest())
kernels = (chaos._block_2d, chaos._block_3d, chaos._block_nd)
print(json.dumps({"digests": digests,
                  "hits": sum(sum(k.stats.cache_hits.values()) for k in kernels),
                  "misses": sum(sum(k.stats.cache_misses.values()) for k in kernels)}))
"""


def _digests_in_a_fresh_process(cache_dir: Path) -> dict:
    result = subprocess.run([sys.executable, "-c", _DIGEST_SCRIPT], cwd=REPO, check=True,
                            capture_output=True, text=True,
                            env={**kernel_environment("jit"), "NUMBA_CACHE_DIR": str(cache_dir)})
    return json.loads(result.stdout)


def test_compiled_and_cached_kernels_give_the_same_points(tmp_path):
    compiled = _digests_in_a_fresh_process(tmp_path)
    assert compiled["misses"] == 3 and compiled["hits"] == 0
    assert any(tmp_path.rglob("*.nbc")), "numba wrote no cache"
    cached = _digests_in_a_fresh_process(tmp_path)
    assert cached["misses"] == 0 and cached["hits"] == 3
    assert cached["digests"] == compiled["digests"]
    expected = []
    for name in ("barnsley-fern", "sierpinski-tetrahedron", "cloud-cumulus"):
        points, maps = _chaos_game_numpy(load_ifs(REPO / f"configs/ifs/{name}.yaml"), 50001,
                                         rng=np.random.default_rng(3))
        expected.append(hashlib.sha256(points.tobytes() + maps.tobytes()).hexdigest())
    assert compiled["digests"] == expected


@pytest.mark.parametrize("kind", KERNEL_KINDS)
def test_the_compiled_loop_is_loaded_only_by_a_large_chaos_game(kind):
    # Start-up, small games (a bounding box, the map pairing, a default frame) stay with numpy;
    # the first call of COMPILED_MIN_POINTS points loads the compiled loop, then every call
    # uses it.  Built ahead of time, it brings no numba into the process at all.
    code = ("import sys, pipeline.cli, pipeline.maths.ifs as m, pipeline.stages.points; "
            "assert 'numba' not in sys.modules, 'numba imported at start-up'; "
            "import numpy as np; from pipeline.formats.ifs_file import load_ifs; "
            "ifs = load_ifs('configs/ifs/koch.yaml'); "
            "m.attractor_bbox(ifs); m.chaos_game(ifs, 30000, rng=np.random.default_rng(0)); "
            "assert m._compiled_loop is None, 'compiled loop loaded by a small game'; "
            "assert 'numba' not in sys.modules, 'numba imported by a small game'; "
            "m.chaos_game(ifs, m.COMPILED_MIN_POINTS, rng=np.random.default_rng(0)); "
            "assert m._compiled_loop is not None; "
            f"assert ('numba' in sys.modules) == {kind == 'jit'}, sorted(sys.modules)")
    subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True,
                   env=kernel_environment(kind))


def test_this_process_has_not_loaded_numba():
    assert "numba" not in sys.modules
