"""Extended-precision refinement (hybridstab.design.extended): the rounded result is the exact
solution's, whatever float64 start the CPU-dependent LAPACK gave."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy

from hybridstab.design import extended, lqr_gains, normal_form, place_poles_paper
from hybridstab.config import load_experiment
from hybridstab.problem import linearization

from .conftest import REPO


def _pendulum():
    """(A, v) of the paper's double pendulum at upright (configs/plants/double_pendulum_paper.yaml)."""
    return linearization(load_experiment(REPO / "configs/paper/double_pendulum_hybrid.yaml").experiment)


def _exact(M):
    return sympy.Matrix([[sympy.Rational(float(x)) for x in row] for row in np.atleast_2d(M)])


def test_solve_is_the_correctly_rounded_exact_solution():
    """M x = b solved exactly in rationals (sympy), then rounded, equals the refined solution bit for bit."""
    rng = np.random.default_rng(7)
    M = rng.normal(size=(5, 5))
    b = rng.normal(size=5)
    exact = _exact(M).LUsolve(_exact(b.reshape(-1, 1)))
    want = np.array([float(sympy.Rational(x)) for x in exact])   # int / int: correctly rounded
    got = extended.to_numpy(extended.solve(M, b), vector=True)
    assert got.tobytes() == want.tobytes()


def test_refinement_forgets_its_start():
    """Starts perturbed by 1e-10 (far more than any CPU's last-bit difference) converge to the same bits."""
    A, v = _pendulum()
    lam = max(np.linalg.eigvals(A).real)
    ell = scipy.linalg.null_space((A - lam * np.eye(4)).T)[:, 0]
    rows = []
    for eps in (0.0, 1e-10, -3e-11):
        mu, l = extended.left_eigenpair(A, lam * (1 + eps), ell * (1 + eps * np.arange(1, 5)))
        lv = extended.mp().fsum(l[i] * float(v[i]) for i in range(4))
        rows.append(extended.to_numpy(-mu * l / lv, vector=True).tobytes())
    assert rows[0] == rows[1] == rows[2]
    B = v[:, None]
    Q, R = np.eye(4), np.array([[1.0]])
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    exact = [extended.to_numpy(extended.riccati(A, B, Q, R, P * (1 + eps))).tobytes() for eps in (0.0, 1e-11)]
    assert exact[0] == exact[1]


def test_gains_place_the_poles_and_match_scipy():
    """The refined §IV gains place the poles and agree with scipy's place_poles to its accuracy."""
    from scipy.signal import place_poles

    A, v = _pendulum()
    poles = [-0.4, -0.5, -0.6, -0.7]
    gamma = place_poles_paper(A, v, poles)
    K = place_poles(A, v[:, None], poles).gain_matrix[0]
    np.testing.assert_allclose(gamma, -K, rtol=1e-9)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A + np.outer(v, gamma)).real), sorted(poles), atol=1e-10)
    # the paper prints gamma = (-3.395, 2.416, -1.1, 1.2595)
    np.testing.assert_allclose(gamma, [-3.395, 2.416, -1.1, 1.2595], atol=5e-4)


def test_lqr_solves_the_riccati_equation_to_extended_precision():
    """The refined P has a Riccati residual at the 1e-40 level (float64 solvers leave ~1e-14)."""
    A, v = _pendulum()
    B, Q, R = v[:, None], np.diag([1.0, 2.0, 3.0, 4.0]), np.array([[0.5]])
    P = extended.riccati(A, B, Q, R, scipy.linalg.solve_continuous_are(A, B, Q, R))
    Am, Bm, Qm = extended.to_mp(A), extended.to_mp(B), extended.to_mp(Q)
    res = Am.T * P + P * Am - P * Bm * Bm.T * P / extended.mp().mpf(0.5) + Qm
    assert max(abs(res[i, j]) for i in range(4) for j in range(4)) < 1e-40
    gamma = lqr_gains(A, v, Q, R)
    np.testing.assert_allclose(gamma, -(B.T @ extended.to_numpy(P))[0] / 0.5, rtol=1e-14)


def test_normal_form_rows_are_exact_for_the_pendulum():
    """The pendulum's switching covector r_2 - r_1 is (1.5, -1.5, 0.5, -1) to the last bit (docs/paper.md: 6 h)."""
    A, v = _pendulum()
    assert normal_form(A, v).switching_covector.tolist() == [1.5, -1.5, 0.5, -1.0]


def test_ill_conditioned_refinement_is_refused():
    """A singular system cannot be refined: ValueError, not a silent wrong answer."""
    with pytest.raises(ValueError, match="singular|ill-conditioned"):
        extended.solve(np.array([[1.0, 1.0], [1.0, 1.0]]), np.array([1.0, 2.0]))


def test_refinement_is_thread_safe():
    """Gains computed in parallel threads (batches build their problems at once) have the bits of
    one computed alone: each thread works in its own precision context."""
    from concurrent.futures import ThreadPoolExecutor

    A, v = _pendulum()
    alone = place_poles_paper(A, v, [-0.4, -0.5, -0.6, -0.7]).tobytes()
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: place_poles_paper(A, v, [-0.4, -0.5, -0.6, -0.7]).tobytes(), range(16)))
    assert set(got) == {alone}
