r"""The density renderer: a chaos game's orbits as a log-density image, in the spirit of flam3.

A frame is a supersampled 2-D histogram of ``samples_per_pixel * width * height`` chaos-game
points (``pipeline.maths.ifs.chaos_game``, seeded the same in every frame, so the random words
are the same and a morph moves every point continuously: no flicker), projected onto the
picture plane, coloured along each orbit (``pipeline.maths.splat``), then tone-mapped by log
density as flam3 does (Draves & Reckase 2003, section 4; flam3's ``rect.c``):

1. per cell of the supersampled grid (``supersample`` x ``supersample`` cells per pixel), with
   n hits, its density relative to an even spread of every sample over the picture,
   d = n s^2 / spp, and its log density

       a = brightness * log(1 + d)                     (flam3's k1 log(1 + k2 n))

   which scales the cell's summed colour by a / n (its mean colour times a).  flam3 divides d
   by the picture's area in world units too, so its exposure changes with the zoom; here it
   does not (the two agree for a picture of area 1, which ``tests/bench_preview.py`` uses);
2. optionally, flam3's density estimation: each cell's (colour, a) is spread by a Gaussian of
   standard deviation h / 3 cells, h = (smoothing * s + 1) / m^0.4 and at least one cell,
   where m counts the hits of the cell's s x s neighbourhood, so sparse regions are smoothed
   and dense ones stay sharp (computed on a few blur levels, see ``_estimate_density``);
3. the supersampled grid is filtered down to pixels by a Gaussian of standard deviation
   ``filter_radius / 2`` pixels (flam3's spatial filter; 0 gives a box over the pixel's cells);
4. gamma: alpha = A^(1/gamma), with flam3's linear ramp below A = 0.01 so that sparse pixels do
   not get the infinite slope of the power at 0; the pixel is its mean colour times alpha,
   clipped to [0, 1] per channel, over the background weighted by 1 - min(alpha, 1)
   (flam3 with vibrancy 1).

Every constant in this chain is fixed by the arguments, never by the frame's content (no
division by the frame's maximum), so a film's frames share one exposure and a morph neither
pumps nor flickers.

Colour
------
Each map has a colour (default ``piece_colours``, the POV-Ray styles' palette), and a point's
colour follows flam3's rule along its orbit, c_t = (1 - s) c_{t-1} + s colour[k_t], with
flam3's default colour speed s = 1/2 (``pipeline.maths.splat``).  At s = 1 a point takes the
colour of the map that produced it, which paints each piece T_i(A) flat, as the POV-Ray tree
style does; at 1/2 every sub-piece T_i T_j ... (A) gets its own blend of its maps' colours, so
the self-similar structure shows at every scale and one can follow which piece becomes which
through a morph.  Both are continuous in the maps for fixed random words, so both keep a film
coherent.  The maps' RGB colours are blended directly, without flam3's palette: the same as
flam3's blend of palette indices when its palette is a straight line in RGB.

Projection
----------
The picture plane is given by ``view``, a (2, n) matrix (or any (m, n) one, m >= 2, of which
the first two rows are used, such as a 3 x 3 rotation): picture x = view[0] @ p, picture y =
view[1] @ p, y up, an orthographic view.  The default takes the first two coordinates, which is
what the POV-Ray film's camera sees (it stands on -z, looks along +z, x to the right and y up),
without its perspective.  ``view_rotation(azimuth, elevation)`` turns a 3-D attractor.  The
framing ``bounds = (x_min, y_min, x_max, y_max)`` of the picture plane fills the image exactly
and must stay fixed for a whole film; ``film_bounds`` makes one of the image's aspect ratio
from every frame's ``picture_box``.  Points outside it are dropped, not wrapped or clamped.

Cost
----
Linear in the samples: at 480 x 360 and 50 samples per pixel (8.6 M points) a frame takes about
0.17 s of one core here once numba's loops are loaded (the chaos game 0.06 s, the splat 0.08 s,
the tone map 0.02 s; writing the PNG another 0.02 s), against 0.31 s for ``flam3-render`` on one
thread with its start; loading the loops costs a process a millisecond where ``make setup`` built
them ahead of time (``pipeline.maths.native``), about 0.5 s with numba's JIT
(``tests/bench_preview.py``).  Density estimation adds about 0.5 s a frame.

References
----------
S. Draves and E. Reckase, "The Fractal Flame Algorithm", 2003 (revised 2008).
flam3, https://github.com/scottdraves/flam3: ``rect.c`` (buckets, log density, filters),
``filters.c`` (the density-estimation and spatial kernels), ``palettes.c``
(``flam3_calc_alpha``).
"""

