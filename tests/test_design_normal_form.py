"""Normal-form coordinates (eq. (1)) of the unstable pair, and barrier pairs in them (docs/paper.md, facts 5, 7)."""

import numpy as np
import pytest

from hybridstab.design import barrier_pair_normal_form, linearize, normal_form
from hybridstab.plants import get_plant

A_FACT3 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [3, -1, 0, 0], [-2, 2, 0, 0]], dtype=float)
V_FACT3 = np.array([0, 0, 2, 0], dtype=float)
H_PAPER = np.array([1 / 4, -1 / 4, 1 / 12, -1 / 6])


def _check_normal_form_properties(A, v, nf, rng):
    # equilibrium under constant alpha (solved here by least squares, not by the library) sits at (alpha, alpha)
    for alpha in (1.0, -2.5):
        x_star = np.linalg.lstsq(A, -v * alpha, rcond=None)[0]
        np.testing.assert_allclose(nf.coordinates(x_star), [alpha, alpha], atol=1e-9)
    # dynamics restricted to the pair: X_i' = lambda_i (X_i - alpha)
    lam = np.array([nf.lambda1, nf.lambda2])
    for _ in range(5):
        xi, alpha = rng.normal(size=A.shape[0]), rng.normal()
        Xdot = nf.coordinates(A @ xi + v * alpha)
        np.testing.assert_allclose(Xdot, lam * (nf.coordinates(xi) - alpha), atol=1e-9)
    # the rows annihilate the stable eigenspace
    w, V = np.linalg.eig(A)
    np.testing.assert_allclose(np.abs(nf.matrix @ V[:, w.real < 0]), 0.0, atol=1e-9)


def test_pendulum_normal_form():
    nf = normal_form(A_FACT3, V_FACT3)
    assert nf.lambda1 == pytest.approx(2.0) and nf.lambda2 == pytest.approx(1.0)
    assert nf.ratio == pytest.approx(2.0)
    _check_normal_form_properties(A_FACT3, V_FACT3, nf, np.random.default_rng(0))


def test_pendulum_h_is_sixth_of_X2_minus_X1():  # docs/paper.md, fact 5
    nf = normal_form(A_FACT3, V_FACT3)
    np.testing.assert_allclose(H_PAPER, (nf.matrix[1] - nf.matrix[0]) / 6, atol=1e-12)
    k, residual = nf.switching_scale(H_PAPER)
    assert k == pytest.approx(1 / 6, abs=1e-12) and residual < 1e-12


def test_normal_form_plant_is_its_own_normal_form():
    plant = get_plant("normal_form")
    A, B = linearize(plant, [0, 0], [0.0], {"lambda1": 3.0, "lambda2": 0.5})
    nf = normal_form(A, B[:, 0])
    np.testing.assert_allclose(nf.matrix, np.eye(2), atol=1e-14)
    assert nf.ratio == pytest.approx(6.0)


@pytest.mark.parametrize("seed", range(3))
def test_random_saddles(seed):
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(4, 4))
    A = S @ np.diag([2.5, 0.7, -1.0, -3.0]) @ np.linalg.inv(S)
    v = rng.normal(size=4)
    nf = normal_form(A, v)
    assert nf.lambda1 == pytest.approx(2.5) and nf.lambda2 == pytest.approx(0.7)
    _check_normal_form_properties(A, v, nf, rng)


def test_pendulum_literal_pairs_c_over_e():  # docs/paper.md, fact 7
    nf = normal_form(A_FACT3, V_FACT3)
    normal = [0.25, -0.25, 0.0833333333, -0.1666666667]  # as configured (10 digits)
    inner = barrier_pair_normal_form(nf, normal, (-0.1, 0.1), (1.0, -1.0))
    assert inner.e == pytest.approx(0.6, rel=1e-8)
    assert inner.c == 1.0
    assert inner.c_over_e == pytest.approx(1 / 0.6, rel=1e-8)
    assert inner.oriented and inner.symmetric
    outer = barrier_pair_normal_form(nf, normal, (-0.5, 0.5), (5.0, -5.0))
    assert outer.e == pytest.approx(3.0, rel=1e-8) and outer.c_over_e == pytest.approx(5 / 3, rel=1e-8)


def test_barrier_pair_orientation_and_asymmetry():
    nf = normal_form(A_FACT3, V_FACT3)
    wrong = barrier_pair_normal_form(nf, H_PAPER, (-0.1, 0.1), (-1.0, 1.0))
    assert not wrong.oriented
    flipped = barrier_pair_normal_form(nf, -H_PAPER, (-0.1, 0.1), (-1.0, 1.0))  # k < 0 flips the sides
    assert flipped.oriented and flipped.k == pytest.approx(-1 / 6)
    lopsided = barrier_pair_normal_form(nf, H_PAPER, (-0.1, 0.3), (2.0, -1.0))
    assert not lopsided.symmetric
    assert lopsided.e == pytest.approx(1.2) and lopsided.center == pytest.approx(0.6) and lopsided.c == 1.5


def test_errors():
    with pytest.raises(ValueError, match="not controllable"):
        normal_form(np.diag([2.0, 1.0, -1.0]), [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="one- or two-dimensional"):
        normal_form(np.diag([3.0, 2.0, 1.0]), [1.0, 1.0, 1.0])
