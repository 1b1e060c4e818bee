r"""The connectedness locus: where over (u, v) in [0, 1]^2 the attractor of T(u, v) is connected.

The locus is the verdict of `connected_batch` on the :math:`R \times R` grid
:math:`u_a = a / (R - 1)`, :math:`v_b = b / (R - 1)`, stored ``connected[b, a]``.  Two ways
compute it (``locus.refine`` in a config):

``full``
    Every cell is decided: :math:`R^2` tests.

``adaptive``
    A coarse lattice is decided, then only where the verdict may change: cost grows with the
    length of the locus' boundary (about :math:`R`), not with the grid's area (:math:`R^2`).

Adaptive refinement
-------------------
*Lattices.*  Level :math:`h` (a power of 2) holds the grid indices :math:`\{0, h, 2h, \dots\}
\cup \{R - 1\}` along each axis; consecutive indices bound the *blocks* of the level.  The
coarse spacing :math:`h_0` is the largest with :math:`\lfloor (R - 1) / h_0 \rfloor \ge 63`,
so the coarse lattice is never coarser than a 64 x 64 grid; for :math:`R \le 126`,
:math:`h_0 = 1` and the adaptive locus *is* the full one (every shipped config and test case).
For :math:`R = 512`, :math:`h_0 = 8` (65 x 65 nodes).

*Certificates.*  `connected_batch` is exact except for gaps in the band :math:`(\tau, 1.1\tau]`
(see `pipeline.maths.connectivity`).  With :math:`\theta` the bottleneck gap (the least
:math:`t` for which the pieces within :math:`t` of each other form a connected graph), the
verdict at :math:`\tau` is True for :math:`\theta \le \tau` and False for
:math:`\theta > 1.1\tau`.  A decided cell is *strong* when its verdict survives a change of
tolerance: a connected cell still connected at :math:`0.8\tau` (so :math:`\theta \le 0.88\tau`),
a disconnected one still disconnected at :math:`1.2\tau` (so :math:`\theta > 1.2\tau`).
Otherwise it is *weak*, :math:`\theta \in (0.8\tau, 1.32\tau]`: near the boundary whatever its
neighbours say.  That is one more test for a cell, and only for decided cells that border
cells that would otherwise be filled in.

*Levels.*  From :math:`h = h_0` down to 2: a block is *active* when its four corners disagree
or one of them is weak, and the active set is grown by one block all round (to follow a
boundary that leaves a block between two corners).  Every level-:math:`h/2` node of an active
block is decided; every undecided cell of an inactive block takes the corners' common verdict.

*Closure.*  Then, on the grid itself, until nothing changes: every undecided cell with a
4-neighbour of the other verdict, or a weak one, is decided, and every decided cell beside an
undecided one is certified.  At the end

1. every decided cell holds exactly the full grid's verdict (the same inputs, and verdicts do
   not depend on how a batch is composed);
2. both cells of every 4-adjacent pair with different verdicts are decided: the boundary is
   traced cell by cell;
3. every 4-connected region :math:`K` of undecided cells has one verdict and is bordered by
   decided, strong cells of that verdict.

The cost is the coarse lattice, :math:`\approx ((R-1)/h_0)^2 \ge 63^2` cells decided and
certified, and a band a few cells wide along the boundary, each cell decided once: about
:math:`c\,R` for a boundary of bounded length, against :math:`R^2` for ``full``.

Guarantee
---------
A cell can differ from the full grid only inside a region :math:`K` of 3., as part of an
*island* of the other verdict lying wholly inside it.  Such an island contains no node of the
coarse lattice (so wherever it crosses a lattice line it is narrower than :math:`h_0` cells),
touches no traced boundary, no cell next to it is weak, and every cell around :math:`K` is
strongly certified: :math:`\theta \le 0.88\tau` around a missed disconnected island,
:math:`\theta > 1.2\tau` around a missed connected one.  Thin features *attached* to anything
found (a sliver off a region, a strip joining two regions, the tip of a tapering wedge) are
traced to their ends whatever their width, since their boundary is connected to a traced one
(2.); near-critical islands (:math:`\theta` within the weak band of a lattice node or of a
traced cell) are found through 3.  What remains possible is a detached island narrower than
the coarse spacing across every lattice line, inside a region certified well away from the
band: a feature that a full 64 x 64 grid would miss as well.  Measured on
configs/dragon-sierpinski.yaml at 512 x 512 (tests/bench_locus.py, the maps paired as its
correspondence stage chooses): about 12% of the cells decided, every cell equal to the full
grid's.  With a connected cell strong from :math:`0.9\tau` on (:math:`\theta \le 0.99\tau`), four
cells of a tiny disconnected island were missed, one of them with a gap bracketed in
:math:`(1.14, 1.28]\,\tau`, beyond the band; without the weak-certificate rule, more.

References
----------
.. [1] M. Hata, "On the structure of self-similar sets", Japan J. Appl. Math. 2 (1985),
       381-414.
.. [2] R. A. Finkel and J. L. Bentley, "Quad trees: a data structure for retrieval on
       composite keys", Acta Inform. 4 (1974), 1-9 (the block refinement).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .connectivity import connected_batch
from .parallel import interleaved_map

if TYPE_CHECKING:
    from .morph import MorphFamily

__all__ = ["Locus", "connectedness_locus", "REFINE_MODES"]

REFINE_MODES = ("adaptive", "full")

# The coarse lattice has at least this many intervals per axis (a 64 x 64 grid): grids up to
# 126 cells a side are decided in full.
_COARSE_INTERVALS = 63
# A connected cell is strong when still connected at _WEAK_LOW * tau, a disconnected one when
# still disconnected at _WEAK_HIGH * tau.
_WEAK_LOW = 0.8
_WEAK_HIGH = 1.2
# Batches smaller than this run in this process (a pool costs about 10 ms).
_POOL_MIN = 32


@dataclass(frozen=True, eq=False)
class Locus:
    """Verdicts on a grid: ``connected[v_index, u_index]`` for T(u[u_index], v[v_index]).

    ``decided`` marks the cells whose verdict was computed (None: all of them); the others
    were filled in by adaptive refinement.
    """

    u: np.ndarray
    v: np.ndarray
    connected: np.ndarray
    tolerance: float
    decided: np.ndarray | None = None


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


def _full(family: "MorphFamily", resolution: int, tolerance: float,
          workers: int | None) -> np.ndarray:
    u = np.linspace(0.0, 1.0, resolution)
    v = np.linspace(0.0, 1.0, resolution)
    connected = np.empty((resolution, resolution), dtype=bool)
    # Interleaved rows balance the work: hard rows (near the locus boundary) are spread.
    for rows, part in interleaved_map(_rows, resolution, family, u, v, tolerance,
                                      workers=workers):
        connected[rows] = part
    return connected


def _cells(share: np.ndarray, linear: np.ndarray, translation: np.ndarray, vi: np.ndarray,
           ui: np.ndarray, known: np.ndarray, decide: np.ndarray, certify: np.ndarray,
           tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Decide and certify the cells ``(vi[k], ui[k])`` for k in ``share``.

    Returns the verdicts (``known`` where not ``decide``) and whether each ``certify`` cell is
    weak (False elsewhere).
    """
    verdict = known[share].copy()
    todo = decide[share]
    if todo.any():
        k = share[todo]
        verdict[todo] = connected_batch(linear[ui[k]], translation[vi[k]], tolerance=tolerance)
    weak = np.zeros(share.size, dtype=bool)
    for value, factor in ((True, _WEAK_LOW), (False, _WEAK_HIGH)):
        test = certify[share] & (verdict == value)
        if test.any():
            k = share[test]
            again = connected_batch(linear[ui[k]], translation[vi[k]],
                                    tolerance=tolerance * factor)
            weak[test] = again != value
    return verdict, weak


