"""A 2-D density swelled into a rounded slab and blurred through its depth, as bytes: the
cloud style's volume (``pipeline.scene.density``), in one compiled loop.

Column (y, x) of density c becomes, at depth z in [-1, 1] (the grid's ``z``),

    v(z) = clip(1 - (z / max(sqrt c, 1e-6))^2, 0, 1) * sqrt c,

then a Gaussian blur along z (its ``weights``, reflected edges, in scipy's order of sums),
clipped to [0, 1] and quantised to a byte as ``rint(255 d)``.  numpy computes the same thing
array by array (``cloud_density`` and ``df3_bytes``), with a temporary of the whole grid at
every step; this is the same arithmetic, operation by operation, a column at a time
(built ahead of time by ``pipeline.maths.native``; the tests compare the two byte for byte).
"""

from __future__ import annotations

import numpy as np

__all__ = ["SIGNATURE"]

SIGNATURE = "void(float64[:, ::1], float64[::1], float64[::1], uint8[:, :, ::1], float64[::1])"


def _reflected(i, n):
    """numpy's "symmetric" padding (scipy's "reflect"): d c b a | a b c d | d c b a."""
    while i < 0 or i >= n:
        i = -i - 1 if i < 0 else 2 * n - 1 - i
    return i


def _slab_loop(column, z, weights, values, volume):
    """Fill ``values`` (nz, ny, nx) from ``column`` (ny, nx); ``weights`` the blur's kernel
    (2 r + 1, reversed as scipy applies it); ``volume`` scratch of nz numbers.

    Two shortcuts give the bytes the arithmetic would: a column of no density is 0 all
    through (its profile times a height of 0), and so is a depth whose taps all lie outside
    the column's non-zero stretch (reflected taps stay within r of the depth, too).  About
    half of a cloud's columns are empty.
    """
    nz = z.shape[0]
    ny, nx = column.shape
    radius = (weights.shape[0] - 1) // 2
    centre = weights[radius]
    for y in range(ny):
        for x in range(nx):
            if column[y, x] == 0.0:
                for k in range(nz):
                    values[k, y, x] = 0
                continue
            height = np.sqrt(column[y, x])
            reach = max(height, 1e-6)
            low, high = nz, -1                  # the non-zero stretch of the profile
            for k in range(nz):
                t = z[k] / reach
                profile = min(max(1.0 - t * t, 0.0), 1.0)
                volume[k] = profile * height
                if volume[k] != 0.0:
                    low = min(low, k)
                    high = k
            for k in range(nz):
                if k + radius < low or k - radius > high:
                    values[k, y, x] = 0
                    continue
                blurred = volume[k] * centre
                if k >= radius and k + radius < nz:         # no tap beyond an edge
                    for j in range(radius, 0, -1):
                        blurred += (volume[k - j] + volume[k + j]) * weights[radius - j]
                else:
                    for j in range(radius, 0, -1):
                        blurred += ((volume[_reflected(k - j, nz)]
                                     + volume[_reflected(k + j, nz)]) * weights[radius - j])
                level = np.rint(min(max(blurred, 0.0), 1.0) * 255.0)
                values[k, y, x] = min(max(level, 0.0), 255.0)
