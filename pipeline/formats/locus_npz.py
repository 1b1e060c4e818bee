"""locus.npz: the locus stage's verdicts, read by the path stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..maths.locus import Locus
from .npz import write_npz

__all__ = ["write_locus", "read_locus"]


def write_locus(path: Path, locus: Locus) -> None:
    """``u``, ``v``, ``connected[v, u]`` and ``tolerance``."""
    write_npz(path, u=locus.u, v=locus.v, connected=locus.connected,
               tolerance=np.float64(locus.tolerance))


def read_locus(path: Path) -> Locus:
    with np.load(path) as data:
        return Locus(u=data["u"], v=data["v"], connected=data["connected"],
                     tolerance=float(data["tolerance"]))
