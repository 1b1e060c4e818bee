"""A quick picture of an attractor (for ``inspect --png``): a seeded chaos game, splatted."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..maths.ifs import IFS, bounding_box, chaos_game
from .images import write_image

__all__ = ["attractor_image", "write_preview"]


def attractor_image(ifs: IFS, *, size: int = 512, n_points: int = 400_000,
                    seed: int = 0) -> np.ndarray:
    """An RGB float image: dark points on white, coloured by the map that made them.

    3-D attractors are shown from above the x-y plane.
    """
    points, produced = chaos_game(ifs, n_points, rng=np.random.default_rng(seed))
    xy = points[:, :2]
    low, high = bounding_box(xy)
    span = max(float((high - low).max()), 1e-12)
    margin = 0.05 * span
    scale = (size - 1) / (span + 2 * margin)
    centre = 0.5 * (low + high)
    col = np.clip(((xy[:, 0] - centre[0]) * scale + size / 2).astype(int), 0, size - 1)
    row = np.clip((size / 2 - (xy[:, 1] - centre[1]) * scale).astype(int), 0, size - 1)
    palette = np.array([[0.12, 0.30, 0.62], [0.80, 0.30, 0.15], [0.15, 0.55, 0.30],
                        [0.60, 0.20, 0.60], [0.85, 0.60, 0.10], [0.10, 0.55, 0.60],
                        [0.45, 0.35, 0.20], [0.35, 0.35, 0.35]])
    # Sums per pixel in the points' order (what np.add.at gives, several times faster).
    pixel = row * size + col
    count = np.bincount(pixel, minlength=size * size).astype(float).reshape(size, size)
    ink = np.stack([np.bincount(pixel, weights=palette[produced % len(palette), channel],
                                minlength=size * size) for channel in range(3)],
                   axis=-1).reshape(size, size, 3)
    colour = ink / np.maximum(count, 1)[..., None]
    # Coverage on a log scale, so sparse parts of the attractor still show.
    alpha = np.log1p(count) / max(np.log1p(count).max(), 1e-12)
    alpha = np.clip(alpha * 1.6, 0, 1)[..., None]
    return 1.0 - alpha * (1.0 - colour)


def write_preview(ifs: IFS, path: Path, *, seed: int = 0) -> None:
    write_image(path, attractor_image(ifs, seed=seed))
