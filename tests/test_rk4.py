"""The integrator: classical RK4 converges with order 4 against the exact flow exp(tA)."""

import numpy as np
import pytest
from scipy.linalg import expm

from hybridstab.kernel import run_trajectory

from .conftest import linear_tree, problem

A = np.array([[0.3, 1.0], [-2.0, -0.1]])
B = np.array([0.5, -1.0])


def _final_error(dt: float, control: float | None) -> float:
    tree = linear_tree(a=A.ravel(), b=B, integrator={"dt": dt, "t_max": 2.0})
    if control is not None:   # one barrier patch everywhere: the constant control u = control
        tree["controller"] = {"barriers": {"normal": [1.0, 0.0], "levels": [0.0], "controls": [control]}}
    pb = problem(tree)
    x0 = np.array([0.7, -0.4])
    tr = run_trajectory(pb, x0)
    T = tr.t[-1]
    u = 0.0 if control is None else control
    # x(T) = e^{TA} x0 + A^{-1}(e^{TA} - I) b u
    E = expm(T * A)
    exact = E @ x0 + np.linalg.solve(A, (E - np.eye(2)) @ B) * u
    return float(np.linalg.norm(tr.x[-1] - exact))


@pytest.mark.parametrize("control", [None, 1.5])
def test_rk4_order_is_four(control):
    dts = np.array([0.2, 0.1, 0.05, 0.025])
    errors = np.array([_final_error(dt, control) for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert 3.8 < slope < 4.2, (slope, errors)
    assert errors[-1] < 1e-7


def test_horizon_is_reached_exactly():
    pb = problem(linear_tree(integrator={"dt": 0.3, "t_max": 3.0}))
    tr = run_trajectory(pb, [0.1, 0.0])
    assert tr.steps == 10 and tr.t[-1] == pytest.approx(3.0)
