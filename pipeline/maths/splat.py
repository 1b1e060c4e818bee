"""Splatting chaos-game orbits into a supersampled colour histogram (flam3's "buckets").

``splat_orbits`` adds the points of one chaos-game call (``pipeline.maths.ifs.chaos_game``,
which returns its chains interleaved: point ``i`` is step ``i // chains`` of chain
``i % chains``) to an accumulator of (red, green, blue, hits) per cell.  Each point is
projected onto the picture plane by a (2, n) matrix, binned, and dropped when it falls outside
the picture (never wrapped or clamped onto the border).  Its colour follows flam3's rule along
its chain (Draves & Reckase 2003, section 4.2):

    c_t = (1 - s) c_{t-1} + s colour[k_t],        c_0 = colour[k_0],

where k_t is the map that produced the point and s the colour speed: s = 1 colours a point by
the map that produced it, s = 1/2 (flam3's default) mixes in the maps before it with weights
1/4, 1/8, ..., so that every sub-piece T_i T_j (A) gets its own blend.

The accumulator is float32 (16 bytes a cell, so a 960 x 720 grid is 11 MB: the loop is bound by
its random accesses, and float64 took 1.7 times as long); a cell counts exactly up to 2^24
hits, far beyond the density at which a pixel is white.  The loop runs compiled (numba,
``cache=True`` next to this file) once ``load`` has been called, otherwise in numpy; the two
agree bit for bit (the same float32 operations in the same order: ``np.add.at`` adds one point
after another), so a picture does not depend on which one drew it.

References
----------
S. Draves and E. Reckase, "The Fractal Flame Algorithm", 2003 (revised 2008).
"""

from __future__ import annotations

import numpy as np

__all__ = ["load", "loaded", "splat_orbits"]

_SIGNATURE = ("void(float64[:, ::1], uint8[::1], float64[:, ::1], float64[::1], float32[:, ::1], "
              "float32, int64, float32[:, ::1], float32[:, :, ::1])")
_loaded = False


def load() -> None:
    """Load the loop built ahead of time (``pipeline.maths.native``), else compile it or load
    it from numba's cache, once per process."""
    global _loaded, _splat_loop
    if _loaded:
        return
    from . import native
    built = native.load()
    if built is not None:
        _splat_loop = built.splat_loop
        _loaded = True
        return
    import numba
    try:
        _splat_loop = numba.njit(_SIGNATURE, cache=True, nogil=True)(_splat_python)
    except RuntimeError as error:
        if "no locator available" not in str(error):
            raise
        _splat_loop = numba.njit(_SIGNATURE, nogil=True)(_splat_python)
    _loaded = True


def loaded() -> bool:
    """Whether ``splat_orbits`` runs compiled in this process."""
    return _loaded


def _splat_loop(points, maps, view, frame, colours, speed, chains, state, cells):
    """The loop of ``splat_orbits`` (plain Python until ``load`` compiles it in place).

    Each point costs a random access into the accumulator, so the rest is kept lean: steps and
    chains as nested loops (no division per point), a flat index, and the projection spelled
    out for 2 and 3 dimensions.
    """
    count, n = points.shape
    rows, columns = cells.shape[0], cells.shape[1]
    flat = cells.reshape(rows * columns * 4)
    keep = np.float32(1.0) - speed
    one = np.float32(1.0)
    x_min, x_scale, y_max, y_scale = frame[0], frame[1], frame[2], frame[3]
    column_end, row_end = float(columns), float(rows)
    for chain in range(min(chains, count)):
        k = maps[chain]
        state[chain, 0] = colours[k, 0]
        state[chain, 1] = colours[k, 1]
        state[chain, 2] = colours[k, 2]
    steps = (count + chains - 1) // chains
    for step in range(steps):
        base = step * chains
        for chain in range(min(chains, count - base)):
            i = base + chain
            k = maps[i]
            if step == 0:
                red, green, blue = state[chain, 0], state[chain, 1], state[chain, 2]
            else:
                red = keep * state[chain, 0] + speed * colours[k, 0]
                green = keep * state[chain, 1] + speed * colours[k, 1]
                blue = keep * state[chain, 2] + speed * colours[k, 2]
                state[chain, 0] = red
                state[chain, 1] = green
                state[chain, 2] = blue
            if n == 2:
                x = view[0, 0] * points[i, 0] + view[0, 1] * points[i, 1]
                y = view[1, 0] * points[i, 0] + view[1, 1] * points[i, 1]
            elif n == 3:
                x = (view[0, 0] * points[i, 0] + view[0, 1] * points[i, 1]
                     + view[0, 2] * points[i, 2])
                y = (view[1, 0] * points[i, 0] + view[1, 1] * points[i, 1]
                     + view[1, 2] * points[i, 2])
            else:
                x = view[0, 0] * points[i, 0]
                y = view[1, 0] * points[i, 0]
                for j in range(1, n):
                    x += view[0, j] * points[i, j]
                    y += view[1, j] * points[i, j]
            column = (x - x_min) * x_scale
            row = (y_max - y) * y_scale
            # Written so that NaN fails it too.
            if column >= 0.0 and column < column_end and row >= 0.0 and row < row_end:
                cell = (int(row) * columns + int(column)) * 4
                flat[cell] += red
                flat[cell + 1] += green
                flat[cell + 2] += blue
                flat[cell + 3] += one


