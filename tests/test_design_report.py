"""design_report: JSON-ready, and its numbers agree with the paper's (docs/paper.md, facts 3-7)."""

import json
import math

import numpy as np
import pytest

from hybridstab.design import design_report, feature_scale
from hybridstab.plants import get_plant

PENDULUM = get_plant("double_pendulum_cart")
PAPER = dict(poles=[-0.4, -0.5, -0.6, -0.7], normal=[0.25, -0.25, 0.0833333333, -0.1666666667],
             levels=[-0.5, -0.3, -0.1, 0.1, 0.3, 0.5], controls=[5, 3, 1, -1, -3, -5], features="sine")


@pytest.fixture(scope="module")
def pendulum_report():
    """The report as a reader of its JSON sees it: every check below is of the parsed text (so the
    report is plain JSON, without NaN, and its numbers survive the trip)."""
    report = design_report(PENDULUM, {"l1": 0.5, "l2": 0.75, "m1": 2.0, "m2": 1.0}, **PAPER)
    return json.loads(json.dumps(report, allow_nan=False))


def test_linearization_and_gains(pendulum_report):
    r = pendulum_report
    np.testing.assert_allclose(r["A"], [[0, 0, 1, 0], [0, 0, 0, 1], [3, -1, 0, 0], [-2, 2, 0, 0]], atol=1e-9)
    np.testing.assert_allclose(r["v"], [0, 0, 2, 0], atol=1e-9)
    np.testing.assert_allclose(r["eigenvalues"], [[2, 0], [1, 0], [-1, 0], [-2, 0]], atol=1e-9)
    assert r["equilibrium_residual"] < 1e-12
    assert r["gain_method"] == "poles"
    np.testing.assert_allclose(r["gains"], [-3.395, 2.416, -1.1, 1.2595], atol=1e-7)
    np.testing.assert_allclose(r["closed_loop_eigenvalues"], [[-0.4, 0], [-0.5, 0], [-0.6, 0], [-0.7, 0]], atol=1e-8)
    assert r["closed_loop_stable"] is True
    assert r["feature_scale"] == [1.0, 1.0, 1.0, 1.0]  # -cos(pi) = 1: gains apply unchanged


def test_switching_normal_and_normal_form(pendulum_report):
    sn = pendulum_report["switching_normal"]
    assert sn["angle_deg"] < 1e-6
    np.testing.assert_allclose(sn["computed"], [0.25, -0.25, 1 / 12, -1 / 6], atol=1e-9)
    nf = pendulum_report["normal_form"]
    assert nf["lambda"] == pytest.approx(2.0)
    assert nf["k"] == pytest.approx(1 / 6, rel=1e-8)
    assert nf["bound"] == pytest.approx(3 + 2 * math.sqrt(2))
    assert nf["threshold"] < nf["bound"]


def test_literal_barrier_pairs_fall_below_the_bound(pendulum_report):  # docs/paper.md, fact 7
    pairs = pendulum_report["barrier_pairs"]
    assert [p["levels"] for p in pairs] == [[-0.5, 0.5], [-0.3, 0.3], [-0.1, 0.1]]
    for p in pairs:
        assert p["c_over_e"] == pytest.approx(1 / 0.6, rel=1e-8)
        assert p["oriented"] and p["symmetric"]
        assert p["ok"] is False and p["cycle_exists"] is False and p["multiplier"] is None
    inner = pairs[-1]
    assert inner["level"] == 0.1 and inner["control"] == -1.0 and inner["e"] == pytest.approx(0.6, rel=1e-8)


def test_normal_form_plant_pair_above_bound():
    plant = get_plant("normal_form")
    # computed unit normal: h = (x2 - x1)/sqrt(2), so levels +-1/sqrt(2) are the lines x2 - x1 = +-1
    lvl = 1 / math.sqrt(2)
    r = design_report(plant, {"lambda1": 3.0, "lambda2": 1.0}, levels=[-lvl, lvl], controls=[4.5, -4.5])
    (pair,) = r["barrier_pairs"]
    assert pair["c_over_e"] == pytest.approx(4.5)
    assert pair["bound"] == pytest.approx(4.0)
    assert pair["ok"] and pair["cycle_exists"] and pair["attracts_origin"] and 0 < pair["multiplier"] < 1
    json.dumps(r, allow_nan=False)


def test_lqr_and_given_gains():
    r = design_report(PENDULUM, {}, lqr={"Q": [1, 1, 1, 1], "R": 1.0})
    assert r["gain_method"] == "lqr" and r["closed_loop_stable"]
    g = design_report(PENDULUM, {}, gains=r["gains"])
    np.testing.assert_allclose(g["closed_loop_eigenvalues"], r["closed_loop_eigenvalues"], atol=1e-12)
    with pytest.raises(ValueError, match="at most one"):
        design_report(PENDULUM, {}, poles=[-1, -2, -3, -4], gains=[0, 0, 0, 0])


def test_plant_without_saddle_reports_errors_not_exceptions():
    r = design_report(get_plant("linear_2d"), {})   # default: a center (eigenvalues +-i)
    assert "imaginary axis" in r["switching_normal"]["error"]
    assert "error" in r["normal_form"] and r["barrier_pairs"] is None
    json.dumps(r, allow_nan=False)


def test_feature_scale_matches_the_kernels_feature_maps():
    """The kernel's linear law alpha = g . phi(x) has d alpha / dx_j = g_j * feature_scale_j at the
    target, for identity and sine features and for targets other than upright."""
    from hybridstab.kernel import engine

    g = np.array([-3.395, 2.416, -1.1, 1.2595])
    mask = PENDULUM.angle_mask()
    for target in ([np.pi, np.pi, 0, 0], [0.0, 0.0, 0, 0], [1.0, 2.5, 0.3, 0]):
        target = np.array(target, dtype=float)
        for name, kind in (("sine", engine.FEATURES_SINE), (None, engine.FEATURES_IDENTITY)):
            def alpha(x):
                return engine.control_value(0, x, x - target, target, mask, g, kind, np.zeros(0))
            eps = 1e-6
            grad = [(alpha(target + eps * e) - alpha(target - eps * e)) / (2 * eps) for e in np.eye(4)]
            np.testing.assert_allclose(grad, g * feature_scale(PENDULUM, target, name), rtol=1e-8)
    with pytest.raises(ValueError, match="features"):
        feature_scale(PENDULUM, [np.pi, np.pi, 0, 0], "cosine")
