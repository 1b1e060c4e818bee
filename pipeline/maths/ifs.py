"""Iterated function systems: the model, its contraction factors, and the attractor's points.

An IFS is N affine maps T_i(x) = C_i x + B_i (eq. 1).  When every map is a contraction
(spectral norm of C_i < 1) the IFS has a unique attractor A = T_1(A) u ... u T_N(A)
(Hutchinson 1981), which the chaos game samples.  Reading and writing IFS files is
``pipeline.formats.ifs_file``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "IFS",
    "contraction_factors",
    "default_weights",
    "fixed_point",
    "chaos_game",
    "load_compiled_chaos_game",
    "compiled_chaos_game_loaded",
    "compiled_choice_applies",
    "attractor_bbox",
    "bounding_box",
]

# Loading the compiled loop with numba's JIT costs a process about 0.5 s and 130 MB (built ahead
# of time, pipeline.maths.native, a millisecond); below this many points a call numpy's loop
# takes under 0.1 s, so the compiled loop is loaded only by a call of at least this many points
# (or by load_compiled_chaos_game), and then serves every call.
COMPILED_MIN_POINTS = 1_000_000
_compiled_loop = None  # pipeline.maths.chaos.run_chaos_game, once loaded


@dataclass(frozen=True, eq=False)
class IFS:
    """An affine IFS {x -> linear[i] @ x + translation[i]}.

    Attributes
    ----------
    name : str
    linear : (N, n, n) ndarray
    translation : (N, n) ndarray
    weights : (N,) ndarray
        Chaos-game probabilities, summing to 1.
    source : str
        Where the coefficients come from.
    """

    name: str
    linear: np.ndarray
    translation: np.ndarray
    weights: np.ndarray
    source: str = ""
    description: str = field(default="")

    @property
    def n_maps(self) -> int:
        return self.linear.shape[0]

    @property
    def dimension(self) -> int:
        return self.linear.shape[1]


def contraction_factors(linear: np.ndarray) -> np.ndarray:
    """Spectral norm of each linear part: ``linear`` (..., n, n) -> (...)."""
    return np.linalg.norm(linear, ord=2, axis=(-2, -1))


def default_weights(linear: np.ndarray) -> np.ndarray:
    """Chaos-game weights proportional to |det|, the usual choice for an even density.

    A singular map (a fern's stem) would get weight 0 and never be drawn, so each weight is
    floored at 1% of the total before normalising.
    """
    dets = np.abs(np.linalg.det(linear))
    total = dets.sum()
    if total <= 0:
        return np.full(len(dets), 1.0 / len(dets))
    w = np.maximum(dets, 0.01 * total)
    return w / w.sum()


def fixed_point(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """The fixed point x = matrix @ x + vector of a contraction (a point of the attractor)."""
    n = matrix.shape[-1]
    return np.linalg.solve(np.eye(n) - matrix, vector[..., None])[..., 0]


def chaos_game(ifs: IFS, n_points: int, *, rng: np.random.Generator,
               chains: int = 2048, burn_in: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Points of the attractor by the chaos game, with the map that produced each.

    Runs ``chains`` independent chains side by side from the fixed point of map 0, which
    already lies on the attractor; ``burn_in`` steps make the chains independent of the
    start.  With the same ``rng`` state, IFS whose maps are close give points that are close
    (each point is T_w(x0) for the same random word w), which is what keeps animation frames
    free of flicker.

    The loop is compiled (``pipeline.maths.chaos``, numba) for 1- to 4-D IFS, from
    ``COMPILED_MIN_POINTS`` points or once loaded, and gives bit for bit the points, maps and
    final ``rng`` state of the numpy loop, ``_chaos_game_numpy``, which runs every other call.

    Returns
    -------
    points : (n_points, n) ndarray
    maps : (n_points,) uint8 ndarray
        The index of the last map applied: point k lies in the attractorlet T_maps[k](A).
    """
    chains = max(1, min(chains, n_points))
    steps = -(-n_points // chains)
    cumulative = np.cumsum(ifs.weights)
    cumulative[-1] = 1.0
    if (not _compiled_applies(ifs, n_points, burn_in, cumulative, rng)
            or (_compiled_loop is None and n_points < COMPILED_MIN_POINTS)):
        return _chaos_game_numpy(ifs, n_points, rng=rng, chains=chains, burn_in=burn_in)
    points, produced = load_compiled_chaos_game()(
        ifs.linear, ifs.translation, cumulative, fixed_point(ifs.linear[0], ifs.translation[0]),
        rng, chains=chains, steps=steps, burn_in=burn_in)
    # Interleaved steps and chains, so that any prefix of the result samples the whole attractor.
    return points[:n_points], produced[:n_points]


def load_compiled_chaos_game():
    """Load the compiled loop now (import numba, load its cached kernels or compile them), so
    that every later call in this process, and in processes forked from it, uses it whatever
    its size.  A parent that is about to fork workers calls this once instead of each worker."""
    global _compiled_loop
    if _compiled_loop is None:
        from . import chaos  # numba: loaded only by processes that need it
        chaos.load()
        _compiled_loop = chaos.run_chaos_game
    return _compiled_loop


def _compiled_applies(ifs: IFS, n_points: int, burn_in: int, cumulative: np.ndarray,
                      rng: np.random.Generator) -> bool:
    """Whether the compiled loop reproduces the numpy version for this call exactly."""
    return (n_points > 0 and burn_in >= 0 and isinstance(rng, np.random.Generator)
            and ifs.dimension in (1, 2, 3, 4)
            and compiled_choice_applies(cumulative, ifs.n_maps)
            and all(a.dtype == np.float64 for a in (ifs.linear, ifs.translation)))


def compiled_choice_applies(cumulative: np.ndarray, n_maps: int) -> bool:
    """Whether the compiled loop's choice of a map from a draw is numpy's
    ``min(searchsorted(cumulative, u, side="right"), n_maps - 1)`` for these weights."""
    return (1 <= n_maps <= 256 and len(cumulative) == n_maps
            and cumulative.dtype == np.float64
            # searchsorted is a count of the entries <= u only on a sorted array, and the last
            # entry must lie above every draw u < 1
            and bool(np.all(np.isfinite(cumulative)))
            and bool(np.all(cumulative[1:-1] >= cumulative[:-2])) and bool(cumulative[-1] >= 1.0))


def compiled_chaos_game_loaded() -> bool:
    """Whether this process has loaded the compiled loop (then it serves every call)."""
    return _compiled_loop is not None


def _chaos_game_numpy(ifs: IFS, n_points: int, *, rng: np.random.Generator,
                      chains: int = 2048, burn_in: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """The chaos game in numpy, vectorised over the chains: the reference the compiled loop
    reproduces, and the loop of every call that does not take the compiled one."""
    chains = max(1, min(chains, n_points))
    steps = -(-n_points // chains)
    cumulative = np.cumsum(ifs.weights)
    cumulative[-1] = 1.0
    x = np.broadcast_to(fixed_point(ifs.linear[0], ifs.translation[0]),
                        (chains, ifs.dimension)).copy()
    points = np.empty((steps, chains, ifs.dimension))
    produced = np.empty((steps, chains), dtype=np.uint8)
    draws = rng.random((burn_in + steps, chains))
    choice = np.minimum(np.searchsorted(cumulative, draws, side="right"), ifs.n_maps - 1)
    if ifs.dimension == 2:
        # 2-D: gather every step's coefficients at once, then the loop is plain arithmetic
        # (several times faster than a batched matrix product per step).
        a, b, c, d = (ifs.linear[:, i, j][choice] for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
        e, f = ifs.translation[:, 0][choice], ifs.translation[:, 1][choice]
        px, py = x[:, 0].copy(), x[:, 1].copy()
        for step in range(burn_in + steps):
            px, py = (a[step] * px + b[step] * py + e[step],
                      c[step] * px + d[step] * py + f[step])
            if step >= burn_in:
                points[step - burn_in, :, 0] = px
                points[step - burn_in, :, 1] = py
        produced[:] = choice[burn_in:]
    else:
        for step in range(burn_in + steps):
            k = choice[step]
            x = np.einsum("cij,cj->ci", ifs.linear[k], x) + ifs.translation[k]
            if step >= burn_in:
                points[step - burn_in] = x
                produced[step - burn_in] = k
    # Interleave steps and chains so that any prefix of the result samples the whole attractor.
    return points.reshape(-1, ifs.dimension)[:n_points], produced.reshape(-1)[:n_points]


def attractor_bbox(ifs: IFS, *, n_points: int = 20000, seed: int = 0) -> np.ndarray:
    """Axis-aligned bounding box of the attractor, (2, n): [min, max] (seeded chaos game)."""
    points, _ = chaos_game(ifs, n_points, rng=np.random.default_rng(seed))
    return bounding_box(points)


def bounding_box(points: np.ndarray) -> np.ndarray:
    """[min, max] of each coordinate of ``points`` (P, n): (2, n), the values
    ``points.min(axis=0)`` and ``points.max(axis=0)`` give.

    Column by column: numpy reduces down the first axis of a (P, 2) array about 25 times
    slower (10 ms for 150,000 points here, against 0.4 ms).

    >>> bounding_box(np.array([[1.0, -2.0], [3.0, 5.0], [-1.0, 0.0]])).tolist()
    [[-1.0, -2.0], [3.0, 5.0]]
    """
    columns = range(points.shape[1])
    return np.array([[points[:, c].min() for c in columns],
                     [points[:, c].max() for c in columns]], dtype=points.dtype)
