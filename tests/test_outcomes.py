"""Outcome classification on trajectories whose fate is known in closed form."""

import math

import numpy as np
import pytest

from hybridstab.kernel import BOUNDED, CAPTURED, DIVERGED, ESCAPED, run_batch, run_trajectory

from .conftest import linear_tree, problem


def test_escape_time_of_exponential_growth():
    """x1' = x1 from 1 leaves |x| <= 10 at t = ln 10 (RK4 at dt = 1e-3 is accurate to ~1e-12)."""
    pb = problem(linear_tree(a=(1, 0, 0, 0), integrator={"dt": 0.001, "t_max": 5.0},
                             classify={"escape_radius": 10.0}))
    tr = run_trajectory(pb, [1.0, 0.0])
    assert tr.outcome == ESCAPED
    assert tr.t[-1] == pytest.approx(math.log(10.0), abs=1.01e-3)
    assert np.isnan(tr.t_capture)


def test_per_coordinate_bounds_escape():
    pb = problem(linear_tree(a=(0, 1, -1, 0), integrator={"dt": 0.001, "t_max": 5.0},
                             classify={"bounds": {"x2": [-0.5, 10.0]}}))
    tr = run_trajectory(pb, [1.0, 0.0])           # x2 = -sin t reaches -0.5 at t = pi/6
    assert tr.outcome == ESCAPED
    assert tr.t[-1] == pytest.approx(math.pi / 6, abs=1.01e-3)


def test_harmonic_oscillator_is_bounded():
    pb = problem(linear_tree(a=(0, 1, -1, 0), integrator={"dt": 0.01, "t_max": 20.0}))
    tr = run_trajectory(pb, [1.0, 0.0])
    assert tr.outcome == BOUNDED and tr.steps == 2000
    np.testing.assert_allclose(tr.x[-1], [math.cos(20.0), -math.sin(20.0)], atol=1e-6)


def test_overflow_is_diverged():
    pb = problem(linear_tree(a=(1e308, 0, 0, 0), integrator={"dt": 0.01, "t_max": 1.0},
                             classify={"escape_radius": 1e300}))
    assert run_trajectory(pb, [1.0, 0.0]).outcome == DIVERGED


def test_capture_by_linear_feedback_everywhere():
    """Without barriers the linear law acts everywhere: x' = A x + b (g . x) is stable here."""
    tree = linear_tree(a=(0, 1, 0, 0), b=(0, 1), integrator={"dt": 0.01, "t_max": 60.0},
                       controller={"linear": {"gains": [-1.0, -2.0]}})     # double pole at -1
    pb = problem(tree)
    res = run_batch(pb, np.array([[0.5, 0.0], [-0.3, 0.2], [0.0, 0.0]]))
    assert list(res.outcome) == [CAPTURED] * 3
    assert res.time_to_capture[2] == 0.0
    assert np.all(res.final_state[:, 0] ** 2 + res.final_state[:, 1] ** 2 < 1e-8)
    # (1 + t) e^{-t} 0.5 falls below 1e-4 near t = 11.3: capture time is about that
    assert 10.0 < res.time_to_capture[0] < 12.5


def test_barriers_without_linear_patch_stay_bounded_on_the_normal_form():
    """Normal form, lambda = (2, 1), one pair at e = 1 with c = 7 > 5.828 (Table I): the origin
    lies in the trapping region, so it never escapes and is never captured (no linear patch)."""
    tree = {
        "name": "nf", "plant": {"model": "normal_form", "params": {"lambda1": 2.0, "lambda2": 1.0}},
        "controller": {"barriers": {"normal": [-1.0, 1.0], "levels": [-1.0, 1.0], "controls": [7.0, -7.0]}},
        "integrator": {"dt": 0.005, "t_max": 40.0},
        "grid": {"axes": {"x1": {"min": -1, "max": 1, "n": 3}}},
        "classify": {"escape_radius": 50.0},
    }
    tr = run_trajectory(problem(tree), [0.0, 0.0])
    assert tr.outcome == BOUNDED
    assert tr.switches > 10
    assert np.max(np.abs(tr.x)) < 14.0
