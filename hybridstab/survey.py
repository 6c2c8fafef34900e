"""Basin survey: grid of initial conditions -> tiles -> parallel kernel -> outcome arrays.

The grid is the cartesian product of the swept axes in config order (``indexing='ij'``), flattened
in C order; coordinates that are not swept take their ``grid.fixed`` value, or the target's.
Points are integrated in tiles (blocks of consecutive points) so progress can be shown; each point
is independent, so the results are identical for any tile size and thread count.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

from .config import ConfigError, Experiment, LoadedConfig, state_defaults
from .kernel import OUTCOME_NAMES, run_batch
from .problem import Problem, build_problem

DEFAULT_TILE = 2048


@dataclass(frozen=True)
class Grid:
    """Swept axes (names and values, config order), the fixed state values and the shape."""

    names: tuple[str, ...]
    values: tuple[np.ndarray, ...]
    base_state: np.ndarray
    axis_index: tuple[int, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.values)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape))

    def points(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Initial states of flat points ``start:stop`` (C order over the grid), shape (m, n)."""
        stop = self.n_points if stop is None else stop
        flat = np.arange(start, stop)
        idx = np.unravel_index(flat, self.shape)
        x0 = np.tile(self.base_state, (len(flat), 1))
        for k, (j, vals) in enumerate(zip(self.axis_index, self.values)):
            x0[:, j] = vals[idx[k]]
        return np.ascontiguousarray(x0)


def make_grid(exp: Experiment) -> Grid:
    """The grid of ``exp``: ``n`` evenly spaced values per axis from min to max inclusive."""
    plant = exp.plant_model
    base = dict(state_defaults(exp))
    base.update(exp.grid.fixed)
    names = tuple(exp.grid.axes)
    values = tuple(np.linspace(a.min, a.max, a.n) for a in exp.grid.axes.values())
    return Grid(names, values, np.array([base[s] for s in plant.state_names], dtype=float),
                tuple(plant.state_names.index(nm) for nm in names))


@dataclass(frozen=True)
class SurveyResult:
    """A finished survey: per-point arrays shaped like the grid, and its summary."""

    name: str
    config_yaml: str
    config_sha256: str
    grid: Grid
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    target: np.ndarray
    gains: np.ndarray | None
    normal: np.ndarray | None
    outcome: np.ndarray
    time_to_capture: np.ndarray
    final_state: np.ndarray
    final_mode: np.ndarray
    switches: np.ndarray
    steps: np.ndarray
    wall_seconds: float
    threads: int
    extra: dict = field(default_factory=dict)

    @property
    def counts(self) -> dict[str, int]:
        c = np.bincount(self.outcome.ravel(), minlength=len(OUTCOME_NAMES))
        return {name: int(c[i]) for i, name in enumerate(OUTCOME_NAMES)}

    @property
    def captured_fraction(self) -> float:
        return self.counts["captured"] / self.outcome.size

    def summary(self) -> dict:
        """The JSON summary (``run --json`` prints it with ``output`` added)."""
        steps = int(self.steps.sum())
        return {
            "name": self.name,
            "n_points": int(self.outcome.size),
            "grid_shape": list(self.grid.shape),
            "axes": {n: [float(v[0]), float(v[-1]), len(v)] for n, v in zip(self.grid.names, self.grid.values)},
            "counts": self.counts,
            "captured_fraction": self.captured_fraction,
            "wall_seconds": self.wall_seconds,
            "threads": self.threads,
            "rk4_steps": steps,
            "steps_per_second": steps / self.wall_seconds if self.wall_seconds > 0 else None,
            "config_sha256": self.config_sha256,
        }


def set_threads(threads: int | None) -> int:
    """Set numba's thread count (None: all available); returns the count in force."""
    limit = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        threads = limit
    if not 1 <= threads <= limit:
        raise ConfigError(f"--threads: expected an integer from 1 to {limit} (this machine's limit), got {threads}.")
    numba.set_num_threads(threads)
    return threads


def run_survey(loaded: LoadedConfig, *, threads: int | None = None, tile_size: int = DEFAULT_TILE,
               progress: Callable[[int], None] | None = None, problem: Problem | None = None) -> SurveyResult:
    """Integrate every grid point of ``loaded`` and collect the outcomes.

    ``progress(k)`` is called after each tile with the number of points it finished.
    """
    exp = loaded.experiment
    problem = problem or build_problem(exp)
    grid = make_grid(exp)
    threads = set_threads(threads)
    n, dim = grid.n_points, problem.plant.n_states
    outcome = np.empty(n, dtype=np.int8)
    t_cap = np.empty(n)
    final = np.empty((n, dim))
    mode = np.empty(n, dtype=np.int32)
    switches = np.empty(n, dtype=np.int32)
    steps = np.empty(n, dtype=np.int64)
    t0 = time.perf_counter()
    for start in range(0, n, tile_size):
        stop = min(n, start + tile_size)
        r = run_batch(problem, grid.points(start, stop))
        outcome[start:stop] = r.outcome
        t_cap[start:stop] = r.t_capture
        final[start:stop] = r.final_state
        mode[start:stop] = r.final_mode
        switches[start:stop] = r.switches
        steps[start:stop] = r.steps
        if progress is not None:
            progress(stop - start)
    wall = time.perf_counter() - t0
    shape = grid.shape
    lin = exp.controller.linear
    return SurveyResult(
        name=exp.name, config_yaml=loaded.yaml_text, config_sha256=loaded.sha256, grid=grid,
        state_names=problem.plant.state_names, state_units=problem.plant.state_units,
        target=problem.target,
        gains=problem.gains if lin is not None else None,
        normal=problem.normal if exp.controller.barriers is not None else None,
        outcome=outcome.reshape(shape), time_to_capture=t_cap.reshape(shape),
        final_state=final.reshape(shape + (dim,)), final_mode=mode.reshape(shape),
        switches=switches.reshape(shape), steps=steps.reshape(shape), wall_seconds=wall, threads=threads,
    )