def _lattice(resolution: int, step: int) -> np.ndarray:
    """Grid indices of level ``step``: multiples of it, and the last index."""
    return np.unique(np.append(np.arange(0, resolution, step), resolution - 1))


def _coarse_step(resolution: int) -> int:
    step = 1
    while (resolution - 1) // (2 * step) >= _COARSE_INTERVALS:
        step *= 2
    return step


def _grow(mask: np.ndarray, *, diagonal: bool = True) -> np.ndarray:
    """``mask`` and its 8-neighbours (4-neighbours unless ``diagonal``)."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    if diagonal:
        out[1:, 1:] |= mask[:-1, :-1]
        out[1:, :-1] |= mask[:-1, 1:]
        out[:-1, 1:] |= mask[1:, :-1]
        out[:-1, :-1] |= mask[1:, 1:]
    return out


def _differs(value: np.ndarray) -> np.ndarray:
    """Cells with a 4-neighbour of another verdict."""
    out = np.zeros_like(value)
    h = value[:, 1:] != value[:, :-1]
    out[:, 1:] |= h
    out[:, :-1] |= h
    w = value[1:] != value[:-1]
    out[1:] |= w
    out[:-1] |= w
    return out


def _node_blocks(blocks: np.ndarray) -> np.ndarray:
    """Nodes that are a corner of a block in ``blocks`` ((n-1, n-1) -> (n, n))."""
    out = np.zeros((blocks.shape[0] + 1, blocks.shape[1] + 1), dtype=bool)
    out[:-1, :-1] |= blocks
    out[1:, :-1] |= blocks
    out[:-1, 1:] |= blocks
    out[1:, 1:] |= blocks
    return out


def _corner_blocks(nodes: np.ndarray) -> np.ndarray:
    """Blocks with a corner in ``nodes`` ((n, n) nodes -> (n-1, n-1) blocks)."""
    return nodes[:-1, :-1] | nodes[1:, :-1] | nodes[:-1, 1:] | nodes[1:, 1:]


def _adaptive(family: "MorphFamily", resolution: int, tolerance: float,
              workers: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The refinement of the module docstring: ``(connected, decided)``, both (R, R)."""
    r = resolution
    grid = np.linspace(0.0, 1.0, r)
    # The same inputs as the full grid's, cell for cell.
    linear = family.linear(grid)
    translation = family.translation(grid)
    value = np.zeros((r, r), dtype=bool)
    decided = np.zeros((r, r), dtype=bool)
    tested = np.zeros((r, r), dtype=bool)
    weak = np.zeros((r, r), dtype=bool)

    def run(decide: np.ndarray, certify: np.ndarray) -> None:
        """Decide the cells of mask ``decide`` and certify those of ``certify``, in parallel."""
        vi, ui = np.nonzero(decide | certify)
        if vi.size == 0:
            return
        flags = (vi, ui)
        args = (linear, translation, vi, ui, value[flags], decide[flags], certify[flags],
                tolerance)
        share_workers = 1 if vi.size < _POOL_MIN else workers
        for share, (verdict, is_weak) in interleaved_map(_cells, vi.size, *args,
                                                         workers=share_workers):
            cells = (vi[share], ui[share])
            value[cells] = verdict
            weak[cells] |= is_weak
        decided[flags] |= decide[flags]
        tested[flags] |= certify[flags]

    step = _coarse_step(r)
    nodes = _lattice(r, step)
    coarse = np.zeros((r, r), dtype=bool)
    coarse[np.ix_(nodes, nodes)] = True
    run(coarse, np.zeros((r, r), dtype=bool))

    while step > 1:
        nodes = _lattice(r, step)
        finer = _lattice(r, step // 2)
        at = np.ix_(nodes, nodes)
        corner = value[at]
        first = corner[:-1, :-1]
        uniform = ((first == corner[1:, :-1]) & (first == corner[:-1, 1:])
                   & (first == corner[1:, 1:]))
        active = _grow(~uniform)
        # Certify the decided corners of the blocks that would be filled in.
        pending = np.zeros((r, r), dtype=bool)
        pending[at] = _node_blocks(~active) & decided[at] & ~tested[at]
        run(np.zeros((r, r), dtype=bool), pending)
        active |= _grow(_corner_blocks(weak[at]))
        # Cell (i, j) lies in block (block[i], block[j]) (half-open; the last index in the last).
        block = np.searchsorted(nodes, np.arange(r), side="right") - 1
        block[-1] = len(nodes) - 2
        fill = ~active[np.ix_(block, block)] & ~decided
        value[fill] = first[np.ix_(block, block)][fill]
        # Decide the finer nodes of the active blocks, edges and corners included.
        cover = active[np.ix_(block, block)]
        cover[1:] |= cover[:-1].copy()
        cover[:, 1:] |= cover[:, :-1].copy()
        target = np.zeros((r, r), dtype=bool)
        target[np.ix_(finer, finer)] = True
        run(target & cover & ~decided, np.zeros((r, r), dtype=bool))
        step //= 2

    while True:
        undecided = ~decided
        frontier = decided & ~tested & _grow(undecided, diagonal=False)
        trigger = undecided & (_differs(value) | _grow(weak & decided, diagonal=False))
        if not (frontier.any() or trigger.any()):
            break
        run(trigger, frontier)
    return value, decided


def connectedness_locus(family: "MorphFamily", *, resolution: int, tolerance: float,
                        workers: int | None = None, refine: str = "full") -> Locus:
    """Decide connectedness of T(u, v) on a ``resolution`` x ``resolution`` grid.

    Parameters
    ----------
    family : MorphFamily
    resolution : int
        R >= 2: u and v run over ``linspace(0, 1, R)``, so the corners (0, 0) and (1, 1) are
        the initial and final IFS themselves.
    tolerance : float
        Pieces meet within ``tolerance`` times the attractor's diameter (`connected_batch`).
    workers : int, optional
        Processes (default: the usable cores).
    refine : {'full', 'adaptive'}, optional
        ``full`` decides every cell (cost linear in R^2); ``adaptive`` a coarse lattice and the
        cells near its boundary (cost about linear in R), see the module docstring for what it
        guarantees.  For R <= 126 both decide every cell and agree exactly.

    Returns
    -------
    Locus
        ``connected`` of shape (R, R), indexed ``[v, u]``; ``decided`` the cells computed
        (all of them for ``full``).
    """
    if refine not in REFINE_MODES:
        raise ValueError(f"refine must be one of {', '.join(REFINE_MODES)}, got {refine!r}")
    u = np.linspace(0.0, 1.0, resolution)
    v = np.linspace(0.0, 1.0, resolution)
    if refine == "full" or _coarse_step(resolution) == 1:
        connected = _full(family, resolution, tolerance, workers)
        decided = np.ones_like(connected)
    else:
        connected, decided = _adaptive(family, resolution, tolerance, workers)
    return Locus(u=u, v=v, connected=connected, tolerance=tolerance, decided=decided)
