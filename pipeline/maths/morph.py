"""The two-parameter family T(u, v) joining two IFS by polar decomposition (eqs. 9-10).

    T_i(u, v) x = R(u) S_i(u) x + (1 - v) B_i^0 + v B_i^1

u moves the linear parts, v the translations; T(0, 0) is the initial IFS and T(1, 1) the final.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ifs import IFS, chaos_game
from .polar import polar

__all__ = ["MorphFamily", "build_morph", "match_maps", "map_cost"]

# Floats of pairwise differences that map_cost holds at once (32 MB).
_COST_BLOCK = 1 << 22


@dataclass(frozen=True, eq=False)
class MorphFamily:
    """T_i(u, v) for i = 0..N-1, ready to evaluate on grids.

    Attributes
    ----------
    rotation0 : (N, n, n) ndarray
        R_i(0), a rotation (det +1).
    generator : (N, n, n) ndarray
        Skew-symmetric L_i with R_i(u) = R_i(0) expm(u L_i); in 2-D, L_i = [[0, -dθ], [dθ, 0]].
    stretch0, stretch1 : (N, n, n) ndarray
        S_i at u = 0 and u = 1, blended linearly.
    translation0, translation1 : (N, n) ndarray
        B_i at v = 0 and v = 1, blended linearly.
    weights0, weights1 : (N,) ndarray
        Chaos-game weights at the two ends, blended with u.
    orientation_flip : (N,) bool ndarray
        Maps whose two ends have opposite orientation (det changes sign once along u).
    initial_index, final_index : (N,) int ndarray
        Which map of the initial / final IFS each map of the family comes from.
    """

    name: str
    rotation0: np.ndarray
    generator: np.ndarray
    stretch0: np.ndarray
    stretch1: np.ndarray
    translation0: np.ndarray
    translation1: np.ndarray
    weights0: np.ndarray
    weights1: np.ndarray
    orientation_flip: np.ndarray
    initial_index: np.ndarray
    final_index: np.ndarray

    @property
    def n_maps(self) -> int:
        return self.rotation0.shape[0]

    @property
    def dimension(self) -> int:
        return self.rotation0.shape[1]

    def rotation(self, u: np.ndarray) -> np.ndarray:
        """R_i(u) for u of shape (K,): (K, N, n, n)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        if self.dimension == 2:
            angle = u[:, None] * self.generator[None, :, 1, 0]  # dθ_i u
            cos, sin = np.cos(angle), np.sin(angle)
            step = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], -2)
        else:
            from scipy.linalg import expm  # imported where used: commands start faster
            # One batched call: the same matrices as one expm per (u, map), three times as
            # fast (the pacing of a 3-D film asks for thousands).
            step = expm(u[:, None, None, None] * self.generator[None])
        return self.rotation0[None] @ step

    def linear(self, u: np.ndarray) -> np.ndarray:
        """The linear parts C_i(u) = R_i(u) S_i(u) for u of shape (K,): (K, N, n, n)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        t = u[:, None, None, None]
        # eq. (10): u moves the linear part, the rotation by its angle, the stretch linearly.
        stretch = (1.0 - t) * self.stretch0[None] + t * self.stretch1[None]
        return self.rotation(u) @ stretch

    def translation(self, v: np.ndarray) -> np.ndarray:
        """The translations B_i(v) for v of shape (K,): (K, N, n)."""
        v = np.atleast_1d(np.asarray(v, dtype=float))
        t = v[:, None, None]
        # eq. (10): v moves the translation.
        return (1.0 - t) * self.translation0[None] + t * self.translation1[None]

    def weights(self, u: float) -> np.ndarray:
        w = (1.0 - u) * self.weights0 + u * self.weights1
        return w / w.sum()

    def at(self, u: float, v: float, *, name: str | None = None) -> IFS:
        """The IFS T(u, v)."""
        return IFS(name=name or f"{self.name}-u{u:.4f}-v{v:.4f}",
                   linear=self.linear([u])[0], translation=self.translation([v])[0],
                   weights=self.weights(u),
                   source=f"morph {self.name} at u={float(u)!r}, v={float(v)!r}")


def map_cost(initial: IFS, final: IFS, *, n_samples: int = 512) -> np.ndarray:
    """Cost of pairing initial map i with final map j: (N0, N1).

    The mean squared distance between T^0_i(p) and T^1_j(p) over sample points p of both
    attractors (seeded), i.e. how far the pieces would have to travel and deform.  It is
    zero exactly when the two maps agree on the attractors.  The samples come from a fixed
    seed, so the pairing is a property of the two IFS alone.
    """
    rng = np.random.default_rng(0)
    samples = np.concatenate([chaos_game(initial, n_samples, rng=rng)[0],
                              chaos_game(final, n_samples, rng=rng)[0]])
    image0 = np.einsum("inm,pm->ipn", initial.linear, samples) + initial.translation[:, None]
    image1 = np.einsum("jnm,pm->jpn", final.linear, samples) + final.translation[:, None]
    # Rows of initial maps a block at a time, so that memory stays near _COST_BLOCK floats
    # however many maps there are (the whole (N0, N1, P, n) difference is gigabytes at 255).
    cost = np.empty((len(image0), len(image1)))
    block = max(1, _COST_BLOCK // max(1, image1.size))
    for start in range(0, len(image0), block):
        diff = image0[start:start + block, None] - image1[None]
        cost[start:start + block] = np.mean(np.sum(diff * diff, axis=-1), axis=-1)
    return cost


def match_maps(initial: IFS, final: IFS,
               correspondence: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pair the maps of two IFS, padding the smaller one with copies of its own maps.

    Duplicating a map leaves an attractor unchanged (A = U T_i(A)), so both IFS can be given
    N = max(N0, N1) maps.  Returns index arrays (N,) into the initial and final maps.

    ``correspondence[k] = j`` sends initial map k to final map j.  Without it the pairing
    minimises :func:`map_cost`: a rectangular assignment matches min(N0, N1) distinct pairs,
    then each map left over on the larger side is paired with its cheapest partner.
    """
    n0, n1 = initial.n_maps, final.n_maps
    if correspondence is not None:
        pairs = [(k, j) for k, j in enumerate(correspondence)]
        used_final = {j for _, j in pairs}
        if n1 > n0:
            cost = map_cost(initial, final)
            for j in range(n1):
                if j not in used_final:
                    pairs.append((int(np.argmin(cost[:, j])), j))
    else:
        from .scipy_compiled import linear_sum_assignment
        cost = map_cost(initial, final)
        rows, cols = linear_sum_assignment(cost)
        pairs = list(zip(rows.tolist(), cols.tolist()))
        if n0 > n1:
            pairs += [(i, int(np.argmin(cost[i]))) for i in range(n0) if i not in set(rows)]
        elif n1 > n0:
            pairs += [(int(np.argmin(cost[:, j])), j) for j in range(n1) if j not in set(cols)]
    pairs.sort()
    return (np.array([i for i, _ in pairs], dtype=int), np.array([j for _, j in pairs], dtype=int))


