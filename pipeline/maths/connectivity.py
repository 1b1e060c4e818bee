r"""Connectedness of IFS attractors by Hata's criterion, certified at a tolerance.

The attractor :math:`A` of contractions :math:`T_i(x) = C_i x + b_i`, :math:`i = 1 \dots N`, is
the unique non-empty compact set with :math:`A = \bigcup_i T_i(A)` (Hutchinson 1981).  Hata
(1985) showed that :math:`A` is connected if and only if the graph on the maps with an edge
:math:`i - j` whenever :math:`T_i(A) \cap T_j(A) \neq \emptyset` is connected.  Here two pieces
*meet* when they come within :math:`\tau = \mathrm{tolerance} \cdot D` of each other, where
:math:`D \le \mathrm{diam}(A)` is a certified lower bound on the diameter (see Diameter below).

Method
------
*Enclosing ball.*  The fixed point :math:`x_0` of :math:`T_1` lies in :math:`A`.  With
:math:`s_i = \|C_i\|_2`, the ball of radius
:math:`\rho_0 = \max_i |T_i(x_0) - x_0| / (1 - s_i)` about :math:`x_0` is mapped into itself by
every map, so it contains :math:`A`.  The balls are then re-centred on :math:`z`, the sampled
point of :math:`A` (see Diameter) nearest the middle of its bounding box: a fixed point often
sits at an extremity (a corner, a curve's end, a trunk's base), and a ball about the middle is
about half as wide.  :math:`\rho = \rho_0 + |z - x_0|` is valid, and is tightened by
:math:`\rho \leftarrow \min(\rho, \max_{|w| = d} (|T_w(z) - z| + \|C_w\|_2 \rho))`, valid again
because the cylinders of depth :math:`d` cover :math:`A`.

*Cylinders.*  For a word :math:`w = w_1 \dots w_k` and
:math:`T_w = T_{w_1} \circ \dots \circ T_{w_k} = (C_w, b_w)`, the cylinder :math:`T_w(A)`
lies in the ball of radius :math:`r_w = \|C_w\|_2 \rho` about its *center*
:math:`T_w(z)`, which is itself a point of :math:`A`, in the piece :math:`T_{w_1}(A)`.  Each
cylinder is tracked by its composite map, so :math:`\|C_w\|_2` is the exact norm of the
composite, not the product of the factors' norms: in 2-D by the closed form
:math:`\tfrac12(\sqrt{(a+d)^2 + (b-c)^2} + \sqrt{(a-d)^2 + (b+c)^2})`, in 3-D by Smith's
eigenvalue formula rounded up, otherwise by SVD.

*Support polygon (2-D).*  The support function :math:`h(y) = \max_{a \in A} y \cdot (a - z)`
satisfies :math:`h(u) = \max_i (u \cdot (T_i(z) - z) + h(C_i^T u))`.  Starting from the ball and
bounding :math:`h` between 16 directions by nonnegative combinations of the two neighbouring
ones, repeated passes give certified bounds :math:`h(u_k) \le h_k`: a polygon around :math:`A`,
far tighter than the ball for elongated or straight-edged attractors and singular maps.  The
extent of a cylinder beyond its center along a unit vector :math:`v` is then
:math:`h(C_w^T v) \le \min(\text{polygon bound}, r_w)`.

*Refinement.*  For every pair :math:`i < j` a list of candidate cylinder pairs
:math:`(u, v)`, :math:`u` starting with :math:`i` and :math:`v` with :math:`j`, is refined
round by round, starting from :math:`([i], [j])`.  With :math:`\delta` the distance between the
centers and :math:`e_u, e_v` the extents of the cylinders towards each other along the line of
centers (:math:`e \le r`):

* :math:`\delta \le \tau` **proves** the edge: two points of :math:`A`, one in each piece, lie
  within :math:`\tau`;
* :math:`\delta > \tau + e_u + e_v` **discards** the candidate: the slab between the two
  supporting lines is wider than :math:`\tau`, so no point of :math:`T_u(A)` comes within
  :math:`\tau` of :math:`T_v(A)`;
* otherwise the larger cylinder is replaced by its :math:`N` children.

A pair whose list empties has no edge.  A candidate still open when both radii are at most the
floor :math:`\phi = \tau / 20` counts as meeting.  After every round the graphs are checked: an
IFS is finished as soon as its proved edges connect it, or as soon as its proved and still
open edges cannot.  To find proofs early, each round also follows, for every pair with at least
a few open candidates, a greedy descent from the candidate with the closest centers: split the
larger side and keep the child whose center is nearest the other center, down to radius
:math:`\tau / 2`.  Its centers are points of the pieces, so a hit proves the edge; a miss is
forgotten and decides nothing.

*Vectorisation.*  Candidates of all IFS and pairs live in flat arrays (composite maps, centers,
norms) tagged by a group index (IFS, pair), so a whole grid advances round by round with a
fixed number of numpy calls; the batch is cut into chunks of at most ``_CHUNK`` IFS (fewer
when there are many maps, down to one), and when a chunk's open candidates would exceed
``_MAX_LIVE`` (memory), half of its unresolved IFS are dropped and redone in a later, smaller
chunk.  Every IFS is computed independently of the others, so the
verdicts do not depend on how a batch is composed or cut.

Error and certification
-----------------------
After :math:`k` refinements a cylinder's center is within :math:`s^k \rho` of every point of
the cylinder (:math:`s = \max_i s_i`): the centers sample :math:`A` ever more densely and the
discard test sharpens at the same rate.  A proved edge is exact: it exhibits two points of
:math:`A`, one per piece, within :math:`\tau`.  A discarded candidate is exact: the bounds
contain the cylinders.  The only approximation is the floor: a candidate kept there satisfies
:math:`\delta \le \tau + r_u + r_v \le \tau + 2\phi`, and its centers lie in :math:`A`.  So with
:math:`g_{ij} = \mathrm{dist}(T_i(A), T_j(A))` the edge is reported present whenever
:math:`g_{ij} \le \tau`, absent whenever :math:`g_{ij} > \tau (1 + 2\phi/\tau) = 1.1\,\tau`,
and either way inside the band :math:`(\tau, 1.1\,\tau]`.  Rounding (about :math:`10^{-14}
\rho` in the centers) is covered by a relative margin of :math:`10^{-9}` and an absolute one of
:math:`10^{-13} \rho` added to the discard threshold.

Two resource limits resolve a pair as *meeting* instead.  A candidate list longer than
``_MAX_CANDIDATES``: the two pieces then run alongside each other, within
:math:`\tau + e_u + e_v`, over a long stretch, and the gap is at most the smallest distance
between centers found so far.  On 64 x 64 grids of morphs between the IFS in configs/ifs
this happens to about one pair in 8000 cells, always with straight or smooth edges facing each
other at :math:`1.0` to :math:`1.4\,\tau` and radii already below :math:`\tau`.  And a pair still
open after ``_MAX_ROUNDS`` rounds, which only contraction factors very near 1 can cause.

Diameter
--------
:math:`D` is the largest width, over 16 directions in 2-D (the axes and diagonals of
:math:`\{-1, 0, 1\}^n` otherwise), of the points :math:`T_w(f_k)`, :math:`|w| = d`, where the
:math:`f_k` are the fixed points of all maps and :math:`d` keeps the count near 256.  They are
points of :math:`A`, so :math:`D \le \mathrm{diam}(A)` and every proved edge holds at
``tolerance`` times the true diameter.  Conversely
:math:`\mathrm{diam}(A) \le D / \cos(\pi/32) + 2 \max_{|w|=d} \|C_w\|_2 \rho_0` in 2-D
(:math:`\sqrt{n}\, D + \dots` otherwise).  In practice the fixed points include the extreme
points of :math:`A` (corners, curve ends), and :math:`D` is within :math:`\cos(\pi/32) \approx
0.995` of the diameter.

References
----------
.. [1] J. E. Hutchinson, "Fractals and self similarity", Indiana Univ. Math. J. 30 (1981),
       713-747.
.. [2] M. Hata, "On the structure of self-similar sets", Japan J. Appl. Math. 2 (1985),
       381-414.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["connected_batch", "is_connected", "piece_graph", "DEFAULT_TOLERANCE"]

# Pieces meet when they come within this fraction of the attractor's diameter: the default of
# every locus, path and ``inspect`` verdict (``locus.tolerance`` in a config).
DEFAULT_TOLERANCE = 1 / 200

# The floor is tau / 20, which puts the undecided band at (tau, 1.1 tau].
_FLOOR_RATIO = 1.0 / 20.0
# Candidate pairs allowed per piece pair before it is resolved as meeting.
_MAX_CANDIDATES = 8192
# Soft bound on the children alive at once in one chunk (about 250 bytes each at peak).
_MAX_LIVE = 1 << 21
# Children made at once when the candidates split (each some hundred bytes while it is tested).
_MAX_CHILDREN = 1 << 19
# IFS per chunk; larger chunks amortise numpy's per-call overhead across more work.
_CHUNK = 4096
# Directions of the support polygon around a planar attractor, and the passes that tighten it.
_SUPPORT_DIRECTIONS = 16
_SUPPORT_PASSES = 24
# Greedy proof descents: at most this many steps each, and only for pairs with at least
# _DIVE_MIN open candidates (the plain refinement is cheap for the others).
_DIVE_STEPS = 40
_DIVE_MIN = 4
# Refinement rounds before open pairs are resolved as meeting (reached only for s near 1).
_MAX_ROUNDS = 4000
# Points used for the diameter estimate, per IFS.
_DIAM_POINTS = 256
# The discard test is widened by this relative margin, and by _ROUNDING * rho, so that
# rounding never discards a pair that meets.
_MARGIN = 1e-9
_ROUNDING = 1e-13
# Absolute floor for tau, relative to the size of the coordinates: it keeps a one-point
# attractor (all maps sharing a fixed point) from being refined forever.
_TAU_MIN = 1e-12


def _spectral_norm(m: np.ndarray) -> np.ndarray:
    """Spectral norms of a stack of square matrices.

    Parameters
    ----------
    m : (..., n, n) ndarray

    Returns
    -------
    (...) ndarray
    """
    n = m.shape[-1]
    if n == 1:
        return np.abs(m[..., 0, 0])
    if n == 2:
        return _norm2(m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1])
    if n == 3:
        return _norm3([m[..., r, c] for r in range(3) for c in range(3)])
    if m.size == 0:
        return np.zeros(m.shape[:-2])
    return np.linalg.svd(m, compute_uv=False)[..., 0]


def _norm2(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Closed-form spectral norm of [[a, b], [c, d]], elementwise.

    The singular values are (p +- q) / 2 with p = |(a + d, b - c)| and q = |(a - d, b + c)|.
    """
    p = a + d
    p *= p
    t = b - c
    t *= t
    p += t
    np.sqrt(p, out=p)
    q = a - d
    q *= q
    t = b + c
    t *= t
    q += t
    np.sqrt(q, out=q)
    p += q
    p *= 0.5
    return p


