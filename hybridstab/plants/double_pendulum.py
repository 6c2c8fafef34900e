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

from .base import RHS_SIGNATURE, Plant

PARAM_NAMES = ("l1", "l2", "m1", "m2")
DEFAULT_PARAMS = {"l1": 0.5, "l2": 0.75, "m1": 2.0, "m2": 1.0}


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
    s1 = math.sin(q1)
    c1 = math.cos(q1)
    s2 = math.sin(q2)
    c2 = math.cos(q2)
    sd = s1 * c2 - c1 * s2
    cd = c1 * c2 + s1 * s2
    den = mu - cd * cd
    pp1 = p1 * p1
    pp2 = p2 * p2
    num1 = s2 * cd - mu * s1 - (l2 * pp2 + l1 * pp1 * cd) * sd + alpha * (c2 * cd - mu * c1)
    num2 = mu * (s1 * cd - s2) + (mu * l1 * pp1 + l2 * pp2 * cd) * sd + alpha * mu * (c1 * cd - c2)
    dxdt[0] = p1
    dxdt[1] = p2
    dxdt[2] = num1 / (l1 * den)
    dxdt[3] = num2 / (l2 * den)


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
)
