"""IFS files: read safely, validate at the door, and write back exactly.

An IFS file is YAML::

    name: sierpinski
    source: "Barnsley, Fractals Everywhere (1988)"
    maps:
      - [0.5, 0, 0, 0.5, 0, 0]          # a b c d e f:  x' = a x + b y + e,  y' = c x + d y + f
      - {linear: [[0.5, 0], [0, 0.5]], translation: [0.5, 0]}   # any dimension
    weights: [1, 1, 1]                   # optional chaos-game probabilities

Every map must be a contraction (spectral norm of its linear part < 1), which is what makes the
attractor exist (Hutchinson 1981).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import yaml

from ..maths.ifs import IFS, contraction_factors, default_weights
from .errors import InputError

__all__ = [
    "parse_ifs",
    "load_ifs",
    "load_yaml",
    "ifs_to_document",
    "ifs_to_yaml",
    "NAME_PATTERN",
]

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")  # use with fullmatch
# A map whose spectral norm reaches this is not a contraction in any useful sense: its attractor
# would need thousands of chaos-game steps to settle.
MAX_CONTRACTION = 0.999
# Each point records the map that made it in one byte (the PLY's uint8 ``map``).
MAX_MAPS = 255
_IFS_KEYS = ("name", "source", "description", "maps", "weights")


def load_yaml(path: str | Path) -> object:
    """Read a YAML file safely: tags such as ``!!python/object`` are refused, never run."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, None, "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot be read ({exc.__class__.__name__})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        raise InputError(path, None, f"not valid YAML{where}: {problem}") from None


