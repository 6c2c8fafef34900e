"""One recorded trajectory of an experiment: :func:`record_trajectory` integrates one initial
state with the experiment's controller (:func:`hybridstab.kernel.run_trajectory`, the same
kernel as the basin survey) over the config's horizon and returns it as a
:class:`~hybridstab.kernel.record.Trajectory` that also names the config it ran. Its file is
:mod:`hybridstab.io.trajectories`; ``--x0`` is read by :func:`hybridstab.arguments.parse_x0`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .config import ConfigError, LoadedConfig
from .kernel import run_trajectory
from .kernel.record import Trajectory
from .problem import Problem, build_problem

__all__ = ["MAX_RECORD_GIB", "record_trajectory"]


#: the most memory one recorded trajectory may take
MAX_RECORD_GIB = 2.0


def record_trajectory(loaded: LoadedConfig, x0, problem: Problem | None = None) -> Trajectory:
    """Integrate one trajectory of ``loaded`` from ``x0`` over the config's horizon."""
    exp = loaded.experiment
    plant = exp.plant_model
    x0 = np.asarray(x0, dtype=np.float64).ravel()
    if x0.shape[0] != plant.n_states:
        raise ConfigError(f"x0: expected {plant.n_states} values ({', '.join(plant.state_names)}), "
                          f"got {x0.shape[0]}.")
    need = (problem.n_steps if problem is not None else exp.integrator.n_steps) + 1
    gib = need * (plant.n_states + 5) * 8 / 2 ** 30     # the recorded x, t, mode, u, h, distance
    if gib > MAX_RECORD_GIB:
        raise ConfigError(f"integrator.t_max / dt: recording {need:.3g} steps of one trajectory needs about "
                          f"{gib:.3g} GiB; at most {MAX_RECORD_GIB:g} GiB is recorded (lower t_max, e.g. "
                          "trajectory --t-max, or raise dt).")
    problem = build_problem(exp) if problem is None else problem
    return dataclasses.replace(run_trajectory(problem, x0), name=exp.name, t_max=float(exp.integrator.t_max),
                               config_yaml=loaded.yaml_text, config_sha256=loaded.sha256)