from __future__ import annotations

import math

import numpy as np

from ..maths import splat
from ..maths.ifs import (COMPILED_MIN_POINTS, IFS, bounding_box, chaos_game,
                         load_compiled_chaos_game)

__all__ = [
    "render_density",
    "scene_document",
    "TONE_KEYS",
    "render_scene_file",
    "accumulate_density",
    "tone_map",
    "piece_colours",
    "projection",
    "view_rotation",
    "picture_box",
    "film_bounds",
]

# The chaos game is played in calls of CHUNK points on CHAINS chains (passed explicitly:
# splat_orbits follows each chain along its points).  A call's 2 MiB of points are still in the
# core's cache when they are splatted, which with 64 MiB calls (2048 chains) took 20% longer;
# each call starts its chains afresh from the fixed point of map 0 (a point of the attractor)
# with chaos_game's 40 steps of burn-in, 8% more steps than points on 256 chains.
CHAINS = 256
CHUNK = 1 << 17
# flam3's gam_lin_thresh: below this value of A the gamma curve is a straight line.
LINEAR_THRESHOLD = 0.01
# flam3's estimator_curve: the density-estimation width falls as hits^-0.4.
ESTIMATOR_CURVE = 0.4

# The POV-Ray styles' piece colours (scenes/common.inc, IFS_Palette, display values), so the
# density film colours each piece as the POV-Ray film does.
_PALETTE = np.array([[0.90, 0.36, 0.28], [0.20, 0.55, 0.85], [0.96, 0.72, 0.22],
                     [0.30, 0.72, 0.45], [0.62, 0.40, 0.82], [0.18, 0.74, 0.76],
                     [0.94, 0.50, 0.62], [0.62, 0.76, 0.28]])


def piece_colours(n_maps: int) -> np.ndarray:
    """(n_maps, 3) display colours in [0, 1], one per map: the POV-Ray styles' palette of 8,
    then hues a golden angle apart (as ``IFS_PieceColor`` in ``scenes/common.inc``).

    Examples
    --------
    >>> piece_colours(10).shape
    (10, 3)
    """
    colours = np.empty((n_maps, 3))
    for k in range(n_maps):
        if k < len(_PALETTE):
            colours[k] = _PALETTE[k]
        else:
            colours[k] = _hsv((0.03 + k * 0.381966) % 1.0, 0.62, 0.88)
    return colours


