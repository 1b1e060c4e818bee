"""The package's floors: imports run one way, the maths imports no I/O, and the fast paths
load no third-party library."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.engine.code import code_closure

from .conftest import REPO

PACKAGE = REPO / "pipeline"
# Lowest first: a module may import its own floor and those below it, never one above.
FLOORS = ["maths", "formats", "scene", "tools", "stages", "engine", "cli"]
# What the mathematical core must never import: file formats, images, plots, programs, clusters.
NOT_IN_MATHS = {"yaml", "json", "csv", "OpenImageIO", "matplotlib", "subprocess", "ffmpeg",
                "dask", "distributed", "dask_jobqueue", "plyfile", "tqdm", "socket", "fcntl"}


def modules() -> list[str]:
    return sorted(".".join(("pipeline",) + p.relative_to(PACKAGE).with_suffix("").parts)
                  for p in PACKAGE.rglob("*.py") if p.name not in ("__init__.py", "__main__.py"))


def floor(module: str) -> int:
    return FLOORS.index(module.split(".")[1])


def third_party_imports(module: str) -> set[str]:
    path = PACKAGE.joinpath(*module.split(".")[1:]).with_suffix(".py")
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.add(node.module.split(".")[0])
    return found - {"pipeline", "__future__"}


def test_every_module_is_on_a_floor():
    assert modules(), "no modules found"
    for module in modules():
        assert module.split(".")[1] in FLOORS, f"{module} is on no floor"


@pytest.mark.parametrize("module", modules())
def test_imports_run_downward(module):
    # code_closure follows every import but those for type checkers only.
    for other in code_closure(module):
        assert floor(other) <= floor(module), f"{module} imports {other}, a floor above it"


def test_no_import_cycles():
    graph = {m: set(code_closure(m)) - {m} for m in modules()}
    for module, reached in graph.items():
        for other in reached:
            assert module not in graph[other], f"{module} and {other} import each other"


@pytest.mark.parametrize("module", [m for m in modules() if m.startswith("pipeline.maths.")])
def test_the_maths_imports_no_io(module):
    assert not third_party_imports(module) & NOT_IN_MATHS, module
    # native finds its built module by a digest of the loops' sources (hashlib, pathlib) and
    # native_build compiles it (numba.pycc, timed and reported in one line).
    assert third_party_imports(module) <= {"numpy", "scipy", "numba", "dataclasses", "typing",
                                           "itertools", "math", "os", "importlib",
                                           "hashlib", "pathlib", "types", "sys", "time",
                                           "warnings", "contextlib", "pickle", "signal"}


def test_fast_paths_load_no_third_party_library():
    # The per-frame render command and the Make plan's table run many times per movie.
    code = ("import sys, pipeline.cli, pipeline.engine.frames, pipeline.engine.keys, "
            "pipeline.engine.makefile, pipeline.stages.graph; "
            "print(sorted(m for m in ('numpy', 'yaml', 'tqdm', 'OpenImageIO') "
            "if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "[]"


def test_closures_follow_imports_but_not_type_checking_ones():
    # Guards what the other tests rely on: the path imports the locus, the locus stage names
    # the runner for type checkers only.
    assert "pipeline.maths.locus" in code_closure("pipeline.maths.path")
    assert "pipeline.engine.runner" not in code_closure("pipeline.stages.locus")
    assert "pipeline.maths.connectivity" in code_closure("pipeline.stages.locus")
