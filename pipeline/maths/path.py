"""A path from (0, 0) to (1, 1) through the connected region of the locus.

Two routes (``path.route``):

``shortest``
    The cheapest 8-neighbour grid route, straightened by shortcuts that stay in connected
    cells: the shortest connected way, which hugs the region's boundary wherever it bends.

``roomy``
    A route that keeps a margin.  A grid node's *clearance* is its (u, v) distance to the
    nearest disconnected node (infinite when there is none); a route's *bottleneck* is the
    least clearance of its nodes farther than ``END_RADIUS`` from both ends (the ends are the
    keyframes themselves, which may sit on the boundary).  The widest route's bottleneck W is
    the largest bottleneck of any connected route; the roomy route is the shortest one through
    the nodes of clearance at least a threshold, the largest of
    ``0.8 W + h/sqrt(2)``, ``0.65 W + h/sqrt(2)``, ``0.5 W + h/sqrt(2)`` (h the grid spacing:
    every point of a cell whose four nodes pass keeps clearance >= 0.8 W, ...), then ``0.8 W``,
    ``0.65 W``, ``0.5 W`` for regions only a few cells wide, whose length is at most
    ``MAX_DETOUR`` times the shortest connected route's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import scipy_compiled
from .locus import Locus
from .scipy_compiled import distance_transform_edt, label

__all__ = ["PlannedPath", "Route", "plan_path", "plan_route", "ease_in_out", "ROUTES",
           "END_RADIUS", "MAX_DETOUR", "node_clearance", "point_clearance", "near_ends",
           "widest_bottleneck", "route_width", "load_route_tools", "load_route_search",
           "polyline_length", "along_polyline"]

ROUTES = ("roomy", "shortest")
# Frames within this (u, v) distance of a segment's end do not count towards its bottleneck.
END_RADIUS = 0.1
# The roomy route may be at most this many times as long as the shortest connected route.
MAX_DETOUR = 1.5

# A step through a disconnected grid node costs this many connected steps: the route takes the
# fewest disconnected nodes it can, and among those the shortest.
_DISCONNECTED_PENALTY = 1.0e4
# Corner-cutting rounds (Chaikin) tried in turn, smoothest first, until the path stays inside.
_SMOOTHING_ROUNDS = (4, 3, 2, 1, 0)


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """Frame positions (u_k, v_k), k = 0..F-1, and whether T(u_k, v_k) is connected."""

    u: np.ndarray
    v: np.ndarray
    connected: np.ndarray
    route_connected: bool
    """True when a route through connected cells joins the two ends."""
    message: str | None
    """A one-line warning when the path cannot stay connected."""
    segment: np.ndarray | None = None
    """Which segment's family each frame's (u, v) is in (all 0 for a film of one segment)."""
    clearance: np.ndarray | None = None
    """Each frame's (u, v) distance to the nearest disconnected cell of its locus."""

    def __post_init__(self) -> None:
        if self.segment is None:
            object.__setattr__(self, "segment", np.zeros(len(self.u), dtype=int))
        if self.clearance is None:
            object.__setattr__(self, "clearance", np.full(len(self.u), np.inf))


def ease_in_out(t: np.ndarray) -> np.ndarray:
    """(1 - cos(pi t)) / 2: starts and stops with zero speed, symmetric about t = 1/2."""
    return 0.5 * (1.0 - np.cos(np.pi * np.asarray(t, dtype=float)))


