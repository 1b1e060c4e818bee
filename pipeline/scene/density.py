"""The cloud style's data: a smooth 3-D density from a frame's points, as a POV-Ray df3 file."""

from __future__ import annotations

import struct

import numpy as np

from ..maths import native

__all__ = ["cloud_density", "cloud_df3", "df3_bytes", "density_shape", "gaussian_blur",
           "DENSITY_LONG_AXIS"]

# The df3 grid: cells along the longer side of the picture, and through the cloud's depth.
DENSITY_LONG_AXIS = 128
DENSITY_DEPTH = 32
# A 3-D cloud's grid: cubic cells, this many along its longest side (depth included), and the
# blur in cells.  Its points fill a volume rather than a picture, so the grid is coarser and
# the blur wider than a 2-D cloud's: the draft's 60,000 points then give puffs without grain
# (wider blurs lose the cauliflower edge), and a frame's df3 is about 0.7 MB.
DENSITY_LONG_AXIS_3D = 96
DENSITY_BLUR_3D = 1.6


def gaussian_blur(values: np.ndarray, sigma: float, *, axes: tuple[int, ...] | None = None,
                  truncate: float = 4.0) -> np.ndarray:
    """scipy.ndimage's ``gaussian_filter`` (``gaussian_filter1d`` for one axis) to the bit, for
    float64 data and its default ``reflect`` edges, in numpy: importing scipy.ndimage takes
    0.2 to 0.3 s before a cloud's first frame, and this is as fast on these grids.

    Each axis in turn, like scipy: the kernel ``exp(-x^2 / 2 sigma^2)`` over ``|x| <= r``,
    ``r = int(truncate * sigma + 0.5)``, divided by its sum; each output is the centre's
    product, then the pairs ``(left + right) * weight`` added from the outermost in, the order
    of scipy's loop for a symmetric kernel.
    """
    out = np.asarray(values, dtype=np.float64)
    weights = _kernel(sigma, truncate)
    radius = (len(weights) - 1) // 2
    for axis in range(out.ndim) if axes is None else axes:
        n = out.shape[axis]
        pad = [(0, 0)] * out.ndim
        pad[axis] = (radius, radius)
        padded = np.pad(out, pad, mode="symmetric")     # scipy's "reflect": d c b a | a b c d

        def shifted(start: int) -> np.ndarray:
            index = [slice(None)] * out.ndim
            index[axis] = slice(start, start + n)
            return padded[tuple(index)]
        blurred = shifted(radius) * weights[radius]
        for j in range(radius, 0, -1):
            blurred += (shifted(radius - j) + shifted(radius + j)) * weights[radius - j]
        out = blurred
    return out


def _kernel(sigma: float, truncate: float = 4.0) -> np.ndarray:
    """scipy's Gaussian kernel over ``|x| <= int(truncate * sigma + 0.5)``, divided by its
    sum, reversed as its correlation applies it."""
    sigma = float(sigma)
    radius = int(truncate * sigma + 0.5)
    x = np.arange(-radius, radius + 1)
    weights = np.exp(-0.5 / (sigma * sigma) * x ** 2)
    return np.ascontiguousarray((weights / weights.sum())[::-1])


# A 2-D cloud's blur across the picture, and through its rounded depth.
_COLUMN_BLUR, _DEPTH_BLUR = 1.75, 1.0


def cloud_df3(records: np.ndarray, box: np.ndarray, dimension: int,
              *, shape: tuple[int, int, int]) -> bytes:
    """The frame's df3: ``df3_bytes(cloud_density(...))``, byte for byte.

    A 2-D cloud's slab (its depth profile, blur and bytes: 12 ms of numpy a frame, written
    while POV-Ray renders the frames before it) runs in one compiled loop where it is built
    (``pipeline.maths.slab``, ``pipeline.maths.native``): 1.7 ms on the default film's
    32 x 95 x 128 grid, which skips its empty columns.
    """
    built = native.load() if dimension < 3 else None
    if built is None:
        return df3_bytes(cloud_density(records, box, dimension, shape=shape))
    nz, ny, nx = shape
    values = np.empty((nz, ny, nx), dtype=np.uint8)
    built.slab_volume(_column(records, box, nx, ny), np.linspace(-1.0, 1.0, nz),
                      _kernel(_DEPTH_BLUR), values, np.empty(nz))
    return struct.pack(">HHH", nx, ny, nz) + values.tobytes()


