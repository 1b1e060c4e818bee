"""The tree and points styles' data: a frame's points as unions of spheres, one per map."""

from __future__ import annotations

import numpy as np

from ..maths import native
from ..maths.numerals import NUMBER_BYTES, POWERS

__all__ = ["spheres_inc"]

_PREFIX = np.frombuffer(b"sphere{<", dtype=np.uint8)
_SUFFIX = {2: np.frombuffer(b",0>,PointRadius}\n", dtype=np.uint8),
           3: np.frombuffer(b">,PointRadius}\n", dtype=np.uint8)}


def _compiled_body(coords: np.ndarray) -> str | None:
    """The piece's sphere lines by the compiled loop (``pipeline.maths.numerals``): the text of
    the template below to the byte; None without the built loops or where it is not sure of a
    number."""
    built = native.load()
    if built is None:
        return None
    width = coords.shape[1]
    suffix = _SUFFIX[width]
    out = np.empty(len(coords) * (len(_PREFIX) + len(suffix) + width * (NUMBER_BYTES + 1)),
                   dtype=np.uint8)
    written = built.numerals_rows(np.ascontiguousarray(coords), _PREFIX, ord(","), suffix,
                                  POWERS, out)
    return None if written < 0 else out[:written].tobytes().decode("ascii")


def spheres_inc(records: np.ndarray, n_maps: int, dimension: int = 2) -> str:
    """The frame's points as one union of spheres per map (``Piece[k]``), radius PointRadius
    (``PieceRadius[k]`` where the style declares that array)."""
    sizes = np.bincount(records["map"], minlength=n_maps)[:n_maps]
    parts = [f"#declare PieceSize = array[{n_maps}] {{" + ", ".join(map(str, sizes)) + "};",
             f"#declare Piece = array[{n_maps}];"]
    axes = ("x", "y", "z") if dimension >= 3 else ("x", "y")
    # One formatting operation for the whole piece: some ten times faster than a loop.
    template = "sphere{<%.6g,%.6g,%.6g>,PointRadius}\n" if dimension >= 3 \
        else "sphere{<%.6g,%.6g,0>,PointRadius}\n"
    for k in range(n_maps):
        if sizes[k] == 0:
            continue
        mine = records[records["map"] == k]
        coords = np.stack([mine[a] for a in axes], axis=1).astype(np.float64)
        body = _compiled_body(coords)
        if body is None:
            body = (template * len(coords)) % tuple(coords.ravel().tolist())
        # A style may give each piece its own radius (tree.inc: thicker trunks), read here
        # rather than by parsing the whole file once per radius.
        parts.append(f"#ifdef (PieceRadius) #if ({k} < dimension_size(PieceRadius, 1)) "
                     f"#declare PointRadius = PieceRadius[{k}]; #end #end")
        parts.append(f"#declare Piece[{k}] = union {{\n{body}}};")
    return "\n".join(parts) + "\n"
