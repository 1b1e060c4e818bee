"""The chaos game's inner loop, compiled (numba): the arithmetic of the numpy version, faster.

``pipeline.maths.ifs.chaos_game`` runs here for 1- to 4-D IFS once a call of
``COMPILED_MIN_POINTS`` points (or ``load_compiled_chaos_game``) has loaded the kernels, so
commands that never play a large chaos game never load numba; so does the pacing's game of many
2- or 3-D IFS with one set of draws (``run_family``, ``pipeline.maths.pacing``) once they are
loaded.  They are built ahead of time into an extension module by ``make setup``
(``pipeline.maths.native``), which a process loads in a millisecond without numba; where it is
not built for this file's source, numba's JIT compiles them once per checkout and caches them
next to this file (``cache=True``, numba's ``__pycache__``).  A process that loads them before
forking hands the compiled code to its workers.

Bit for bit the numpy version (``ifs._chaos_game_numpy``), for the same generator state:

- the draws are the generator's doubles in the same order, ``rng.random`` filling one block of
  rows after another (the stream continues across calls), and the generator ends in the same
  state;
- the map of a draw u is ``min(searchsorted(cumulative, u, side="right"), N - 1)``, which for
  non-decreasing ``cumulative[:-1]`` and ``cumulative[-1] = 1 > u`` is the number of
  ``cumulative[:-1]`` that are <= u;
- 2-D: ``a*px + b*py + e`` and ``c*px + d*py + f``, evaluated left to right;
- n-D: ``einsum("cij,cj->ci")`` on x86-64 sums the products p_j of a row in SIMD lanes (zero
  padded) and reduces them pairwise, ((p0 + p2) + (p1 + p3)) for n <= 4 with 2, 4 or 8 lanes
  (AVX-512 measured by the tests, SSE and AVX2 follow from numpy's loop), then adds that to its
  zeroed output (+ 0.0: a zero sum is +0), then the translation.  For n > 4 the pairing
  depends on the lanes (and fuses with FMA), so those IFS stay with numpy.

Numba compiles without fast-math, so LLVM neither reorders these sums nor fuses a multiply and
an add into an FMA.
"""

from __future__ import annotations

import numpy as np

__all__ = ["load", "run_chaos_game", "run_family"]

# Doubles drawn per block: 512 KB, in cache while the kernel reads them.
_BLOCK_DRAWS = 1 << 16
# Up to this many maps a linear scan (branch-free); above it a binary search.
_SCAN_MAPS = 16

# The kernels below are plain Python until load() compiles them in place (importing this module
# loads no numba: pytest's doctest collection imports every module).  Each one's numba
# signature; _choose first, as the others call it.
_SIGNATURES = {
    "_choose": "int64(float64[::1], int64, float64)",
    "_block_2d": "void(float64[:, ::1], float64[::1], float64[:, ::1], float64[:, ::1], "
                 "float64[:, ::1], uint8[::1], int64)",
    "_block_3d": "void(float64[:, ::1], float64[::1], float64[:, ::1], float64[:, ::1], "
                 "float64[:, ::1], uint8[::1], int64)",
    "_block_nd": "void(float64[:, ::1], float64[::1], float64[:, :, ::1], float64[:, ::1], "
                 "float64[:, ::1], float64[:, ::1], uint8[::1], int64)",
}
_loaded = False


def load() -> None:
    """Load the kernels built ahead of time, else compile them or load them from numba's
    cache, once per process.

    The module built ahead of time (``pipeline.maths.native``) loads in a millisecond; numba's
    cache is on disk next to this file (its ``__pycache__``, else the user's cache folder), or
    in memory only where no cache folder is writable, rather than failing.
    """
    global _loaded
    if _loaded:
        return
    from . import native
    built = native.load()
    if built is not None:
        # Compiled ahead of time (``pipeline.maths.native``): no numba in this process.
        for name in _SIGNATURES:
            globals()[name] = getattr(built, "chaos" + name)
        _loaded = True
        return
    import numba
    for name, signature in _SIGNATURES.items():
        options = {"inline": "always"} if name == "_choose" else {}
        try:
            compiled = numba.njit(signature, cache=True, nogil=True, **options)(globals()[name])
        except RuntimeError as error:
            if "no locator available" not in str(error):
                raise
            compiled = numba.njit(signature, nogil=True, **options)(globals()[name])
        globals()[name] = compiled
    _loaded = True


