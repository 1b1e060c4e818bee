"""Build the compiled loops ahead of time: ``python -m pipeline.maths.native_build [FOLDER]``.

See ``pipeline.maths.native``, which finds and loads what this writes.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from . import chaos, numerals, slab, splat
from .native import EXPORTS, FOLDER, load, module_path

__all__ = ["build", "main"]


def build(folder: Path = FOLDER) -> Path:
    """Compile the loops into ``folder`` (the file named by :func:`module_path`), written
    under a temporary name and renamed whole; builds for other sources there are removed."""
    import warnings

    import numba
    with warnings.catch_warnings():
        # pycc is "pending deprecation" in numba; a later pin that drops it finds no module
        # here and the JIT serves, so the warning says nothing the film needs.
        warnings.simplefilter("ignore", numba.NumbaPendingDeprecationWarning)
        from numba.pycc import CC
    if chaos._loaded or splat._loaded:
        raise RuntimeError("build the loops in a process that has not loaded them")
    modules = {"chaos": chaos, "splat": splat, "slab": slab, "numerals": numerals}
    signatures = {"chaos": chaos._SIGNATURES, "splat": {"_splat_python": splat._SIGNATURE},
                  "slab": {"_slab_loop": slab.SIGNATURE},
                  "numerals": {"_rows_loop": numerals.SIGNATURE}}
    target = module_path(folder)
    name = target.name.split(".", 1)[0]
    folder.mkdir(parents=True, exist_ok=True)
    scratch = folder / f".building-{os.getpid()}"
    scratch.mkdir(exist_ok=True)
    # The loops call their helpers by their global names: there they must be numba's
    # functions, inlined (as the JIT inlines _choose), and put back afterwards.
    helpers = [(chaos, "_choose"), (slab, "_reflected"), (numerals, "_put_g6"),
               (numerals, "_put_digits")]
    plain = [getattr(owner, helper) for owner, helper in helpers]
    for owner, helper in helpers:
        typed = (chaos._SIGNATURES["_choose"],) if helper == "_choose" else ()   # as the JIT's
        setattr(owner, helper, numba.njit(*typed, inline="always")(getattr(owner, helper)))
    try:
        cc = CC(name, source_module=chaos)
        cc.output_dir = str(scratch)
        for module, function, exported in EXPORTS:
            cc.export(exported, signatures[module][function])(getattr(modules[module], function))
        cc.compile()
        os.replace(scratch / target.name, target)
    finally:
        for (owner, helper), function in zip(helpers, plain):
            setattr(owner, helper, function)
        for leftover in scratch.iterdir():
            leftover.unlink()
        scratch.rmdir()
    for other in folder.glob("_kernels_*"):
        if other != target:
            other.unlink(missing_ok=True)
    return target


def main(arguments: list[str]) -> int:
    """Build the module (into FOLDER, or the folder given) unless it is built there for these
    sources; one line either way, and exit status 0: without it the JIT serves."""
    folder = Path(arguments[0]) if arguments else FOLDER
    if load(folder) is not None:
        return 0
    started = time.perf_counter()
    try:
        path = build(folder)
    except Exception as error:   # no C compiler, no pycc in this numba, a read-only checkout
        reason = str(error).strip().splitlines()[0][:160] if str(error).strip() else ""
        print(f"note: the compiled loops were not built ahead of time ({type(error).__name__}"
              f"{': ' + reason if reason else ''}); numba's JIT compiles them instead, "
              f"about 0.5 s a process", file=sys.stderr)
        return 0
    print(f"compiled loops: {path} ({time.perf_counter() - started:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
