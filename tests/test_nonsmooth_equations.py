"""Equation plants with sign, abs and where inside other functions: they compile, their rhs is the
hand-written numpy formula, their Jacobian is the central finite difference away from the kinks
(sign and where's condition have derivative 0 almost everywhere, |a|' = sign(a) a'), and they run."""

from __future__ import annotations

import numpy as np
import pytest

from hybridstab.design.linearize import fd_jacobian
from hybridstab.kernel import run_batch
from hybridstab.problem import build_problem
from hybridstab.initial_conditions import make_grid

from .conftest import experiment


@pytest.fixture(autouse=True)
def _private_plant_cache(tmp_path_factory, monkeypatch):
    """Generated plant modules go to one private folder per test session (compiled once)."""
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


def _tree(plant, axes, **extra):
    tree = {"name": "nonsmooth", "plant": plant, "integrator": {"dt": 0.01, "t_max": 2.0}, "grid": {"axes": axes}}
    tree.update(extra)
    return tree


#: v' = -x + sign(...) with a sign around exp and abs of a shifted state (its argument is > 0 for a > 0).
SIGN_OF_ABS = {
    "model": "equations", "states": ["x", "v"], "params": {"a": 0.5},
    "equations": {"x": "v", "v": "-x + sign(a + a*exp(-abs(v - a)/a) + a*abs(v - a)/a)"},
    "equilibrium": [1, 0],
}


def sign_of_abs_numpy(z, a):
    x, v = z
    return np.array([v, -x + np.sign(a + a * np.exp(-np.abs(v - a) / a) + a * np.abs(v - a) / a)])


#: where nested inside sin and exp (with and / not in a condition), abs of expressions, sign of a
#: quotient (whose realness sympy cannot tell), a control.
NESTED_WHERE = {
    "model": "equations", "states": ["x", "v"], "control": "u", "params": {"a": 0.7, "b": 1.3},
    "equations": {
        "x": "sin(where(x > 0, x*v, -b*x)) + exp(where(v < a and not x < -1, v**2/2, a*v)) - 1",
        "v": "-abs(x - 2*v)*v - a*abs(sin(x) + b*v) + abs(u - x)*u + b*sign(v/a - x)*exp(-x**2)",
    },
}


def nested_where_numpy(z, u, a, b):
    x, v = z
    inner = np.where(x > 0, x * v, -b * x)
    grow = np.where((v < a) & ~(x < -1), v**2 / 2, a * v)
    return np.array([np.sin(inner) + np.exp(grow) - 1,
                     -np.abs(x - 2 * v) * v - a * np.abs(np.sin(x) + b * v) + np.abs(u - x) * u
                     + b * np.sign(v / a - x) * np.exp(-x**2)])


def nested_where_near_kink(z, u, a, b) -> bool:
    x, v = z
    return min(abs(x), abs(v - a), abs(x + 1), abs(x - 2 * v), abs(np.sin(x) + b * v), abs(u - x),
               abs(v / a - x)) < 0.02


def _plant(spec):
    return experiment(_tree(spec, {"x": {"min": -1.0, "max": 1.0, "n": 2}})).plant_model


def test_sign_around_exp_and_abs_compiles_and_matches_numpy():
    plant = _plant(SIGN_OF_ABS)
    rng = np.random.default_rng(11)
    for _ in range(200):
        z = rng.uniform(-3.0, 3.0, 2)
        a = rng.uniform(0.2, 2.0)
        got = plant.evaluate(z, np.zeros(0), np.array([a]))
        np.testing.assert_allclose(got, sign_of_abs_numpy(z, a), rtol=1e-13, atol=1e-13)


def test_sign_around_exp_and_abs_has_the_finite_difference_jacobian():
    """sign's argument stays positive for a > 0: no kink, so the jacobian is [[0, 1], [-1, 0]]
    everywhere, as the finite differences of the numpy formula say."""
    plant = _plant(SIGN_OF_ABS)
    rng = np.random.default_rng(12)
    for _ in range(50):
        z = rng.uniform(-3.0, 3.0, 2)
        a = rng.uniform(0.2, 2.0)
        A, B = plant.jacobian(z, np.zeros(0), np.array([a]))
        np.testing.assert_allclose(A, fd_jacobian(lambda w: sign_of_abs_numpy(w, a), z), atol=1e-9)
        np.testing.assert_array_equal(A, [[0.0, 1.0], [-1.0, 0.0]])
        assert B.shape == (2, 0)


def test_where_inside_sin_and_exp_and_abs_of_expressions_match_numpy():
    plant = _plant(NESTED_WHERE)
    rng = np.random.default_rng(13)
    for _ in range(300):
        z = rng.uniform(-2.5, 2.5, 2)
        u = rng.uniform(-2.0, 2.0)
        a, b = rng.uniform(0.2, 2.0, 2)
        got = plant.evaluate(z, np.array([u]), np.array([a, b]))
        np.testing.assert_allclose(got, nested_where_numpy(z, u, a, b), rtol=1e-13, atol=1e-13)


def test_where_inside_sin_and_exp_and_abs_of_expressions_have_the_finite_difference_jacobian():
    plant = _plant(NESTED_WHERE)
    rng = np.random.default_rng(14)
    checked = 0
    while checked < 100:
        z = rng.uniform(-2.5, 2.5, 2)
        u = rng.uniform(-2.0, 2.0)
        a, b = rng.uniform(0.2, 2.0, 2)
        if nested_where_near_kink(z, u, a, b):
            continue
        A, B = plant.jacobian(z, np.array([u]), np.array([a, b]))
        zu = np.append(z, u)
        J = fd_jacobian(lambda w: nested_where_numpy(w[:2], w[2], a, b), zu)
        scale = max(1.0, np.abs(J).max())
        np.testing.assert_allclose(A, J[:, :2], atol=1e-8 * scale)
        np.testing.assert_allclose(B, J[:, 2:], atol=1e-8 * scale)
        checked += 1


def test_a_tiny_survey_of_the_sign_plant_captures_only_its_equilibrium():
    """x'' = -x + 1 circles around (1, 0) for ever: the grid point on the equilibrium is captured
    at once, every other point stays bounded."""
    tree = _tree(SIGN_OF_ABS, {"x": {"min": 0.0, "max": 2.0, "n": 3}, "v": {"min": -1.0, "max": 1.0, "n": 3}},
                 classify={"capture_radius2": 1e-6})
    exp = experiment(tree)
    x0 = make_grid(exp).points()
    res = run_batch(build_problem(exp), x0)
    at_equilibrium = np.all(x0 == [1.0, 0.0], axis=1)
    assert at_equilibrium.sum() == 1
    np.testing.assert_array_equal(res.outcome, np.where(at_equilibrium, 0, 1))