def _choose(cumulative, n_last, u):
    """How many of ``cumulative[:n_last]`` (non-decreasing) are <= u."""
    if n_last <= _SCAN_MAPS:
        k = 0
        for j in range(n_last):
            k += cumulative[j] <= u
        return k
    low, high = 0, n_last
    while low < high:
        middle = (low + high) >> 1
        if cumulative[middle] <= u:
            low = middle + 1
        else:
            high = middle
    return low


def _block_2d(draws, cumulative, coefficients, state, points, maps, first_row):
    """Apply one block of draws to the 2-D chains ``state`` (chains, 2) in place.

    ``coefficients[k]`` is map k's [a, b, c, d, e, f]; draw row r is output row
    ``first_row + r`` of ``points`` (chains per row), written when it is >= 0 (burn-in before).
    """
    rows, chains = draws.shape
    n_last = cumulative.shape[0] - 1
    for r in range(rows):
        out = first_row + r
        for c in range(chains):
            k = _choose(cumulative, n_last, draws[r, c])
            px = state[c, 0]
            py = state[c, 1]
            nx = coefficients[k, 0] * px + coefficients[k, 1] * py + coefficients[k, 4]
            ny = coefficients[k, 2] * px + coefficients[k, 3] * py + coefficients[k, 5]
            state[c, 0] = nx
            state[c, 1] = ny
            if out >= 0:
                i = out * chains + c
                points[i, 0] = nx
                points[i, 1] = ny
                maps[i] = k


def _block_3d(draws, cumulative, coefficients, state, points, maps, first_row):
    """As ``_block_2d`` in 3-D: ``coefficients[k]`` is map k's linear part, row by row, then
    its translation (12 numbers); each row's sum is einsum's ((p0 + p2) + p1) + 0.0."""
    rows, chains = draws.shape
    n_last = cumulative.shape[0] - 1
    for r in range(rows):
        out = first_row + r
        for c in range(chains):
            k = _choose(cumulative, n_last, draws[r, c])
            x0 = state[c, 0]
            x1 = state[c, 1]
            x2 = state[c, 2]
            m = coefficients[k]
            y0 = ((m[0] * x0 + m[2] * x2) + m[1] * x1) + 0.0 + m[9]
            y1 = ((m[3] * x0 + m[5] * x2) + m[4] * x1) + 0.0 + m[10]
            y2 = ((m[6] * x0 + m[8] * x2) + m[7] * x1) + 0.0 + m[11]
            state[c, 0] = y0
            state[c, 1] = y1
            state[c, 2] = y2
            if out >= 0:
                i = out * chains + c
                points[i, 0] = y0
                points[i, 1] = y1
                points[i, 2] = y2
                maps[i] = k


def _block_nd(draws, cumulative, linear, translation, state, points, maps, first_row):
    """Apply one block of draws to 1- or 4-D chains as einsum does (see the module).

    ``linear`` (N, 4, 4) and ``translation`` (N, 4) are the maps zero-padded to 4-D, ``state``
    (chains, 4) the chains (padded with zeros, which stay zero); ``points`` has n columns.
    """
    rows, chains = draws.shape
    n_last = cumulative.shape[0] - 1
    n = points.shape[1]
    for r in range(rows):
        out = first_row + r
        for c in range(chains):
            k = _choose(cumulative, n_last, draws[r, c])
            x0 = state[c, 0]
            x1 = state[c, 1]
            x2 = state[c, 2]
            x3 = state[c, 3]
            y0 = ((linear[k, 0, 0] * x0 + linear[k, 0, 2] * x2)
                  + (linear[k, 0, 1] * x1 + linear[k, 0, 3] * x3)) + 0.0 + translation[k, 0]
            y1 = ((linear[k, 1, 0] * x0 + linear[k, 1, 2] * x2)
                  + (linear[k, 1, 1] * x1 + linear[k, 1, 3] * x3)) + 0.0 + translation[k, 1]
            y2 = ((linear[k, 2, 0] * x0 + linear[k, 2, 2] * x2)
                  + (linear[k, 2, 1] * x1 + linear[k, 2, 3] * x3)) + 0.0 + translation[k, 2]
            y3 = ((linear[k, 3, 0] * x0 + linear[k, 3, 2] * x2)
                  + (linear[k, 3, 1] * x1 + linear[k, 3, 3] * x3)) + 0.0 + translation[k, 3]
            state[c, 0] = y0
            state[c, 1] = y1
            state[c, 2] = y2
            state[c, 3] = y3
            if out >= 0:
                i = out * chains + c
                points[i, 0] = y0
                if n > 1:
                    points[i, 1] = y1
                if n > 2:
                    points[i, 2] = y2
                if n > 3:
                    points[i, 3] = y3
                maps[i] = k


