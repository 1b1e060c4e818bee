"""Three of scipy's compiled routines, loaded without the packages around them.

Importing ``scipy.optimize`` or ``scipy.ndimage`` costs a process 0.35 to 0.5 s on a small
machine: the packages import scipy's array-API layer (which imports every numpy submodule to
copy its names) and rewrite the docstring of every function they export.  The stages need
three compiled routines of theirs:

- the linear sum assignment (which map becomes which: ``scipy.optimize._lsap``);
- the Euclidean feature transform, for each locus node's distance to the nearest
  disconnected one (``scipy.ndimage._nd_image``);
- the labelling of connected regions, for whether a route joins the ends
  (``scipy.ndimage._ni_label``).

Each is loaded from the file scipy installs (about 15 ms for all three) and called as scipy's
own Python wrapper calls it, so the answers are scipy's to the bit.  Where that cannot be done
(another layout of scipy), the package is imported as usual.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
from types import ModuleType

import numpy as np

__all__ = ["linear_sum_assignment", "distance_transform_edt", "label", "load"]

_loaded: dict[str, ModuleType | None] = {}


def _extension(subpackage: str, name: str) -> ModuleType | None:
    """scipy.SUBPACKAGE.NAME, a compiled module, loaded alone (None where it cannot be)."""
    key = f"{subpackage}.{name}"
    if key not in _loaded:
        _loaded[key] = None
        try:
            import scipy
            folder = os.path.join(scipy.__path__[0], subpackage)
            for suffix in importlib.machinery.EXTENSION_SUFFIXES:
                path = os.path.join(folder, f"{name}{suffix}")
                if os.path.isfile(path):
                    spec = importlib.util.spec_from_file_location(f"scipy.{key}", path)
                    module = importlib.util.module_from_spec(spec)
                    spec.loader.exec_module(module)
                    _loaded[key] = module
                    break
        except (ImportError, OSError, AttributeError):
            pass
    return _loaded[key]


def load() -> None:
    """Load the three routines in this process now (a process about to fork workers that
    need them loads them once, not once in each)."""
    for subpackage, name in (("optimize", "_lsap"), ("ndimage", "_nd_image"),
                             ("ndimage", "_ni_label")):
        _extension(subpackage, name)


def linear_sum_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the assignment of least total ``cost``, as
    ``scipy.optimize.linear_sum_assignment`` gives it."""
    module = _extension("optimize", "_lsap")
    if module is None or not hasattr(module, "linear_sum_assignment"):
        from scipy.optimize import linear_sum_assignment as solver
        return solver(cost)
    return module.linear_sum_assignment(cost)


def distance_transform_edt(mask: np.ndarray, sampling: tuple[float, ...]) -> np.ndarray:
    """Each element's distance to the nearest zero element of ``mask``, the grid spaced by
    ``sampling`` along each axis: ``scipy.ndimage.distance_transform_edt(mask, sampling)``.

    The feature transform is scipy's own; the distances are then computed as its wrapper
    computes them, operation for operation.
    """
    module = _extension("ndimage", "_nd_image")
    if module is None or not hasattr(module, "euclidean_feature_transform"):
        from scipy.ndimage import distance_transform_edt as transform
        return transform(mask, sampling=sampling)
    image = np.atleast_1d(np.where(mask, 1, 0).astype(np.int8))
    spacing = np.asarray(sampling, dtype=np.float64)
    if spacing.shape != (image.ndim,):
        raise ValueError(f"sampling must give one spacing per axis ({image.ndim})")
    features = np.zeros((image.ndim,) + image.shape, dtype=np.int32)
    module.euclidean_feature_transform(image, spacing, features)
    offsets = (features - np.indices(image.shape, dtype=features.dtype)).astype(np.float64)
    for axis in range(image.ndim):
        offsets[axis, ...] *= spacing[axis]
    np.multiply(offsets, offsets, offsets)
    return np.sqrt(np.add.reduce(offsets, axis=0))


def label(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    """The connected regions of ``mask`` numbered 1, 2, ... (0 outside), neighbours given by
    ``structure`` (3 x 3 ...): the labels of ``scipy.ndimage.label(mask, structure)``."""
    module = _extension("ndimage", "_ni_label")
    image = np.asarray(mask)
    if module is None or not hasattr(module, "_label") or image.size == 0 or image.ndim == 0:
        from scipy.ndimage import label as scipy_label
        return scipy_label(image, structure=structure)[0]
    neighbours = np.asarray(structure, dtype=bool)
    if neighbours.shape != (3,) * image.ndim:
        raise ValueError("structure must be 3 along each of the mask's axes")
    labels = np.empty(image.shape, np.intp if image.size >= 2 ** 31 - 2 else np.int32)
    module._label(image, neighbours, labels)
    return labels
