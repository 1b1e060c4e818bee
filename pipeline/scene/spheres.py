"""The tree and points styles' data: a frame's points as unions of spheres, one per map."""

from __future__ import annotations

import numpy as np

from ..maths import native
from ..maths.numerals import NUMBER_BYTES, POWERS

__all__ = ["spheres_inc"]

# A point's line, around its numbers (x, y, and z for a 3-D IFS; a 2-D one's z is 0).
_PREFIX = "sphere{<"
_SUFFIX = {2: ",0>,PointRadius}\n", 3: ">,PointRadius}\n"}
_BYTES = {text: np.frombuffer(text.encode(), dtype=np.uint8)
          for text in (_PREFIX, *_SUFFIX.values())}


def _body(coords: np.ndarray) -> str:
    """The piece's sphere lines, each number as ``%.6g`` writes it: by the compiled loop
    (``pipeline.maths.numerals``) where it is built and sure of every number, else by
    Python's formatting (one operation for the whole piece: ten times faster than a loop)."""
    width = coords.shape[1]
    body = _compiled_body(coords, _SUFFIX[width])
    if body is None:
        line = _PREFIX + ",".join(["%.6g"] * width) + _SUFFIX[width]
        body = (line * len(coords)) % tuple(coords.ravel().tolist())
    return body


def _compiled_body(coords: np.ndarray, suffix: str) -> str | None:
    built = native.load()
    if built is None:
        return None
    out = np.empty(len(coords) * (len(_PREFIX) + len(suffix)
                                  + coords.shape[1] * (NUMBER_BYTES + 1)), dtype=np.uint8)
    written = built.numerals_rows(np.ascontiguousarray(coords), _BYTES[_PREFIX], ord(","),
                                  _BYTES[suffix], POWERS, out)
    return None if written < 0 else out[:written].tobytes().decode("ascii")


def spheres_inc(records: np.ndarray, n_maps: int, dimension: int = 2) -> str:
    """The frame's points as one union of spheres per map (``Piece[k]``), radius PointRadius
    (``PieceRadius[k]`` where the style declares that array)."""
    sizes = np.bincount(records["map"], minlength=n_maps)[:n_maps]
    parts = [f"#declare PieceSize = array[{n_maps}] {{" + ", ".join(map(str, sizes)) + "};",
             f"#declare Piece = array[{n_maps}];"]
    axes = ("x", "y", "z") if dimension >= 3 else ("x", "y")
    for k in range(n_maps):
        if sizes[k] == 0:
            continue
        mine = records[records["map"] == k]
        coords = np.stack([mine[a] for a in axes], axis=1).astype(np.float64)
        body = _body(coords)
        # A style may give each piece its own radius (tree.inc: thicker trunks), read here
        # rather than by parsing the whole file once per radius.
        parts.append(f"#ifdef (PieceRadius) #if ({k} < dimension_size(PieceRadius, 1)) "
                     f"#declare PointRadius = PieceRadius[{k}]; #end #end")
        parts.append(f"#declare Piece[{k}] = union {{\n{body}}};")
    return "\n".join(parts) + "\n"
