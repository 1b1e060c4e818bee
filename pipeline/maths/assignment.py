"""The linear sum assignment (which map becomes which), without importing scipy.optimize.

``scipy.optimize.linear_sum_assignment`` is a compiled module, ``scipy.optimize._lsap``; the
package around it imports the whole of scipy.optimize (linear programming, minimisers: half a
second on a small machine), every time a stage process pairs two IFS.  This loads the compiled
module alone, from where scipy installs it: the same function, so the same pairings.  Where
that cannot be done (another layout of scipy), the package is imported as usual.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
from typing import Callable

import numpy as np

__all__ = ["linear_sum_assignment"]

_solver: Callable | None = None


def _load() -> Callable:
    try:
        import scipy
        folder = os.path.join(scipy.__path__[0], "optimize")
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = os.path.join(folder, f"_lsap{suffix}")
            if os.path.isfile(path):
                spec = importlib.util.spec_from_file_location("scipy.optimize._lsap", path)
                module = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(module)
                return module.linear_sum_assignment
    except (ImportError, OSError, AttributeError):
        pass
    from scipy.optimize import linear_sum_assignment as solver
    return solver


def linear_sum_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the assignment of least total ``cost``, as scipy gives it."""
    global _solver
    if _solver is None:
        _solver = _load()
    return _solver(cost)
