"""linearize / control_curve_tangent against analytic jacobians, sympy, docs/paper.md, fact 3 and fsolve."""

import dataclasses

import numpy as np
import pytest
import scipy.optimize
import sympy as sp

from hybridstab.design import control_curve_tangent, fd_jacobian, linearize
from hybridstab.plants import get_plant

PENDULUM = get_plant("double_pendulum_cart")
NORMAL = get_plant("normal_form")
LINEAR = get_plant("linear_2d")

# docs/paper.md, fact 3 (checked there with sympy): linearization at the upright equilibrium
A_FACT3 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [3, -1, 0, 0], [-2, 2, 0, 0]], dtype=float)
V_FACT3 = np.array([0, 0, 2, 0], dtype=float)


@pytest.mark.parametrize("seed", range(5))
def test_fd_matches_analytic_normal_form(seed):
    rng = np.random.default_rng(seed)
    lam2 = rng.uniform(0.2, 3.0)
    params = {"lambda1": lam2 + rng.uniform(0.1, 5.0), "lambda2": lam2}
    x, u = rng.normal(size=2) * 3, rng.normal(size=1)
    A_an, B_an = linearize(NORMAL, x, u, params, method="analytic")
    A_fd, B_fd = linearize(NORMAL, x, u, params, method="fd")
    np.testing.assert_allclose(A_fd, A_an, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(B_fd, B_an, rtol=1e-10, atol=1e-10)
    # and the analytic one is eq. (1) itself
    np.testing.assert_allclose(A_an, np.diag([params["lambda1"], lam2]))


@pytest.mark.parametrize("seed", range(5))
def test_fd_matches_analytic_linear_2d(seed):
    rng = np.random.default_rng(100 + seed)
    params = dict(zip(LINEAR.param_names, rng.normal(size=6) * 2))
    x, u = rng.normal(size=2) * 10, rng.normal(size=1) * 10
    A_an, B_an = linearize(LINEAR, x, u, params, method="analytic")
    A_fd, B_fd = linearize(LINEAR, x, u, params, method="fd")
    np.testing.assert_allclose(A_fd, A_an, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(B_fd, B_an, rtol=1e-10, atol=1e-10)


def test_auto_uses_analytic_when_available():
    A, B = linearize(LINEAR, [0.3, 0.4], [0.0], {"a11": 1.25, "a12": -0.5, "b2": 3.0})
    np.testing.assert_array_equal(A, [[1.25, -0.5], [-1.0, 0.0]])
    np.testing.assert_array_equal(B, [[0.0], [3.0]])


@pytest.mark.parametrize("method", ["auto", "analytic", "fd"])
def test_pendulum_upright_matches_notes_fact3(method):
    A, B = linearize(PENDULUM, [np.pi, np.pi, 0, 0], [0.0], {}, method=method)
    assert B.shape == (4, 1)
    np.testing.assert_allclose(A, A_FACT3, atol=1e-9)
    np.testing.assert_allclose(B[:, 0], V_FACT3, atol=1e-9)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A).real), [-2, -1, 1, 2], atol=1e-9)
    if method != "fd":   # the analytic jacobian (used by "auto") gives fact 3's integers exactly
        np.testing.assert_array_equal(A, A_FACT3)
        np.testing.assert_array_equal(B[:, 0], V_FACT3)


def _pendulum_fd(x, u, params):
    """(A, B) of the pendulum by ``fd_jacobian`` of its jitted rhs over (x, u)."""
    p = PENDULUM.param_array(params)

    def f(z):
        out = np.empty(4)
        PENDULUM.rhs(0.0, np.ascontiguousarray(z[:4]), np.ascontiguousarray(z[4:]), p, out)
        return out

    J = fd_jacobian(f, np.concatenate([x, [u]]))
    return J[:, :4], J[:, 4:]


def _random_pendulum_case(rng):
    """Params with m1/m2 >= 1 (D >= 1, where the FD stencil's truncation error is <~ 2e-9), any angles."""
    m2 = rng.uniform(0.3, 2.0)
    params = {"l1": rng.uniform(0.3, 2.0), "l2": rng.uniform(0.3, 2.0), "m1": m2 * rng.uniform(1.0, 4.0), "m2": m2}
    x = np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 2), rng.uniform(-1.5, 1.5, 2)])
    return params, x, rng.uniform(-5.0, 5.0)


def test_pendulum_analytic_jacobian_matches_finite_differences():
    assert PENDULUM.jacobian is not None
    rng = np.random.default_rng(2024)
    for _ in range(200):
        params, x, u = _random_pendulum_case(rng)
        A, B = linearize(PENDULUM, x, [u], params, method="analytic")
        A_fd, B_fd = _pendulum_fd(x, u, params)
        scale = max(1.0, np.abs(A).max(), np.abs(B).max())
        np.testing.assert_allclose(A, A_fd, rtol=0, atol=1e-8 * scale)
        np.testing.assert_allclose(B, B_fd, rtol=0, atol=1e-8 * scale)
        # linearize(method="fd") is the same stencil on the same rhs
        A_lin, B_lin = linearize(PENDULUM, x, [u], params, method="fd")
        np.testing.assert_array_equal(A_lin, A_fd)
        np.testing.assert_array_equal(B_lin, B_fd)


