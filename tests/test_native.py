"""The loops compiled ahead of time (pipeline.maths.native): found by their sources' digest,
never loaded stale, written whole, and optional.

That they compute what numba's JIT and numpy compute is tested with the loops themselves, both
ways: tests/test_chaos.py (every chaos-game case) and tests/test_flame.py (the splat).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

from pipeline.maths import native

from .conftest import REPO, kernel_environment, require_native_kernels


def _sources_in(folder):
    folder.mkdir(parents=True, exist_ok=True)
    for name in native._SOURCES:
        shutil.copy(native._HERE / name, folder / name)
    return folder


def test_a_build_for_other_sources_is_never_loaded(tmp_path, monkeypatch):
    built = require_native_kernels()
    monkeypatch.setattr(native, "_HERE", _sources_in(tmp_path / "maths"))
    folder = tmp_path / "cache"
    folder.mkdir()
    # The same sources: the same name, and the module loads from there.
    name = native.module_path(folder).name
    assert name == os.path.basename(built.__file__)
    shutil.copy(built.__file__, folder / name)
    assert native.load(folder).chaos_block_2d(*_no_rows()) is None
    # A loop edited since: another name, and the build beside it is not loaded.
    with open(tmp_path / "maths" / "chaos.py", "a") as source:
        source.write("\n# edited\n")
    assert native.module_path(folder).name != name
    assert native.load(folder) is None


def _no_rows():
    import numpy as np
    return (np.empty((0, 4)), np.array([0.5, 1.0]), np.zeros((2, 6)), np.zeros((4, 2)),
            np.empty((0, 2)), np.empty(0, np.uint8), 0)


def test_a_damaged_module_or_the_jit_setting_leaves_the_loops_to_numba(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    folder.mkdir()
    native.module_path(folder).write_bytes(b"\x7fELF truncated")
    assert native.load(folder) is None
    shutil.copy(require_native_kernels().__file__, native.module_path(folder))
    assert native.load(folder) is not None
    monkeypatch.setenv(native.ENVIRONMENT, "jit")
    assert native.load(folder) is None


def test_the_build_writes_one_module_whole_and_removes_older_ones(tmp_path):
    folder = tmp_path / "cache"
    folder.mkdir()
    older = folder / f"_kernels_0123456789abcdef{native.module_path(folder).suffix}"
    older.write_bytes(b"an older build")
    command = [sys.executable, "-m", "pipeline.maths.native_build", str(folder)]
    first = subprocess.run(command, cwd=REPO, capture_output=True, text=True, check=True,
                           env=kernel_environment("jit"))
    assert first.stdout.startswith("compiled loops: ") and not first.stderr, first.stderr
    assert sorted(p.name for p in folder.iterdir()) == [native.module_path(folder).name]
    # A fresh process runs the chaos game with it, without numba.
    code = ("import sys; from pathlib import Path; from pipeline.maths import native; "
            f"m = native.load(Path({str(folder)!r})); "
            "assert m is not None and 'numba' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True,
                   env=kernel_environment("jit") | {native.ENVIRONMENT: ""})
    # Built already: nothing to do, nothing said.
    again = subprocess.run(command, cwd=REPO, capture_output=True, text=True, check=True,
                           env=kernel_environment("jit") | {native.ENVIRONMENT: ""})
    assert (again.stdout, again.stderr) == ("", "")


def test_without_a_c_compiler_it_says_so_in_one_line_and_the_jit_serves(tmp_path):
    folder = tmp_path / "cache"
    result = subprocess.run([sys.executable, "-m", "pipeline.maths.native_build", str(folder)],
                            cwd=REPO, capture_output=True, text=True,
                            env={**os.environ, "CC": str(tmp_path / "no-such-compiler")})
    assert result.returncode == 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("note: the compiled loops were not built"), \
        result.stderr
    assert "numba's JIT compiles them instead" in lines[0]
    assert not list(folder.glob("_kernels_*")) and not list(folder.glob(".building-*"))


def test_make_rebuilds_the_module_when_any_source_of_its_name_changes():
    # Make's rule and the module's name follow the same files: a source that only one of them
    # knew would leave the other stale (or, the other way, rebuild for nothing).
    makefile = (REPO / "Makefile").read_text().replace("\\\n", " ")
    listed = re.search(r"^KERNEL_SOURCES := \$\(addprefix pipeline/maths/,(.*?)\)$", makefile,
                       re.MULTILINE)
    assert listed is not None
    assert sorted(listed.group(1).split()) == sorted(native._SOURCES)
