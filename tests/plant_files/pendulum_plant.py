"""A plant written in Python, as a user would for the ``plant: {python: ...}`` route or an entry
point: a pendulum with friction whose pivot is driven, theta'' = -c theta' - sin(theta) + u."""

import math

import numpy as np

from hybridstab.plants import RHS_LANES_SIGNATURE, RHS_SIGNATURE, Plant, lazy_njit


@lazy_njit(RHS_SIGNATURE, error_model="numpy")
def rhs(t, x, u, params, dxdt):
    dxdt[0] = x[1]
    dxdt[1] = -params[0] * x[1] - math.sin(x[0]) + u[0]


@lazy_njit(RHS_LANES_SIGNATURE, error_model="numpy")
def rhs_lanes(t, X, U, params, DX):
    for i in range(X.shape[1]):
        DX[0, i] = X[1, i]
        DX[1, i] = -params[0] * X[1, i] - math.sin(X[0, i]) + U[i]


def jacobian(x, u, params):
    return np.array([[0.0, 1.0], [-math.cos(x[0]), -params[0]]]), np.array([[0.0], [1.0]])


PLANT = Plant(
    name="user_pendulum", description="a pendulum with friction, written in Python",
    state_names=("theta", "omega"), state_units=("rad", "rad/s"), angles=("theta",),
    control_names=("u",), param_names=("c",), default_params={"c": 0.5},
    rhs=rhs, upright=lambda params: np.zeros(2), jacobian=jacobian, rhs_lanes=rhs_lanes,
)