def _split_weights(ifs: IFS, index: np.ndarray) -> np.ndarray:
    """Weights of the padded IFS: a map used k times gives each copy 1/k of its weight."""
    counts = np.bincount(index, minlength=ifs.n_maps)
    return ifs.weights[index] / counts[index]


def _reflection_of_null_direction(H: np.ndarray) -> np.ndarray:
    """I - 2 e e^T for e the eigenvector of H's smallest eigenvalue."""
    _, vectors = np.linalg.eigh(H)
    e = vectors[:, 0]
    return np.eye(H.shape[0]) - 2.0 * np.outer(e, e)


def _rotation_generator(R0: np.ndarray, R1: np.ndarray, extra_turns: int) -> np.ndarray:
    """Skew L with R0 expm(L) = R1, along the shorter arc (plus whole turns in 2-D)."""
    if R0.shape[0] == 2:
        delta = np.arctan2(R1[1, 0], R1[0, 0]) - np.arctan2(R0[1, 0], R0[0, 0])
        # The shorter way round: wrap into (-pi, pi].
        delta = np.pi - np.mod(np.pi - delta, 2.0 * np.pi)
        delta += 2.0 * np.pi * extra_turns
        return np.array([[0.0, -delta], [delta, 0.0]])
    # The principal logarithm is the geodesic: rotation angle at most pi.
    from scipy.linalg import logm
    L = np.real(logm(R0.T @ R1))
    return 0.5 * (L - L.T)


