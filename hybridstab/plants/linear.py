"""A planar linear system  x' = A x + b u  (parameters a11, a12, a21, a22, b1, b2).

Not from the paper: a reference plant with a closed-form flow, exp(tA), used to check the
integrator's order and the switching logic against exact solutions.
"""

from __future__ import annotations

import numpy as np

from .base import RHS_LANES_SIGNATURE, RHS_SIGNATURE, Plant, lazy_njit


@lazy_njit(RHS_SIGNATURE, error_model="numpy")
def linear_rhs(t, x, u, params, dxdt):
    """Write A x + b u with A = [[a11, a12], [a21, a22]], b = (b1, b2) read from ``params``."""
    dxdt[0] = params[0] * x[0] + params[1] * x[1] + params[4] * u[0]
    dxdt[1] = params[2] * x[0] + params[3] * x[1] + params[5] * u[0]


@lazy_njit(RHS_LANES_SIGNATURE, error_model="numpy")
def linear_rhs_lanes(t, X, U, params, DX):
    """``linear_rhs`` for every lane (column) of X, the same arithmetic in the same order."""
    for i in range(X.shape[1]):
        DX[0, i] = params[0] * X[0, i] + params[1] * X[1, i] + params[4] * U[i]
        DX[1, i] = params[2] * X[0, i] + params[3] * X[1, i] + params[5] * U[i]


def _jacobian(x, u, params):
    p = np.asarray(params, dtype=float)
    return p[:4].reshape(2, 2), p[4:6].reshape(2, 1)


LINEAR_2D = Plant(
    name="linear_2d",
    description="planar linear system x' = A x + b u (a reference with a closed-form flow)",
    state_names=("x1", "x2"),
    state_units=("", ""),
    angles=(),
    control_names=("u",),
    param_names=("a11", "a12", "a21", "a22", "b1", "b2"),
    default_params={"a11": 0.0, "a12": 1.0, "a21": -1.0, "a22": 0.0, "b1": 0.0, "b2": 1.0},
    rhs=linear_rhs,
    upright=lambda params: np.zeros(2),
    jacobian=_jacobian,
    rhs_lanes=linear_rhs_lanes,
)
