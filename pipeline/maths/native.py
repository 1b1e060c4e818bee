"""The compiled loops, built ahead of time into one extension module (numba's ``pycc``).

numba compiles the chaos game's kernels (``chaos``) and the density renderer's splat
(``splat``) at their first use and caches the machine code next to their files; the cloud
style's slab (``slab``) and the scenes' numbers (``numerals``) have no other compiled form
(numpy and Python write the same bytes without them).  Loading that
cache still costs a fresh process about 0.5 s of a core and 100 MB: numba's import, then its
compiler's registries, which it loads before it looks in the cache.  Every film pays it before
its first frame, and every preview before its first picture.  So ``make setup`` also builds
the same functions once with numba's ahead-of-time compiler, into an extension module that
imports in a millisecond and needs neither numba nor LLVM at run time.

- The same Python functions, compiled by the same numba, without fast-math: bit for bit the
  JIT's arithmetic (``tests/test_chaos.py`` and ``tests/test_flame.py`` play every case both
  ways).
- For a generic CPU of the machine's architecture, not this machine's own model, so that a
  checkout shared by the nodes of a cluster runs on every one of them (the loops are scalar:
  the JIT's code for this machine was as fast within the noise).
- Named by a digest of the loops' source files and numba's version: a loop edited since the
  build is never served stale.  A process that finds no module for the sources it has, or
  runs with ``PIPELINE_KERNELS=jit``, compiles with numba's JIT as before.

``python -m pipeline.maths.native_build`` builds it (Make's rule for it is part of ``setup``);
it needs a C compiler, and where there is none it says so in one line and the JIT serves.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
from pathlib import Path
from types import ModuleType

__all__ = ["load", "module_path", "EXPORTS", "FOLDER", "ENVIRONMENT"]

_HERE = Path(__file__).resolve().parent
# Beside numba's own cache of the same loops (git ignores it).
FOLDER = _HERE / "__pycache__"
# (module, function, exported name): the signatures are the modules' own, which their JIT
# compiles too.
EXPORTS = (("chaos", "_choose", "chaos_choose"),
           ("chaos", "_block_2d", "chaos_block_2d"),
           ("chaos", "_block_3d", "chaos_block_3d"),
           ("chaos", "_block_nd", "chaos_block_nd"),
           ("splat", "_splat_python", "splat_loop"),
           ("slab", "_slab_loop", "slab_volume"),
           ("numerals", "_rows_loop", "numerals_rows"))
# The files the module is built from, which name it (Make's KERNEL_SOURCES: a test checks).
_SOURCES = ("chaos.py", "splat.py", "slab.py", "numerals.py", "native.py", "native_build.py")
# Set to "jit" to compile with numba's JIT even where the module is built.
ENVIRONMENT = "PIPELINE_KERNELS"

_loaded: ModuleType | None = None
_looked = False


def _digest() -> str:
    """The sources' digest, and numba's version (its ``_version.py``: found, not imported)."""
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update((_HERE / name).read_bytes())
    spec = importlib.util.find_spec("numba")
    version = Path(spec.origin).with_name("_version.py") if spec and spec.origin else None
    h.update(version.read_bytes() if version is not None and version.is_file() else b"none")
    return h.hexdigest()[:16]


def module_path(folder: Path = FOLDER) -> Path:
    """Where the module for the sources at hand is, or would be, built."""
    return folder / f"_kernels_{_digest()}{importlib.machinery.EXTENSION_SUFFIXES[0]}"


def load(folder: Path = FOLDER) -> ModuleType | None:
    """The built module for these sources (once per process), or None: not built, built for
    other sources, not loadable here, or ``PIPELINE_KERNELS=jit``."""
    global _loaded, _looked
    if _looked and folder == FOLDER:
        return _loaded
    module = None
    if os.environ.get(ENVIRONMENT, "") != "jit":
        path = module_path(folder)
        if path.is_file():
            name = path.name.split(".", 1)[0]
            try:
                loader = importlib.machinery.ExtensionFileLoader(name, str(path))
                spec = importlib.util.spec_from_file_location(name, path, loader=loader)
                module = importlib.util.module_from_spec(spec)
                loader.exec_module(module)
            except (ImportError, OSError):
                module = None     # another architecture's build, a truncated file: the JIT
    if folder == FOLDER:
        _loaded, _looked = module, True
    return module
