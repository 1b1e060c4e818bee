"""path.csv: the path stage's frame positions, read by the points stage.

``frame,segment,u,v,connected,clearance``: the segment a frame lies on, its (u, v) in that
segment's family, whether T(u, v) tested connected there, and its (u, v) distance to the
nearest disconnected cell of that segment's locus (``inf`` when there is none).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..maths.path import PlannedPath
from .files import write_atomic

__all__ = ["write_path", "read_path"]


def write_path(path: Path, planned: PlannedPath) -> None:
    """One row per frame, positions in full precision (repr)."""
    lines = ["frame,segment,u,v,connected,clearance"] + [
        f"{k},{s},{u!r},{v!r},{str(bool(ok)).lower()},{c:.6g}"
        for k, (s, u, v, ok, c) in enumerate(zip(
            planned.segment.tolist(), planned.u.tolist(), planned.v.tolist(),
            planned.connected.tolist(), planned.clearance.tolist()))]
    write_atomic(path, "\n".join(lines) + "\n")


def read_path(path: Path) -> PlannedPath:
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    u = np.array([float(r["u"]) for r in rows])
    v = np.array([float(r["v"]) for r in rows])
    ok = np.array([r["connected"] == "true" for r in rows])
    # Files written before segments and clearance existed have neither column.
    segment = np.array([int(r.get("segment") or 0) for r in rows], dtype=int)
    clearance = np.array([float(r.get("clearance") or "inf") for r in rows])
    # What the planner knew of the route is not in the file; all frames connected is the part
    # of it that matters downstream.
    return PlannedPath(u=u, v=v, connected=ok, route_connected=bool(ok.all()), message=None,
                       segment=segment, clearance=clearance)
