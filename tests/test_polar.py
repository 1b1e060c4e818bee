import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from pipeline.maths.polar import polar

RECONSTRUCTION_TOL = 1e-12   # ||U H - M|| / ||M||: a backward-stable factorisation, rounding only
ORTHOGONALITY_TOL = 1e-12    # ||U^T U - I||: U from a closed form or a converged Newton iteration
SCIPY_AGREEMENT_TOL = 1e-10  # two different algorithms agree to rounding times a mild condition
PSD_TOL = 1e-12              # relative: eigenvalues of H may dip below 0 by rounding only
DET_TOL = 1e-12              # det U = +-1 for an orthogonal U: a few products of rounded entries
HAND_TOL = 1e-15             # factors known in closed form, entries of order 1: a few ulps
SQRT_TOL = 1e-7              # H of a singular M: sqrt of rounded eigenvalues ~ sqrt(eps) near 0
TINY = 1e-300                # floor for ||M||, so that the zero matrix compares as 0 <= 0


def check_identities(M, U, H):
    n = M.shape[-1]
    scale = np.maximum(np.linalg.norm(M, axis=(-2, -1)), TINY)
    assert np.all(np.linalg.norm(U @ H - M, axis=(-2, -1)) <= RECONSTRUCTION_TOL * scale + TINY)
    assert np.all(np.linalg.norm(np.swapaxes(U, -1, -2) @ U - np.eye(n), axis=(-2, -1))
                  <= ORTHOGONALITY_TOL)
    assert np.array_equal(H, np.swapaxes(H, -1, -2))
    assert np.all(np.linalg.eigvalsh(H) >= -PSD_TOL * scale[..., None])


# Precomputed cases: (M, U, H) by hand.
CASES = [
    (np.diag([2.0, 3.0]), np.eye(2), np.diag([2.0, 3.0])),
    (np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([[0.0, -1.0], [1.0, 0.0]]), np.eye(2)),
    # a reflection times a stretch
    (np.array([[0.5, 0.0], [0.0, -0.25]]), np.diag([1.0, -1.0]), np.diag([0.5, 0.25])),
    # rotation by 30 degrees times diag(0.6, 0.3)
    (np.array([[np.cos(np.pi / 6) * 0.6, -np.sin(np.pi / 6) * 0.3],
               [np.sin(np.pi / 6) * 0.6, np.cos(np.pi / 6) * 0.3]]),
     np.array([[np.cos(np.pi / 6), -np.sin(np.pi / 6)], [np.sin(np.pi / 6), np.cos(np.pi / 6)]]),
     np.diag([0.6, 0.3])),
    (np.diag([2.0, -1.0, 3.0]), np.diag([1.0, -1.0, 1.0]), np.diag([2.0, 1.0, 3.0])),
]


@pytest.mark.parametrize("M, U_expected, H_expected", CASES)
def test_precomputed_cases(M, U_expected, H_expected):
    U, H = polar(M)
    np.testing.assert_allclose(U, U_expected, atol=HAND_TOL)
    np.testing.assert_allclose(H, H_expected, atol=HAND_TOL)


def test_closed_form_normalisation_fixes_the_papers_eq7():
    # eq. (7) as printed (M + sign(det) cof M) is not orthogonal: it is scaled by
    # sqrt(||M||_F^2 + 2|det M|).
    M = np.array([[0.4, -0.3], [0.2, 0.5]])
    a, b, c, d = M.ravel()
    unnormalised = M + np.sign(np.linalg.det(M)) * np.array([[d, -c], [-b, a]])
    assert not np.allclose(unnormalised.T @ unnormalised, np.eye(2))
    U, _ = polar(M)
    np.testing.assert_allclose(U, unnormalised / np.sqrt((M**2).sum() + 2 * abs(np.linalg.det(M))),
                               atol=HAND_TOL)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_random_matrices_match_scipy(n):
    rng = np.random.default_rng(n)
    M = rng.normal(size=(3000, n, n)) * rng.uniform(0.01, 10, size=(3000, 1, 1))
    U, H = polar(M)
    check_identities(M, U, H)
    for k in range(0, 3000, 150):
        U_ref, H_ref = scipy.linalg.polar(M[k])
        np.testing.assert_allclose(U[k], U_ref, atol=SCIPY_AGREEMENT_TOL)
        np.testing.assert_allclose(H[k], H_ref, atol=SCIPY_AGREEMENT_TOL * np.abs(M[k]).max())


@pytest.mark.parametrize("n", [2, 3])
def test_negative_determinants(n):
    rng = np.random.default_rng(10 + n)
    M = rng.normal(size=(2000, n, n))
    M[:, 0] *= np.where(np.linalg.det(M) > 0, -1.0, 1.0)[:, None]
    assert np.all(np.linalg.det(M) < 0)
    U, H = polar(M)
    check_identities(M, U, H)
    np.testing.assert_allclose(np.linalg.det(U), -1.0, atol=DET_TOL)


@pytest.mark.parametrize("n", [2, 3])
def test_near_singular(n):
    rng = np.random.default_rng(20 + n)
    W, _ = np.linalg.qr(rng.normal(size=(500, n, n)))
    V, _ = np.linalg.qr(rng.normal(size=(500, n, n)))
    sigma = np.ones((500, n))
    sigma[:, -1] = 10.0 ** rng.uniform(-14, -6, size=500)
    M = W * sigma[:, None, :] @ np.swapaxes(V, -1, -2)
    U, H = polar(M)
    check_identities(M, U, H)


@pytest.mark.parametrize("M", [
    np.array([[0.0, 0.0], [0.0, 0.16]]),            # the fern's stem
    np.array([[0.0, 0.0], [0.0, 0.0]]),
    np.array([[0.3, 0.6], [0.1, 0.2]]),             # rank one
    np.diag([0.5, 0.0, 0.2]),
    np.zeros((3, 3)),
])
def test_rank_deficient_maps_get_a_rotation(M):
    U, H = polar(M)
    check_identities(M, U, H)
    assert np.linalg.det(U) == pytest.approx(1.0, abs=DET_TOL)
    values, vectors = np.linalg.eigh(M.T @ M)
    root = vectors @ np.diag(np.sqrt(np.maximum(values, 0))) @ vectors.T
    np.testing.assert_allclose(H, root, atol=SQRT_TOL)


# Matrix entries as an IFS would have them: no subnormal dust, which no map is made of.
ENTRIES = st.floats(-10, 10, allow_subnormal=False).map(lambda x: 0.0 if abs(x) < 1e-100 else x)


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, (2, 2), elements=ENTRIES))
def test_property_2x2(M):
    U, H = polar(M)
    check_identities(M, U, H)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (3, 3), elements=ENTRIES))
def test_property_3x3(M):
    U, H = polar(M)
    check_identities(M, U, H)


def test_batch_shapes_and_errors():
    M = np.random.default_rng(0).normal(size=(4, 5, 2, 2))
    U, H = polar(M)
    assert U.shape == H.shape == M.shape
    with pytest.raises(ValueError, match=r"square matrices, got shape \(2, 3\)"):
        polar(np.zeros((2, 3)))