def _norm3(e: list[np.ndarray]) -> np.ndarray:
    """Spectral norm of 3 x 3 matrices given row-major entries, elementwise, rounded up.

    The largest eigenvalue of the Gram matrix G = M^T M by the trigonometric formula for
    symmetric 3 x 3 matrices (Smith 1961), many times faster than batched SVD.  Its rounding
    error is at most about 2 sqrt(eps) relative (where acos is steep), so the result is
    enlarged by 1e-7 relative to stay an upper bound: radii must never come out too small.

    References
    ----------
    .. [1] O. K. Smith, "Eigenvalues of a symmetric 3 x 3 matrix", Comm. ACM 4 (1961), 168.
    """
    # Scale each matrix to entries of at most 1 so that the squares and cubes below can
    # neither overflow nor underflow.
    big = np.abs(e[0])
    for x in e[1:]:
        big = np.maximum(big, np.abs(x))
    big = np.where(big > 0, big, 1.0)
    e = [x / big for x in e]
    col = [(e[c], e[3 + c], e[6 + c]) for c in range(3)]

    def dot(i, j):
        a, b = col[i], col[j]
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    g00, g11, g22 = dot(0, 0), dot(1, 1), dot(2, 2)
    g01, g02, g12 = dot(0, 1), dot(0, 2), dot(1, 2)
    q = (g00 + g11 + g22) / 3.0
    off = g01 * g01 + g02 * g02 + g12 * g12
    d0, d1, d2 = g00 - q, g11 - q, g22 - q
    p = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0)
    safe = np.where(p > 0, p, 1.0)
    # det((G - q I) / p) / 2, clipped into acos's domain against rounding.
    det = (d0 * (d1 * d2 - g12 * g12) - g01 * (g01 * d2 - g12 * g02)
           + g02 * (g01 * g12 - d1 * g02))
    r = np.clip(det / (2.0 * safe ** 3), -1.0, 1.0)
    top = q + 2.0 * p * np.cos(np.arccos(r) / 3.0)
    return np.sqrt(np.maximum(top, 0.0)) * (big * (1.0 + 1e-7))