def _column(records: np.ndarray, box: np.ndarray, nx: int, ny: int) -> np.ndarray:
    """A 2-D cloud's blurred point density (ny, nx) in [0, 1]."""
    return _normalise(gaussian_blur(_histogram2d(records, box, nx, ny), _COLUMN_BLUR))


def cloud_density(records: np.ndarray, box: np.ndarray, dimension: int,
                  *, shape: tuple[int, int, int]) -> np.ndarray:
    """A smooth 3-D density (nz, ny, nx) in [0, 1] from the frame's points, over ``box``.

    A 2-D attractor becomes a cloud by a rounded thickness: the blurred point density d(x, y)
    sets both how opaque a column is and how tall it swells in z (h ~ sqrt d), so dense parts
    billow and thin parts stay wispy.  A 3-D attractor is simply histogrammed and blurred.
    """
    nz, ny, nx = shape
    low, high = box
    if dimension >= 3:
        hist, _ = np.histogramdd(
            np.stack([records["z"], records["y"], records["x"]], axis=1),
            bins=(nz, ny, nx), range=[(low[2], high[2]), (low[1], high[1]), (low[0], high[0])])
        density = gaussian_blur(hist, DENSITY_BLUR_3D)
        return _normalise(density)
    column = _column(records, box, nx, ny)
    z = np.linspace(-1.0, 1.0, nz)[:, None, None]
    height = np.sqrt(column)[None]                     # relative half-thickness of each column
    profile = np.clip(1.0 - (z / np.maximum(height, 1e-6)) ** 2, 0.0, 1.0)
    volume = profile * np.sqrt(column)[None]
    # The columns are already smooth across; soften the profile's edge in depth only.
    return np.clip(gaussian_blur(volume, _DEPTH_BLUR, axes=(0,)), 0.0, 1.0)


def _histogram2d(records: np.ndarray, box: np.ndarray, nx: int, ny: int) -> np.ndarray:
    """Point counts on an (ny, nx) grid over the box (points outside are dropped)."""
    low, high = box
    ix = np.floor((records["x"] - low[0]) * (nx / (high[0] - low[0]))).astype(np.int64)
    iy = np.floor((records["y"] - low[1]) * (ny / (high[1] - low[1]))).astype(np.int64)
    keep = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    counts = np.bincount(iy[keep] * nx + ix[keep], minlength=nx * ny)
    return counts.reshape(ny, nx).astype(np.float64)


def _normalise(density: np.ndarray) -> np.ndarray:
    positive = density[density > 0]
    if positive.size == 0:
        return density
    # A high percentile rather than the maximum: one dense spot (a fixed point where pieces
    # overlap) must not make the rest of the cloud faint.
    top = np.percentile(positive, 99.0)
    return np.clip(density / max(top, 1e-12), 0.0, 1.0)


def df3_bytes(density: np.ndarray) -> bytes:
    """POV-Ray df3: three big-endian uint16 sizes (x, y, z), then uint8 values, x fastest."""
    nz, ny, nx = density.shape
    values = np.clip(np.rint(density * 255.0), 0, 255).astype(np.uint8)
    return struct.pack(">HHH", nx, ny, nz) + np.ascontiguousarray(values).tobytes()


def density_shape(box: np.ndarray, dimension: int = 2,
                  detail: float = 1.0) -> tuple[int, int, int]:
    """(nz, ny, nx) for a box: DENSITY_LONG_AXIS cells along its longer side in the picture
    and DENSITY_DEPTH through a 2-D cloud's depth; a 3-D cloud's cells are cubes,
    DENSITY_LONG_AXIS_3D along its longest side.

    ``detail`` (``scene.cloud_detail``) multiplies the cells across the picture of a 2-D cloud:
    the blur stays the same number of cells, so it shrinks and the small puffs on the large
    ones show; a final frame's ten times as many points keep each cell as well filled as a
    draft's.  A 3-D cloud keeps its grid: its cells grow as the cube, and a finer one breaks
    its puffs into grains (seen at 2, with 600,000 points).
    """
    width, height, depth = box[1] - box[0]
    if dimension >= 3:
        scale = DENSITY_LONG_AXIS_3D / max(width, height, depth)
        return tuple(max(8, int(round(side * scale))) for side in (depth, height, width))
    scale = DENSITY_LONG_AXIS * detail / max(width, height)
    return (DENSITY_DEPTH, max(8, int(round(height * scale))), max(8, int(round(width * scale))))
