"""Polar decomposition M = U H of square matrices, batched."""

from __future__ import annotations

import numpy as np

__all__ = ["polar"]

# Below this ratio of smallest to largest singular value the Newton iteration loses accuracy
# (it inverts M); the SVD handles those matrices, singular ones included.
_NEWTON_MIN_RCOND = 1e-8
_NEWTON_MAX_STEPS = 100


def polar(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Polar decomposition ``M = U @ H`` with U orthogonal and H symmetric positive semi-definite.

    Parameters
    ----------
    M : (..., n, n) array_like
        Real square matrices.

    Returns
    -------
    U : (..., n, n) ndarray
        Orthogonal: ``U.T @ U == I``.  Unique when M is invertible.  When M is singular any
        orthogonal U with ``U @ H == M`` is a polar factor; this function then returns the one
        with ``det U = +1``, so that a rank-deficient map (a fern's stem, a tree's trunk) gets
        a rotation and interpolates continuously.
    H : (..., n, n) ndarray
        Symmetric positive semi-definite, ``H = sqrt(M.T @ M)``, always unique.

    Notes
    -----
    For 2 x 2 matrices the closed form of Karam et al. (eq. 7) is used with the normalisation
    the paper omits::

        U = (M + sign(det M) cof M) / sqrt(||M||_F**2 + 2 |det M|),   cof M = [[d, -c], [-b, a]]

    (M + s cof M is a scaled orthogonal matrix for s = +-1, and its squared Frobenius norm is
    2 (||M||_F**2 + 2 s det M)).  For n x n, Higham's scaled Newton iteration (eq. 5 with the
    Frobenius-norm scaling of Higham 1986) converges quadratically; nearly singular matrices
    go through the SVD instead.  H is formed as ``U.T @ M`` and symmetrised.

    References
    ----------
    .. [1] N. J. Higham, "Computing the polar decomposition -- with applications",
       SIAM J. Sci. Stat. Comput. 7(4), 1160-1174, 1986.
    .. [2] H. Karam, A. Hassanien, M. Nakajima, "Fractal animation metamorphosis based on
       polar decomposition", eqs. (5)-(8).

    Examples
    --------
    >>> M = np.array([[0.5, -0.3], [0.2, 0.4]])
    >>> U, H = polar(M)
    >>> bool(np.allclose(U @ H, M) and np.allclose(U.T @ U, np.eye(2)))
    True
    """
    M = np.asarray(M, dtype=float)
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"polar needs (..., n, n) square matrices, got shape {M.shape}")
    if M.shape[-1] == 2:
        U = _polar_factor_2x2(M)
    else:
        U = _polar_factor_nxn(M)
    H = np.swapaxes(U, -1, -2) @ M
    H = 0.5 * (H + np.swapaxes(H, -1, -2))
    return U, H


def _polar_factor_2x2(M: np.ndarray) -> np.ndarray:
    a, b, c, d = M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1]
    det = a * d - b * c
    # sign(0) is taken as +1: for a singular M both signs give a valid factor, and +1 gives the
    # rotation (det U = +1).
    s = np.where(det < 0, -1.0, 1.0)
    # eq. (7): U = M + sign(det M) cof M, then normalised.
    U = np.empty_like(M)
    U[..., 0, 0] = a + s * d
    U[..., 0, 1] = b - s * c
    U[..., 1, 0] = c - s * b
    U[..., 1, 1] = d + s * a
    scale = np.sqrt(np.maximum(a * a + b * b + c * c + d * d + 2.0 * np.abs(det), 0.0))
    zero = scale == 0.0
    scale = np.where(zero, 1.0, scale)
    U /= scale[..., None, None]
    # The zero matrix: every orthogonal U works; take the identity.
    U[zero] = np.eye(2)
    return U


def _polar_factor_nxn(M: np.ndarray) -> np.ndarray:
    n = M.shape[-1]
    flat = M.reshape(-1, n, n)
    U = np.empty_like(flat)
    sigma = np.linalg.svd(flat, compute_uv=False)
    smax = sigma[:, 0]
    regular = sigma[:, -1] > _NEWTON_MIN_RCOND * np.where(smax > 0, smax, 1.0)
    if regular.any():
        U[regular] = _higham_newton(flat[regular])
    if (~regular).any():
        U[~regular] = _svd_factor(flat[~regular])
    return U.reshape(M.shape)


def _higham_newton(M: np.ndarray) -> np.ndarray:
    """Scaled Newton iteration X <- (g X + X^-T / g) / 2, g = sqrt(||X^-1||_F / ||X||_F)."""
    X = M.copy()
    for _ in range(_NEWTON_MAX_STEPS):
        X_inv_T = np.swapaxes(np.linalg.inv(X), -1, -2)
        # Higham (1986) eq. (3.4): the optimal-ish scaling in the Frobenius norm.
        gamma = np.sqrt(np.linalg.norm(X_inv_T, axis=(-2, -1)) / np.linalg.norm(X, axis=(-2, -1)))
        g = gamma[:, None, None]
        X_next = 0.5 * (g * X + X_inv_T / g)  # eq. (5), scaled
        change = np.linalg.norm(X_next - X, axis=(-2, -1))
        X = X_next
        if np.all(change <= 1e-15 * np.sqrt(X.shape[-1])):
            break
    # Two unscaled steps polish the last rounding errors (the scaling is ~1 at convergence).
    for _ in range(2):
        X = 0.5 * (X + np.swapaxes(np.linalg.inv(X), -1, -2))
    return X


def _svd_factor(M: np.ndarray) -> np.ndarray:
    W, sigma, Vt = np.linalg.svd(M)
    U = W @ Vt
    # For a singular M the sign of the singular pair belonging to sigma = 0 is free; flip it so
    # that det U = +1 (a rotation), matching the 2 x 2 convention.
    flip = np.linalg.det(U) < 0
    singular = sigma[:, -1] <= 1e-14 * np.maximum(sigma[:, 0], 1e-300)
    fix = flip & singular
    if fix.any():
        W = W.copy()
        W[fix, :, -1] *= -1.0
        U[fix] = W[fix] @ Vt[fix]
    return U
