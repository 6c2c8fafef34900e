"""Independent checks of the plants' vector fields.

Double pendulum on a zero-mass cart (paper §IV)
-----------------------------------------------
The equations of motion are derived here from scratch with sympy, not copied from the paper:
two point masses on massless rods, the fulcrum at horizontal position ``X(t)``,

    r1 = (X + l1 sin q1, -l1 cos q1),     r2 = r1 + (l2 sin q2, -l2 cos q2),
    L  = m1 |r1'|^2 / 2 + m2 |r2'|^2 / 2 - g (m1 y1 + m2 y2),     g = 1,

Euler-Lagrange equations in (q1, q2) solved for q1'', q2''. The prescribed fulcrum motion enters
only through X'' (X and X' drop out), and the result is compared with ``double_pendulum_rhs`` with
``p_i = q_i'`` (angular velocities, docs/paper.md, fact 3).

**Sign convention (confirmed by these tests): X'' = +alpha.** The paper's control alpha is the
fulcrum's horizontal acceleration in the direction of increasing X, i.e. the direction in which
sin q moves the bobs (q measured counter-clockwise from the downward vertical, so a bob at
q = pi/2 sits at +l in x). With X'' = -alpha the derivation does *not* match (tested too), so the
convention is not a matter of taste: a positive alpha accelerates the fulcrum towards the side the
bobs move to when q increases from 0.

Normal form (paper §II, eq. (1))
--------------------------------
``x_i' = lambda_i (x_i - c)``, checked against its closed-form solution
``x_i(t) = c + exp(lambda_i t) (x_i(0) - c)`` and its analytic Jacobian.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from hybridstab.plants import get_plant

PARAM_NAMES = ("l1", "l2", "m1", "m2")
N_STATES_PER_SET = 40          # random states (and controls) per parameter set
N_PARAM_SETS = 5               # 5 x 40 = 200 random evaluations
RTOL = 1e-10


# --------------------------------------------------------------------------------------------
# sympy derivation, once per module
# --------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def lagrangian_rhs():
    """Lambdified ``(q1, q2, p1, p2, alpha, l1, l2, m1, m2, sign) -> (q1'', q2'')``.

    ``sign`` selects the convention X'' = sign * alpha, so both readings can be tested with one
    derivation. Also returns the symbolic Jacobian of the full first-order field at upright.
    """
    t = sp.symbols("t")
    l1, l2, m1, m2 = sp.symbols("l1 l2 m1 m2", positive=True)
    alpha, sign = sp.symbols("alpha sign", real=True)
    q1 = sp.Function("q1")(t)
    q2 = sp.Function("q2")(t)
    X = sp.Function("X")(t)

    x1 = X + l1 * sp.sin(q1)
    y1 = -l1 * sp.cos(q1)
    x2 = x1 + l2 * sp.sin(q2)
    y2 = y1 - l2 * sp.cos(q2)
    g = 1
    T = sp.Rational(1, 2) * m1 * (x1.diff(t) ** 2 + y1.diff(t) ** 2) \
        + sp.Rational(1, 2) * m2 * (x2.diff(t) ** 2 + y2.diff(t) ** 2)
    V = g * (m1 * y1 + m2 * y2)
    L = T - V

    Q1, Q2, P1, P2, A1, A2 = sp.symbols("Q1 Q2 P1 P2 A1 A2", real=True)
    eqs = []
    for q in (q1, q2):
        el = sp.diff(L.diff(q.diff(t)), t) - L.diff(q)
        el = el.subs(X.diff(t, 2), sign * alpha)
        el = el.subs({q1.diff(t, 2): A1, q2.diff(t, 2): A2})
        el = el.subs({q1.diff(t): P1, q2.diff(t): P2})
        el = sp.expand(el.subs({q1: Q1, q2: Q2}))
        assert not el.has(X), "the fulcrum position/velocity must drop out of the equations"
        eqs.append(el)
    sol = sp.solve(eqs, [A1, A2], dict=True)
    assert len(sol) == 1
    acc1, acc2 = sol[0][A1], sol[0][A2]

    args = (Q1, Q2, P1, P2, alpha, l1, l2, m1, m2, sign)
    accel = sp.lambdify(args, [acc1, acc2], "numpy")

    # Jacobian of F = (p1, p2, q1'', q2'') w.r.t. (q1, q2, p1, p2) and alpha, at upright, alpha = 0.
    F = sp.Matrix([P1, P2, acc1, acc2])
    upright = {Q1: sp.pi, Q2: sp.pi, P1: 0, P2: 0, alpha: 0, sign: 1}
    A_sym = F.jacobian([Q1, Q2, P1, P2]).subs(upright)
    B_sym = F.diff(alpha).subs(upright)
    jac = sp.lambdify((l1, l2, m1, m2), [A_sym, B_sym], "numpy")
    return accel, jac


def _random_params(rng):
    # positive, spanning an order of magnitude or so each way, incl. m1 << m2 (mu close to 1)
    return dict(zip(PARAM_NAMES, np.exp(rng.uniform(np.log(0.1), np.log(5.0), 4))))


def _random_states(rng, n):
    q = rng.uniform(-2 * np.pi, 2 * np.pi, (n, 2))
    p = rng.normal(0.0, 2.0, (n, 2))
    alpha = rng.uniform(-6.0, 6.0, n)
    return np.hstack([q, p]), alpha


def _compare(accel, sign, seed):
    """Max relative error of the plant's (p1', p2') vs the Lagrangian's (q1'', q2'')."""
    plant = get_plant("double_pendulum_cart")
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(N_PARAM_SETS):
        params = _random_params(rng)
        states, alphas = _random_states(rng, N_STATES_PER_SET)
        for x, a in zip(states, alphas):
            got = plant.evaluate(x, a, params)
            # the kinematic half: q' = p (p's are angular velocities)
            np.testing.assert_array_equal(got[:2], x[2:])
            ref = np.array(accel(*x, a, params["l1"], params["l2"], params["m1"], params["m2"], sign),
                           dtype=float)
            # The plant's numerator sums terms of size O(|alpha| + mu + l p^2); an absolute floor at
            # that scale keeps accidental near-zero accelerations from failing a pure relative test.
            term_scale = (1 + abs(a) + params["m1"] / params["m2"]
                          + max(params["l1"], params["l2"]) * float(x[2] ** 2 + x[3] ** 2))
            floor = 1e-14 * term_scale / min(params["l1"], params["l2"])
            err = np.abs(got[2:] - ref) / np.maximum(np.abs(ref), floor)
            worst = max(worst, float(err.max()))
    return worst


def test_double_pendulum_matches_lagrangian_with_plus_alpha(lagrangian_rhs):
    """The §IV field equals the Euler-Lagrange equations with X'' = +alpha, g = 1."""
    accel, _ = lagrangian_rhs
    worst = _compare(accel, sign=+1, seed=1995)
    print(f"max relative error vs sympy derivation (X'' = +alpha): {worst:.3e}")
    assert worst < RTOL, f"max relative error {worst:.3e} exceeds {RTOL:g}"


def test_double_pendulum_does_not_match_minus_alpha(lagrangian_rhs):
    """The opposite reading X'' = -alpha is clearly wrong (so the sign is pinned down)."""
    accel, _ = lagrangian_rhs
    worst = _compare(accel, sign=-1, seed=7)
    assert worst > 1e-2


def test_double_pendulum_unforced_is_sign_independent(lagrangian_rhs):
    """With alpha = 0 both conventions coincide with the plant: the gravity/inertia part alone."""
    accel, _ = lagrangian_rhs
    plant = get_plant("double_pendulum_cart")
    rng = np.random.default_rng(3)
    for _ in range(3):
        params = _random_params(rng)
        states, _ = _random_states(rng, 20)
        for x in states:
            got = plant.evaluate(x, 0.0, params)[2:]
            for sign in (1, -1):
                ref = np.array(accel(*x, 0.0, *(params[k] for k in PARAM_NAMES), sign), dtype=float)
                np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-13)


# --------------------------------------------------------------------------------------------
# linearization at upright (docs/paper.md, fact 3), by central finite differences
# --------------------------------------------------------------------------------------------

def _fd_jacobian(plant, x0, u0, params, h=1e-6):
    n, m = plant.n_states, plant.n_controls
    x0 = np.asarray(x0, dtype=float)
    u0 = np.atleast_1d(np.asarray(u0, dtype=float))
    A = np.empty((n, n))
    B = np.empty((n, m))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        A[:, j] = (plant.evaluate(x0 + e, u0, params) - plant.evaluate(x0 - e, u0, params)) / (2 * h)
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        B[:, j] = (plant.evaluate(x0, u0 + e, params) - plant.evaluate(x0, u0 - e, params)) / (2 * h)
    return A, B


def test_upright_is_equilibrium():
    plant = get_plant("double_pendulum_cart")
    params = plant.param_array()
    x0 = plant.upright(params)
    np.testing.assert_allclose(x0, [np.pi, np.pi, 0.0, 0.0])
    np.testing.assert_allclose(plant.evaluate(x0, 0.0), 0.0, atol=1e-15)


def test_linearization_at_upright_matches_notes_fact_3():
    """l1=1/2, l2=3/4, m1=2, m2=1 (mu=3): A as in docs/paper.md, fact 3, eigenvalues ±1, ±2, v=(0,0,2,0)."""
    plant = get_plant("double_pendulum_cart")
    params = {"l1": 0.5, "l2": 0.75, "m1": 2.0, "m2": 1.0}
    A, B = _fd_jacobian(plant, [np.pi, np.pi, 0.0, 0.0], 0.0, params)
    A_expected = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [3, -1, 0, 0], [-2, 2, 0, 0]], dtype=float)
    np.testing.assert_allclose(A, A_expected, atol=1e-8)
    np.testing.assert_allclose(B[:, 0], [0.0, 0.0, 2.0, 0.0], atol=1e-8)
    eig = np.sort(np.linalg.eigvals(A).real)
    np.testing.assert_allclose(eig, [-2.0, -1.0, 1.0, 2.0], atol=1e-7)
    np.testing.assert_allclose(np.linalg.eigvals(A).imag, 0.0, atol=1e-7)


def test_linearization_at_upright_matches_sympy_for_random_params(lagrangian_rhs):
    """Finite-difference and analytic Jacobians of the plant = symbolic Jacobian of the Lagrangian derivation."""
    _, jac = lagrangian_rhs
    plant = get_plant("double_pendulum_cart")
    rng = np.random.default_rng(11)
    for _ in range(5):
        params = _random_params(rng)
        A_fd, B_fd = _fd_jacobian(plant, [np.pi, np.pi, 0.0, 0.0], 0.0, params)
        A_sym, B_sym = (np.array(M, dtype=float) for M in jac(*(params[k] for k in PARAM_NAMES)))
        scale = max(1.0, np.abs(A_sym).max())
        np.testing.assert_allclose(A_fd, A_sym, rtol=1e-6, atol=1e-7 * scale)
        np.testing.assert_allclose(B_fd, B_sym.reshape(B_fd.shape), rtol=1e-6, atol=1e-7 * scale)
        # and the plant's analytic jacobian (what linearize uses) to rounding error
        A_an, B_an = plant.jacobian(np.array([np.pi, np.pi, 0.0, 0.0]), np.zeros(1), plant.param_array(params))
        np.testing.assert_allclose(A_an, A_sym, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(B_an, B_sym.reshape(B_an.shape), rtol=0, atol=1e-12 * scale)


# --------------------------------------------------------------------------------------------
# normal form (paper §II, eq. (1))
# --------------------------------------------------------------------------------------------

def _normal_form_solution(t, x0, c, lam):
    return c + np.exp(lam * t) * (x0 - c)


def test_normal_form_rhs_is_the_closed_form():
    plant = get_plant("normal_form")
    rng = np.random.default_rng(5)
    for _ in range(50):
        lam2 = rng.uniform(0.1, 3.0)
        lam1 = lam2 * rng.uniform(1.01, 10.0)
        params = {"lambda1": lam1, "lambda2": lam2}
        assert plant.check_params(params) == []
        x = rng.normal(0.0, 2.0, 2)
        c = rng.uniform(-3.0, 3.0)
        got = plant.evaluate(x, c, params)
        np.testing.assert_allclose(got, [lam1 * (x[0] - c), lam2 * (x[1] - c)], rtol=1e-15, atol=1e-15)


def test_normal_form_closed_form_solution_solves_the_field():
    """d/dt of x_i(t) = c + exp(lambda_i t)(x_i(0) - c), by central differences, equals F(x(t))."""
    plant = get_plant("normal_form")
    rng = np.random.default_rng(6)
    h = 1e-5
    for _ in range(20):
        lam = np.array(sorted(rng.uniform(0.1, 3.0, 2), reverse=True))
        params = {"lambda1": lam[0], "lambda2": lam[1]}
        x0 = rng.normal(0.0, 1.0, 2)
        c = rng.uniform(-1.0, 1.0)
        t = rng.uniform(0.0, 2.0)
        xt = _normal_form_solution(t, x0, c, lam)
        dxdt = (_normal_form_solution(t + h, x0, c, lam) - _normal_form_solution(t - h, x0, c, lam)) / (2 * h)
        np.testing.assert_allclose(plant.evaluate(xt, c, params), dxdt, rtol=1e-8, atol=1e-9)
        # (c, c) is the equilibrium for control c
        np.testing.assert_allclose(plant.evaluate([c, c], c, params), 0.0, atol=1e-15)


def test_normal_form_integrates_to_closed_form():
    """A tight scipy integration of the plant's field lands on the closed-form solution."""
    from scipy.integrate import solve_ivp

    plant = get_plant("normal_form")
    params = {"lambda1": 2.0, "lambda2": 1.0}
    x0 = np.array([0.3, -0.2])
    c = 0.1
    t1 = 1.5
    sol = solve_ivp(lambda t, x: plant.evaluate(x, c, params, t), (0.0, t1), x0,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sol.y[:, -1], _normal_form_solution(t1, x0, c, np.array([2.0, 1.0])),
                               rtol=1e-9)


def test_normal_form_jacobian_matches_finite_differences():
    plant = get_plant("normal_form")
    assert plant.jacobian is not None
    rng = np.random.default_rng(8)
    for _ in range(5):
        params = {"lambda1": rng.uniform(1.5, 4.0), "lambda2": rng.uniform(0.1, 1.4)}
        pa = plant.param_array(params)
        x = rng.normal(0.0, 1.0, 2)
        c = rng.uniform(-1.0, 1.0)
        A_fd, B_fd = _fd_jacobian(plant, x, c, params)
        A, B = plant.jacobian(x, np.array([c]), pa)
        np.testing.assert_allclose(A, A_fd, atol=1e-8)
        np.testing.assert_allclose(np.asarray(B).reshape(B_fd.shape), B_fd, atol=1e-8)
