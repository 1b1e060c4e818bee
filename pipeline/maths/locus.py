"""The connectedness locus: where over (u, v) in [0, 1]^2 the attractor of T(u, v) is connected."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .connectivity import connected_batch
from .parallel import interleaved_map

if TYPE_CHECKING:
    from .morph import MorphFamily

__all__ = ["Locus", "connectedness_locus"]


@dataclass(frozen=True, eq=False)
class Locus:
    """Verdicts on a grid: ``connected[v_index, u_index]`` for T(u[u_index], v[v_index])."""

    u: np.ndarray
    v: np.ndarray
    connected: np.ndarray
    tolerance: float


def _rows(rows: np.ndarray, family: "MorphFamily", u: np.ndarray, v: np.ndarray,
          tolerance: float) -> np.ndarray:
    v_rows = v[rows]
    linear = family.linear(u)                      # (R, N, n, n): depends on u only
    translation = family.translation(v_rows)       # (V, N, n): depends on v only
    n_u, n_v = len(u), len(v_rows)
    batch_linear = np.broadcast_to(linear[None], (n_v,) + linear.shape)
    batch_translation = np.broadcast_to(translation[:, None], (n_v, n_u) + translation.shape[1:])
    shape = (n_v * n_u,) + linear.shape[1:]
    verdict = connected_batch(batch_linear.reshape(shape),
                              batch_translation.reshape((n_v * n_u,) + translation.shape[1:]),
                              tolerance=tolerance)
    return verdict.reshape(n_v, n_u)


def connectedness_locus(family: "MorphFamily", *, resolution: int, tolerance: float,
                        workers: int | None = None) -> Locus:
    """Decide connectedness of T(u, v) on a ``resolution`` x ``resolution`` grid.

    u and v run over ``linspace(0, 1, resolution)``, so the corners (0, 0) and (1, 1) are the
    initial and final IFS themselves.  Rows of v are split between ``workers`` processes
    (default: the machine's cores); the cost is linear in the number of cells.
    """
    u = np.linspace(0.0, 1.0, resolution)
    v = np.linspace(0.0, 1.0, resolution)
    connected = np.empty((resolution, resolution), dtype=bool)
    # Interleaved rows balance the work: hard rows (near the locus boundary) are spread.
    for rows, part in interleaved_map(_rows, resolution, family, u, v, tolerance,
                                      workers=workers):
        connected[rows] = part
    return Locus(u=u, v=v, connected=connected, tolerance=tolerance)