def _rows_norm(m: np.ndarray, n: int) -> np.ndarray:
    """Spectral norms of matrices stored row-major along axis 0.

    Parameters
    ----------
    m : (n * n, ...) ndarray

    Returns
    -------
    (...) ndarray
    """
    if n == 2:
        return _norm2(m[0], m[1], m[2], m[3])
    if n == 1:
        return np.abs(m[0])
    if n == 3:
        return _norm3(list(m))
    stacked = np.moveaxis(m.reshape((n, n) + m.shape[1:]), (0, 1), (-2, -1))
    return _spectral_norm(stacked)


def _directions(n: int) -> np.ndarray:
    """Unit directions for width estimates: 16 in the plane, axes and diagonals otherwise.

    Returns
    -------
    (K, n) ndarray
    """
    if n == 2:
        angle = np.arange(16) * (np.pi / 16)
        return np.stack([np.cos(angle), np.sin(angle)], axis=1)
    if n == 1:
        return np.ones((1, 1))
    # One of each +-pair of the nonzero vectors in {-1, 0, 1}^n.
    vectors = [v for v in itertools.product((-1.0, 0.0, 1.0), repeat=n)
               if any(v) and next(x for x in v if x) > 0]
    u = np.array(vectors)
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _connected(edges: np.ndarray, iu: np.ndarray, ju: np.ndarray, n_maps: int) -> np.ndarray:
    """Whether each graph of a batch is connected.

    Parameters
    ----------
    edges : (B, P) bool ndarray
        Edge ``p`` joins nodes ``iu[p]`` and ``ju[p]``.

    Returns
    -------
    (B,) bool ndarray
    """
    b = edges.shape[0]
    if n_maps > 62:
        adj = np.zeros((b, n_maps, n_maps), dtype=np.float32)
        adj[:, iu, ju] = edges
        adj[:, ju, iu] = edges
        reach = np.zeros((b, 1, n_maps), dtype=np.float32)
        reach[:, 0, 0] = 1.0
        for _ in range(n_maps - 1):
            reach = np.minimum(reach + reach @ adj, 1.0)
        return reach[:, 0, :].all(axis=1)
    # Neighbourhoods as bit masks: one pass over the nodes grows the reached set by a step.
    bit = np.left_shift(1, np.arange(n_maps, dtype=np.int64))
    near = np.broadcast_to(bit[:, None], (n_maps, b)).copy()
    e = edges.astype(np.int64)
    for p in range(iu.size):
        near[iu[p]] |= e[:, p] << ju[p]
        near[ju[p]] |= e[:, p] << iu[p]
    reach = np.ones(b, dtype=np.int64)
    for _ in range(n_maps - 1):
        grown = reach.copy()
        for k in range(n_maps):
            grown |= near[k] * ((reach >> k) & 1)
        reach = grown
    return reach == (1 << n_maps) - 1


