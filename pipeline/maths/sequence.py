"""A film through several IFS: keyframes K_0, ..., K_{m-1}, and back to K_0 in a loop.

Segment k joins keyframe k to keyframe k + 1 (the last segment of a loop joins K_{m-1} to
K_0) by its own two-parameter family T_k(u, v) (`pipeline.maths.morph`), with its own locus and
its own connected path.  What ties the segments together is the *map chain*: the film has one
set of N maps, and map i of the film is map ``chain[k, i]`` of keyframe k.  Every segment's
family pairs map ``chain[k, i]`` of K_k with map ``chain[k + 1, i]`` of K_{k+1}, so

- map i keeps its identity (its place, its chaos-game weight and its colour) through the whole
  film, and the point data moves continuously across a keyframe: the end of segment k and the
  start of segment k + 1 are the same IFS, map for map;
- N is the largest keyframe's map count; a keyframe with fewer maps lists some of them more
  than once, which leaves its attractor unchanged (A = U T_i(A)).

The chain grows one segment at a time.  A segment's *pairing* is a list of (position, map)
pairs from the film's current positions (maps of K_k) to the maps of K_{k+1} that covers both
sides; the larger side is mapped onto the smaller (a surjection), so each pair is either the
only one of its position or the only one of its map.  A position paired with several maps is
split: its copies share its history up to K_k and go their own ways after.  In a loop the
closing segment's pairing is not chosen: it is the chain itself, K_{m-1} back to K_0.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from .ifs import IFS
from .morph import MorphFamily, build_morph, map_cost

__all__ = ["Pairing", "MapChain", "Sequence", "segment_ends", "padded", "extend_chain",
           "geometric_pairing", "explicit_pairing", "all_pairings", "pairing_cost",
           "build_sequence", "fitted"]

Pairing = list[tuple[int, int]]
"""(position, map of the next keyframe) pairs, sorted."""


def segment_ends(keyframes: int, loop: bool) -> list[tuple[int, int]]:
    """(from, to) keyframe indices of every segment, in film order."""
    ends = [(k, k + 1) for k in range(keyframes - 1)]
    return ends + [(keyframes - 1, 0)] if loop else ends


@dataclass(frozen=True, eq=False)
class MapChain:
    """``index[k, i]``: which map of keyframe k is the film's map i; (m, N) ints."""

    index: np.ndarray
    loop: bool

    @property
    def n_maps(self) -> int:
        return self.index.shape[1]

    def segments(self) -> list[tuple[int, int]]:
        return segment_ends(self.index.shape[0], self.loop)


def padded(ifs: IFS, index: np.ndarray) -> IFS:
    """``ifs`` with maps ``index`` (repeats allowed): the same attractor, a map used k times
    giving each copy 1/k of its weight."""
    counts = np.bincount(index, minlength=ifs.n_maps)
    weights = ifs.weights[index] / counts[index]
    return dataclasses.replace(ifs, linear=ifs.linear[index], translation=ifs.translation[index],
                               weights=weights)


def extend_chain(history: np.ndarray, pairing: Pairing) -> np.ndarray:
    """The chain through one more keyframe: (k + 1, p) -> (k + 2, len(pairing)).

    A position listed in several pairs is split into copies with its history.
    """
    positions = np.array([i for i, _ in pairing], dtype=int)
    targets = np.array([j for _, j in pairing], dtype=int)
    return np.vstack([history[:, positions], targets[None]])


def geometric_pairing(current: IFS, target: IFS, cost: np.ndarray | None = None) -> Pairing:
    """The pairing of least geometric cost (`map_cost`): a rectangular assignment of
    min(p, n) distinct pairs, then each position or map left over paired with its cheapest
    partner.  Between two keyframes it is `match_maps`' choice.  ``cost`` is
    ``map_cost(current, target)`` where the caller has it already (seconds at 255 maps)."""
    from .scipy_compiled import linear_sum_assignment
    if cost is None:
        cost = map_cost(current, target)
    rows, cols = linear_sum_assignment(cost)
    pairs = list(zip(rows.tolist(), cols.tolist()))
    p, n = cost.shape
    if p > n:
        pairs += [(i, int(np.argmin(cost[i]))) for i in range(p) if i not in set(rows)]
    elif n > p:
        pairs += [(int(np.argmin(cost[:, j])), j) for j in range(n) if j not in set(cols)]
    return sorted(pairs)


def explicit_pairing(current: IFS, target: IFS, history_row: np.ndarray,
                     correspondence: list[int]) -> Pairing:
    """The pairing a written correspondence gives: map a of K_k becomes map
    ``correspondence[a]`` of K_{k+1}.

    The first position holding map a follows it; maps of K_{k+1} that nothing reaches take the
    cheapest position (a copy), as `match_maps` pads; the other copies of a follow a.
    """
    pairs: Pairing = [(i, int(correspondence[a])) for i, a in enumerate(history_row.tolist())]
    reached = {j for _, j in pairs}
    missing = [j for j in range(target.n_maps) if j not in reached]
    if missing:
        cost = map_cost(current, target)
        pairs += [(int(np.argmin(cost[:, j])), j) for j in missing]
    return sorted(pairs)


def all_pairings(p: int, n: int) -> list[Pairing]:
    """Every pairing of p positions with n maps: the surjections of the larger side onto the
    smaller.  (6 -> 6: 720; 6 -> 4: 1560; 5 -> 5: 120.)"""
    larger, smaller = max(p, n), min(p, n)
    found = []
    for onto in itertools.product(range(smaller), repeat=larger):
        if len(set(onto)) == smaller:
            # onto[x] is the partner on the smaller side of item x of the larger side.
            found.append(sorted((x, onto[x]) if p >= n else (onto[x], x)
                                for x in range(larger)))
    return found


