"""points/bounds.npz: each frame's bounding box and trunk roles, read by the scenes stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .npz import write_npz

__all__ = ["write_bounds", "read_bounds"]


def write_bounds(path: Path, boxes: np.ndarray, roles: np.ndarray) -> None:
    """Each frame's bounding box (F, 2, 3) and its maps' trunk roles (F, N)."""
    write_npz(path, boxes=boxes, roles=roles)


def read_bounds(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with np.load(path) as data:
        return data["boxes"], data["roles"]