# The plain function, whatever load() puts in its place: the one numba compiles.
_splat_python = _splat_loop


def _splat_numpy(points, maps, view, frame, colours, speed, chains, state, cells):
    """``_splat_loop`` in numpy: the same arithmetic in the same order (``state`` unused)."""
    count, n = points.shape
    rows, columns = cells.shape[0], cells.shape[1]
    if speed == 1.0:
        # (1 - 1) c + 1 colour == colour exactly for the finite, non-negative c of the loop.
        colour = colours[maps]
    else:
        colour = np.empty((count, 3), dtype=np.float32)
        keep = np.float32(1.0) - speed
        previous = None
        for start in range(0, count, chains):
            stop = min(start + chains, count)
            own = colours[maps[start:stop]]
            if previous is None:
                colour[start:stop] = own
            else:
                colour[start:stop] = keep * previous[:stop - start] + speed * own
            previous = colour[start:stop]
    # Points that overflowed (never from contractions) are dropped, as by the loop, silently.
    with np.errstate(invalid="ignore", over="ignore"):
        x = view[0, 0] * points[:, 0]
        y = view[1, 0] * points[:, 0]
        for j in range(1, n):
            x = x + view[0, j] * points[:, j]
            y = y + view[1, j] * points[:, j]
        column = (x - frame[0]) * frame[1]
        row = (frame[2] - y) * frame[3]
        inside = (column >= 0.0) & (column < columns) & (row >= 0.0) & (row < rows)
    index = row[inside].astype(np.intp) * columns + column[inside].astype(np.intp)
    flat = cells.reshape(rows * columns, 4)
    # ufunc.at adds one point after another in the accumulator's float32, as the loop does.
    for channel in range(3):
        np.add.at(flat[:, channel], index, colour[inside, channel])
    np.add.at(flat[:, 3], index, np.float32(1.0))


def splat_orbits(points: np.ndarray, maps: np.ndarray, cells: np.ndarray, *, view: np.ndarray,
                 frame: np.ndarray, colours: np.ndarray, colour_speed: float,
                 chains: int) -> None:
    """Add one chaos-game call's points to ``cells`` (rows, columns, 4) in place.

    Parameters
    ----------
    points : (count, n) float64 ndarray
        ``chaos_game``'s points, chains interleaved (point ``i`` is chain ``i % chains``).
    maps : (count,) uint8 ndarray
        The map that produced each point.
    cells : (rows, columns, 4) float32 ndarray
        Per cell the sums of red, green and blue, and the number of hits; row 0 at the top.
    view : (2, n) ndarray
        Projection onto the picture plane: picture x = view[0] @ p, picture y = view[1] @ p
        (y up).
    frame : (4,) ndarray
        ``[x_min, columns / (x_max - x_min), y_max, rows / (y_max - y_min)]``: a point falls in
        column ``floor((x - x_min) * frame[1])`` and row ``floor((y_max - y) * frame[3])``.
    colours : (N, 3) ndarray
        Each map's colour.
    colour_speed : float in (0, 1]
        s in c_t = (1 - s) c_{t-1} + s colour[k_t].
    chains : int
        The chains of the call (``min(chains, count)`` as ``chaos_game`` used them).

    Examples
    --------
    >>> cells = np.zeros((2, 2, 4), np.float32)
    >>> points = np.array([[0.25, 0.75], [0.75, 0.25], [5.0, 0.5]])
    >>> splat_orbits(points, np.array([0, 1, 1], np.uint8), cells, view=np.eye(2),
    ...              frame=np.array([0.0, 2.0, 1.0, 2.0]), colours=np.eye(3)[:2],
    ...              colour_speed=1.0, chains=3)
    >>> cells[..., 3].tolist()     # top-left and bottom-right; the third point is outside
    [[1.0, 0.0], [0.0, 1.0]]
    """
    chains = max(1, int(chains))
    if cells.dtype != np.float32 or cells.ndim != 3 or cells.shape[2] != 4 \
            or not cells.flags.c_contiguous:
        raise ValueError("cells must be a C-contiguous (rows, columns, 4) float32 array")
    state = np.zeros((chains, 3), dtype=np.float32)
    arguments = (np.ascontiguousarray(points, dtype=np.float64),
                 np.ascontiguousarray(maps, dtype=np.uint8),
                 np.ascontiguousarray(view, dtype=np.float64),
                 np.ascontiguousarray(frame, dtype=np.float64),
                 np.ascontiguousarray(colours, dtype=np.float32), np.float32(colour_speed),
                 chains, state, cells)
    if _loaded:
        _splat_loop(*arguments)
    else:
        _splat_numpy(*arguments)
