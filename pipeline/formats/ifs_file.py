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
import os
import re
import stat
from pathlib import Path

import numpy as np
import yaml

from ..maths.ifs import IFS, contraction_factors, default_weights
from .errors import InputError, key_label, kind_of

__all__ = [
    "parse_ifs",
    "load_ifs",
    "load_yaml",
    "ifs_to_document",
    "ifs_to_yaml",
    "NAME_PATTERN",
    "MAX_COORDINATE",
    "MAX_FILE_BYTES",
]

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")  # use with fullmatch
# A map whose spectral norm reaches this is not a contraction in any useful sense: its attractor
# would need thousands of chaos-game steps to settle.
MAX_CONTRACTION = 0.999
# Each point records the map that made it in one byte (the PLY's uint8 ``map``).
MAX_MAPS = 255
# Every number of an IFS file, and the attractor's distance from the origin, are at most this.
# The chaos game (float64), the points (float32, up to 3e38), the framing, the camera and
# POV-Ray's scene text are then far from overflow for every frame of a morph too: a frame's
# translations are blends of the two ends' and its contraction stays below MAX_CONTRACTION, so
# its attractor lies within MAX_COORDINATE / (1 - MAX_CONTRACTION) = 1e9 of the origin.
MAX_COORDINATE = 1e6
# Only regular files of at most this size are read as configs or IFS files (the largest IFS
# accepted, 255 maps in 3-D written out with comments, is under 100 kB).
MAX_FILE_BYTES = 1 << 20
# Limits of the YAML loader (see _Loader).
MAX_YAML_DEPTH = 32
MAX_YAML_VALUES = 100_000
_IFS_KEYS = ("name", "source", "description", "maps", "weights")


class _Refused(yaml.YAMLError):
    """A document the loader will not build: ``rule`` at ``key`` (a key path, or None)."""

    def __init__(self, rule: str, key: str | None = None):
        super().__init__(rule)
        self.rule, self.key = rule, key


try:
    from yaml._yaml import CParser as _CParser
except ImportError:                 # a PyYAML built without libyaml: all in Python
    _SafeBase: type = yaml.SafeLoader
else:
    class _SafeBase(yaml.composer.Composer, _CParser, yaml.constructor.SafeConstructor,
                    yaml.resolver.Resolver):
        """``yaml.SafeLoader`` with libyaml's scanner and parser (about 4x faster), and
        PyYAML's own composer, which :class:`_Loader` extends."""

        def __init__(self, stream):
            _CParser.__init__(self, stream)
            yaml.composer.Composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)