def pairing_cost(cost: np.ndarray, pairing: Pairing) -> float:
    """Total geometric cost of a pairing, from `map_cost`'s (p, n) matrix."""
    return float(sum(cost[i, j] for i, j in pairing))


def closing_pairing(chain: np.ndarray) -> Pairing:
    """The closing segment of a loop: every position back to its map of K_0."""
    return [(i, int(j)) for i, j in enumerate(chain[0].tolist())]


def _order(chain: np.ndarray) -> np.ndarray:
    """Positions sorted by their whole history: for two keyframes, `match_maps`' order."""
    return np.lexsort(chain[::-1])


@dataclass(frozen=True, eq=False)
class Sequence:
    """The film's keyframes, map chain, one family per segment and its one set of weights."""

    keyframes: tuple[IFS, ...]
    chain: MapChain
    families: tuple[MorphFamily, ...]
    weights: np.ndarray
    """The chaos-game weights of every frame: the mean of the keyframes' (padded) weights.
    Weights shape only the density; one set for the film means that every frame replays the
    same random words with the same maps, so no point jumps to another map."""

    @property
    def n_maps(self) -> int:
        return self.chain.n_maps

    @property
    def dimension(self) -> int:
        return self.keyframes[0].dimension

    @property
    def segments(self) -> list[tuple[int, int]]:
        return self.chain.segments()

    def at(self, segment: int, u: float, v: float, *, name: str) -> IFS:
        """T_segment(u, v) with the film's weights."""
        return dataclasses.replace(self.families[segment].at(u, v, name=name),
                                   weights=self.weights)


def build_sequence(keyframes: list[IFS], pairings: list[Pairing], *, loop: bool,
                   extra_turns: int = 0, name: str = "morph") -> Sequence:
    """The sequence whose chain follows ``pairings`` (one per segment, the closing segment of
    a loop excluded).

    Examples
    --------
    Every keyframe is some segment's end, map for map:

    >>> from pipeline.maths.ifs import default_weights
    >>> def ifs(name, scale, count):
    ...     linear = np.stack([scale * np.eye(2)] * count)
    ...     translation = np.array([[0.3 * i, 0.1 * i * i] for i in range(count)])
    ...     return IFS(name, linear, translation, default_weights(linear))
    >>> a, b, c = ifs("a", 0.5, 2), ifs("b", 0.4, 3), ifs("c", 0.6, 2)
    >>> s = build_sequence([a, b, c], [geometric_pairing(a, b), None], loop=True)
    >>> s.n_maps, len(s.families)
    (3, 3)
    >>> bool(np.allclose(s.families[0].at(1, 1).linear, s.families[1].at(0, 0).linear))
    True
    """
    m = len(keyframes)
    history = np.arange(keyframes[0].n_maps)[None]
    for k in range(m - 1):
        current = padded(keyframes[k], history[k])
        pairing = pairings[k]
        if pairing is None:
            pairing = geometric_pairing(current, keyframes[k + 1])
        history = extend_chain(history, pairing)
    history = history[:, _order(history)]
    chain = MapChain(index=history, loop=loop)
    families = []
    for a, b in chain.segments():
        families.append(build_morph(padded(keyframes[a], history[a]),
                                    padded(keyframes[b], history[b]),
                                    correspondence=list(range(chain.n_maps)),
                                    extra_turns=extra_turns, name=name))
    # eq. the two-keyframe film's weights: the family's weights at u = 1/2.
    weights = np.zeros(chain.n_maps)
    ends = [f.weights0 for f in families] + ([] if loop else [families[-1].weights1])
    for w in ends:
        weights = weights + (1.0 / len(ends)) * w
    return Sequence(keyframes=tuple(keyframes), chain=chain, families=tuple(families),
                    weights=weights / weights.sum())


def fitted(ifs: IFS) -> IFS:
    """``ifs`` moved and scaled so that its attractor's bounding box has its larger side 1,
    stands on y = 0 and is centred on the other axes.

    The maps are conjugated by S(x) = s x + t: S T_i S^-1 has attractor S(A), the same linear
    part C_i and the translation s b_i + t - C_i t, so shape, connectedness and the chaos
    game's words are unchanged.

    >>> from pipeline.maths.ifs import default_weights, attractor_bbox
    >>> linear = np.stack([0.5 * np.eye(2)] * 3)
    >>> big = IFS("t", linear, np.array([[0.0, 0.0], [8.0, 0.0], [4.0, 6.0]]),
    ...           default_weights(linear))
    >>> np.round(attractor_bbox(fitted(big)), 2).tolist()
    [[-0.5, 0.0], [0.5, 0.75]]
    """
    from .ifs import attractor_bbox
    box = attractor_bbox(ifs, n_points=20000, seed=0)
    side = float((box[1] - box[0]).max())
    if side <= 0:
        return ifs
    s = 1.0 / side
    centre = 0.5 * (box[0] + box[1])
    shift = -s * centre
    if ifs.dimension >= 2:
        shift[1] = -s * box[0, 1]                 # standing on y = 0
    translation = s * ifs.translation + shift - ifs.linear @ shift
    return dataclasses.replace(ifs, translation=translation,
                               source=f"{ifs.source} (fitted to a unit box)".strip())
