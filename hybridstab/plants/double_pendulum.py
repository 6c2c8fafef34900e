"""Double pendulum on a zero-mass cart with controlled horizontal acceleration (paper §IV).

Two point masses m1, m2 on massless rods l1, l2; body 1 hangs from the fulcrum, body 2 from
body 1. Units with gravity g = 1; angles q1, q2 are measured from the downward vertical, so the
upright equilibrium is q1 = q2 = pi, p1 = p2 = 0. As NOTES.md (fact 3) records, q' = p: the p's
are angular velocities. With mu = 1 + m1/m2, D = mu - cos^2(q1 - q2) and control alpha (the
fulcrum's horizontal acceleration):

    q1' = p1,   q2' = p2
    p1' = [ sin q2 cos(q1-q2) - mu sin q1 - (l2 p2^2 + l1 p1^2 cos(q1-q2)) sin(q1-q2)
            + alpha (-mu cos q1 + cos q2 cos(q1-q2)) ] / (l1 D)
    p2' = [ mu (sin q1 cos(q1-q2) - sin q2) + (mu l1 p1^2 + l2 p2^2 cos(q1-q2)) sin(q1-q2)
            + alpha (-mu cos q2 + mu cos q1 cos(q1-q2)) ] / (l2 D)

The right-hand side evaluates four transcendental functions, not six: sin and cos of q1 - q2
follow from those of q1 and q2 by the angle-difference identities.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .base import RHS_LANES_SIGNATURE, RHS_SIGNATURE, Plant, lazy_njit

PARAM_NAMES = ("l1", "l2", "m1", "m2")
DEFAULT_PARAMS = {"l1": 0.5, "l2": 0.75, "m1": 2.0, "m2": 1.0}


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(s1, c1, s2, c2, p1, p2, alpha, l1, l2, mu):
    """(p1', p2') of the module docstring from sin / cos of q1, q2 (one formula for both RHS)."""
    sd = s1 * c2 - c1 * s2
    cd = c1 * c2 + s1 * s2
    den = mu - cd * cd
    pp1 = p1 * p1
    pp2 = p2 * p2
    num1 = s2 * cd - mu * s1 - (l2 * pp2 + l1 * pp1 * cd) * sd + alpha * (c2 * cd - mu * c1)
    num2 = mu * (s1 * cd - s2) + (mu * l1 * pp1 + l2 * pp2 * cd) * sd + alpha * mu * (c1 * cd - c2)
    return num1 / (l1 * den), num2 / (l2 * den)


@njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def double_pendulum_rhs(t, x, u, params, dxdt):
    """Write the §IV vector field at state ``x = (q1, q2, p1, p2)`` and control ``u = (alpha,)``."""
    l1 = params[0]
    l2 = params[1]
    mu = 1.0 + params[2] / params[3]
    q1 = x[0]
    q2 = x[1]
    p1 = x[2]
    p2 = x[3]
    alpha = u[0]
    dxdt[0] = p1
    dxdt[1] = p2
    dxdt[2], dxdt[3] = accelerations(math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2), p1, p2, alpha,
                                     l1, l2, mu)


# fdlibm's __kernel_sin / __kernel_cos coefficients (|x| <= pi/4, polynomial error <= 2^-58) and
# pi/2 in three parts for the Cody-Waite reduction (e_rem_pio2.c)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21
_INV_PIO2 = 6.36619772367581382433e-01


@njit(cache=True, error_model="numpy")
def sincos(x):
    """(sin x, cos x) without branches, so a loop over lanes vectorizes.

    x = k pi/2 + r with |r| <= pi/4 (three-part Cody-Waite reduction, exact products for
    |k| < 2^20, i.e. |x| < 1.6e6), fdlibm's kernel polynomials on r, the quadrant k mod 4 applied
    by selects. tests/test_lanes.py bounds the error against numpy at 2 ulp for |x| <= 1e5.
    """
    kf = math.floor(x * _INV_PIO2 + 0.5)
    r = ((x - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_2T
    z = r * r
    s = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    q = np.int64(kf) & 3
    odd = (q & 1) == 1
    ss = c if odd else s
    cc = s if odd else c
    ss = -ss if (q & 2) != 0 else ss
    cc = -cc if ((q + 1) & 2) != 0 else cc
    return ss, cc


@lazy_njit(RHS_LANES_SIGNATURE, error_model="numpy")
def double_pendulum_rhs_lanes(t, X, U, params, DX):
    """``double_pendulum_rhs`` for every lane (column) of X, with the branch-free ``sincos``
    instead of libm's (so the loop vectorizes; results differ from ``rhs`` by a few ulp)."""
    l1 = params[0]
    l2 = params[1]
    mu = 1.0 + params[2] / params[3]
    for i in range(X.shape[1]):
        s1, c1 = sincos(X[0, i])
        s2, c2 = sincos(X[1, i])
        p1 = X[2, i]
        p2 = X[3, i]
        a1, a2 = accelerations(s1, c1, s2, c2, p1, p2, U[i], l1, l2, mu)
        DX[0, i] = p1
        DX[1, i] = p2
        DX[2, i] = a1
        DX[3, i] = a2


def _upright(params: np.ndarray) -> np.ndarray:
    return np.array([math.pi, math.pi, 0.0, 0.0])


def _check(params) -> list[str]:
    errors = []
    for k in PARAM_NAMES:
        if not params[k] > 0:
            errors.append(f"{k} must be positive, got {params[k]!r}")
    return errors


DOUBLE_PENDULUM = Plant(
    name="double_pendulum_cart",
    description="inverted double pendulum on a zero-mass cart, control = fulcrum acceleration (paper §IV)",
    state_names=("q1", "q2", "p1", "p2"),
    state_units=("rad", "rad", "rad/s", "rad/s"),
    angles=("q1", "q2"),
    control_names=("alpha",),
    param_names=PARAM_NAMES,
    default_params=DEFAULT_PARAMS,
    rhs=double_pendulum_rhs,
    upright=_upright,
    check_params=_check,
    rhs_lanes=double_pendulum_rhs_lanes,
)