class _Loader(_SafeBase):
    """``yaml.safe_load``'s loader (no ``!!python`` tags), with limits and a few fixes.

    - At most :data:`MAX_YAML_DEPTH` levels of nesting (an IFS file needs 6, a config with an
      inline IFS 7): deeper input would exhaust Python's recursion limit.
    - At most :data:`MAX_YAML_VALUES` values once aliases are expanded.  Aliases themselves
      are allowed (repeating a map or a section with ``&map`` / ``*map`` is a fair use), but
      what they stand for is counted each time it is used: that expanded size is what every
      consumer of the document (validation, an error message) pays for, and what an alias
      bomb (nine levels of nine aliases: 9^9 items from a few hundred bytes) inflates.  A
      document that refers to itself is refused outright.  The count covers plain documents
      too: the largest IFS the pipeline accepts (255 maps in 3-D) has about 5100 values.
    - A key repeated in one mapping is refused (YAML forbids it; PyYAML keeps the last).
    - ``1e5``, ``-2E-3``, ``1.5e150`` are numbers (YAML 1.1, which PyYAML follows, needs a dot
      and a signed exponent, and reads them as strings).
    - A value that cannot be built (a date like 2001-02-30, an integer of 5000 digits) is a
      YAML error with its line, not a ValueError.
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._total = 0               # values of the document so far, aliases expanded
        self._sizes: dict = {}        # node -> its number of values, aliases expanded
        self._where: list = []        # the (parent, index) of each node being composed

    def _key_path(self) -> str | None:
        """The key path of the node being composed (``render.width``, ``maps[2][4]``)."""
        path = ""
        for parent, index in self._where:
            if parent is None:
                continue
            if isinstance(index, int):
                path += f"[{index}]"
            elif index is None:
                path += ".(a key)" if path else "(a key)"
            else:
                label = key_label(self.construct_object(index)) if isinstance(
                    index, yaml.ScalarNode) else None
                label = label or "(a key)"
                path += f".{label}" if path else label
        return path or None

    def _count(self, values: int, mark) -> None:
        """Add ``values`` to the document's running total; refuse it once over the limit
        (counted as it is read, so a long list is refused without being read to its end)."""
        self._total += values
        if self._total > MAX_YAML_VALUES:
            raise _Refused(f"too large: more than {MAX_YAML_VALUES} values once YAML aliases "
                           f"are expanded (at line {mark.line + 1})", self._key_path())

    def compose_node(self, parent, index):
        self._where.append((parent, index))
        try:
            if self.check_event(yaml.AliasEvent):
                event = self.peek_event()
                node = self.anchors.get(event.anchor)
                if node is not None and node not in self._sizes:
                    raise _Refused(f"the alias *{event.anchor[:40]} at line "
                                   f"{event.start_mark.line + 1} is inside the value it names "
                                   "(a document that contains itself)")
                node = super().compose_node(parent, index)   # (undefined: a YAML error)
                self._count(self._sizes[node], event.start_mark)
                return node
            if len(self._where) > MAX_YAML_DEPTH:
                line = self.peek_event().start_mark.line + 1
                raise _Refused(f"nested deeper than {MAX_YAML_DEPTH} levels (at line {line})")
            node = super().compose_node(parent, index)
            if isinstance(node, yaml.MappingNode):
                self._check_unique_keys(node)
            if isinstance(node, yaml.ScalarNode):
                size = 1
            elif isinstance(node, yaml.SequenceNode):
                size = 1 + sum(self._sizes[child] for child in node.value)
            else:
                size = 1 + sum(self._sizes[k] + self._sizes[v] for k, v in node.value)
            self._sizes[node] = size
            self._count(1, node.start_mark)     # its contents were counted as they came
            return node
        finally:
            self._where.pop()

    def _check_unique_keys(self, node: yaml.MappingNode) -> None:
        seen: dict = {}             # key -> the line it was first given on
        for key_node, _ in node.value:
            if (not isinstance(key_node, yaml.ScalarNode)
                    or key_node.tag == "tag:yaml.org,2002:merge"):
                continue            # a mapping or list as a key is refused when built
            key = self.construct_object(key_node)
            line = key_node.start_mark.line + 1
            try:
                first = seen.get(key)
            except TypeError:       # unhashable: refused when built
                continue
            if first is not None:
                label = key_label(key)
                where = self._key_path()
                path = (f"{where}.{label}" if where else label) if label else where
                raise _Refused(f"duplicate key{'' if label else ' (not a plain name)'} at "
                               f"line {line}, first given at line {first}", path)
            seen[key] = line

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep)
        except (ValueError, OverflowError) as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"a value that cannot be read ({exc.__class__.__name__})",
                node.start_mark) from None


# Exponent forms without a dot, or with an unsigned exponent: 1e5, -2E-3, 1.5e150, .5e3.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _read_bounded(path: Path) -> str:
    """The text of a regular file of at most :data:`MAX_FILE_BYTES` (anything else refused).

    A device (``/dev/zero``) would be read until memory runs out and a FIFO would block, so
    the file is checked before it is opened, opened without blocking, checked again (it may
    have been swapped since), and read no further than one byte past the limit.
    """
    limit = f"{MAX_FILE_BYTES} bytes (1 MiB), the most a config or IFS file may have"

    def check(info: os.stat_result) -> None:
        if not stat.S_ISREG(info.st_mode):
            raise InputError(path, None, "is not a regular file (only regular files are read, "
                             "not folders, devices or pipes)")
        if info.st_size > MAX_FILE_BYTES:
            raise InputError(path, None, f"is larger than {limit}")

    try:
        check(os.stat(path))
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as stream:
            check(os.fstat(fd))       # the same file as the one checked, or refused now
            data = stream.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise InputError(path, None, "file not found") from None
    except (OSError, ValueError) as exc:
        raise InputError(path, None, f"cannot be read ({exc.__class__.__name__})") from None
    if len(data) > MAX_FILE_BYTES:
        raise InputError(path, None, f"is larger than {limit}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(path, None, "cannot be read (UnicodeDecodeError: not UTF-8 text)") \
            from None


def load_yaml(path: str | Path) -> object:
    """Read a YAML file safely: tags such as ``!!python/object`` are refused, never run.

    Only a regular file of at most :data:`MAX_FILE_BYTES` is read, and the document is
    built within the limits of :class:`_Loader` (nesting, expanded size, unique keys).
    """
    path = Path(path)
    text = _read_bounded(path)
    try:
        return yaml.load(text, Loader=_Loader)
    except _Refused as exc:
        raise InputError(path, exc.key, exc.rule) from None
    except yaml.reader.ReaderError as exc:
        raise InputError(path, None, f"not valid YAML: a character YAML does not allow "
                         f"(#x{exc.character:04x}) at position {exc.position}"
                         if isinstance(exc.character, int) else "not valid YAML") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        if len(problem) > 100:
            problem = problem[:97] + "..."
        raise InputError(path, None, f"not valid YAML{where}: {problem}") from None
    except RecursionError:  # a safety net: the depth limit above stops this first
        raise InputError(path, None, f"nested deeper than {MAX_YAML_DEPTH} levels") from None


def _number(value: object, origin: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(origin, key, f"must be a number with |x| <= {MAX_COORDINATE:g}",
                         value)
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(origin, key, "must be a finite number (not NaN or infinity)", value)
    if not abs(value) <= MAX_COORDINATE:      # compared before float(): ints may be huge
        raise InputError(origin, key, f"must be a number with |x| <= {MAX_COORDINATE:g}",
                         value)
    return float(value)


def _enclosing_radius(linear: np.ndarray, translation: np.ndarray,
                      factors: np.ndarray) -> float:
    """A bound on |x| over the attractor: it lies in every ball B(c, r) that each map sends
    into itself, and r = max_i |T_i(c) - c| / (1 - s_i) does (|T_i(y) - c| <= s_i r +
    |T_i(c) - c| <= r).  The smaller of the bounds for c = 0 and c = map 0's fixed point.
    """
    room = 1.0 - factors
    about_origin = float(np.max(np.linalg.norm(translation, axis=1) / room))
    n = linear.shape[-1]
    centre = np.linalg.solve(np.eye(n) - linear[0], translation[0])
    moved = np.einsum("kij,j->ki", linear, centre) + translation - centre
    about_fixed = float(np.linalg.norm(centre) + np.max(np.linalg.norm(moved, axis=1) / room))
    return min(about_origin, about_fixed)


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
                             sorted(key_label(k) or "?" for k in item))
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
    # A document that is not an IFS at all (a system file someone pointed ``initial:`` at) is
    # described by its type only: its text is never quoted.
    if not isinstance(doc, dict):
        raise InputError(origin, None, f"must be a mapping with a 'maps' list, got "
                         f"{kind_of(doc)}")
    if not any(key in _IFS_KEYS for key in doc):
        raise InputError(origin, None, "must be a mapping with a 'maps' list, got a mapping "
                         f"with none of the keys {', '.join(_IFS_KEYS)}")
    for key in doc:
        if key not in _IFS_KEYS:
            label = key_label(key)
            raise InputError(origin, label, f"unknown key{'' if label else ' (not a plain name)'}"
                             f" (allowed: {', '.join(_IFS_KEYS)})")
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
        raise InputError(origin, "maps", f"must be a list of maps, got {kind_of(maps)}")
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
        if not s < MAX_CONTRACTION:       # (NaN included)
            raise InputError(origin, f"maps[{i}]", "is not a contraction: the spectral norm "
                             f"of its linear part must be < {MAX_CONTRACTION}, got {s:.6g}")
    radius = _enclosing_radius(linear, translation, factors)
    if not radius <= MAX_COORDINATE:
        raise InputError(origin, "maps", f"the attractor must lie within {MAX_COORDINATE:g} "
                         "of the origin (bounded by max_i |T_i(c) - c| / (1 - s_i) + |c|, "
                         f"s_i the contraction factors), got {radius:.3g}")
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


class _FlowRowsDumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    """Writes each map row on one line, the way people write IFS tables (with libyaml's
    emitter where PyYAML has it: the same text, four times as fast, for a film's hundreds of
    frame files)."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(x, (list, dict)) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowRowsDumper.add_representer(list, _represent_list)


def ifs_to_yaml(ifs: IFS) -> str:
    """The IFS as a YAML document that :func:`load_ifs` reads back exactly (repr floats)."""
    return yaml.dump(ifs_to_document(ifs), Dumper=_FlowRowsDumper, sort_keys=False,
                     allow_unicode=True, width=120)


