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
    h = hashlib.sha256()
    for name in code_closure(module):
        h.update(name.encode() + b"\0" + _module_file(name).read_bytes() + b"\0")
    return h.hexdigest()[:20]
