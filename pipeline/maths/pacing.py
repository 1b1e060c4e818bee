"""Frames spaced by how much the shape changes, not by distance in (u, v).

The chaos game replays the same random words in every frame, so point i of one frame and
point i of the next are the same word applied to two IFS: they correspond.  The *change*
between two IFS is the mean distance their corresponding points lie apart,

    d(T, T') = mean_i |x_i(T) - x_i(T')|,

and a route's *shape length* is the sum of d over closely spaced samples along it.  Frames are
placed at equal shape-length steps (`place_frames`), so the motion looks even: a stretch of
(u, v) where the shape hardly moves is crossed quickly, one where it changes fast slowly.

Ease (``path.ease``) slows only the start and the end of a film that is not a loop: the step
grows over the first ``ramp`` steps as (1 - cos)/2 and shrinks over the last ones the same
way, and is constant in between, through every intermediate keyframe.  A ramp of n steps
changes consecutive steps by at most pi / (2 n) of the cruising step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ifs import compiled_chaos_game_loaded, compiled_choice_applies, fixed_point

__all__ = ["corresponding_points", "mean_displacement", "place_frames", "FramePlacement",
           "ramp_steps", "PACINGS"]

PACINGS = ("shape", "uv")
# Points whose displacement measures the shape's change: chains x steps, after burn-in.
_CHAINS = 1024
_STEPS = 2
# Point k depends on the last steps of its word only: after 24 steps of contraction (<= 0.8
# for the library's maps) the start contributes under 0.5% of the attractor's size, and it
# moves continuously with the IFS anyway.
_BURN_IN = 24
# Each ramp of an eased film has this many steps at least (consecutive steps then differ by
# at most pi / 16 ~ 0.2 of the cruising step), and about an eighth of the film.
_RAMP_MIN = 8
_RAMP_SHARE = 0.125


def corresponding_points(linear: np.ndarray, translation: np.ndarray, cumulative: np.ndarray,
                         *, rng: np.random.Generator, chains: int = _CHAINS,
                         steps: int = _STEPS, burn_in: int = _BURN_IN) -> np.ndarray:
    """The chaos game of many IFS with one set of random words: (M, chains * steps, n).

    Parameters
    ----------
    linear : (M, N, n, n) ndarray
    translation : (M, N, n) ndarray
    cumulative : (N,) ndarray
        Cumulative chaos-game weights (the last 1), shared by the M IFS.

    Point k of every IFS is the same word applied from that IFS's own start (the fixed point
    of its map 0), so points of nearby IFS lie close together.
    """
    M, N, n = translation.shape
    start = fixed_point(linear[:, 0], translation[:, 0])
    draws = rng.random((burn_in + steps, chains))
    if (n in (2, 3) and M > 0 and burn_in >= 0 and compiled_chaos_game_loaded()
            and linear.shape == (M, N, n, n)
            and linear.dtype == translation.dtype == np.float64
            and compiled_choice_applies(cumulative, N)):
        # The same arithmetic compiled, once a process has loaded the chaos game's kernels
        # (the film's points need them anyway): the points below to the bit, many times faster.
        from .chaos import run_family
        return run_family(linear, translation, cumulative, start, draws, burn_in=burn_in)
    x = np.broadcast_to(start[:, None], (M, chains, n)).copy()
    choice = np.minimum(np.searchsorted(cumulative, draws, side="right"), N - 1)
    out = np.empty((M, steps, chains, n))
    if n == 2:
        # 2-D: plain arithmetic on gathered coefficients, several times faster than einsum.
        a, b, c, d = (np.ascontiguousarray(linear[:, :, i, j])
                      for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
        e, f = np.ascontiguousarray(translation[..., 0]), np.ascontiguousarray(translation[..., 1])
        px, py = x[..., 0], x[..., 1]
        for step in range(burn_in + steps):
            k = choice[step]
            px, py = (a[:, k] * px + b[:, k] * py + e[:, k],
                      c[:, k] * px + d[:, k] * py + f[:, k])
            if step >= burn_in:
                out[:, step - burn_in, :, 0] = px
                out[:, step - burn_in, :, 1] = py
        return out.reshape(M, steps * chains, n)
    if n == 3:
        # 3-D: einsum's own arithmetic, spelled out, five times faster.  For a row of three
        # products einsum adds (p0 + p2) + p1 to its zeroed output (see
        # pipeline.maths.chaos), then the translation is added: the same bits.
        rows = [[np.ascontiguousarray(linear[:, :, i, j]) for j in range(3)] for i in range(3)]
        shift = [np.ascontiguousarray(translation[..., i]) for i in range(3)]
        p = [x[..., 0], x[..., 1], x[..., 2]]
        for step in range(burn_in + steps):
            k = choice[step]
            p = [(0.0 + ((a[:, k] * p[0] + c[:, k] * p[2]) + b[:, k] * p[1])) + e[:, k]
                 for (a, b, c), e in zip(rows, shift)]
            if step >= burn_in:
                for i in range(3):
                    out[:, step - burn_in, :, i] = p[i]
        return out.reshape(M, steps * chains, n)
    for step in range(burn_in + steps):
        k = choice[step]
        x = np.einsum("mcij,mcj->mci", linear[:, k], x) + translation[:, k]
        if step >= burn_in:
            out[:, step - burn_in] = x
    return out.reshape(M, steps * chains, n)


def mean_displacement(points: np.ndarray) -> np.ndarray:
    """d between consecutive IFS of ``points`` (M, P, n): (M - 1,).

    The lengths are ``numpy.linalg.norm``'s, to the bit: the squares summed coordinate by
    coordinate in order, then the root.  Spelled out, because norm's reduction down an axis of
    two or three is six times slower than the sums themselves.
    """
    if points.shape[-1] > 3:    # norm's sums may go pairwise there
        return np.linalg.norm(np.diff(points, axis=0), axis=-1).mean(axis=1)
    step = points[1:] - points[:-1]
    square = step * step
    total = square[..., 0]
    for axis in range(1, points.shape[-1]):
        total = total + square[..., axis]
    return np.sqrt(total).mean(axis=1)


def ramp_steps(moving: int) -> int:
    """Steps in each ramp of an eased film of ``moving`` frames."""
    steps = moving - 1
    return max(1, min(steps // 3, max(_RAMP_MIN, int(round(_RAMP_SHARE * moving)))))


def _step_weights(moving: int, ease: bool) -> np.ndarray:
    """Relative size of each of the ``moving - 1`` steps of a film that is not a loop."""
    steps = moving - 1
    w = np.ones(steps)
    if ease and steps >= 2:
        n = ramp_steps(moving)
        ramp = 0.5 * (1.0 - np.cos(np.pi * (np.arange(n) + 0.5) / n))
        w[:n] = np.minimum(w[:n], ramp)
        w[steps - n:] = np.minimum(w[steps - n:], ramp[::-1])
    return w


@dataclass(frozen=True, eq=False)
class FramePlacement:
    """Where each frame lies: its segment and its shape length into that segment."""

    segment: np.ndarray
    position: np.ndarray
    keyframe_frames: np.ndarray
    """The frame that shows each keyframe (its first, when held)."""


def place_frames(lengths: list[float], frames: int, *, loop: bool, ease: bool,
                 holds: list[int] | None = None) -> FramePlacement:
    """Frames at even steps of shape length over segments of ``lengths``, every keyframe on a
    frame of its own.

    ``frames`` counts every frame, holds included: keyframe k is shown ``holds[k]`` times (1 by
    default).  Without ``loop`` the first frame is keyframe 0 and the last the last keyframe;
    in a loop frame ``moving`` would be keyframe 0 again, so the step from the last frame to
    the first is one more step like the others.  Each segment gets a whole number of steps,
    as close as rounding allows to its share of the length.

    Examples
    --------
    Keyframe 1 starts segment 1; in a loop of the same frames every step is 4.0 / 9:

    >>> p = place_frames([1.0, 3.0], 9, loop=False, ease=False)
    >>> p.segment.tolist(), p.position.tolist(), p.keyframe_frames.tolist()
    ([0, 0, 1, 1, 1, 1, 1, 1, 1], [0.0, 0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0], [0, 2, 8])
    >>> p = place_frames([1.0, 3.0], 9, loop=True, ease=False, holds=[1, 2])
    >>> p.segment.tolist(), p.keyframe_frames.tolist()
    ([0, 0, 1, 1, 1, 1, 1, 1, 1], [0, 2])
    """
    m = len(lengths)
    keyframes = m if loop else m + 1
    holds = list(holds or [1] * keyframes)
    moving = frames - sum(h - 1 for h in holds)
    lengths = np.maximum(np.asarray(lengths, dtype=float), 1e-12)
    ends = np.concatenate([[0.0], np.cumsum(lengths)])          # S_k
    if loop:
        clock = np.arange(moving + 1) / moving * ends[-1]        # frame `moving` = frame 0
        last = moving
    else:
        w = _step_weights(moving, ease)
        clock = np.concatenate([[0.0], np.cumsum(w)]) / w.sum() * ends[-1]
        last = moving - 1
    # The frame of each keyframe: the nearest clock tick, at least one step past the last.
    at = [0]
    for k in range(1, m):
        want = int(np.argmin(np.abs(clock - ends[k])))
        at.append(min(max(want, at[-1] + 1), last - (m - k)))
    at.append(last)
    segment = np.empty(last + 1, dtype=int)
    position = np.empty(last + 1)
    for k in range(m):
        j = np.arange(at[k], at[k + 1] + 1)
        share = (clock[j] - clock[at[k]]) / (clock[at[k + 1]] - clock[at[k]])
        segment[j] = k
        position[j] = share * lengths[k]
    if loop:
        segment, position = segment[:moving], position[:moving]
    # eq. of a hold: keyframe k's frame repeated.  Keyframe k sits at the start of segment k
    # (the last keyframe of a film that is not a loop at the end of the last segment).
    shown = np.array(at[:keyframes])
    repeat = np.ones(len(segment), dtype=int)
    for k, h in enumerate(holds):
        repeat[shown[k]] += h - 1
    firsts = np.concatenate([[0], np.cumsum(repeat)[:-1]])
    return FramePlacement(segment=np.repeat(segment, repeat),
                          position=np.repeat(position, repeat),
                          keyframe_frames=firsts[shown])
