"""A damped pendulum driven by a constant torque, theta'' = -c theta' - sin(theta) + tau: with
tau > 1 it has no equilibrium and rotates for ever (theta grows without bound, a periodic orbit on
the circle), the observing kernel's case of an angle coordinate that must be wrapped."""

import math

import numpy as np

from hybridstab.plants import RHS_SIGNATURE, Plant, lazy_njit


@lazy_njit(RHS_SIGNATURE, error_model="numpy")
def rhs(t, x, u, params, dxdt):
    dxdt[0] = x[1]
    dxdt[1] = -params[0] * x[1] - math.sin(x[0]) + params[1] + u[0]


PLANT = Plant(
    name="driven_pendulum", description="a damped pendulum driven by a constant torque",
    state_names=("theta", "omega"), state_units=("rad", "rad/s"), angles=("theta",),
    control_names=("u",), param_names=("c", "tau"), default_params={"c": 0.1, "tau": 1.5},
    rhs=rhs, upright=lambda params: np.zeros(2),
)