def _prepare(linear: np.ndarray, translation: np.ndarray, tolerance: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Per-IFS quantities for the refinement: shifted maps, norms, rho, tau, support.

    Parameters
    ----------
    linear : (B, N, n, n) ndarray
    translation : (B, N, n) ndarray
    tolerance : float

    Returns
    -------
    shift : (B, N, n) ndarray
        ``T_i(z) - z``: the translations in coordinates centred on the base point ``z``, a
        point of the attractor near the middle of its bounding box.
    norms : (B, N) ndarray
        Spectral norms of the linear parts.
    rho : (B,) ndarray
        Radius about ``z`` of a ball containing the attractor.
    tau : (B,) ndarray
        The meeting distance.
    support : (B, K) ndarray or None
        For ``n = 2``, bounds on the support function of ``A - z``; see `_support_bounds`.
    """
    bsz, n_maps, n, _ = linear.shape
    eye = np.eye(n)
    x0 = np.linalg.solve(eye - linear[:, 0], translation[:, 0][..., None])[..., 0]
    shift = (linear @ x0[:, None, :, None])[..., 0] + translation - x0[:, None, :]
    norms = _spectral_norm(linear)
    rho = np.max(np.linalg.norm(shift, axis=-1) / (1.0 - norms), axis=1)
    scale = rho + np.linalg.norm(x0, axis=-1)

    # Fixed points of every map, shifted: T_k(f) = f  <=>  (I - C_k)(f - x0) = T_k(x0) - x0.
    fixed = np.linalg.solve(eye - linear, shift[..., None])[..., 0]

    # All words of depth d, as (C_w, T_w(x0) - x0) in shifted coordinates.
    depth = 1
    while n_maps ** (depth + 2) <= _DIAM_POINTS:
        depth += 1
    wc = linear
    wt = shift
    for _ in range(depth - 1):
        # (C_w, t_w) o (C_m, t_m) = (C_w C_m, C_w t_m + t_w), summed by hand over the inner
        # index: broadcasting elementwise products beats batched matmul on 2 x 2 blocks.
        a = wc[:, :, None]                       # (B, w, 1, n, n)
        wt = (sum(a[..., k] * shift[:, None, :, None, k] for k in range(n))
              + wt[:, :, None, :]).reshape(bsz, -1, n)
        wc = sum(a[..., :, k, None] * linear[:, None, :, None, k, :]
                 for k in range(n)).reshape(bsz, -1, n, n)
    wnorm = _spectral_norm(wc)

    # points[b, r, (w, m)] = (T_w(f_m) - x0)_r, coordinates first for contiguous reductions.
    points = np.stack([
        (sum(wc[:, :, None, r, k] * fixed[:, None, :, k] for k in range(n))
         + wt[:, :, None, r]).reshape(bsz, -1) for r in range(n)], axis=1)
    proj = _directions(n) @ points
    diam = np.max(proj.max(axis=2) - proj.min(axis=2), axis=1)
    tau = np.maximum(tolerance * diam, _TAU_MIN * scale)

    # Re-centre on z, the sampled point of A nearest the middle of the bounding box: balls
    # about z are about half as wide as balls about a fixed point, which often sits at an
    # extremity (a corner, a curve's end, a trunk's base).
    middle = 0.5 * (points.max(axis=2) + points.min(axis=2))
    pick = np.argmin(np.sum((points - middle[:, :, None]) ** 2, axis=1), axis=1)
    z = points[np.arange(bsz), :, pick]  # z - x0
    shift = shift + (linear @ z[:, None, :, None])[..., 0] - z[:, None, :]
    rho = np.minimum(rho + np.linalg.norm(z, axis=-1),
                     np.max(np.linalg.norm(shift, axis=-1) / (1.0 - norms), axis=1))
    # The depth-d cylinders cover A, so each pass is a valid bound given the previous one.
    wdist = np.linalg.norm(wt + (wc @ z[:, None, :, None])[..., 0] - z[:, None, :], axis=-1)
    for _ in range(6):
        rho = np.minimum(rho, np.max(wdist + wnorm * rho[:, None], axis=1))
    support = None
    if n == 2 and _SUPPORT_DIRECTIONS:
        support = _support_bounds(linear, shift, rho)
        # The polygon lies within max_k h_k / cos(pi / K) of z.
        rho = np.minimum(rho, support.max(axis=1) / np.cos(np.pi / _SUPPORT_DIRECTIONS))
    return shift, norms, rho, tau, support


def _children(side: np.ndarray, maps: np.ndarray, ifs: np.ndarray, n: int) -> np.ndarray:
    """Compose each cylinder of ``side`` with every map of its IFS.

    Parameters
    ----------
    side : (n * n + n + 1, m) ndarray
        Row-major ``C_w``, the center ``T_w(z) - z`` and ``|C_w|_2`` of m cylinders.
    maps : (n * n + n, B, N) ndarray
        Row-major ``C_k`` and ``T_k(z) - z`` of every map of every IFS.
    ifs : (m,) int ndarray
        The IFS of each cylinder.

    Returns
    -------
    (n * n + n + 1, m, N) ndarray
        The cylinders ``w k`` in the same layout.
    """
    nn = n * n
    child = np.take(maps, ifs, axis=1)  # (nn + n, m, N), rows contiguous
    m, n_maps = child.shape[1:]
    new = np.empty((nn + n + 1, m, n_maps))
    tmp = np.empty((m, n_maps))
    a = side[:, :, None]
    for r in range(n):
        for c in range(n):
            out = new[r * n + c]
            np.multiply(a[r * n], child[c], out=out)
            for k in range(1, n):
                np.multiply(a[r * n + k], child[k * n + c], out=tmp)
                out += tmp
        out = new[nn + r]
        np.multiply(a[r * n], child[nn], out=out)
        for k in range(1, n):
            np.multiply(a[r * n + k], child[nn + k], out=tmp)
            out += tmp
        out += a[nn + r]
    new[-1] = _rows_norm(new[:nn], n)
    return new


def _sector(y1: np.ndarray, y2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Write vectors as nonnegative combinations of the two neighbouring support directions.

    Parameters
    ----------
    y1, y2 : (...) ndarray
        Components of the vectors ``y``.

    Returns
    -------
    k : (...) int ndarray
        Sector index: ``y`` lies between ``u_k`` and ``u_{k+1}`` (indices mod K), where
        ``u_k = (cos 2 pi k / K, sin 2 pi k / K)`` and ``K = _SUPPORT_DIRECTIONS``.
    alpha, beta : (...) ndarray
        Nonnegative weights with ``y = alpha u_k + beta u_{k+1}``.
    """
    n_dir = _SUPPORT_DIRECTIONS
    step = 2.0 * np.pi / n_dir
    pos = np.arctan2(y2, y1) * (1.0 / step)
    k = np.floor(pos).astype(np.intp)
    k %= n_dir
    angle = np.arange(n_dir + 1) * step
    cos, sin = np.cos(angle), np.sin(angle)
    # Cramer's rule with the unit vectors u_k, u_{k+1}, whose cross product is sin(step).
    c0, s0, c1, s1 = cos[k], sin[k], cos[k + 1], sin[k + 1]
    scale = 1.0 / np.sin(step)
    alpha = (y1 * s1 - y2 * c1) * scale
    beta = (y2 * c0 - y1 * s0) * scale
    # Rounding at a sector edge can leave -1e-17; a negative weight would not be a valid bound.
    np.maximum(alpha, 0.0, out=alpha)
    np.maximum(beta, 0.0, out=beta)
    return k, alpha, beta


def _support_bounds(linear: np.ndarray, shift: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Upper bounds on the support function of the attractor, in K directions (n = 2).

    With coordinates centred on z, ``h(y) = max_{a in A} y . (a - z)`` satisfies
    ``h(u) = max_i (u . (T_i(z) - z) + h(C_i^T u))`` because A is the union of its pieces.
    Starting from the ball (``h <= rho |y|``) and bounding ``h`` between directions by
    nonnegative combinations of neighbouring ones, every pass of this identity gives valid
    bounds again; the result describes a polygon around A, much tighter than the ball for
    elongated or straight-edged attractors.

    Parameters
    ----------
    linear : (B, N, 2, 2) ndarray
    shift : (B, N, 2) ndarray
        ``T_i(z) - z``.
    rho : (B,) ndarray

    Returns
    -------
    (B, K) ndarray
        Bounds on ``h(u_k)``, ``u_k = (cos 2 pi k / K, sin 2 pi k / K)``.
    """
    bsz = linear.shape[0]
    n_dir = _SUPPORT_DIRECTIONS
    angle = np.arange(n_dir) * (2.0 * np.pi / n_dir)
    u1, u2 = np.cos(angle), np.sin(angle)
    # y = C_i^T u_k, (B, N, K); base = u_k . (T_i(z) - z).
    y1 = linear[:, :, 0, 0, None] * u1 + linear[:, :, 1, 0, None] * u2
    y2 = linear[:, :, 0, 1, None] * u1 + linear[:, :, 1, 1, None] * u2
    base = shift[:, :, 0, None] * u1 + shift[:, :, 1, None] * u2
    k, alpha, beta = _sector(y1, y2)
    ball = base + np.sqrt(y1 * y1 + y2 * y2) * rho[:, None, None]
    rows = np.arange(bsz)[:, None, None] * n_dir
    k0 = rows + k
    k1 = rows + (k + 1) % n_dir
    h = np.repeat(rho[:, None], n_dir, axis=1)
    for _ in range(_SUPPORT_PASSES):
        flat = h.reshape(-1)
        new = np.minimum(base + alpha * flat[k0] + beta * flat[k1], ball).max(axis=1)
        h = np.minimum(h, new)
    return h


def _solve_chunk(linear: np.ndarray, translation: np.ndarray, tolerance: float,
                 full: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the refinement for one chunk of IFS.

    Parameters
    ----------
    linear : (B, N, n, n) ndarray
    translation : (B, N, n) ndarray
    tolerance : float
    full : bool
        Decide every pair (for `piece_graph`) instead of stopping each IFS at its verdict.

    Returns
    -------
    verdict : (B,) bool ndarray
    edges : (B, P) bool ndarray
        Meeting pairs ``(iu[p], ju[p])``; final only when ``full`` (otherwise only the edges that
        were needed to reach the verdict are certain).
    evicted : (B,) bool ndarray
        IFS dropped to keep memory bounded; their verdicts are meaningless and must be redone.
    """
    bsz, n_maps, n, _ = linear.shape
    iu, ju = np.triu_indices(n_maps, 1)
    n_pairs = iu.size
    n_groups = bsz * n_pairs
    cap = _MAX_CANDIDATES

    shift, norms, rho, tau, support = _prepare(linear, translation, tolerance)
    if support is not None:
        support = support.reshape(-1)
    floor = tau * _FLOOR_RATIO
    nn = n * n
    rows = nn + n + 1  # row-major C, then the center, then the norm of C
    # Per IFS and map, the coefficients a child needs, laid out (nn + n, B, N) so that a
    # gather by IFS yields contiguous rows.
    maps = np.concatenate([linear.reshape(bsz, n_maps, nn), shift], axis=2).transpose(2, 0, 1)
    maps = np.ascontiguousarray(maps)

    group_ifs = np.repeat(np.arange(bsz), n_pairs)
    # Candidate state: side a, side b, and the group (IFS, pair) it belongs to.
    side = np.concatenate([maps, norms[None]], axis=0)  # (rows, B, N)
    sa = side[:, :, iu].reshape(rows, -1)
    sb = side[:, :, ju].reshape(rows, -1)
    group = np.arange(n_groups)

    meet = np.zeros(n_groups, dtype=bool)       # proved, or resolved as meeting
    resolved = np.zeros(bsz, dtype=bool)
    verdict = np.zeros(bsz, dtype=bool)
    evicted = np.zeros(bsz, dtype=bool)

    def center_distance(sa, sb):
        diff = sa[nn:nn + n] - sb[nn:nn + n]
        return np.sqrt(np.einsum("k...,k...->...", diff, diff))

    def extent(y1, y2, ifs, ball):
        """Bound on h_A(y) from the support polygon, never above the ball's ``|y| rho``."""
        k, alpha, beta = _sector(y1, y2)
        row = ifs * _SUPPORT_DIRECTIONS
        k1 = k + 1
        k1[k1 == _SUPPORT_DIRECTIONS] = 0
        h = alpha * support[row + k] + beta * support[row + k1]
        return np.minimum(h, ball, out=h)

    def test(sa, sb, group):
        """Prove, discard, or stop at the floor; returns the mask of pairs left open.

        ``sa`` may hold several cylinders per pair along a last axis, ``sb`` one per pair.
        """
        ifs = group_ifs[group]
        if sa.ndim == 3:
            sb = sb[:, :, None]
            ifs = ifs[:, None]
            group = group[:, None]
        dist = center_distance(sa, sb)
        t = tau[ifs]
        proved = dist <= t
        if proved.any():
            meet[np.broadcast_to(group, proved.shape)[proved]] = True
        rc = rho[ifs]
        ra = sa[-1] * rc
        rb = sb[-1] * rc
        if support is None:
            reach = ra + rb
        else:
            # Extents of the two cylinders towards each other along the line of centers:
            # h_A(C_a^T v) and h_A(-C_b^T v), v the unit vector from a's center to b's.
            inv = 1.0 / np.maximum(dist, 1e-300)
            v1 = (sb[4] - sa[4]) * inv
            v2 = (sb[5] - sa[5]) * inv
            reach = extent(sa[0] * v1 + sa[2] * v2, sa[1] * v1 + sa[3] * v2, ifs, ra)
            reach += extent(-(sb[0] * v1 + sb[2] * v2), -(sb[1] * v1 + sb[3] * v2), ifs, rb)
        keep = dist <= t + reach * (1.0 + _MARGIN) + (_MARGIN * t + _ROUNDING * rc)
        keep &= ~meet[group]
        at_floor = keep & (np.maximum(ra, rb) <= floor[ifs])
        if at_floor.any():
            meet[np.broadcast_to(group, at_floor.shape)[at_floor]] = True
            keep &= ~meet[group]
        return keep, dist

    def dive(sa, sb, group, dist):
        """Greedy descent from each group's closest pair, looking for a proof only.

        Follows the child whose center is nearest the other side's center, splitting the
        larger side, until both radii are below tau.  Every center is a point of its piece,
        so a hit proves the edge; a miss proves nothing and is simply forgotten.
        """
        busy = np.bincount(group, minlength=n_groups) >= _DIVE_MIN
        best = np.full(n_groups, np.inf)
        np.minimum.at(best, group, dist)
        pick = np.nonzero((dist <= best[group]) & busy[group])[0]
        pick = pick[np.unique(group[pick], return_index=True)[1]]
        da, db, dg = sa[:, pick], sb[:, pick], group[pick]
        for _ in range(_DIVE_STEPS):
            ifs = group_ifs[dg]
            rc = rho[ifs]
            big = np.maximum(da[-1], db[-1]) * rc > tau[ifs] * 0.5
            if not big.all():
                da, db, dg = da[:, big], db[:, big], dg[big]
                ifs, rc = ifs[big], rc[big]
            if dg.size == 0:
                break
            swap = da[-1] < db[-1]
            new = _children(np.where(swap, db, da), maps, ifs, n)
            other = np.where(swap, da, db)
            d = center_distance(new, other[:, :, None])
            k = np.argmin(d, axis=1)
            m = np.arange(dg.size)
            hit = d[m, k] <= tau[ifs]
            if hit.any():
                meet[dg[hit]] = True
            da, db = new[:, m, k], other
            keep = ~meet[dg]
            da, db, dg = da[:, keep], db[:, keep], dg[keep]

    keep, dist = test(sa, sb, group)
    group, sa, sb, dist = group[keep], sa[:, keep], sb[:, keep], dist[keep]

    for _ in range(_MAX_ROUNDS):
        if group.size:
            dive(sa, sb, group, dist)
        count = np.bincount(group, minlength=n_groups)
        over = count > cap
        if over.any():
            meet |= over
            count[over] = 0
        if not full:
            todo = np.flatnonzero(~resolved)
            yes = meet.reshape(bsz, n_pairs)[todo]
            maybe = yes | (count > 0).reshape(bsz, n_pairs)[todo]
            linked = _connected(yes, iu, ju, n_maps)
            done = linked | ~_connected(maybe, iu, ju, n_maps)
            verdict[todo[done]] = linked[done]
            resolved[todo[done]] = True
        alive = ~meet[group] & ~resolved[group_ifs[group]]
        if not alive.all():
            group, sa, sb = group[alive], sa[:, alive], sb[:, alive]
        if group.size == 0:
            break

        m = group.size
        if m * n_maps > _MAX_LIVE:
            ifs = group_ifs[group]
            busy = np.unique(ifs)
            if busy.size > 1:
                drop = np.zeros(bsz, dtype=bool)
                drop[busy[busy.size // 2:]] = True
                evicted |= drop
                resolved |= drop
                alive = ~drop[ifs]
                group, sa, sb = group[alive], sa[:, alive], sb[:, alive]
                m = group.size

        # Split the larger cylinder; the pair is symmetric, so swap it into side a first.
        swap = sa[-1] < sb[-1]
        if swap.any():
            tmp = sa[:, swap]
            sa[:, swap] = sb[:, swap]
            sb[:, swap] = tmp
        # In slices of candidates with at most _MAX_CHILDREN children: one IFS of many maps
        # can hold more open pairs than memory allows on its own.  A slice sees the proofs of
        # the slices before it, not after; what it keeps of a pair proved later is dropped in
        # the next round, so the verdicts do not depend on the slicing.
        step = max(1, _MAX_CHILDREN // n_maps)
        parts = []
        for lo in range(0, m, step):
            part = slice(lo, lo + step)
            new = _children(sa[:, part], maps, group_ifs[group[part]], n)
            keep, d = test(new, sb[:, part], group[part])
            # Gather the survivors only, rather than repeating side b for every child first.
            flat = np.flatnonzero(keep)
            parent = flat // n_maps + lo
            parts.append((new.reshape(rows, -1)[:, flat], parent, d.reshape(-1)[flat]))
        if len(parts) == 1:
            (sa, parent, dist), = parts
        else:
            sa = np.concatenate([p[0] for p in parts], axis=1)
            parent = np.concatenate([p[1] for p in parts])
            dist = np.concatenate([p[2] for p in parts])
        sb = sb[:, parent]
        group = group[parent]
    else:
        # Still open after _MAX_ROUNDS: resolved as meeting (documented in the module).
        meet[group] = True

    edges = meet.reshape(bsz, n_pairs)
    rest = ~resolved
    if rest.any():
        verdict[rest] = _connected(edges[rest], iu, ju, n_maps)
    return verdict, edges, evicted


def _run(linear: np.ndarray, translation: np.ndarray, tolerance: float,
         full: bool) -> tuple[np.ndarray, np.ndarray]:
    """Validate, chunk the batch, and redo evicted IFS in smaller chunks.

    Parameters
    ----------
    linear : (B, N, n, n) array_like
    translation : (B, N, n) array_like
    tolerance : float
    full : bool
        Decide every pair, as `piece_graph` needs.

    Returns
    -------
    verdict : (B,) bool ndarray
    edges : (B, P) bool ndarray
    """
    linear = np.asarray(linear, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    if linear.ndim != 4 or linear.shape[-1] != linear.shape[-2]:
        raise ValueError(f"linear must have shape (B, N, n, n), got {linear.shape}")
    bsz, n_maps, n, _ = linear.shape
    if translation.shape != (bsz, n_maps, n):
        raise ValueError(f"translation must have shape {(bsz, n_maps, n)}, got "
                         f"{translation.shape}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be positive and finite, got {tolerance}")
    if n_maps < 1 or n < 1:
        raise ValueError(f"need at least one map in at least one dimension, got {linear.shape}")
    if not (np.isfinite(linear).all() and np.isfinite(translation).all()):
        raise ValueError("coefficients must be finite")
    if bsz and not (_spectral_norm(linear) < 1.0).all():
        # The enclosing ball, and with it every bound here, needs s_i < 1.
        raise ValueError("every linear part must be a contraction (spectral norm < 1)")
    n_pairs = n_maps * (n_maps - 1) // 2
    verdict = np.ones(bsz, dtype=bool)
    edges = np.zeros((bsz, n_pairs), dtype=bool)
    if n_maps == 1 or bsz == 0:
        return verdict, edges

    # Each IFS starts with one candidate per pair of maps, and the first split gives each
    # candidate n_maps children: fewer IFS a chunk when there are many maps, so that the first
    # round's children fit within _MAX_LIVE where one IFS's can (from about 160 maps even one
    # IFS's exceed it, and the _MAX_CHILDREN slices bound the memory).  Sized by candidates
    # alone, a chunk of a 255-map grid started 255 times over the bound and spent its first
    # rounds evicting: twice the time and three times the memory.
    chunk = max(1, min(_CHUNK, _MAX_LIVE // (n_pairs * n_maps)))
    queue = [np.arange(start, min(start + chunk, bsz)) for start in range(0, bsz, chunk)]
    while queue:
        index = queue.pop()
        v, e, ev = _solve_chunk(linear[index], translation[index], float(tolerance), full)
        ok = ~ev
        verdict[index[ok]] = v[ok]
        edges[index[ok]] = e[ok]
        if ev.any():
            queue.append(index[ev])
    return verdict, edges


def connected_batch(linear: np.ndarray, translation: np.ndarray, *,
                    tolerance: float = DEFAULT_TOLERANCE) -> np.ndarray:
    r"""Decide, for a batch of affine IFS, whether each attractor is connected.

    Parameters
    ----------
    linear : (B, N, n, n) array_like
        Linear parts :math:`C_i`; each must be a contraction (spectral norm < 1).  Singular and
        orientation-reversing maps are fine.
    translation : (B, N, n) array_like
        Translations :math:`b_i`, so that :math:`T_i(x) = C_i x + b_i`.
    tolerance : float, optional
        Pieces :math:`i` and :math:`j` meet when they come within ``tolerance`` times the
        attractor's diameter.  Must be positive.

    Returns
    -------
    (B,) bool ndarray
        True where the graph of meeting pieces is connected (Hata's criterion).

    Notes
    -----
    The verdict is exact for every pair of pieces whose gap :math:`g` is at most :math:`\tau`
    (they meet) or more than :math:`1.1\tau` (they do not), :math:`\tau = \mathrm{tolerance}
    \cdot D`, :math:`D \le \mathrm{diam}(A)` a certified lower bound; gaps in
    :math:`(\tau, 1.1\tau]` can go either way.  See the module docstring for the method, the
    diameter bound and the resource limits.  The IFS are processed together, round by round;
    a single-map IFS is connected.

    References
    ----------
    .. [1] J. E. Hutchinson, "Fractals and self similarity", Indiana Univ. Math. J. 30 (1981),
           713-747.
    .. [2] M. Hata, "On the structure of self-similar sets", Japan J. Appl. Math. 2 (1985),
           381-414.
    """
    return _run(linear, translation, tolerance, full=False)[0]


def is_connected(linear: np.ndarray, translation: np.ndarray, *,
                 tolerance: float = DEFAULT_TOLERANCE) -> bool:
    """Decide whether the attractor of one affine IFS is connected.

    Parameters
    ----------
    linear : (N, n, n) array_like
    translation : (N, n) array_like
    tolerance : float, optional
        Relative to the attractor's diameter; see `connected_batch`.

    Returns
    -------
    bool

    See Also
    --------
    connected_batch : the same test for many IFS at once.

    Examples
    --------
    The three corner maps r x + (1 - r) p_i of a triangle are connected iff r >= 1/2:

    >>> corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    >>> def corner_maps(r):
    ...     return np.stack([r * np.eye(2)] * 3), (1 - r) * corners
    >>> is_connected(*corner_maps(0.5)), is_connected(*corner_maps(0.4))
    (True, False)
    """
    linear = np.asarray(linear, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    return bool(connected_batch(linear[None], translation[None], tolerance=tolerance)[0])


def piece_graph(linear: np.ndarray, translation: np.ndarray, *,
                tolerance: float = DEFAULT_TOLERANCE) -> np.ndarray:
    """Which pieces of one attractor meet: the graph of Hata's criterion.

    Parameters
    ----------
    linear : (N, n, n) array_like
    translation : (N, n) array_like
    tolerance : float, optional
        Relative to the attractor's diameter; see `connected_batch`.

    Returns
    -------
    (N, N) bool ndarray
        Symmetric; entry ``[i, j]`` is True when pieces ``i`` and ``j`` come within
        ``tolerance`` times the diameter (with the band of `connected_batch`).  The diagonal is
        False.

    Notes
    -----
    Unlike `connected_batch`, every pair is decided, none skipped once the verdict is known,
    so this is slower.
    """
    linear = np.asarray(linear, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    n_maps = linear.shape[0]
    edges = _run(linear[None], translation[None], tolerance, full=True)[1][0]
    iu, ju = np.triu_indices(n_maps, 1)
    adj = np.zeros((n_maps, n_maps), dtype=bool)
    adj[iu, ju] = edges
    adj[ju, iu] = edges
    return adj