def _hsv(h: float, s: float, v: float) -> np.ndarray:
    i = int(h * 6.0) % 6
    f = h * 6.0 - math.floor(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    return np.array([(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i])


def projection(view: np.ndarray | None, dimension: int) -> np.ndarray:
    """The (2, dimension) picture-plane projection of ``view`` (see the module's Projection).

    Examples
    --------
    >>> projection(None, 3).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    if view is None:
        full = np.zeros((2, dimension))
        full[0, 0] = 1.0
        if dimension > 1:
            full[1, 1] = 1.0
        return full
    view = np.asarray(view, dtype=np.float64)
    if view.ndim != 2 or view.shape[0] < 2 or view.shape[1] != dimension:
        raise ValueError(f"view must be a (2, {dimension}) or ({dimension}, {dimension}) matrix "
                         f"for a {dimension}-D IFS, got shape {view.shape}")
    if not np.all(np.isfinite(view[:2])):
        raise ValueError("view must be finite")
    return np.ascontiguousarray(view[:2])


def view_rotation(azimuth: float = 0.0, elevation: float = 0.0) -> np.ndarray:
    """A (3, 3) rotation R for ``view``: the attractor turned by ``azimuth`` degrees about the
    vertical (y) axis, then tilted by ``elevation`` degrees about the horizontal (x) axis.

    Picture coordinates are (R p)[:2]; R = R_x(elevation) R_y(azimuth), so R^T R = I.

    Examples
    --------
    >>> R = view_rotation(30.0, 20.0)
    >>> bool(np.allclose(R.T @ R, np.eye(3)) and np.allclose(view_rotation(), np.eye(3)))
    True
    """
    a, e = math.radians(azimuth), math.radians(elevation)
    turn = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0],
                     [-math.sin(a), 0.0, math.cos(a)]])
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(e), -math.sin(e)],
                     [0.0, math.sin(e), math.cos(e)]])
    return tilt @ turn


def picture_box(ifs: IFS, *, view: np.ndarray | None = None, n_points: int = 20000,
                seed: int = 0) -> np.ndarray:
    """(4,) ``(x_min, y_min, x_max, y_max)`` of the attractor's picture (a seeded chaos game of
    ``n_points`` points, projected by ``view``)."""
    points, _ = chaos_game(ifs, n_points, rng=np.random.default_rng(seed))
    picture = points @ projection(view, ifs.dimension).T
    return bounding_box(picture).reshape(-1)


def film_bounds(boxes: np.ndarray, *, width: int, height: int,
                margin: float = 0.05) -> np.ndarray:
    """One framing for a whole film: the union of every frame's picture box (F, 4), with
    ``margin`` of its larger side free on every side, widened about its centre to the image's
    aspect ratio ``width / height`` (square pixels).

    Examples
    --------
    >>> film_bounds(np.array([[0.0, 0.0, 1.0, 1.0], [0.5, 0.0, 2.0, 1.0]]), width=4,
    ...             height=2, margin=0.0).tolist()
    [0.0, 0.0, 2.0, 1.0]
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if not np.all(np.isfinite(boxes)):
        raise ValueError("picture boxes must be finite")
    low = boxes[:, :2].min(axis=0)
    high = boxes[:, 2:].max(axis=0)
    centre = 0.5 * (low + high)
    side = float(max(high - low))
    if side <= 0:
        # A point: a picture one unit (or its distance from the origin) across.
        side = 1.0 + float(np.abs(centre).max())
    half = 0.5 * (high - low) + margin * side
    aspect = width / height
    half_x = max(half[0], half[1] * aspect, 1e-12 * side)
    half_y = half_x / aspect
    return np.array([centre[0] - half_x, centre[1] - half_y, centre[0] + half_x,
                     centre[1] + half_y])


def _frame(bounds, rows: int, columns: int) -> np.ndarray:
    """``splat_orbits``' frame for ``bounds``, checked."""
    bounds = np.asarray(bounds, dtype=np.float64).reshape(-1)
    if bounds.shape != (4,) or not np.all(np.isfinite(bounds)):
        raise ValueError(f"bounds must be four finite numbers (x_min, y_min, x_max, y_max), "
                         f"got {bounds.tolist()[:8]}")
    x_min, y_min, x_max, y_max = bounds
    if not (x_max > x_min and y_max > y_min):
        raise ValueError(f"bounds must have x_max > x_min and y_max > y_min, "
                         f"got {bounds.tolist()}")
    return np.array([x_min, columns / (x_max - x_min), y_max, rows / (y_max - y_min)])


def accumulate_density(ifs: IFS, *, width: int, height: int, bounds, samples_per_pixel: float,
                       seed: int, view: np.ndarray | None = None, supersample: int = 2,
                       colours: np.ndarray | None = None,
                       colour_speed: float = 0.5) -> np.ndarray:
    """The supersampled histogram (height * s, width * s, 4) of a frame: per cell the sums of
    red, green and blue of its points and their number, row 0 at the top.

    ``round(samples_per_pixel * width * height)`` chaos-game points are drawn from
    ``np.random.default_rng(seed)``; see ``render_density`` for the parameters.
    """
    if width < 1 or height < 1 or supersample < 1:
        raise ValueError(f"width, height and supersample must be >= 1, got {width}, {height}, "
                         f"{supersample}")
    if not samples_per_pixel > 0 or not math.isfinite(samples_per_pixel):
        raise ValueError(f"samples_per_pixel must be > 0, got {samples_per_pixel}")
    if not 0.0 < colour_speed <= 1.0:
        raise ValueError(f"colour_speed must be in (0, 1], got {colour_speed}")
    colours = piece_colours(ifs.n_maps) if colours is None else np.asarray(colours, float)
    if colours.shape != (ifs.n_maps, 3) or not np.all(np.isfinite(colours)):
        raise ValueError(f"colours must be ({ifs.n_maps}, 3) finite numbers, one per map, "
                         f"got shape {colours.shape}")
    rows, columns = height * supersample, width * supersample
    frame = _frame(bounds, rows, columns)
    view = projection(view, ifs.dimension)
    total = max(1, int(round(samples_per_pixel * width * height)))
    if total >= COMPILED_MIN_POINTS:
        # Both loops compiled, whatever the size of the last call.
        load_compiled_chaos_game()
        splat.load()
    cells = np.zeros((rows, columns, 4), dtype=np.float32)
    rng = np.random.default_rng(seed)
    for start in range(0, total, CHUNK):
        count = min(CHUNK, total - start)
        points, produced = chaos_game(ifs, count, rng=rng, chains=CHAINS)
        splat.splat_orbits(points, produced, cells, view=view, frame=frame, colours=colours,
                           colour_speed=colour_speed, chains=min(CHAINS, count))
    return cells


def tone_map(cells: np.ndarray, *, samples_per_pixel: float, supersample: int = 2,
             brightness: float = 4.0, gamma: float = 4.0, background=(0.0, 0.0, 0.0),
             filter_radius: float = 0.5, smoothing: float = 0.0) -> np.ndarray:
    """A (height, width, 3) float32 image in [0, 1] from ``accumulate_density``'s histogram,
    by log density (see the module's steps 1-4).

    Examples
    --------
    >>> cells = np.zeros((4, 4, 4))
    >>> cells[:2, :2] = [5.0, 0.0, 0.0, 5.0]          # 5 red hits in the top-left pixel
    >>> image = tone_map(cells, samples_per_pixel=1.0, filter_radius=0)
    >>> image.shape, float(image[1, 1].max())        # 2 x 2 pixels, the others empty
    ((2, 2, 3), 0.0)
    >>> bool(image[0, 0, 0] > 0.9 and image[0, 0, 1:].max() == 0)
    True
    """
    if not brightness > 0 or not gamma > 0 or not math.isfinite(brightness * gamma):
        raise ValueError(f"brightness and gamma must be > 0, got {brightness}, {gamma}")
    if filter_radius < 0 or smoothing < 0:
        raise ValueError(f"filter_radius and smoothing must be >= 0, got {filter_radius}, "
                         f"{smoothing}")
    background = np.asarray(background, dtype=np.float32).reshape(3)
    cells = np.asarray(cells, dtype=np.float32)
    s = int(supersample)
    if (cells.ndim != 3 or cells.shape[2] != 4 or s < 1 or cells.shape[0] % s
            or cells.shape[1] % s or not samples_per_pixel > 0):
        raise ValueError(f"tone_map needs (rows, columns, 4) cells, rows and columns multiples "
                         f"of supersample {supersample}, and samples_per_pixel > 0; got shape "
                         f"{cells.shape} and {samples_per_pixel}")
    hits = cells[..., 3]
    # Step 1: log density per cell, scaling the cell's summed colour by a / n.  The planes are
    # laid out channel first (4, rows, columns), where the filters below run three times as
    # fast as on interleaved channels.
    log_density = np.float32(brightness) * np.log1p(hits * np.float32(s * s / samples_per_pixel))
    scale = np.divide(log_density, hits, out=np.zeros_like(hits), where=hits > 0)
    planes = np.empty((4,) + hits.shape, dtype=np.float32)
    np.multiply(np.moveaxis(cells, 2, 0), scale, out=planes)
    if smoothing > 0:
        planes = _estimate_density(planes, hits, s, smoothing)
    # Step 3: supersampled cells down to pixels.
    pixels = _filter_down(_filter_down(planes, s, filter_radius, axis=1), s, filter_radius,
                          axis=2)
    # Step 4: gamma on the pixel's log density, its mean colour scaled by the result.
    value = pixels[3]
    alpha = _alpha(value, 1.0 / gamma, LINEAR_THRESHOLD)
    ratio = np.divide(alpha, value, out=np.zeros_like(value), where=value > 0)
    image = np.empty(value.shape + (3,), dtype=np.float32)
    np.multiply(np.moveaxis(pixels[:3], 0, 2), ratio[..., None], out=image)
    np.clip(image, 0.0, 1.0, out=image)
    image += (1.0 - np.clip(alpha, 0.0, 1.0))[..., None] * background
    return np.clip(image, 0.0, 1.0, out=image)


def render_density(ifs: IFS, *, width: int, height: int, bounds, samples_per_pixel: float = 50.0,
                   seed: int = 0, view: np.ndarray | None = None, supersample: int = 2,
                   colours: np.ndarray | None = None, colour_speed: float = 0.5,
                   brightness: float = 4.0, gamma: float = 4.0, background=(0.0, 0.0, 0.0),
                   filter_radius: float = 0.5, smoothing: float = 0.0) -> np.ndarray:
    """One frame of the density film: a (height, width, 3) float32 image in [0, 1].

    Parameters
    ----------
    ifs : IFS
        The frame's IFS, of any dimension (projected by ``view``).
    width, height : int
        The image's size in pixels.
    bounds : (4,) array_like
        ``(x_min, y_min, x_max, y_max)`` of the picture plane that fills the image; fixed for
        a whole film, and of the image's aspect ratio or the picture is stretched
        (``film_bounds`` makes one).  Points outside are dropped.
    samples_per_pixel : float
        Chaos-game points per pixel of the image (flam3's quality).
    seed : int
        The chaos game's seed: the same in every frame of a film (the same random words).
    view : (2, n) or (n, n) ndarray, optional
        The projection onto the picture plane (the module's Projection); default the first two
        coordinates.
    supersample : int
        Histogram cells per pixel along each side (flam3's oversample).
    colours : (N, 3) ndarray, optional
        Each map's colour, display values in [0, 1]; default ``piece_colours``.
    colour_speed : float in (0, 1]
        flam3's colour speed along an orbit: 1 colours a point by the map that produced it,
        1/2 (flam3's default) blends in the maps before it, so sub-pieces get their own blends.
    brightness, gamma : float
        flam3's brightness and gamma (its defaults, 4 and 4).
    background : (3,) array_like
        The colour where there are no points.
    filter_radius : float
        flam3's spatial filter radius in pixels: a Gaussian of standard deviation
        ``filter_radius / 2`` pixels; 0 for a box over each pixel's cells.
    smoothing : float
        flam3's density-estimation radius (``estimator``) in pixels; 0 (the default) turns it
        off.

    Returns
    -------
    image : (height, width, 3) float32 ndarray
        Row 0 at the top; ``pipeline.formats.images.write_image`` writes it.

    Examples
    --------
    >>> from pipeline.formats.ifs_file import load_ifs
    >>> from pipeline.formats.checkout import CONFIG_DIR
    >>> ifs = load_ifs(CONFIG_DIR / "ifs/sierpinski.yaml")
    >>> bounds = film_bounds(picture_box(ifs)[None], width=64, height=48)
    >>> image = render_density(ifs, width=64, height=48, bounds=bounds, samples_per_pixel=20)
    >>> image.shape, image.dtype.name, bool(image.max() > 0.5 and image[0, 0].max() == 0)
    ((48, 64, 3), 'float32', True)
    """
    cells = accumulate_density(ifs, width=width, height=height, bounds=bounds,
                               samples_per_pixel=samples_per_pixel, seed=seed, view=view,
                               supersample=supersample, colours=colours,
                               colour_speed=colour_speed)
    return tone_map(cells, samples_per_pixel=samples_per_pixel, supersample=supersample,
                    brightness=brightness, gamma=gamma, background=background,
                    filter_radius=filter_radius, smoothing=smoothing)


def _alpha(value: np.ndarray, exponent: float, threshold: float) -> np.ndarray:
    """flam3_calc_alpha: value^exponent, blended linearly into the line through 0 and
    (threshold, threshold^exponent) below ``threshold``."""
    powered = np.power(np.maximum(value, 0.0), exponent)
    fraction = np.clip(value / threshold, 0.0, 1.0)
    line = value * (threshold ** exponent / threshold)
    return np.where(value < threshold, (1.0 - fraction) * line + fraction * powered, powered)


def _filter_down(planes: np.ndarray, s: int, radius: float, *, axis: int) -> np.ndarray:
    """Filter the cells of ``planes`` along ``axis`` down to one value per ``s`` cells: a
    Gaussian of standard deviation ``radius / 2`` pixels about each pixel's centre, truncated
    at 3 standard deviations and normalised (outside the grid counts as empty), or a box over
    the pixel's own cells for radius 0."""
    if s == 1 and radius <= 0:
        return planes
    sigma = 0.5 * radius * s                                  # in cells
    reach = max(int(math.ceil(3.0 * sigma - 0.5 * (s - 1))), 0) if sigma > 0 else 0
    offsets = np.arange(-reach, s + reach)                    # from the pixel's first cell
    from_centre = offsets - 0.5 * (s - 1)
    if sigma > 0:
        weights = np.exp(-0.5 * (from_centre / sigma) ** 2)
        weights[np.abs(from_centre) > 3.0 * sigma + 1e-9] = 0.0
    else:
        weights = np.ones(len(offsets))
    weights /= weights.sum()
    n_cells = planes.shape[axis]
    n_out = n_cells // s
    shape = list(planes.shape)
    shape[axis] = n_out
    out = np.zeros(shape, dtype=planes.dtype)
    for offset, weight in zip(offsets, weights):
        if weight == 0.0:
            continue
        # Pixels p whose cell p * s + offset lies on the grid.
        first = max(0, (s - 1 - offset) // s)
        last = min(n_out, (n_cells - 1 - offset) // s + 1)
        if last <= first:
            continue
        source = [slice(None)] * planes.ndim
        source[axis] = slice(first * s + offset, (last - 1) * s + offset + 1, s)
        target = [slice(None)] * planes.ndim
        target[axis] = slice(first, last)
        out[tuple(target)] += float(weight) * planes[tuple(source)]
    return out


def _estimate_density(weighted: np.ndarray, hits: np.ndarray, s: int,
                      radius: float) -> np.ndarray:
    """flam3's density estimation of ``weighted`` (4, rows, columns), the cells' log-scaled
    planes: each cell's values spread by a Gaussian of standard deviation h / 3 cells,
    h = (radius * s + 1) / n^0.4 (n the hits of its s x s neighbourhood), not spread where
    h <= 1.

    flam3 scatters each cell with its own kernel; here the cells are split between blur levels
    a factor 2 apart (a cell's weight shared linearly in log sigma between the two levels
    around its own sigma), and each level is one Gaussian filter, so the cost is a few image
    filters whatever the number of points (about 0.5 s at 480 x 360, supersample 2).  Light
    is conserved, but for what spills off the grid: a cell's shares sum to 1, as does every
    kernel.
    """
    from scipy.ndimage import gaussian_filter, uniform_filter   # only where smoothing is asked
    widest = (radius * s + 1.0) / 3.0
    local = uniform_filter(hits, size=s, mode="constant") * (s * s)
    occupied = hits > 0
    h = (radius * s + 1.0) / np.power(np.maximum(local, 1.0), ESTIMATOR_CURVE)
    sigma = np.where(h > 1.0, h / 3.0, 0.0)
    # Levels 0, then widest / 2^k down to about 1/3 of a cell.
    levels = [widest / 2.0 ** k for k in range(int(math.log2(max(widest * 3.0, 1.0))) + 1)]
    levels = np.array([0.0] + sorted(levels))
    position = np.zeros_like(sigma)
    spread = sigma > 0
    first = levels[1]
    below = spread & (sigma < first)
    position[below] = sigma[below] / first
    above = spread & ~below
    position[above] = 1.0 + np.log2(np.minimum(sigma[above], levels[-1]) / first)
    position = np.clip(position, 0.0, len(levels) - 1.0)
    low = np.floor(position).astype(np.intp)
    upper_share = position - low
    out = np.zeros_like(weighted)
    for level, width in enumerate(levels):
        share = np.where(low == level, 1.0 - upper_share, 0.0)
        share += np.where(low + 1 == level, upper_share, 0.0)
        share *= occupied
        if not share.any():
            continue
        part = weighted * share
        if width > 0:
            part = gaussian_filter(part, sigma=(0.0, width, width), mode="constant",
                                   truncate=3.0)
        out += part
    return out


# --- the density style's scene file ------------------------------------------------------------

def scene_document(ifs: IFS, *, bounds, seed: int, settings: dict,
                   view: np.ndarray | None = None) -> dict:
    """What a frame of ``style: density`` is rendered from (its scenes/frame_NNNN.flame.json):
    the frame's maps and weights, the film's framing, the seed and the tone settings (the
    config's ``preview`` section: samples_per_pixel, supersample, brightness, gamma,
    colour_speed, filter_radius, smoothing).  The image size is the render stage's."""
    return {"name": ifs.name, "linear": ifs.linear.tolist(),
            "translation": ifs.translation.tolist(), "weights": ifs.weights.tolist(),
            "bounds": [float(b) for b in bounds], "seed": int(seed),
            "view": None if view is None else np.asarray(view).tolist(),
            "tone": {key: settings[key] for key in TONE_KEYS}}


# render_density's keywords that a config's `preview` section sets.
TONE_KEYS = ("samples_per_pixel", "supersample", "brightness", "gamma", "colour_speed",
             "filter_radius", "smoothing")


def render_scene_file(document: dict, *, width: int, height: int) -> np.ndarray:
    """The image of a :func:`scene_document` at ``width`` x ``height``."""
    ifs = IFS(name=str(document["name"]), linear=np.asarray(document["linear"], dtype=float),
              translation=np.asarray(document["translation"], dtype=float),
              weights=np.asarray(document["weights"], dtype=float))
    view = document.get("view")
    tone = document["tone"]
    return render_density(ifs, width=width, height=height, bounds=document["bounds"],
                          seed=int(document["seed"]),
                          view=None if view is None else np.asarray(view, dtype=float),
                          samples_per_pixel=float(tone["samples_per_pixel"]),
                          supersample=int(tone["supersample"]),
                          brightness=float(tone["brightness"]), gamma=float(tone["gamma"]),
                          colour_speed=float(tone["colour_speed"]),
                          filter_radius=float(tone["filter_radius"]),
                          smoothing=float(tone["smoothing"]))
