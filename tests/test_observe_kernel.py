"""The observing kernel (``engine.sweep_observed`` through ``run_observed_batch``): each
trajectory's orbit summary against closed forms and independent integrations, and its states
bitwise those of the survey kernel.

References: the Hopf normal form x' = x - y - x r^2, y' = x + y - y r^2 (the unit circle, period
2 pi, the unstable origin); a damped linear oscillator (a fixed point at the origin); the forced
linear oscillator x'' + c x' + x = A cos(w t) (its steady state in closed form, seen by a
stroboscopic section); a pendulum driven by a constant torque (rotating for ever, its period
measured by scipy's solve_ivp).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numba
import numpy as np
import pytest

from hybridstab.kernel import engine, run_batch, run_observed_batch
from hybridstab.orbits import OrbitKind

from .conftest import linear_tree, problem
from .plant_files.driven_pendulum_plant import PLANT as DRIVEN_PENDULUM

FIXED, PERIODIC, SET, NONE = (int(k) for k in (OrbitKind.FIXED_POINT, OrbitKind.PERIODIC, OrbitKind.SET,
                                                 OrbitKind.NONE))


def _spec(**fields) -> engine.ObserveSpec:
    settings = dict(transient_steps=0, section_steps=0, tolerance=1e-4, repeats=3, max_period=2000,
                    probe_steps=50, early_stop=1)
    settings.update(fields)
    return engine.ObserveSpec(**settings)


def _equation_problem(states, equations, dt, t_max, **plant):
    """An uncontrolled equation plant that nothing captures (capture radius 0)."""
    tree = {"name": "observed", "plant": {"model": "equations", "states": states, "equations": equations, **plant},
            "integrator": {"dt": dt, "t_max": t_max},
            "grid": {"axes": {states[0]: {"min": -1, "max": 1, "n": 2}}}}
    return dataclasses.replace(problem(tree), capture_r2=0.0)


def _hopf(dt=0.01, t_max=80.0):
    return _equation_problem(["x", "y"], {"x": "x - y - x*(x**2 + y**2)", "y": "x + y - y*(x**2 + y**2)"},
                             dt, t_max)


HOPF_STARTS = np.array([[0.5, 0.0], [2.0, 1.0], [-0.1, 0.3], [0.0, -1.5]])


def test_hopf_limit_cycle_is_a_period_2pi_orbit_on_the_unit_circle():
    pb = _hopf()
    res, orb = run_observed_batch(pb, _spec(transient_steps=2000, tolerance=1e-3), HOPF_STARTS)
    assert (res.outcome == engine.BOUNDED).all() and (orb.kind == PERIODIC).all()
    np.testing.assert_allclose(orb.period, 2 * math.pi, rtol=1e-6)
    # x = cos(t + phase), y = sin(t + phase) over one period: mean 0, standard deviation 1/sqrt 2, box [-1, 1]
    np.testing.assert_allclose(orb.point, 0.0, atol=2e-3)
    np.testing.assert_allclose(orb.spread, 1 / math.sqrt(2), atol=2e-3)
    np.testing.assert_allclose(orb.lower, -1.0, atol=1e-3)
    np.testing.assert_allclose(orb.upper, 1.0, atol=1e-3)


def test_hopf_period_error_shrinks_when_the_step_is_halved():
    """RK4's phase error and the parabolic refinement of the return times: each halving of dt
    divides the period's error by more than 8 (measured: about 20 and 200)."""
    errors = []
    for dt in (0.08, 0.04, 0.02):
        pb = _hopf(dt=dt, t_max=60.0)
        res, orb = run_observed_batch(pb, _spec(transient_steps=round(20.0 / dt), tolerance=1e-3,
                                                max_period=round(10.0 / dt)), HOPF_STARTS[:2])
        assert (orb.kind == PERIODIC).all(), dt
        errors.append(np.abs(orb.period - 2 * math.pi).max())
    assert errors[0] < 1e-5 and errors[1] < errors[0] / 8 and errors[2] < errors[1] / 8, errors


def test_hopf_origin_is_a_fixed_point():
    pb = _hopf(t_max=20.0)
    res, orb = run_observed_batch(pb, _spec(), np.zeros((1, 2)))
    assert res.outcome[0] == engine.BOUNDED and orb.kind[0] == FIXED and math.isnan(orb.period[0])
    np.testing.assert_array_equal(orb.point[0], [0.0, 0.0])
    np.testing.assert_array_equal(orb.spread[0], [0.0, 0.0])
    np.testing.assert_array_equal(orb.lower[0], orb.upper[0])
    # established by repeats probes of probe_steps steps each: it stops at the third probe
    assert res.steps[0] == 3 * 50
