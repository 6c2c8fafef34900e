"""The planar normal form of paper §II, eq. (1):  x_i' = lambda_i (x_i - c),  i = 1, 2.

The control c moves the (source) equilibrium (c, c) along the diagonal, the "control line".
Parameters lambda1 > lambda2 > 0. Solutions: x_i(t) = c + exp(lambda_i t) (x_i(0) - c).
The origin, the equilibrium for c = 0, is the target.
"""

from __future__ import annotations

import numpy as np

from .base import RHS_LANES_SIGNATURE, RHS_SIGNATURE, Plant, lazy_njit


@lazy_njit(RHS_SIGNATURE, error_model="numpy")
def normal_form_rhs(t, x, u, params, dxdt):
    """Write (lambda1 (x1 - c), lambda2 (x2 - c)) for ``u = (c,)``, ``params = (lambda1, lambda2)``."""
    c = u[0]
    dxdt[0] = params[0] * (x[0] - c)
    dxdt[1] = params[1] * (x[1] - c)


@lazy_njit(RHS_LANES_SIGNATURE, error_model="numpy")
def normal_form_rhs_lanes(t, X, U, params, DX):
    """``normal_form_rhs`` for every lane (column) of X, the same arithmetic."""
    for i in range(X.shape[1]):
        DX[0, i] = params[0] * (X[0, i] - U[i])
        DX[1, i] = params[1] * (X[1, i] - U[i])


def _jacobian(x, u, params):
    lam1, lam2 = float(params[0]), float(params[1])
    return np.diag([lam1, lam2]), np.array([[-lam1], [-lam2]])


def _check(params) -> list[str]:
    if not params["lambda1"] > params["lambda2"] > 0:
        return [f"expected lambda1 > lambda2 > 0, got lambda1={params['lambda1']!r}, lambda2={params['lambda2']!r}"]
    return []


NORMAL_FORM = Plant(
    name="normal_form",
    description="planar normal form x_i' = lambda_i (x_i - c) of paper §II, eq. (1)",
    state_names=("x1", "x2"),
    state_units=("", ""),
    angles=(),
    control_names=("c",),
    param_names=("lambda1", "lambda2"),
    default_params={"lambda1": 2.0, "lambda2": 1.0},
    rhs=normal_form_rhs,
    upright=lambda params: np.zeros(2),
    check_params=_check,
    jacobian=_jacobian,
    rhs_lanes=normal_form_rhs_lanes,
)
