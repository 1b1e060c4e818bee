"""correspondence.json: which map becomes which in every segment, and why.

Written by the correspondence stage, read by every stage that builds the film's families::

    {"maps": N,
     "pairings": [[[position, map], ...], ...],   # one per chosen segment (a loop's closing
                                                  #   segment follows from the others)
     "chain": [[...], ...],                       # chain[k][i]: keyframe k's map for map i
     "segments": [{"segment": 0, "from": "sierpinski", "to": "tree", "mode": "auto",
                   "reason": "...", "chosen": {...}, "geometric": {...},
                   "candidates": [{"pairs": [[i, j], ...], "cost": 0.1, "width": 0.2,
                                   "connected_share": 0.8}, ...]}, ...]}

A width is the bottleneck of the widest connected route over the coarse locus (null: no
cell disconnected, as wide as can be; negative: no connected route).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from .files import write_atomic

__all__ = ["write_correspondence", "read_pairings", "json_width"]


def json_width(width: float) -> float | None:
    return None if math.isinf(width) else round(float(width), 6)


def write_correspondence(path: Path, document: dict[str, Any]) -> None:
    write_atomic(path, json.dumps(document, indent=1) + "\n")


def read_pairings(path: Path) -> list[list[tuple[int, int]]]:
    with open(path) as handle:
        document = json.load(handle)
    return [[(int(i), int(j)) for i, j in pairing] for pairing in document["pairings"]]