def _sympy_pendulum_jacobian(l1, l2, m1, m2):
    """Jacobian of the §IV equations, typed in from the paper (independent of the plant module).

    The parameters may be numbers or sympy symbols (then they are trailing arguments of the
    returned functions, after q1, q2, p1, p2, alpha)."""
    q1, q2, p1, p2, al = sp.symbols("q1 q2 p1 p2 alpha")
    symbolic = tuple(v for v in (l1, l2, m1, m2) if isinstance(v, sp.Symbol))
    mu = 1 + (m1 / m2 if symbolic else sp.nsimplify(m1) / sp.nsimplify(m2))
    c, s = sp.cos(q1 - q2), sp.sin(q1 - q2)
    D = mu - c**2
    f3 = (sp.sin(q2) * c - mu * sp.sin(q1) - (l2 * p2**2 + l1 * p1**2 * c) * s
          + al * (-mu * sp.cos(q1) + sp.cos(q2) * c)) / (l1 * D)
    f4 = (mu * (sp.sin(q1) * c - sp.sin(q2)) + (mu * l1 * p1**2 + l2 * p2**2 * c) * s
          + al * (-mu * sp.cos(q2) + mu * sp.cos(q1) * c)) / (l2 * D)
    F = sp.Matrix([p1, p2, f3, f4])
    args = (q1, q2, p1, p2, al) + symbolic
    return (sp.lambdify(args, F.jacobian([q1, q2, p1, p2]), "numpy"),
            sp.lambdify(args, F.jacobian([al]), "numpy"))


@pytest.mark.parametrize("method, tol", [("fd", 1e-9), ("analytic", 1e-13)])
def test_pendulum_jacobian_matches_sympy_at_generic_points(method, tol):
    params = {"l1": 0.7, "l2": 0.4, "m1": 1.5, "m2": 0.8}
    jA, jB = _sympy_pendulum_jacobian(sp.Rational(7, 10), sp.Rational(2, 5), sp.Rational(3, 2), sp.Rational(4, 5))
    rng = np.random.default_rng(7)
    for _ in range(4):
        x = rng.uniform(-4, 4, size=4)
        u = rng.uniform(-3, 3)
        A, B = linearize(PENDULUM, x, [u], params, method=method)
        A_ref = np.array(jA(*x, u), dtype=float)
        B_ref = np.array(jB(*x, u), dtype=float)
        scale = max(1.0, np.abs(A_ref).max())
        np.testing.assert_allclose(A, A_ref, atol=tol * scale)
        np.testing.assert_allclose(B, B_ref, atol=tol * scale)


def test_pendulum_analytic_jacobian_matches_sympy_at_random_params():
    """Far from the paper's point too (m1/m2 down to 0.05, D down to ~0.05), to rounding error."""
    l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    jA, jB = _sympy_pendulum_jacobian(l1, l2, m1, m2)
    rng = np.random.default_rng(11)
    for _ in range(200):
        pv = (rng.uniform(0.2, 3.0), rng.uniform(0.2, 3.0), rng.uniform(0.1, 3.0), rng.uniform(0.1, 2.0))
        x = np.concatenate([rng.uniform(-7, 7, 2), rng.uniform(-4, 4, 2)])
        u = rng.uniform(-10, 10)
        A, B = PENDULUM.jacobian(x, np.array([u]), np.array(pv))
        A_ref = np.array(jA(*x, u, *pv), dtype=float)
        B_ref = np.array(jB(*x, u, *pv), dtype=float).reshape(4, 1)
        scale = max(1.0, np.abs(A_ref).max(), np.abs(B_ref).max())
        np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(B, B_ref, rtol=0, atol=1e-12 * scale)


def test_parameter_array_and_errors():
    p = PENDULUM.param_array({})
    A1, _ = linearize(PENDULUM, [np.pi, np.pi, 0, 0], 0.0, p)
    A2, _ = linearize(PENDULUM, [np.pi, np.pi, 0, 0], 0.0, None)
    np.testing.assert_array_equal(A1, A2)
    no_jacobian = dataclasses.replace(PENDULUM, jacobian=None)
    with pytest.raises(ValueError, match="no analytic jacobian"):
        linearize(no_jacobian, [np.pi, np.pi, 0, 0], 0.0, method="analytic")
    # without one, "auto" falls back to finite differences
    for method in ("auto", "fd"):
        A3, _ = linearize(no_jacobian, [np.pi, np.pi, 0, 0], 0.0, method=method)
        np.testing.assert_array_equal(A3, linearize(PENDULUM, [np.pi, np.pi, 0, 0], 0.0, method="fd")[0])
    with pytest.raises(ValueError, match="length 4"):
        linearize(PENDULUM, [np.pi, np.pi, 0], 0.0)
    with pytest.raises(ValueError, match="method"):
        linearize(PENDULUM, [np.pi, np.pi, 0, 0], 0.0, method="complex-step")


def test_control_curve_tangent_pendulum_matches_nonlinear_equilibria():
    t = control_curve_tangent(A_FACT3, V_FACT3)
    np.testing.assert_allclose(t, [-1, -1, 0, 0], atol=1e-12)  # parallel to (1, 1, 0, 0) (docs/paper.md, fact 5)
    # independent: the equilibrium of the nonlinear plant under a small constant control
    alpha = 1e-4
    f = lambda x: PENDULUM.evaluate(x, [alpha], {})
    x_star = scipy.optimize.fsolve(f, [np.pi, np.pi, 0, 0], xtol=1e-14)
    dx = (x_star - [np.pi, np.pi, 0, 0]) / alpha
    np.testing.assert_allclose(dx, t, atol=1e-3)


def test_control_curve_tangent_normal_form_is_diagonal():
    # eq. (1): the equilibrium under control c is (c, c)
    A, B = linearize(NORMAL, [0, 0], [0.0], {"lambda1": 3.0, "lambda2": 0.5})
    np.testing.assert_allclose(control_curve_tangent(A, B[:, 0]), [1, 1], atol=1e-14)


def test_control_curve_tangent_singular_A():
    with pytest.raises(ValueError, match="singular"):
        control_curve_tangent(np.diag([1.0, 0.0]), [1.0, 1.0])