def _grid_route(connected: np.ndarray) -> tuple[np.ndarray, int]:
    """Cheapest 8-neighbour route from node (0, 0) to (R-1, R-1): (K, 2) [v_index, u_index]."""
    from scipy.sparse import coo_matrix          # scipy is imported where it is used: the
    from scipy.sparse.csgraph import dijkstra    # stage commands start faster without it
    rows, cols = connected.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    node_cost = np.where(connected, 1.0, _DISCONNECTED_PENALTY).ravel()
    sources, targets, weights = [], [], []
    for dv, du in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = index[max(0, -dv):rows - max(0, dv), max(0, -du):cols - max(0, du)]
        b = index[max(0, dv):rows - max(0, -dv), max(0, du):cols - max(0, -du)]
        a, b = a.ravel(), b.ravel()
        length = np.hypot(dv, du)
        w = length * 0.5 * (node_cost[a] + node_cost[b])
        sources += [a, b]
        targets += [b, a]
        weights += [w, w]
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(sources),
                                                  np.concatenate(targets))),
                       shape=(rows * cols, rows * cols)).tocsr()
    _, predecessors = dijkstra(graph, indices=0, return_predecessors=True)
    node = rows * cols - 1
    route = [node]
    while node != 0:
        node = predecessors[node]
        route.append(node)
    route.reverse()
    route = np.array(route)
    bad = int((~connected.ravel()[route]).sum())
    return np.stack([route // cols, route % cols], axis=1), bad


def _inside(connected: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Conservative test on the grid: all four grid nodes around each (u, v) are connected."""
    rows, cols = connected.shape
    fu = np.clip(points[:, 0] * (cols - 1), 0, cols - 1)
    fv = np.clip(points[:, 1] * (rows - 1), 0, rows - 1)
    u0, v0 = np.floor(fu).astype(int), np.floor(fv).astype(int)
    u1, v1 = np.minimum(u0 + 1, cols - 1), np.minimum(v0 + 1, rows - 1)
    # A point exactly on a grid line needs only the nodes of that line.
    u1 = np.where(fu == u0, u0, u1)
    v1 = np.where(fv == v0, v0, v1)
    return (connected[v0, u0] & connected[v0, u1] & connected[v1, u0] & connected[v1, u1])


def _segment_inside(connected: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    n = max(2, int(np.ceil(np.abs(b - a).max() * (max(connected.shape) - 1) * 4)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool(_inside(connected, a + t * (b - a)).all())


def _bad_length(connected: np.ndarray, polyline: np.ndarray) -> float:
    """Length of the polyline outside the connected cells (sampled at a quarter cell)."""
    total = 0.0
    step = 0.25 / (max(connected.shape) - 1)
    for a, b in zip(polyline[:-1], polyline[1:]):
        length = float(np.hypot(*(b - a)))
        n = max(2, int(np.ceil(length / step)) + 1)
        t = (np.arange(n - 1) + 0.5)[:, None] / (n - 1)
        total += length * float((~_inside(connected, a + t * (b - a))).mean())
    return total


def _pull_string(connected: np.ndarray, points: np.ndarray, good: np.ndarray) -> np.ndarray:
    """Greedy shortcuts: from each kept vertex jump to the farthest one in straight sight.

    Inside a connected stretch of the route (``good`` vertices) a shortcut must stay in
    connected cells; a disconnected stretch is crossed in a straight line, its shortest way.
    """
    kept = [0]
    while kept[-1] < len(points) - 1:
        start = kept[-1]
        nxt = start + 1
        for j in range(len(points) - 1, start + 1, -1):
            crossing = not good[start:j + 1].all()
            if crossing:
                # Only across one disconnected stretch, from its last good vertex to the next.
                inner = good[start + 1:j]
                if not (good[start] and good[j] and not inner.any()):
                    continue
            if crossing or _segment_inside(connected, points[start], points[j]):
                nxt = j
                break
        kept.append(nxt)
    return points[kept]


def _chaikin(points: np.ndarray, rounds: int) -> np.ndarray:
    """Corner cutting: each round replaces every corner by two points at 1/4 and 3/4."""
    for _ in range(rounds):
        if len(points) < 3:
            break
        a, b = points[:-1], points[1:]
        cut = np.empty((2 * len(a), 2))
        cut[0::2] = 0.75 * a + 0.25 * b
        cut[1::2] = 0.25 * a + 0.75 * b
        points = np.concatenate([points[:1], cut[1:-1], points[-1:]])
    return points


def _smoothest(connected: np.ndarray, pulled: np.ndarray, raw: np.ndarray, *,
               route_connected: bool, frames: int, ease: bool,
               test: Callable[[np.ndarray, np.ndarray], np.ndarray],
               mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The smoothest corner-cut version of ``pulled`` whose ``frames`` resampled points all
    pass ``test`` (else the one passing most; the raw grid route ``raw`` last, since its every
    vertex tested connected): (polyline, points, verdicts).

    A disconnected route is judged by how long it stays disconnected, not by how many frames
    fail: frames are spaced by length, so a longer detour would hide a stretch among more.
    With ``mask``, a smoothed version must also stay in those cells.
    """
    candidates = [_chaikin(pulled, rounds) for rounds in _SMOOTHING_ROUNDS] + [raw]
    allowed = _bad_length(connected, pulled) + 1.0 / (max(connected.shape) - 1)
    best = None
    for polyline in candidates:
        if not route_connected and _bad_length(connected, polyline) > allowed:
            continue
        if mask is not None and polyline is not raw and _bad_length(mask, polyline) > 0:
            continue
        uv = _resample(polyline, frames, ease)
        ok = np.asarray(test(uv[:, 0], uv[:, 1]), dtype=bool)
        if best is None or (route_connected and ok.sum() > best[2].sum()):
            best = (polyline, uv, ok)
        if ok.all() or not route_connected:
            break
    return best


def _resample(points: np.ndarray, frames: int, ease: bool) -> np.ndarray:
    """``frames`` points evenly spaced along the polyline's length (eased at the ends)."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, 1.0, frames)
    if ease:
        t = ease_in_out(t)
    s = t * arc[-1]
    return np.stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])], axis=1)


def plan_path(locus: Locus, *, frames: int, mode: str = "connected", ease: bool = True,
              test: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> PlannedPath:
    """Frames from (0, 0) to (1, 1), inside the connected region of ``locus`` when possible.

    The route is the cheapest 8-neighbour grid path, where a disconnected node costs
    ``_DISCONNECTED_PENALTY`` connected ones; it is straightened by shortcuts that stay in
    connected grid cells, its corners are rounded by Chaikin's corner cutting (as many rounds
    as keep it inside), and it is resampled to ``frames`` points evenly spaced along its length
    (``ease`` slows the two ends).  ``test(u, v)`` is the exact connectivity test at the frame
    positions; a frame that fails it while the route is connected falls back to a less smoothed
    path.  ``mode='diagonal'`` is the plain u = v path of the paper.
    """
    connected = locus.connected
    test = test or (lambda u, v: _inside(connected, np.stack([u, v], axis=1)))
    ends_ok = bool(connected[0, 0] and connected[-1, -1])
    if mode == "diagonal":
        t = ease_in_out(np.linspace(0, 1, frames)) if ease else np.linspace(0, 1, frames)
        ok = test(t, t)
        message = None if ok.all() else (f"the diagonal path u = v leaves the connected region "
                                         f"in {int((~ok).sum())} of {frames} frames")
        return PlannedPath(u=t, v=t.copy(), connected=ok, route_connected=bool(ok.all()),
                           message=message)

    route, bad_nodes = _grid_route(connected)
    scale = np.array([1.0 / (connected.shape[1] - 1), 1.0 / (connected.shape[0] - 1)])
    points = route[:, ::-1] * scale          # (u, v)
    route_connected = bad_nodes == 0
    pulled = _pull_string(connected, points, connected.ravel()[
        route[:, 0] * connected.shape[1] + route[:, 1]])
    _, uv, ok = _smoothest(connected, pulled, points, route_connected=route_connected,
                           frames=frames, ease=ease, test=test)
    if route_connected and not ok.all():
        # Frames that still fail sit where the region is thinner than the grid shows: move each
        # to the nearest grid node of the route, which the locus found connected.
        for k in np.flatnonzero(~ok):
            uv[k] = points[np.argmin(np.hypot(*(points - uv[k]).T))]
        ok = np.asarray(test(uv[:, 0], uv[:, 1]), dtype=bool)
    message = None
    if not ends_ok:
        which = " and ".join(name for name, good in (("initial", connected[0, 0]),
                                                     ("final", connected[-1, -1])) if not good)
        message = (f"the {which} IFS is itself disconnected; the path keeps the disconnected "
                   f"stretch as short as it can ({int((~ok).sum())} of {frames} frames)")
    elif not route_connected:
        message = (f"no route through connected cells joins (0, 0) and (1, 1); the path keeps "
                   f"the disconnected stretch as short as it can ({int((~ok).sum())} of "
                   f"{frames} frames)")
    elif not ok.all():
        message = f"{int((~ok).sum())} of {frames} frames test disconnected at their exact (u, v)"
    return PlannedPath(u=uv[:, 0], v=uv[:, 1], connected=np.asarray(ok, dtype=bool),
                       route_connected=route_connected, message=message)


# --- clearance and the roomy route ---------------------------------------------------------

def node_clearance(connected: np.ndarray) -> np.ndarray:
    """Each grid node's (u, v) distance to the nearest disconnected node: (R, R), 0 on the
    disconnected nodes, infinite everywhere when every node is connected."""
    if connected.all():
        return np.full(connected.shape, np.inf)
    rows, cols = connected.shape
    return distance_transform_edt(connected, sampling=(1.0 / (rows - 1), 1.0 / (cols - 1)))


def point_clearance(connected: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The (u, v) distance of each point to the nearest disconnected grid node (inf if none)."""
    u, v = np.atleast_1d(np.asarray(u, dtype=float)), np.atleast_1d(np.asarray(v, dtype=float))
    rows, cols = connected.shape
    bad_v, bad_u = np.nonzero(~connected)
    if len(bad_u) == 0:
        return np.full(len(u), np.inf)
    from scipy.spatial import cKDTree
    tree = cKDTree(np.stack([bad_u / (cols - 1), bad_v / (rows - 1)], axis=1))
    distance, _ = tree.query(np.stack([u, v], axis=1))
    return distance


def near_ends(u: np.ndarray, v: np.ndarray, radius: float = END_RADIUS) -> np.ndarray:
    """Whether each (u, v) lies within ``radius`` of (0, 0) or of (1, 1)."""
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    return (np.hypot(u, v) <= radius) | (np.hypot(1.0 - u, 1.0 - v) <= radius)


def _node_values(connected: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """What a node gives a route's bottleneck: its clearance, infinity near the ends, and -1
    where it is disconnected (no connected route passes it)."""
    rows, cols = connected.shape
    vv, uu = np.meshgrid(np.linspace(0, 1, rows), np.linspace(0, 1, cols), indexing="ij")
    value = np.where(near_ends(uu, vv), np.inf, clearance)
    return np.where(connected, value, -1.0)


def load_route_search() -> None:
    """Import the graph search every route over the grid takes (scipy.sparse.csgraph, with
    the scipy.linalg it brings: 0.2 s) in this process now: a film does it while the loci
    are computed, rather than in the path stage, after them."""
    import scipy.sparse.csgraph  # noqa: F401


def load_route_tools() -> None:
    """Load what `route_width` needs on a locus that is not connected everywhere (scipy's
    feature transform and labelling, `pipeline.maths.scipy_compiled`) in this process now.

    A process about to fork workers that score such routes then loads it once, rather than
    once in every worker of every pool.  (It was scipy.ndimage, 0.3 to 0.4 s of CPU each to
    import, most of the correspondence search of a five-map film; the compiled routines
    alone take about 15 ms.)
    """
    scipy_compiled.load()


def _ends_joined(mask: np.ndarray) -> bool:
    labels = label(mask, structure=np.ones((3, 3), dtype=int))
    return bool(labels[0, 0] and labels[0, 0] == labels[-1, -1])


def widest_bottleneck(connected: np.ndarray, clearance: np.ndarray | None = None) -> float:
    """W: the largest bottleneck of any 8-neighbour route of connected nodes from (0, 0) to
    (1, 1); 0 when there is no such route, infinite when no node away from the ends is
    disconnected.

    The largest threshold whose nodes (of value at least it) still join the two ends, by
    bisection over the nodes' values.
    """
    clearance = node_clearance(connected) if clearance is None else clearance
    value = _node_values(connected, clearance)
    if np.isposinf(value).all():
        # Every node connected and nowhere near a disconnected one: the one level there is
        # joins the ends, and no labelling need say so.
        return np.inf
    if not _ends_joined(value >= 0):
        return 0.0
    levels = np.unique(value[value >= 0])
    low, high = 0, len(levels) - 1          # levels[low] always joins the ends
    while low < high:
        mid = (low + high + 1) // 2
        if _ends_joined(value >= levels[mid]):
            low = mid
        else:
            high = mid - 1
    return float(levels[low])


def polyline_length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def along_polyline(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along the polyline: (len(s), 2)."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    return np.stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])], axis=1)


@dataclass(frozen=True, eq=False)
class Route:
    """One segment's way through its locus, before frames are placed on it."""

    polyline: np.ndarray
    """(K, 2) (u, v) vertices from (0, 0) to (1, 1)."""
    nodes: np.ndarray
    """(J, 2) the grid nodes it was made from, where a frame that fails the exact test goes."""
    route_connected: bool
    ends_connected: bool
    widest: float
    """W of `widest_bottleneck` (0 without a connected route)."""
    shortest_length: float
    """Length of the shortest connected route (the string-pulled grid route)."""
    threshold: float
    """The least node clearance the route keeps away from its ends (0 for ``shortest``)."""


def _roomy_thresholds(widest: float, spacing: float) -> list[float]:
    cell = spacing / np.sqrt(2.0)
    wanted = [0.8 * widest + cell, 0.65 * widest + cell, 0.5 * widest + cell,
              0.8 * widest, 0.65 * widest, 0.5 * widest]
    return [t for t in wanted if t <= widest]


def plan_route(locus: Locus, *, route: str = "roomy", mode: str = "connected",
               test: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
               frames: int = 32) -> Route:
    """The polyline of one segment (see the module docstring for ``route``).

    The smoothest of its corner-cut versions whose ``frames`` evenly spaced points pass
    ``test(u, v)`` (the exact test at their positions) is kept, as :func:`plan_path` does; a
    roomy route's versions must also stay in the cells it chose.
    """
    connected = locus.connected
    test = test or (lambda u, v: _inside(connected, np.stack([u, v], axis=1)))
    ends_ok = bool(connected[0, 0] and connected[-1, -1])
    if mode == "diagonal":
        line = np.array([[0.0, 0.0], [1.0, 1.0]])
        return Route(polyline=line, nodes=line, route_connected=False, ends_connected=ends_ok,
                     widest=widest_bottleneck(connected), shortest_length=float(np.sqrt(2.0)),
                     threshold=0.0)
    grid, bad_nodes = _grid_route(connected)
    rows, cols = connected.shape
    scale = np.array([1.0 / (cols - 1), 1.0 / (rows - 1)])
    nodes = grid[:, ::-1] * scale
    route_connected = bad_nodes == 0
    pulled = _pull_string(connected, nodes, connected.ravel()[grid[:, 0] * cols + grid[:, 1]])
    shortest_length = polyline_length(pulled)
    clearance = node_clearance(connected)
    widest = widest_bottleneck(connected, clearance)
    mask, threshold = connected, 0.0
    if route == "roomy" and route_connected and 0.0 < widest < np.inf:
        vv, uu = np.meshgrid(np.linspace(0, 1, rows), np.linspace(0, 1, cols), indexing="ij")
        near = near_ends(uu, vv)
        for level in _roomy_thresholds(widest, float(scale.max())):
            allowed = connected & ((clearance >= level) | near)
            roomy, bad = _grid_route(allowed)
            if bad:
                continue
            roomy_nodes = roomy[:, ::-1] * scale
            roomy_pulled = _pull_string(allowed, roomy_nodes, np.ones(len(roomy), dtype=bool))
            if polyline_length(roomy_pulled) <= MAX_DETOUR * shortest_length:
                mask, threshold, nodes, pulled = allowed, level, roomy_nodes, roomy_pulled
                break
    polyline, _, _ = _smoothest(connected, pulled, nodes, route_connected=route_connected,
                                frames=frames, ease=False, test=test,
                                mask=mask if threshold > 0 else None)
    return Route(polyline=polyline, nodes=nodes, route_connected=route_connected,
                 ends_connected=ends_ok, widest=widest, shortest_length=shortest_length,
                 threshold=threshold)


def route_width(connected: np.ndarray) -> float:
    """How good a locus is for a film: W of :func:`widest_bottleneck` when a connected route
    joins the ends, else minus the share of the grid's side that the least disconnected route
    spends on disconnected nodes (so fewer is better)."""
    widest = widest_bottleneck(connected)
    if widest > 0:
        return widest
    _, bad = _grid_route(connected)
    return -bad / connected.shape[0]