def run_chaos_game(linear: np.ndarray, translation: np.ndarray, cumulative: np.ndarray,
                   start: np.ndarray, rng: np.random.Generator, *, chains: int, steps: int,
                   burn_in: int) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` rows of ``chains`` points after ``burn_in`` rows, from ``start`` (n,).

    ``cumulative`` (N,) is the weights' cumulative sum with its last entry 1.0, non-decreasing
    before it.  Returns points (steps * chains, n) and maps (steps * chains,) uint8, row-major
    in (step, chain), as the numpy version before its truncation to n_points.
    """
    load()
    n_maps, n = translation.shape
    points = np.empty((steps * chains, n))
    maps = np.empty(steps * chains, dtype=np.uint8)
    cumulative = np.ascontiguousarray(cumulative, dtype=np.float64)
    if n in (2, 3):
        coefficients = np.empty((n_maps, n * n + n))
        coefficients[:, :n * n] = linear.reshape(n_maps, n * n)
        coefficients[:, n * n:] = translation
        state = np.empty((chains, n))
        state[:] = start
        kernel = _block_2d if n == 2 else _block_3d
    else:
        padded_linear = np.zeros((n_maps, 4, 4))
        padded_linear[:, :n, :n] = linear
        padded_translation = np.zeros((n_maps, 4))
        padded_translation[:, :n] = translation
        state = np.zeros((chains, 4))
        state[:, :n] = start
    block_rows = max(1, _BLOCK_DRAWS // chains)
    buffer = np.empty((min(block_rows, burn_in + steps), chains))
    row = 0
    while row < burn_in + steps:
        rows = min(block_rows, burn_in + steps - row)
        draws = buffer[:rows]
        rng.random(out=draws)
        if n in (2, 3):
            kernel(draws, cumulative, coefficients, state, points, maps, row - burn_in)
        else:
            _block_nd(draws, cumulative, padded_linear, padded_translation, state, points, maps,
                      row - burn_in)
        row += rows
    return points, maps


def run_family(linear: np.ndarray, translation: np.ndarray, cumulative: np.ndarray,
               start: np.ndarray, draws: np.ndarray, *, burn_in: int) -> np.ndarray:
    """The chaos game of M 2- or 3-D IFS with the same ``draws`` (rows, chains).

    ``linear`` (M, N, n, n) and ``translation`` (M, N, n) are the IFS, ``start`` (M, n) each
    one's start for all its chains, ``cumulative`` as for :func:`run_chaos_game`.  Returns
    points (M, (rows - burn_in) * chains, n), row-major in (step, chain) for each IFS: the
    same kernels, so each IFS gets the numpy arithmetic's points to the bit.
    """
    load()
    M, n_maps, n = translation.shape
    rows, chains = draws.shape
    draws = np.ascontiguousarray(draws, dtype=np.float64)
    cumulative = np.ascontiguousarray(cumulative, dtype=np.float64)
    coefficients = np.empty((M, n_maps, n * n + n))
    coefficients[..., :n * n] = linear.reshape(M, n_maps, n * n)
    coefficients[..., n * n:] = translation
    points = np.empty((M, (rows - burn_in) * chains, n))
    maps = np.empty((rows - burn_in) * chains, dtype=np.uint8)   # the same for every IFS
    state = np.empty((chains, n))
    kernel = _block_2d if n == 2 else _block_3d
    for m in range(M):
        state[:] = start[m]
        kernel(draws, cumulative, coefficients[m], state, points[m], maps, -burn_in)
    return points
