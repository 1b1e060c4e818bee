"""path.csv: the path stage's frame positions, read by the points stage."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..maths.path import PlannedPath
from .files import write_atomic

__all__ = ["write_path", "read_path"]


def write_path(path: Path, planned: PlannedPath) -> None:
    """``frame,u,v,connected``, one row per frame, positions in full precision (repr)."""
    lines = ["frame,u,v,connected"] + [
        f"{k},{u!r},{v!r},{str(bool(ok)).lower()}"
        for k, (u, v, ok) in enumerate(zip(planned.u.tolist(), planned.v.tolist(),
                                           planned.connected.tolist()))]
    write_atomic(path, "\n".join(lines) + "\n")


def read_path(path: Path) -> PlannedPath:
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    u = np.array([float(r["u"]) for r in rows])
    v = np.array([float(r["v"]) for r in rows])
    ok = np.array([r["connected"] == "true" for r in rows])
    # What the planner knew of the route is not in the file; all frames connected is the part
    # of it that matters downstream.
    return PlannedPath(u=u, v=v, connected=ok, route_connected=bool(ok.all()), message=None)
