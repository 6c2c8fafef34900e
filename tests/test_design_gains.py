"""Gains: the §IV formula vs docs/paper.md, fact 4 and scipy.signal.place_poles; LQR vs Riccati and a closed form."""

import numpy as np
import pytest
import scipy.signal

from hybridstab.design import closed_loop_matrix, linearize, lqr_gains, place_poles_paper, solve_lqr
from hybridstab.plants import get_plant

A_FACT3 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [3, -1, 0, 0], [-2, 2, 0, 0]], dtype=float)
V_FACT3 = np.array([0, 0, 2, 0], dtype=float)
POLES = [-0.4, -0.5, -0.6, -0.7]
GAMMA_PAPER = [-3.395, 2.416, -1.1, 1.2595]  # §IV, "exactly"


def _sorted(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((z.imag, z.real))]


def test_paper_gains_fact4():
    gamma = place_poles_paper(A_FACT3, V_FACT3, POLES)
    np.testing.assert_allclose(gamma, GAMMA_PAPER, atol=1e-12)
    assert np.round(gamma, 4).tolist() == GAMMA_PAPER


def test_paper_gains_from_the_linearized_plant():
    A, B = linearize(get_plant("double_pendulum_cart"), [np.pi, np.pi, 0, 0], [0.0], {})
    gamma = place_poles_paper(A, B[:, 0], POLES)
    np.testing.assert_allclose(gamma, GAMMA_PAPER, atol=1e-7)


def test_closed_loop_has_requested_poles_and_matches_scipy():
    gamma = place_poles_paper(A_FACT3, V_FACT3, POLES)
    eig = np.linalg.eigvals(closed_loop_matrix(A_FACT3, V_FACT3, gamma))
    np.testing.assert_allclose(_sorted(eig), _sorted(POLES), atol=1e-9)
    K = scipy.signal.place_poles(A_FACT3, V_FACT3[:, None], POLES).gain_matrix
    np.testing.assert_allclose(gamma, -K[0], atol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_random_systems_with_complex_pairs_match_scipy(seed):
    rng = np.random.default_rng(seed)
    n = 4
    A = rng.normal(size=(n, n))
    v = rng.normal(size=n)
    poles = [-1.0 + 0.5j, -1.0 - 0.5j, -2.0, -0.3] if seed % 2 else [-0.5 + 2j, -0.5 - 2j, -1 + 1j, -1 - 1j]
    gamma = place_poles_paper(A, v, poles)
    assert gamma.dtype == np.float64
    eig = np.linalg.eigvals(A + np.outer(v, gamma))
    np.testing.assert_allclose(_sorted(eig), _sorted(poles), atol=1e-7)
    K = scipy.signal.place_poles(A, v[:, None], poles).gain_matrix
    np.testing.assert_allclose(gamma, -K[0], rtol=1e-6, atol=1e-8)


def test_pole_at_open_loop_eigenvalue_is_rejected():
    with pytest.raises(ValueError, match="eigenvalue of A"):
        place_poles_paper(A_FACT3, V_FACT3, [-0.4, -0.5, -1.0, -0.7])


def test_repeated_poles_are_rejected():
    with pytest.raises(ValueError, match="repeated pole"):
        place_poles_paper(A_FACT3, V_FACT3, [-0.5, -0.5, -0.6, -0.7])


def test_unpaired_complex_pole_is_rejected():
    with pytest.raises(ValueError, match="conjugate"):
        place_poles_paper(A_FACT3, V_FACT3, [-0.5 + 1j, -0.5 + 1j * 0.5, -0.6, -0.7])


def test_uncontrollable_system_is_rejected():
    A = np.diag([-1.0, -2.0, 1.0])
    v = np.array([1.0, 0.0, 1.0])  # the mode -2 is not reached by the control
    with pytest.raises(ValueError, match="not controllable"):
        place_poles_paper(A, v, [-3.0, -4.0, -5.0])


def test_wrong_number_of_poles():
    with pytest.raises(ValueError, match="need 4 poles"):
        place_poles_paper(A_FACT3, V_FACT3, [-1, -2, -3])


def test_lqr_satisfies_riccati_and_stabilizes():
    Q = np.diag([1.0, 2.0, 0.5, 0.1])
    R = 0.3
    sol = solve_lqr(A_FACT3, V_FACT3, Q, R)
    P = np.array(sol.P)
    B = V_FACT3[:, None]
    residual = A_FACT3.T @ P + P @ A_FACT3 - P @ B @ B.T @ P / R + Q
    assert np.abs(residual).max() < 1e-9 * max(1.0, np.abs(P).max())
    np.testing.assert_allclose(P, P.T, atol=1e-10)
    assert np.linalg.eigvalsh(0.5 * (P + P.T)).min() > 0
    np.testing.assert_allclose(sol.gamma, -(B.T @ P)[0] / R, atol=1e-12)
    assert np.linalg.eigvals(closed_loop_matrix(A_FACT3, V_FACT3, sol.gamma)).real.max() < 0
    np.testing.assert_array_equal(lqr_gains(A_FACT3, V_FACT3, np.diag(Q), R), sol.gamma)


def test_lqr_scalar_closed_form():
    # x' = a x + b u, cost q x^2 + r u^2: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2, gamma = -b P / r
    a, b, q, r = 1.3, 2.0, 3.0, 0.5
    P = r * (a + np.sqrt(a * a + b * b * q / r)) / (b * b)
    gamma = lqr_gains([[a]], [b], [[q]], r)
    np.testing.assert_allclose(gamma, [-b * P / r], rtol=1e-12)


def test_lqr_errors():
    with pytest.raises(ValueError, match="stabiliz"):
        lqr_gains(np.diag([1.0, 2.0]), [1.0, 0.0], np.eye(2), 1.0)  # unstable mode 2 not controllable
    with pytest.raises(ValueError, match="positive scalar"):
        lqr_gains(A_FACT3, V_FACT3, np.eye(4), 0.0)
    with pytest.raises(ValueError, match="semidefinite"):
        lqr_gains(A_FACT3, V_FACT3, -np.eye(4), 1.0)
