"""Switching normal (§II remark 2) vs the paper's h, numpy eigenvectors, and hand-made saddles."""

import numpy as np
import pytest

from hybridstab.design import linearize, match_covector, switching_normal
from hybridstab.plants import get_plant

A_FACT3 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [3, -1, 0, 0], [-2, 2, 0, 0]], dtype=float)
V_FACT3 = np.array([0, 0, 2, 0], dtype=float)
H_PAPER = np.array([1 / 4, -1 / 4, 1 / 12, -1 / 6])  # §IV: h = (q1-pi)/4 - (q2-pi)/4 + p1/12 - p2/6


def _stable_eigenvectors(A):
    w, V = np.linalg.eig(A)
    return V[:, w.real < 0]


def test_pendulum_normal_is_parallel_to_paper_h():
    sn = switching_normal(A_FACT3, V_FACT3)
    np.testing.assert_allclose(np.linalg.norm(sn.normal), 1.0)
    assert sn.normal @ V_FACT3 > 0  # orientation: positive control raises h
    np.testing.assert_allclose(sn.normal, H_PAPER / np.linalg.norm(H_PAPER), atol=1e-12)


def test_pendulum_normal_matched_to_paper_reference():
    A, B = linearize(get_plant("double_pendulum_cart"), [np.pi, np.pi, 0, 0], [0.0], {})
    sn = switching_normal(A, B[:, 0], reference=H_PAPER)
    np.testing.assert_allclose(sn.normal, H_PAPER, atol=1e-9)
    assert sn.angle_deg < 1e-6
    assert sn.match.rel_residual < 1e-9


def test_pendulum_normal_annihilates_stable_space_and_tangent():
    sn = switching_normal(A_FACT3, V_FACT3)
    Vs = _stable_eigenvectors(A_FACT3)
    assert Vs.shape[1] == 2
    np.testing.assert_allclose(sn.normal @ Vs, 0.0, atol=1e-12)
    np.testing.assert_allclose(sn.normal @ np.array([1.0, 1.0, 0.0, 0.0]), 0.0, atol=1e-12)
    # not the control direction itself (docs/paper.md, fact 5)
    assert abs(sn.normal @ V_FACT3) > 0.1


def test_paper_h_itself_annihilates_stable_eigenvectors():
    # independent sanity check of the reference: eigenvectors (1, 2, -1, -2), (1, -1, -2, 2) by hand
    for w in ([1, 2, -1, -2], [1, -1, -2, 2], [1, 1, 0, 0]):
        assert abs(H_PAPER @ np.array(w, float)) < 1e-15


def test_angle_to_a_tilted_reference():
    w = np.array([1.0, 1.0, 0.0, 0.0])  # orthogonal to H_PAPER
    ref = H_PAPER + 0.05 * w
    expected = np.degrees(np.arctan(0.05 * np.linalg.norm(w) / np.linalg.norm(H_PAPER)))
    sn = switching_normal(A_FACT3, V_FACT3, reference=ref)
    np.testing.assert_allclose(sn.angle_deg, expected, rtol=1e-9)
    np.testing.assert_allclose(sn.normal, H_PAPER, atol=1e-12)  # least-squares scale onto ref


def test_reference_with_opposite_sign_gives_negative_scale():
    sn = switching_normal(A_FACT3, V_FACT3, reference=-2 * H_PAPER)
    np.testing.assert_allclose(sn.normal, -2 * H_PAPER, atol=1e-12)
    assert sn.match.factor < 0 and sn.angle_deg < 1e-6


def test_match_covector_right_angle():
    m = match_covector([1.0, 0.0], [0.0, 2.0])
    assert m.angle_deg == pytest.approx(90.0)
    assert m.factor == 0.0


@pytest.mark.parametrize("seed", range(4))
def test_random_saddle_with_complex_stable_pair(seed):
    rng = np.random.default_rng(seed)
    J = np.zeros((5, 5))
    J[0, 0], J[1, 1] = 3.0, 1.5
    J[2:4, 2:4] = [[-1.0, 2.0], [-2.0, -1.0]]
    J[4, 4] = -0.5
    S = rng.normal(size=(5, 5))
    A = S @ J @ np.linalg.inv(S)
    v = rng.normal(size=5)
    sn = switching_normal(A, v)
    Vs = _stable_eigenvectors(A)
    assert Vs.shape[1] == 3
    np.testing.assert_allclose(np.abs(sn.normal @ Vs), 0.0, atol=1e-9)
    np.testing.assert_allclose(sn.normal @ np.linalg.solve(A, v), 0.0, atol=1e-9)


def test_errors():
    with pytest.raises(ValueError, match="one- or two-dimensional unstable"):
        switching_normal(np.diag([1.0, 2.0, 3.0, -2.0]), [1.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="complex pair"):
        switching_normal(np.array([[1.0, 2.0, 0], [-2.0, 1.0, 0], [0, 0, -1.0]]), [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="imaginary axis"):
        switching_normal(np.diag([1.0, 2.0, 0.0]), [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="distinct"):
        switching_normal(np.diag([1.0, 1.0, -1.0]), [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="eigendirection"):
        switching_normal(np.diag([2.0, 1.0, -1.0]), [1.0, 0.0, 1.0])  # mode 1 not moved by the control
    with pytest.raises(ValueError, match="stable eigenspace"):
        switching_normal(np.diag([2.0, 1.0, -1.0]), [0.0, 0.0, 1.0])
