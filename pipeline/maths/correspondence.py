"""Choosing which map becomes which for connectedness: the pairing whose coarse locus leaves
the widest connected route.

Karam et al. call choosing the correspondence "the most tedious part".  Pairing maps by
geometry alone (`pipeline.maths.sequence.geometric_pairing`) moves each piece the least, but
says nothing about whether the in-between shapes stay connected.  Here every pairing of a
segment (all of them when the larger side has at most ``ENUMERATE_UP_TO`` maps; beyond, the
geometric one and its ``FEW`` cheapest single swaps) gets a coarse ``COARSE`` x ``COARSE``
locus (or the film's own grid, if that is coarser), and its *width* is the bottleneck of the
widest connected route across it (`pipeline.maths.path.route_width`: negative when no
connected route exists, infinite when no cell is disconnected).  The widest wins; ties go to
the lower geometric cost (`map_cost`), so where connectedness does not decide, the choice is
the geometric one.

Candidates are scored in order of cost, and the search stops at the first whose coarse locus
is connected everywhere: nothing can be wider, and everything after it costs more.

In a loop the closing segment's pairing is not free (it returns every map to its place in
keyframe 0), so the last free choice is scored by the narrower of its own segment and the
closing one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .connectivity import connected_batch
from .ifs import IFS
from .morph import build_morph, map_cost
from .parallel import results_in_order, usable_cores
from .path import load_route_tools, route_width
from .sequence import (Pairing, all_pairings, extend_chain, geometric_pairing, padded,
                       pairing_cost)

__all__ = ["ScoredPairing", "Choice", "choose_pairing", "COARSE", "ENUMERATE_UP_TO", "FEW"]

COARSE = 13
ENUMERATE_UP_TO = 6
FEW = 12
# Candidates scored per batch: the search can stop after any batch.
_BATCH = 24
# Cells times maps certified in one call by a scoring worker (a few MB of coefficients).
_BATCH_MAP_CELLS = 1 << 16


@dataclass(frozen=True)
class ScoredPairing:
    pairing: Pairing
    cost: float
    width: float
    connected_share: float
    """Of the coarse locus (the least of the two in a loop's last free choice)."""


@dataclass(frozen=True)
class Choice:
    chosen: ScoredPairing
    geometric: ScoredPairing
    scored: list[ScoredPairing]
    """In cost order, as far as the search went."""
    considered: int
    """How many pairings there were."""


def _coarse_loci(ends: list[tuple[IFS, IFS]], tolerance: float, extra_turns: int,
                 size: int) -> np.ndarray:
    """The size x size coarse loci, [v, u], of the segments ``ends``, as one batch.

    The verdicts do not depend on how a batch is made up (each IFS is decided on its own), and
    one call of the certificate for all of them pays numpy's per-call cost once rather than
    once per candidate.
    """
    grid = np.linspace(0.0, 1.0, size)
    shape = (size, size)
    linears, translations = [], []
    for start, end in ends:
        family = build_morph(start, end, correspondence=list(range(start.n_maps)),
                             extra_turns=extra_turns)
        linear, translation = family.linear(grid), family.translation(grid)
        linears.append(np.broadcast_to(linear[None], shape + linear.shape[1:])
                       .reshape((-1,) + linear.shape[1:]))
        translations.append(np.broadcast_to(translation[:, None], shape + translation.shape[1:])
                            .reshape((-1,) + translation.shape[1:]))
    verdict = connected_batch(np.concatenate(linears), np.concatenate(translations),
                              tolerance=tolerance)
    return verdict.reshape((len(ends),) + shape)


def _segment_ends(keyframes: list[IFS], history: np.ndarray, k: int, pairing: Pairing,
                  closing: bool) -> list[tuple[IFS, IFS]]:
    """The (start, end) IFS of the segments a pairing of segment k decides."""
    chain = extend_chain(history, pairing)
    ends = [(padded(keyframes[k], chain[k]), padded(keyframes[k + 1], chain[k + 1]))]
    if closing:
        ends.append((padded(keyframes[k + 1], chain[k + 1]), padded(keyframes[0], chain[0])))
    return ends


def _score(share: np.ndarray, keyframes, history, k, pairings, closing, tolerance,
           extra_turns, size) -> list[tuple[float, float]]:
    ends = [_segment_ends(keyframes, history, k, pairings[index], closing) for index in share]
    flat = [pair for pairs in ends for pair in pairs]
    # As many loci a batch as keep its coefficients small (one at a time for hundreds of maps,
    # where the certificate works one IFS at a time anyway).
    per_batch = max(1, _BATCH_MAP_CELLS // (size * size * flat[0][0].n_maps))
    loci = (locus for start in range(0, len(flat), per_batch)
            for locus in _coarse_loci(flat[start:start + per_batch], tolerance, extra_turns,
                                      size))
    scores = []
    for pairs in ends:
        connected = [next(loci) for _ in pairs]
        scores.append((min(route_width(c) for c in connected),
                       min(float(c.mean()) for c in connected)))
    return scores


def _candidates(current: IFS, target: IFS, cost: np.ndarray) -> tuple[list[Pairing], int]:
    p, n = current.n_maps, target.n_maps
    if max(p, n) <= ENUMERATE_UP_TO:
        found = all_pairings(p, n)
        return found, len(found)
    best = geometric_pairing(current, target, cost)
    found = {tuple(best)}
    costs = {tuple(best): pairing_cost(cost, best)}
    # Where each position is in one pair, every swap's cost at once (the same sums).
    swap_costs = iter(_swap_costs(cost, best)) if p >= n else None
    # Its single swaps: exchange the partners of two pairs.
    for a in range(len(best)):
        for b in range(a + 1, len(best)):
            (i, j), (i2, j2) = best[a], best[b]
            swapped = best[:a] + [(i, j2)] + best[a + 1:b] + [(i2, j)] + best[b + 1:]
            key = tuple(sorted(swapped))
            found.add(key)
            if swap_costs is not None:
                value = next(swap_costs)            # one per swap, duplicates included
                costs.setdefault(key, value)
            elif key not in costs:
                costs[key] = pairing_cost(cost, list(key))
    # The set's order breaks ties, as it always has.
    ranked = sorted(found, key=costs.__getitem__)
    return [list(c) for c in ranked[:FEW + 1]], len(found)


def _swap_costs(cost: np.ndarray, best: Pairing, block: int = 4096) -> np.ndarray:
    """`pairing_cost` of every single swap of ``best`` (pairs a < b, in row order), to the bit.

    Each position appears once in ``best`` (p >= n), so a swap keeps the pairs' order and its
    cost is the same sum, left to right, with two terms replaced: `numpy.add.accumulate` adds
    in that order, as `pairing_cost` does.  (At 255 maps the 32,385 sums one by one took 3 s.)
    """
    i = np.array([x for x, _ in best])
    j = np.array([y for _, y in best])
    values = cost[i, j]
    a, b = np.triu_indices(len(best), 1)
    out = np.empty(a.size)
    for lo in range(0, a.size, block):
        sa, sb = a[lo:lo + block], b[lo:lo + block]
        rows = np.repeat(values[None], sa.size, axis=0)
        r = np.arange(sa.size)
        rows[r, sa] = cost[i[sa], j[sb]]
        rows[r, sb] = cost[i[sb], j[sa]]
        out[lo:lo + block] = np.add.accumulate(rows, axis=1)[:, -1]
    return out


def choose_pairing(keyframes: list[IFS], history: np.ndarray, k: int, *, closing: bool,
                   tolerance: float, extra_turns: int = 0, coarse: int = COARSE,
                   workers: int | None = None) -> Choice:
    """The pairing of segment k (keyframe k to k + 1) whose coarse locus is widest.

    ``history`` (k + 1, p) is the chain so far; ``closing`` scores the loop's closing segment
    with it (segment k is then the last free one).  ``coarse`` is the side of the scoring
    grid: a film whose own locus is coarser than `COARSE` passes its resolution, since a
    finer score than the locus that plans the path would only cost time (a cell of a
    255-map IFS costs about 0.4 CPU-seconds).
    """
    current = padded(keyframes[k], history[k])
    target = keyframes[k + 1]
    cost = map_cost(current, target)
    geometric = geometric_pairing(current, target, cost)
    candidates, considered = _candidates(current, target, cost)
    if geometric not in candidates:
        candidates.append(geometric)
    # Candidates that give the same segments are one: copies of a map are interchangeable
    # (unless a loop's closing segment tells them apart by where they came from).
    unique: dict[tuple, Pairing] = {}
    for pairing in candidates:
        rows = history if closing else history[k:k + 1]
        key = tuple(sorted((tuple(rows[:, i].tolist()), j) for i, j in pairing))
        unique.setdefault(key, pairing)
    candidates = sorted(unique.values(), key=lambda c: (pairing_cost(cost, c), c))
    if closing:
        back = map_cost(keyframes[k + 1], keyframes[0])     # last keyframe's maps to the first's

        def closing_cost(pairing: Pairing) -> float:
            chain = extend_chain(history, pairing)
            return float(back[chain[k + 1], chain[0]].sum())
        costs = [pairing_cost(cost, c) + closing_cost(c) for c in candidates]
        order = np.argsort(costs, kind="stable")
        candidates = [candidates[i] for i in order]
        costs = [costs[i] for i in order]
    else:
        costs = [pairing_cost(cost, c) for c in candidates]
    scored: list[ScoredPairing] = []
    start, size = 0, max(2, min(_BATCH, usable_cores()))
    while start < len(candidates):
        if scored:
            # The cheapest pairings were not connected everywhere, so the others' loci are
            # likely not to be either: import what scores those before the workers fork,
            # not in each of them.  (A first batch connected everywhere needs none of it.)
            load_route_tools()
        batch = candidates[start:start + size]
        widths = results_in_order(_score, len(batch), keyframes, history, k, batch, closing,
                                  tolerance, extra_turns, coarse, workers=workers)
        scored += [ScoredPairing(pairing=c, cost=costs[start + i], width=w, connected_share=s)
                   for i, (c, (w, s)) in enumerate(zip(batch, widths))]
        if any(s.width == np.inf for s in scored):
            break
        # Small first batches: the cheapest pairings are often connected everywhere.
        start, size = start + size, min(_BATCH, 4 * size)
    chosen = min(scored, key=lambda s: (-s.width, s.cost))
    geometric_scored = next((s for s in scored if s.pairing == geometric), None)
    if geometric_scored is None:
        # Not reached by the search (something cheaper was connected everywhere): score it.
        ((w, s),) = _score(np.arange(1), keyframes, history, k, [geometric], closing,
                           tolerance, extra_turns, coarse)
        geometric_scored = ScoredPairing(pairing=geometric, cost=pairing_cost(cost, geometric),
                                         width=w, connected_share=s)
    return Choice(chosen=chosen, geometric=geometric_scored, scored=scored,
                  considered=considered)
