"""Framing for the whole movie, and which pieces are trunks: numbers the styles read."""

from __future__ import annotations

import numpy as np

__all__ = ["scene_bounds", "trunk_roles", "camera_angle"]

# A map whose smallest singular value is below this fraction of its largest is a trunk (bark).
_TRUNK_THIN = 0.25
# The thinnest side a movie's framing gets, relative to its larger side.
_MIN_SIDE = 0.02


def scene_bounds(boxes: np.ndarray, dimension: int, *, thickness: float) -> np.ndarray:
    """Union of all frames' boxes (F, 2, 3) -> (2, 3), the framing for the whole movie.

    A 2-D attractor is flat; it (and a 3-D one that is nearly flat) gets a depth of
    ``thickness`` times its larger side so the camera and the cloud's density box have room
    in z.
    """
    low, high = boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)
    # A degenerate attractor (a point, a segment) still needs a picture and a density grid:
    # no side in x or y is thinner than _MIN_SIDE of the larger one (or, for a point, of its
    # distance from the origin plus one).
    side = max(float(high[0] - low[0]), float(high[1] - low[1]))
    if side <= 0:
        side = 1.0 + float(np.abs(low[:2]).max())
    for axis in range(2):
        if high[axis] - low[axis] < _MIN_SIDE * side:
            middle = 0.5 * (low[axis] + high[axis])
            low[axis], high[axis] = middle - 0.5 * _MIN_SIDE * side, middle + 0.5 * _MIN_SIDE * side
    half = 0.5 * thickness * max(high[0] - low[0], high[1] - low[1], 1e-9)
    if dimension == 2:
        low[2], high[2] = -half, half
    elif high[2] - low[2] < half:
        # A 3-D attractor that is (nearly) flat in z gets the same room as a 2-D one.
        middle = 0.5 * (low[2] + high[2])
        low[2], high[2] = middle - half, middle + half
    return np.stack([low, high])


def trunk_roles(linear: np.ndarray) -> np.ndarray:
    """Per map, 1 for an ordinary piece and down to 0 for a trunk or stem.

    A trunk is a thin piece: its map squeezes one direction much more than the other (the
    fern's stem has singular values 0.16 and 0, the library tree's trunk 0.4 and 0.08).  The
    role ramps from 0 at a singular-value ratio of ``_TRUNK_THIN`` to 1 at twice that, so it is
    continuous in the maps: a piece that becomes a trunk during a morph turns from leaf to bark
    gradually instead of switching colour between two frames.
    """
    sigma = np.linalg.svd(linear, compute_uv=False)
    thinness = sigma[:, -1] / np.maximum(sigma[:, 0], 1e-300)
    return np.clip((thinness - _TRUNK_THIN) / _TRUNK_THIN, 0.0, 1.0)


def camera_angle(frame: int, frames: int, orbit: float) -> float:
    """Degrees the camera has turned about the vertical axis at ``frame`` of ``frames``.

    The turn grows evenly, ``orbit * frame / frames``: a film's last frame stops one step short
    of ``orbit``, so a loop whose orbit is a multiple of 360 steps from its last frame back
    into its first like any other.  The framing does not depend on it: the styles fit the
    camera to a box that holds the bounds at every angle (``scenes/common.inc``).

    >>> camera_angle(0, 96, 180.0), camera_angle(48, 96, 180.0)
    (0.0, 90.0)
    """
    return float(orbit) * int(frame) / int(frames)
