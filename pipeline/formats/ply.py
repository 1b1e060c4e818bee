"""PLY point files: a frame's points (x y z float32) and the map that made each (uint8).

Written by hand rather than through plyfile: one fixed binary layout, written atomically, and
read back with one ``frombuffer`` (plyfile is what the tests check the files against)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .files import atomic_path, reporting

__all__ = ["write_ply", "read_ply", "PLY_DTYPE"]

PLY_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("map", "u1")])


def write_ply(path: str | Path, records: np.ndarray) -> None:
    """Binary little-endian PLY with vertex properties x y z (float32) and map (uint8)."""
    header = ("ply\nformat binary_little_endian 1.0\ncomment fractal morph frame points\n"
              f"element vertex {len(records)}\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar map\nend_header\n")
    with atomic_path(path) as temp, reporting(path):
        with open(temp, "wb") as handle:
            handle.write(header.encode("ascii"))
            handle.write(np.ascontiguousarray(records, dtype=PLY_DTYPE).tobytes())


def read_ply(path: str | Path) -> np.ndarray:
    """Read back a file written by :func:`write_ply`."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    return np.frombuffer(data[end:], dtype=PLY_DTYPE)
