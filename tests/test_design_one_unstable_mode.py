"""The design with one unstable eigenvalue (beyond the paper's two): normal form X' = lambda (X - alpha),
switching function h = -X, a barrier pair traps |X| <= e exactly when c/e > 1.

References: the closed-form 1-D flow (trapping and its basin |X0| < c), left eigenvectors computed
by numpy, and the cart-pole's hybrid design against the linear controller alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from hybridstab.config import load_experiment
from hybridstab.design import normal_form, switching_normal
from hybridstab.design.report import design_report
from hybridstab.surveys import run_survey

from .conftest import REPO, experiment

EXAMPLES = REPO / "configs" / "examples"


@pytest.fixture(autouse=True)
def _private_plant_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


def _relay_tree(c, e, lam=2.0):
    return {"name": "relay", "plant": {"model": "equations", "states": ["x"], "control": "u",
                                       "params": {"lam": lam}, "equations": {"x": "lam*(x - u)"}},
            "controller": {"barriers": {"normal": "auto", "levels": [-e, e], "controls": [c, -c]}},
            "integrator": {"dt": 0.001, "t_max": 10.0},
            "grid": {"axes": {"x": {"min": -3.0, "max": 3.0, "n": 61}}},
            "classify": {"escape_radius": 5.0}}


def test_one_dimensional_normal_form_and_switching_normal():
    """x' = lam (x - u): the normal form is X = x itself (equilibrium X = alpha) and h = -X."""
    nf = normal_form(np.array([[2.0]]), [-2.0])
    assert nf.dim == 1 and nf.lambda1 == 2.0 and nf.lambda2 is None and nf.ratio is None
    np.testing.assert_allclose(nf.matrix, [[1.0]])
    np.testing.assert_allclose(nf.switching_covector, [-1.0])
    sn = switching_normal(np.array([[2.0]]), [-2.0])
    np.testing.assert_allclose(sn.unit, [-1.0])


def test_switching_normal_is_the_left_eigenvector_of_the_unstable_mode():
    rng = np.random.default_rng(4)
    Q = rng.normal(size=(4, 4))
    A = Q @ np.diag([1.7, -0.5, -1.0, -3.0]) @ np.linalg.inv(Q)
    v = rng.normal(size=4)
    sn = switching_normal(A, v)
    np.testing.assert_allclose(sn.unit @ A, 1.7 * sn.unit, atol=1e-9)
    assert sn.unit @ v > 0
    nf = normal_form(A, v)
    # the control curve x*(alpha) = -A^{-1} v alpha sits at X = alpha, so h = -X = -alpha there
    np.testing.assert_allclose(nf.matrix[0] @ -np.linalg.solve(A, v), 1.0, rtol=1e-9)
    k, residual = nf.switching_scale(sn.unit)
    assert residual < 1e-9


@pytest.mark.parametrize("c, e, traps", [(1.0, 0.5, True), (0.4, 0.5, False)])
def test_a_pair_traps_the_strip_exactly_when_c_exceeds_e(c, e, traps):
    """Closed form of x' = lam (x - u) with h = -x and u = +c in the patch below h = e, -c above
    h = -e: for c > e the relay keeps |x| <= e and every |x0| < c reaches the strip (|x0| > c
    escapes); for c < e nothing is held but the patches' own equilibria x = -+c."""
    exp = experiment(_relay_tree(c, e))
    report = design_report(exp.plant_model, {"lam": 2.0}, target=[0.0], normal="auto", levels=[-e, e],
                           controls=[c, -c])
    pair = report["barrier_pairs"][0]
    assert report["normal_form"]["dim"] == 1 and pair["bound"] == 1.0
    assert pair["c_over_e"] == pytest.approx(c / e) and pair["oriented"] and pair["ok"] is traps
    from hybridstab.kernel import run_batch
    from hybridstab.problem import build_problem
    from hybridstab.initial_conditions import make_grid

    x0 = make_grid(exp).points()[:, 0]
    res = run_batch(build_problem(exp), x0[:, None])
    if traps:
        expected = np.where(np.abs(x0) < c, 1, np.where(np.abs(x0) == c, 1, 2))   # 1 bounded, 2 escaped
        np.testing.assert_array_equal(res.outcome, expected)
        inside = res.outcome == 1
        held = np.abs(res.final_state[inside, 0])
        # one RK4 step past a level at most: |x'| <= lam (e + c)
        assert held[np.abs(x0[inside]) < c].max() <= e + 2.0 * (e + c) * 0.001 * 1.01
    else:       # only the held equilibria x = -+c of the two patches stay (unstable: roundoff grows slowly)
        equilibria = np.abs(np.abs(x0) - c) < 1e-9
        assert equilibria.sum() == 2 and (res.outcome[~equilibria] == 2).all()
    wrong = design_report(exp.plant_model, {"lam": 2.0}, target=[0.0], normal="auto", levels=[-e, e],
                          controls=[-c, c])["barrier_pairs"][0]
    assert not wrong["oriented"] and not wrong["ok"]


def test_the_cart_pole_hybrid_design_captures_more_than_the_linear_law_alone():
    """configs/examples/cart_pole_hybrid.yaml at 15 x 15: its pair passes the c/e > 1 check and the
    hybrid controller captures strictly more of the region than its linear law alone."""
    from hybridstab.workflows.design import design_from_experiment

    sets = ["grid.axes.theta.n=15", "grid.axes.omega.n=15"]
    hybrid = load_experiment(EXAMPLES / "cart_pole_hybrid.yaml", sets)
    report = design_from_experiment(hybrid.experiment)
    assert report["normal_form"]["dim"] == 1 and all(p["ok"] for p in report["barrier_pairs"])
    h = run_survey(hybrid).counts
    lin = run_survey(load_experiment(EXAMPLES / "cart_pole_free_cart_linear.yaml", sets)).counts
    assert h["bounded"] == 0 and h["captured"] > lin["captured"], (h, lin)