def build_morph(initial: IFS, final: IFS, *, correspondence: list[int] | None = None,
                extra_turns: int = 0, name: str = "morph") -> MorphFamily:
    """Join two IFS of the same dimension by the polar-decomposition family (eq. 10).

    Notes
    -----
    Each linear part is written C = R S with R a rotation and S interpolated linearly; the
    rotation angle goes along the shorter arc (``extra_turns`` adds whole turns in 2-D).

    - Both ends with det > 0: C = U H is the polar decomposition, R = U, S = H.  H(u) is a
      convex combination of positive definite matrices, so by Minkowski's determinant
      inequality |det C(u)| >= min(|det C(0)|, |det C(1)|): no intermediate map is singular.
    - Both ends with det < 0: U = R F with one fixed reflection F = diag(1, .., 1, -1), so
      S = F H; the same bound holds.
    - One end singular (a trunk of zero width): its polar factor is not unique, and the one
      whose orientation matches the other end is used, so the map is treated as same-oriented.
    - Opposite orientations (det C(0) > 0 > det C(1), or the reverse): no path avoids a
      singular map.  The det < 0 end is written C = U H = (U F_e)(F_e H) with F_e = I - 2 e e^T
      reflecting H's least-stretched direction e, so R = U F_e is a rotation and
      S = F_e H = H - 2 lambda_min e e^T is symmetric with one negative eigenvalue.  S(u) is
      then a positive definite matrix plus a rank-one negative term whose weight grows
      monotonically in u, so det C(u) changes sign exactly once, and the map collapses onto a
      line only at that one u (listed in ``orientation_flip``).

    Maps are paired by :func:`match_maps`; the ends are reproduced to rounding error.

    Examples
    --------
    T(0, 0) is the initial IFS and T(1, 1) the final one (up to the order of the maps):

    >>> from pipeline.maths.ifs import default_weights
    >>> def ifs(name, linear, translation):
    ...     linear = np.asarray(linear, dtype=float)
    ...     return IFS(name, linear, np.asarray(translation, dtype=float),
    ...                default_weights(linear))
    >>> a = ifs("a", [[[0.5, 0], [0, 0.5]]] * 2, [[0, 0], [0.5, 0]])
    >>> b = ifs("b", [[[0, -0.6], [0.6, 0]], [[0.4, 0], [0, -0.4]]], [[0.1, 0], [0, 0.3]])
    >>> family = build_morph(a, b)
    >>> bool(np.allclose(family.at(0, 0).linear, a.linear[family.initial_index]))
    True
    >>> bool(np.allclose(family.at(1, 1).linear, b.linear[family.final_index]))
    True
    """
    if initial.dimension != final.dimension:
        raise ValueError(f"IFS dimensions differ: {initial.dimension} and {final.dimension}")
    index0, index1 = match_maps(initial, final, correspondence)
    n = initial.dimension
    reflect = np.eye(n)
    reflect[-1, -1] = -1.0
    M0, M1 = initial.linear[index0], final.linear[index1]
    U0, H0 = polar(M0)
    U1, H1 = polar(M1)
    det0, det1 = np.linalg.det(M0), np.linalg.det(M1)
    scale = np.maximum(np.abs(M0).max(axis=(1, 2)), np.abs(M1).max(axis=(1, 2)))
    singular0 = np.abs(det0) <= 1e-12 * np.maximum(scale, 1e-300) ** n
    singular1 = np.abs(det1) <= 1e-12 * np.maximum(scale, 1e-300) ** n
    # An exactly singular end takes the orientation of the other end (both factors are valid).
    negative0 = np.where(singular0, (det1 < 0) & ~singular1, det0 < 0)
    negative1 = np.where(singular1, negative0, det1 < 0)
    rotation0, rotation1 = [], []
    stretch0, stretch1 = [], []
    for k in range(len(index0)):
        u0, h0, u1, h1 = U0[k], H0[k], U1[k], H1[k]
        if singular0[k] and (np.linalg.det(u0) < 0) != negative0[k]:
            u0 = u0 @ _reflection_of_null_direction(h0)
        if singular1[k] and (np.linalg.det(u1) < 0) != negative1[k]:
            u1 = u1 @ _reflection_of_null_direction(h1)
        if negative0[k] == negative1[k]:
            f = reflect if negative0[k] else np.eye(n)
            r0, s0, r1, s1 = u0 @ f, f @ h0, u1 @ f, f @ h1
        elif negative1[k]:
            f = _reflection_of_null_direction(h1)
            r0, s0, r1, s1 = u0, h0, u1 @ f, f @ h1
        else:
            f = _reflection_of_null_direction(h0)
            r0, s0, r1, s1 = u0 @ f, f @ h0, u1, h1
        rotation0.append(r0)
        rotation1.append(r1)
        stretch0.append(s0)
        stretch1.append(s1)
    rotation0 = np.array(rotation0)
    generator = np.array([_rotation_generator(r0, r1, extra_turns)
                          for r0, r1 in zip(rotation0, rotation1)])
    weights0 = _split_weights(initial, index0)
    weights1 = _split_weights(final, index1)
    return MorphFamily(
        name=name, rotation0=rotation0, generator=generator,
        stretch0=np.array(stretch0), stretch1=np.array(stretch1),
        translation0=initial.translation[index0], translation1=final.translation[index1],
        weights0=weights0 / weights0.sum(), weights1=weights1 / weights1.sum(),
        orientation_flip=negative0 != negative1, initial_index=index0, final_index=index1)

