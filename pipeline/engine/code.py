"""The code a stage runs, hashed: its module and every module of this package it imports.

The import graph is read from the source (``ast``), not by importing, so the Make plan step can
hash every stage's code without loading numpy.  Imports under ``if TYPE_CHECKING:`` are for
type checkers only and do not count.  This is Snakemake's code-change trigger at module
granularity: editing a module makes every stage that runs it stale, with no version number to
remember.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path

__all__ = ["code_closure", "code_digest", "PACKAGE"]

PACKAGE = "pipeline"
_PACKAGE_DIR = Path(__file__).resolve().parent.parent


def _module_file(module: str) -> Path | None:
    parts = module.split(".")[1:]
    base = _PACKAGE_DIR.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


@lru_cache(maxsize=None)
def _imported(module: str) -> frozenset[str]:
    """The modules of this package that ``module``'s source imports, anywhere in it."""
    source = _module_file(module).read_text(encoding="utf-8")
    package = module if _module_file(module).name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for part in child.orelse:
                    visit(part)
                continue
            if isinstance(child, ast.Import):
                found.update(a.name for a in child.names if a.name.split(".")[0] == PACKAGE)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[:len(base) - (child.level - 1)]
                    target = ".".join(base + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                if target.split(".")[0] != PACKAGE:
                    continue
                found.add(target)
                # `from . import scene` names a module, `from .ifs import IFS` a name in one.
                found.update(f"{target}.{a.name}" for a in child.names
                             if _module_file(f"{target}.{a.name}") is not None)
            visit(child)

    visit(ast.parse(source))
    return frozenset(m for m in found if _module_file(m) is not None)


@lru_cache(maxsize=None)
def code_closure(module: str) -> tuple[str, ...]:
    """``module`` and the modules of this package it imports, directly or not, sorted."""
    seen: set[str] = set()
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(_imported(name) - seen)
    # A package's __init__ is imported on the way to its modules; it holds only a docstring.
    return tuple(sorted(m for m in seen if m == module or _module_file(m).name != "__init__.py"))


@lru_cache(maxsize=None)
def code_digest(module: str) -> str:
    """A digest of the source of ``module`` and everything of this package it imports."""
    cached = _cached_digests()
    if module in cached:
        return cached[module]
    h = hashlib.sha256()
    for name in code_closure(module):
        h.update(name.encode() + b"\0" + _module_file(name).read_bytes() + b"\0")
    digest = h.hexdigest()[:20]
    cached[module] = digest
    _save_digests(cached)
    return digest


# Every stage command hashes the code of every stage (its key holds them all), which means
# parsing the package's modules in each process.  The digests are kept beside Python's own
# bytecode cache, valid while no source file of the package changed name, size or time.
_CACHE = _PACKAGE_DIR / "__pycache__" / "code-digests.json"


@lru_cache(maxsize=None)
def _tree_stamp() -> str:
    h = hashlib.sha256()
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        stat = path.stat()
        h.update(f"{path.relative_to(_PACKAGE_DIR)}\0{stat.st_size}\0{stat.st_mtime_ns}\0".encode())
    return h.hexdigest()[:20]


_memo: dict[str, str] | None = None


def _cached_digests() -> dict[str, str]:
    global _memo
    if _memo is None:
        _memo = {}
        try:
            stored = json.loads(_CACHE.read_text())
            if stored.get("tree") == _tree_stamp():
                _memo = dict(stored["digests"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            pass
    return _memo


def _save_digests(digests: dict[str, str]) -> None:
    # Best effort and atomic: a read-only checkout or a race only costs the next process the
    # parse.
    try:
        _CACHE.parent.mkdir(exist_ok=True)
        temp = _CACHE.with_name(f".{_CACHE.name}.{os.getpid()}")
        temp.write_text(json.dumps({"tree": _tree_stamp(), "digests": digests}))
        os.replace(temp, _CACHE)
    except OSError:
        pass
