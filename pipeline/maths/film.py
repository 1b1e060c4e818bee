"""The film's frames: a route through every segment's locus, frames placed along them by the
shape's change, each frame tested at its exact (u, v).

Per segment, `pipeline.maths.path.plan_route` gives a polyline from (0, 0) to (1, 1) (roomy
or shortest); its shape length is measured (`pipeline.maths.pacing`), frames are placed at
even steps of it across all segments, every keyframe on a frame (`place_frames`), and each
frame's (u, v) is read off its polyline.  A frame that fails the exact connectivity test where
its segment has a connected route is moved to the nearest grid node of the route, which the
locus found connected.  A film of one segment with ``pacing='uv'`` and ``route='shortest'``
is the original planner, :func:`pipeline.maths.path.plan_path`, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .connectivity import connected_batch
from .locus import Locus
from .pacing import corresponding_points, mean_displacement, place_frames
from .parallel import results_in_order
from .path import (PlannedPath, Route, along_polyline, near_ends, plan_path, plan_route,
                   point_clearance, polyline_length)
from .sequence import Sequence

__all__ = ["FilmPath", "plan_film", "shape_profile", "SegmentReport"]

# Samples per segment for its shape length: about this many per frame, within these bounds.
_SAMPLES_PER_FRAME = 6
_SAMPLES = (48, 768)
# The shape length is measured with its own fixed seed: it is a property of the shapes, and
# the path does not depend on the points' seed.
_PACING_SEED = 0
# Rounds of measuring the change between consecutive frames and correcting their steps.
_EVEN_OUT_ROUNDS = 2


@dataclass(frozen=True)
class SegmentReport:
    frames: int
    widest: float
    bottleneck: float
    """The least clearance of its frames farther than END_RADIUS from its ends (inf: none)."""
    length: float
    shortest_length: float
    route_connected: bool
    ends_connected: bool


@dataclass(frozen=True, eq=False)
class FilmPath:
    planned: PlannedPath
    routes: list[Route]
    reports: list[SegmentReport]
    messages: list[str]
    keyframe_frames: np.ndarray


def shape_profile(sequence: Sequence, segment: int, polyline: np.ndarray,
                  samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) arc length and shape length at ``samples`` points evenly spaced along the
    polyline: both (samples,), from 0."""
    arc = np.linspace(0.0, polyline_length(polyline), samples)
    uv = along_polyline(polyline, arc)
    family = sequence.families[segment]
    cumulative = np.cumsum(sequence.weights)
    cumulative[-1] = 1.0
    points = corresponding_points(family.linear(uv[:, 0]), family.translation(uv[:, 1]),
                                  cumulative, rng=np.random.default_rng(_PACING_SEED))
    shape = np.concatenate([[0.0], np.cumsum(mean_displacement(points))])
    # Strictly increasing even where nothing moves (two equal keyframes): such a stretch is
    # then crossed evenly in (u, v), in no time.
    return arc, shape + 1e-9 * arc


