"""Motion blur: where along the path each sub-frame of a frame lies.

Frame k is shown at time k (frames are one time unit apart).  With ``samples`` S and
``shutter`` F, its sub-frames sit at the centres of S equal parts of [k - F/2, k + F/2]:

    t_i = k + F ((i + 1/2) / S - 1/2),   i = 0 .. S - 1.

Between frames j and j + 1 the path is followed linearly in (u, v) of frame j's segment.  When
frame j + 1 starts the next segment, it is keyframe K_{s+1}, which is also the end (1, 1) of
frame j's segment s, so the sub-frames run on to (1, 1) of segment s: through a keyframe
without a jump.  A loop wraps (after the last frame comes the first); a film that is not a
loop holds still before its first frame and after its last.
"""

from __future__ import annotations

import numpy as np

__all__ = ["subframe_times", "positions_at"]


def subframe_times(frame: int, samples: int, shutter: float) -> np.ndarray:
    """t_i of the module docstring: (samples,)."""
    return frame + shutter * ((np.arange(samples) + 0.5) / samples - 0.5)


def positions_at(times: np.ndarray, segment: np.ndarray, u: np.ndarray, v: np.ndarray, *,
                 loop: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(segment, u, v) at each time, from the frames' own (``segment``, ``u``, ``v``).

    >>> seg, u, v = np.array([0, 0, 1]), np.array([0.0, 0.5, 0.0]), np.array([0.0, 0.5, 0.0])
    >>> positions_at(np.array([0.5, 1.5, 2.0]), seg, u, v, loop=False)
    (array([0, 0, 1]), array([0.25, 0.75, 0.  ]), array([0.25, 0.75, 0.  ]))
    """
    frames = len(segment)
    times = np.asarray(times, dtype=float)
    times = np.mod(times, frames) if loop else np.clip(times, 0.0, frames - 1)
    j = np.minimum(np.floor(times).astype(int), frames - 1)
    a = times - j
    nxt = (j + 1) % frames if loop else np.minimum(j + 1, frames - 1)
    # The next frame in this segment's coordinates: itself, or (1, 1) where a segment starts.
    crosses = segment[nxt] != segment[j]
    u1 = np.where(crosses, 1.0, u[nxt])
    v1 = np.where(crosses, 1.0, v[nxt])
    return segment[j], (1.0 - a) * u[j] + a * u1, (1.0 - a) * v[j] + a * v1
