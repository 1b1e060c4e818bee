"""numpy's .npz archives, written atomically (the locus and the per-frame bounds)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .files import write_atomic

__all__ = ["write_npz"]


def write_npz(path: Path, **arrays: np.ndarray) -> None:
    with io.BytesIO() as buffer:
        np.savez(buffer, **arrays)
        write_atomic(path, buffer.getvalue())