def _even_out(sequence: Sequence, segment: int, polyline: np.ndarray, arc: np.ndarray,
              shape: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Frame positions (shape length into the segment) corrected so that the change *from
    frame to frame* follows the planned steps.

    The shape length sums small changes; where the route bends, the shape changes direction
    and the change between two frames either side of the bend is less than that sum (a chord
    against its arc), so those steps would look slow.  Each round measures the change between
    consecutive frames (and to the segment's end) and scales each step by planned / measured,
    keeping the segment's ends where they are.  Returns the corrected positions and the sum
    of the changes measured between its frames in the last round.
    """
    stops = np.unique(np.concatenate([position, [0.0, shape[-1]]]))
    planned = np.diff(stops)
    if len(stops) < 3:
        return position, float(shape[-1])
    family = sequence.families[segment]
    cumulative = np.cumsum(sequence.weights)
    cumulative[-1] = 1.0
    current = stops
    for _ in range(_EVEN_OUT_ROUNDS):
        uv = along_polyline(polyline, np.interp(current, shape, arc))
        points = corresponding_points(family.linear(uv[:, 0]), family.translation(uv[:, 1]),
                                      cumulative, rng=np.random.default_rng(_PACING_SEED))
        measured = np.maximum(mean_displacement(points), 1e-15)
        steps = np.diff(current) * planned / measured
        current = np.concatenate([[0.0], np.cumsum(steps)]) * (shape[-1] / steps.sum())
        current[-1] = shape[-1]
    # The segment's length as its frames' changes add up (measured in the last round).
    return np.interp(position, stops, current), float(measured.sum())


def _exact_test(sequence: Sequence, segment: int,
                tolerance: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    family = sequence.families[segment]

    def test(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        # The verdict at each frame's own (u, v), not its grid cell's.
        return connected_batch(family.linear(u), family.translation(v), tolerance=tolerance)
    return test


def _bottleneck(clearance: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
    counted = ~near_ends(u, v)
    return float(clearance[counted].min()) if counted.any() else float("inf")


def plan_film(sequence: Sequence, loci: list[Locus], *, frames: int, holds: list[int],
              loop: bool, mode: str = "connected", route: str = "roomy",
              pacing: str = "shape", ease: bool = True, tolerance: float) -> FilmPath:
    """Every frame's segment and (u, v); see the module docstring."""
    segments = len(loci)
    messages: list[str] = []
    if segments == 1 and pacing == "uv" and route == "shortest" and set(holds) == {1}:
        planned = plan_path(loci[0], frames=frames, mode=mode, ease=ease,
                            test=_exact_test(sequence, 0, tolerance))
        routes = [plan_route(loci[0], route="shortest", mode=mode)]
        placed_segment = np.zeros(frames, dtype=int)
        u, v, ok = planned.u, planned.v, planned.connected
        if planned.message:
            messages.append(planned.message)
        keyframe_frames = np.array([0, frames - 1])
    else:
        per_segment = max(4, frames // segments)
        samples = int(np.clip(_SAMPLES_PER_FRAME * per_segment, *_SAMPLES))
        # Each step below is independent from segment to segment: the segments are shared
        # among the cores (a film of one segment stays in this process).
        planned_routes = results_in_order(_routes_and_profiles, segments, sequence, loci, route,
                                     mode, tolerance, per_segment, samples, pacing)
        routes = [r for r, _ in planned_routes]
        profiles = [profile for _, profile in planned_routes]
        lengths = [shape[-1] for _, shape in profiles]
        # Twice for shape pacing: the second time with each segment's length as its frames'
        # changes add up (see _even_out), so that steps match across segments too.
        attempts = 2 if pacing == "shape" else 1
        for attempt in range(attempts):
            placement = place_frames(lengths, frames, loop=loop, ease=ease and not loop,
                                     holds=holds)
            placed_segment = placement.segment
            keyframe_frames = placement.keyframe_frames
            # From the placement's length units to each segment's shape length.
            positions = [placement.position[placed_segment == k] * (shape[-1] / lengths[k])
                         for k, (_, shape) in enumerate(profiles)]
            placed = results_in_order(_frames_of_segments, segments, sequence, routes, profiles,
                                 positions, pacing, tolerance if attempt == attempts - 1
                                 else None)
            lengths = [changes for _, changes, _ in placed] if pacing == "shape" else lengths
        u, v = np.empty(frames), np.empty(frames)
        ok = np.zeros(frames, dtype=bool)
        for k, ((uv, _, result), r) in enumerate(zip(placed, routes)):
            mine = placed_segment == k
            u[mine], v[mine], ok[mine] = uv[:, 0], uv[:, 1], result
            names = [sequence.keyframes[e] for e in sequence.segments[k]]
            bad_ends = [f"keyframe {e} ({ifs.name})" for e, ifs, good in zip(
                sequence.segments[k], names, (loci[k].connected[0, 0], loci[k].connected[-1, -1]))
                if not good]
            messages += _segment_messages(k, segments, r, result, mode, bad_ends)
    clearance = np.empty(frames)
    reports = []
    for k, (locus, r) in enumerate(zip(loci, routes)):
        mine = placed_segment == k
        clearance[mine] = point_clearance(locus.connected, u[mine], v[mine])
        reports.append(SegmentReport(frames=int(mine.sum()), widest=r.widest,
                                     bottleneck=_bottleneck(clearance[mine], u[mine], v[mine]),
                                     length=polyline_length(r.polyline),
                                     shortest_length=r.shortest_length,
                                     route_connected=r.route_connected,
                                     ends_connected=r.ends_connected))
    planned = PlannedPath(u=u, v=v, connected=ok, route_connected=all(r.route_connected
                                                                      for r in routes),
                          message="; ".join(messages) or None, segment=placed_segment,
                          clearance=clearance)
    return FilmPath(planned=planned, routes=routes, reports=reports, messages=messages,
                    keyframe_frames=keyframe_frames)


def _routes_and_profiles(share: np.ndarray, sequence: Sequence, loci: list[Locus], route: str,
                         mode: str, tolerance: float, per_segment: int, samples: int,
                         pacing: str) -> list:
    """(route, (arc, shape)) of each segment of ``share``: its way through its locus and its
    shape length along it."""
    out = []
    for k in share:
        r = plan_route(loci[k], route=route, mode=mode, test=_exact_test(sequence, k, tolerance),
                       frames=per_segment)
        if pacing == "shape":
            profile = shape_profile(sequence, k, r.polyline, samples)
        else:
            arc = np.linspace(0.0, polyline_length(r.polyline), samples)
            profile = (arc, arc)
        out.append((r, profile))
    return out


def _frames_of_segments(share: np.ndarray, sequence: Sequence, routes: list[Route],
                        profiles: list, positions: list[np.ndarray], pacing: str,
                        tolerance: float | None) -> list:
    """(uv, changes, connected) of each segment of ``share``: its frames' (u, v) from their
    planned ``positions``, evened out for shape pacing (``changes``: the segment's length as
    its frames' changes add up; None for uv pacing), and with ``tolerance`` each frame's exact
    test (a frame that fails it where the route is connected moved to the route's nearest
    node; None without a tolerance)."""
    out = []
    for k in share:
        (arc, shape), r, position = profiles[k], routes[k], positions[k]
        changes = None
        if pacing == "shape":
            position, changes = _even_out(sequence, k, r.polyline, arc, shape, position)
        # Shape length to (u, v) length; a stretch where nothing moves is crossed at once.
        uv = along_polyline(r.polyline, np.interp(position, shape, arc))
        # The ends exactly: a keyframe is its segment's (0, 0) or (1, 1), not a rounding away
        # from it.
        uv[position <= 0.0] = 0.0
        uv[position >= shape[-1]] = 1.0
        result = None
        if tolerance is not None:
            test = _exact_test(sequence, k, tolerance)
            # Contiguous copies: numpy's vector loops for contiguous arrays may round a last
            # bit differently from its strided ones.
            result = np.asarray(test(uv[:, 0].copy(), uv[:, 1].copy()), dtype=bool)
            if r.route_connected and r.ends_connected and not result.all():
                # Where the region is thinner than the grid shows: the nearest route node.
                for i in np.flatnonzero(~result):
                    uv[i] = r.nodes[np.argmin(np.hypot(*(r.nodes - uv[i]).T))]
                result = np.asarray(test(uv[:, 0].copy(), uv[:, 1].copy()), dtype=bool)
        out.append((uv, changes, result))
    return out


def _segment_messages(k: int, segments: int, r: Route, ok: np.ndarray, mode: str,
                      bad_ends: list[str]) -> list[str]:
    where = f"segment {k}: " if segments > 1 else ""
    bad = int((~ok).sum())
    if mode == "diagonal":
        return [] if not bad else [f"{where}the diagonal path u = v leaves the connected "
                                   f"region in {bad} of {len(ok)} frames"]
    if not r.ends_connected:
        which = " and ".join(bad_ends)
        return [f"{where}{which} {'is' if len(bad_ends) == 1 else 'are'} itself disconnected; "
                f"the path keeps the disconnected stretch as short as it can ({bad} of "
                f"{len(ok)} frames)"]
    if not r.route_connected:
        return [f"{where}no route through connected cells joins (0, 0) and (1, 1); the path "
                f"keeps the disconnected stretch as short as it can ({bad} of {len(ok)} "
                "frames)"]
    if bad:
        return [f"{where}{bad} of {len(ok)} frames test disconnected at their exact (u, v)"]
    return []
