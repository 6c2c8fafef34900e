"""Double pendulum on a zero-mass cart with controlled horizontal acceleration (paper §IV).

Two point masses m1, m2 on massless rods l1, l2; body 1 hangs from the fulcrum, body 2 from
body 1. Units with gravity g = 1; angles q1, q2 are measured from the downward vertical, so the
upright equilibrium is q1 = q2 = pi, p1 = p2 = 0. As docs/paper.md (fact 3) records, q' = p: the p's
are angular velocities. With mu = 1 + m1/m2, D = mu - cos^2(q1 - q2) and control alpha (the
fulcrum's horizontal acceleration):

    q1' = p1,   q2' = p2
    p1' = [ sin q2 cos(q1-q2) - mu sin q1 - (l2 p2^2 + l1 p1^2 cos(q1-q2)) sin(q1-q2)
            + alpha (-mu cos q1 + cos q2 cos(q1-q2)) ] / (l1 D)
    p2' = [ mu (sin q1 cos(q1-q2) - sin q2) + (mu l1 p1^2 + l2 p2^2 cos(q1-q2)) sin(q1-q2)
            + alpha (-mu cos q2 + mu cos q1 cos(q1-q2)) ] / (l2 D)

The right-hand side evaluates four transcendental functions, not six: sin and cos of q1 - q2
follow from those of q1 and q2 by the angle-difference identities. They come from a branch-free
sin/cos of our own (fdlibm's kernel polynomials, within 2 ulp of libm), not from libm: the same
code then serves one trajectory at a time and lanes of trajectories, and vectorizes in the latter.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .base import RHS_LANES_SIGNATURE, RHS_SIGNATURE, Plant, lazy_njit
# fdlibm's kernel polynomials' coefficients (fixed numbers: that the cache does not watch the file
# they are written in does not matter)
from ..sincos_coefficients import C1, C2, C3, C4, C5, C6, S1, S2, S3, S4, S5, S6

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


# pi/2 in three parts for the Cody-Waite reduction (e_rem_pio2.c)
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
    s = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    q = np.int64(kf) & 3
    odd = (q & 1) == 1
    ss = c if odd else s
    cc = s if odd else c
    ss = -ss if (q & 2) != 0 else ss
    cc = -cc if ((q + 1) & 2) != 0 else cc
    return ss, cc


@lazy_njit(RHS_SIGNATURE, error_model="numpy")
def double_pendulum_rhs(t, x, u, params, dxdt):
    """Write the §IV vector field at state ``x = (q1, q2, p1, p2)`` and control ``u = (alpha,)``.

    sin / cos come from the branch-free ``sincos`` below, the same as in ``rhs_lanes``, so the
    reference and lanes kernels compute bitwise the same trajectories."""
    l1 = params[0]
    l2 = params[1]
    mu = 1.0 + params[2] / params[3]
    s1, c1 = sincos(x[0])
    s2, c2 = sincos(x[1])
    p1 = x[2]
    p2 = x[3]
    dxdt[0] = p1
    dxdt[1] = p2
    dxdt[2], dxdt[3] = accelerations(s1, c1, s2, c2, p1, p2, u[0], l1, l2, mu)


@lazy_njit(RHS_LANES_SIGNATURE, error_model="numpy")
def double_pendulum_rhs_lanes(t, X, U, params, DX):
    """``double_pendulum_rhs`` for every lane (column) of X (the same arithmetic; the branch-free
    ``sincos`` lets the loop over lanes vectorize)."""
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


def _jacobian(x, u, params):
    """(A, B) = (dF/dx, dF/dalpha) of the module docstring's field, analytically (plain numpy).

    With a_i = num_i / (l_i D) the accelerations of ``accelerations``: d a_i = (d num_i - a_i l_i dD) / (l_i D),
    where d sin(q1-q2) = cos(q1-q2) (dq1 - dq2), d cos(q1-q2) = -sin(q1-q2) (dq1 - dq2) and
    dD = -2 cos(q1-q2) d cos(q1-q2). tests/test_design_linearize.py checks it against finite
    differences and sympy.
    """
    l1, l2, m1, m2 = (float(v) for v in params[:4])
    mu = 1.0 + m1 / m2
    q1, q2, p1, p2 = (float(v) for v in x[:4])
    alpha = float(u[0])
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    sd = s1 * c2 - c1 * s2                     # sin(q1 - q2)
    cd = c1 * c2 + s1 * s2                     # cos(q1 - q2)
    den = mu - cd * cd
    pp1, pp2 = p1 * p1, p2 * p2
    k1 = l2 * pp2 + l1 * pp1 * cd              # p1' numerator: ... - k1 sd ...
    k2 = mu * l1 * pp1 + l2 * pp2 * cd         # p2' numerator: ... + k2 sd ...
    num1 = s2 * cd - mu * s1 - k1 * sd + alpha * (c2 * cd - mu * c1)
    num2 = mu * (s1 * cd - s2) + k2 * sd + alpha * mu * (c1 * cd - c2)
    a1, a2 = num1 / (l1 * den), num2 / (l2 * den)
    # derivatives with respect to q1 (d/dq2 of sd, cd, D is minus these)
    dsd, dcd = cd, -sd
    dden = -2.0 * cd * dcd
    n1_q1 = s2 * dcd - mu * c1 - (l1 * pp1 * dcd) * sd - k1 * dsd + alpha * (c2 * dcd + mu * s1)
    n1_q2 = c2 * cd - s2 * dcd + (l1 * pp1 * dcd) * sd + k1 * dsd + alpha * (-s2 * cd - c2 * dcd)
    n2_q1 = mu * (c1 * cd + s1 * dcd) + (l2 * pp2 * dcd) * sd + k2 * dsd + alpha * mu * (-s1 * cd + c1 * dcd)
    n2_q2 = mu * (-s1 * dcd - c2) - (l2 * pp2 * dcd) * sd - k2 * dsd + alpha * mu * (-c1 * dcd + s2)
    n1_p1, n1_p2 = -2.0 * l1 * p1 * cd * sd, -2.0 * l2 * p2 * sd
    n2_p1, n2_p2 = 2.0 * mu * l1 * p1 * sd, 2.0 * l2 * p2 * cd * sd
    n1_al, n2_al = c2 * cd - mu * c1, mu * (c1 * cd - c2)
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2] = [(n1_q1 - a1 * l1 * dden) / (l1 * den), (n1_q2 + a1 * l1 * dden) / (l1 * den),
            n1_p1 / (l1 * den), n1_p2 / (l1 * den)]
    A[3] = [(n2_q1 - a2 * l2 * dden) / (l2 * den), (n2_q2 + a2 * l2 * dden) / (l2 * den),
            n2_p1 / (l2 * den), n2_p2 / (l2 * den)]
    B = np.array([[0.0], [0.0], [n1_al / (l1 * den)], [n2_al / (l2 * den)]])
    return A, B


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
    jacobian=_jacobian,
    rhs_lanes=double_pendulum_rhs_lanes,
)