def _number(value: object, origin: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(origin, key, "must be a number", value)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(origin, key, "must be a finite number (not NaN or infinity)", value)
    return number


def _parse_map(item: object, origin: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(item, list):
        if len(item) != 6:
            raise InputError(origin, key, "a row map must have 6 numbers [a, b, c, d, e, f]",
                             item)
        a, b, c, d, e, f = (_number(x, origin, f"{key}[{k}]") for k, x in enumerate(item))
        return np.array([[a, b], [c, d]]), np.array([e, f])
    if isinstance(item, dict):
        unknown = set(item) - {"linear", "translation"}
        if unknown or "linear" not in item or "translation" not in item:
            raise InputError(origin, key, "a map must be {linear: [[...]], translation: [...]}",
                             sorted(item))
        linear, translation = item["linear"], item["translation"]
        if (not isinstance(linear, list) or not linear
                or not all(isinstance(row, list) for row in linear)):
            raise InputError(origin, f"{key}.linear", "must be a square list of lists", linear)
        n = len(linear)
        if any(len(row) != n for row in linear):
            raise InputError(origin, f"{key}.linear", f"must be square ({n} rows of {n})",
                             [len(row) for row in linear])
        if not isinstance(translation, list) or len(translation) != n:
            raise InputError(origin, f"{key}.translation", f"must be a list of {n} numbers",
                             translation)
        matrix = np.array([[_number(x, origin, f"{key}.linear[{r}][{c}]")
                            for c, x in enumerate(row)] for r, row in enumerate(linear)])
        vector = np.array([_number(x, origin, f"{key}.translation[{k}]")
                           for k, x in enumerate(translation)])
        return matrix, vector
    raise InputError(origin, key, "a map must be a list of 6 numbers or a {linear, translation} "
                     "mapping", item)


def parse_ifs(doc: object, *, origin: str, default_name: str = "ifs") -> IFS:
    """Validate a parsed IFS document and build an :class:`IFS`.

    Raises
    ------
    InputError
        With the file, the key (``maps[2]`` names the map) and the rule broken.
    """
    if doc is None:
        raise InputError(origin, None, "is empty: an IFS needs a 'maps' list")
    if not isinstance(doc, dict):
        raise InputError(origin, None, "must be a mapping with a 'maps' list",
                         type(doc).__name__)
    for key in doc:
        if key not in _IFS_KEYS:
            raise InputError(origin, str(key), f"unknown key (allowed: {', '.join(_IFS_KEYS)})")
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise InputError(origin, "name", "must be a plain identifier (letters, digits, . _ -)",
                         name)
    for key in ("source", "description"):
        if not isinstance(doc.get(key, ""), str):
            raise InputError(origin, key, "must be a string", doc[key])
    maps = doc.get("maps")
    if maps is None:
        raise InputError(origin, "maps", "is missing: an IFS needs at least one map")
    if not isinstance(maps, list):
        raise InputError(origin, "maps", "must be a list of maps", type(maps).__name__)
    if not maps:
        raise InputError(origin, "maps", "is empty: an IFS needs at least one map")
    if len(maps) > MAX_MAPS:
        raise InputError(origin, "maps", f"at most {MAX_MAPS} maps", len(maps))
    parsed = [_parse_map(item, origin, f"maps[{i}]") for i, item in enumerate(maps)]
    dims = [m.shape[0] for m, _ in parsed]
    for i, dim in enumerate(dims):
        if dim != dims[0]:
            raise InputError(origin, f"maps[{i}]", f"has dimension {dim} but maps[0] has "
                             f"{dims[0]}: all maps must have the same dimension")
    linear = np.stack([m for m, _ in parsed])
    translation = np.stack([t for _, t in parsed])
    factors = contraction_factors(linear)
    for i, s in enumerate(factors):
        if s >= MAX_CONTRACTION:
            raise InputError(origin, f"maps[{i}]", "is not a contraction: the spectral norm "
                             f"of its linear part must be < {MAX_CONTRACTION}, got {s:.6g}")
    weights = doc.get("weights")
    if weights is None:
        weight_array = default_weights(linear)
    else:
        if not isinstance(weights, list) or len(weights) != len(maps):
            raise InputError(origin, "weights", f"must be a list of {len(maps)} numbers, one "
                             "per map", weights)
        weight_array = np.array([_number(w, origin, f"weights[{k}]")
                                 for k, w in enumerate(weights)])
        for k, w in enumerate(weight_array):
            if w < 0:
                raise InputError(origin, f"weights[{k}]", "must be >= 0", float(w))
        if weight_array.sum() <= 0:
            raise InputError(origin, "weights", "must not all be zero", weights)
        weight_array = weight_array / weight_array.sum()
    return IFS(name=name, linear=linear, translation=translation, weights=weight_array,
               source=doc.get("source", ""), description=doc.get("description", ""))


def load_ifs(path: str | Path) -> IFS:
    """Load and validate an IFS file (see the module docstring for the format)."""
    path = Path(path)
    return parse_ifs(load_yaml(path), origin=str(path), default_name=path.stem)


def ifs_to_document(ifs: IFS) -> dict:
    """The IFS as a plain document in the file format (rows for 2-D, mappings otherwise)."""
    maps = []
    for matrix, vector in zip(ifs.linear, ifs.translation):
        if ifs.dimension == 2:
            (a, b), (c, d) = matrix
            maps.append([float(x) for x in (a, b, c, d, vector[0], vector[1])])
        else:
            maps.append({"linear": matrix.tolist(), "translation": vector.tolist()})
    doc = {"name": ifs.name, "source": ifs.source, "maps": maps,
           "weights": [float(w) for w in ifs.weights]}
    if ifs.description:
        doc["description"] = ifs.description
    return doc


class _FlowRowsDumper(yaml.SafeDumper):
    """Writes each map row on one line, the way people write IFS tables."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(x, (list, dict)) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowRowsDumper.add_representer(list, _represent_list)


def ifs_to_yaml(ifs: IFS) -> str:
    """The IFS as a YAML document that :func:`load_ifs` reads back exactly (repr floats)."""
    return yaml.dump(ifs_to_document(ifs), Dumper=_FlowRowsDumper, sort_keys=False,
                     allow_unicode=True, width=120)


