"""Basin survey: initial conditions (a grid or a sample) -> tiles -> parallel kernel -> outcomes.

The grid is the cartesian product of the swept axes in config order (``indexing='ij'``), flattened
in C order; coordinates that are not swept take their ``grid.fixed`` value, or the target's.
Points are integrated in tiles (blocks of consecutive flat points, :func:`tile_spans`) so progress
can be shown and a run can be written to disk tile by tile and resumed (:mod:`hybridstab.workflows.run`);
each point is independent (with noise, its random stream is chosen by its flat index), so the
results are identical for any tile size and thread count. A sampled survey (``sample:``) draws its
points instead (:class:`hybridstab.sampling.SampleDesign`, point i a pure function of the seed and
i) and reports fractions with confidence intervals (:mod:`hybridstab.sampling.intervals`). A
refined grid (``grid.refine``, :mod:`hybridstab.refine`) computes only the points near its basin
boundaries, in tiles of gathered points (arrays of flat indices), and infers the others.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import numba
import numpy as np

from .config import ConfigError, Experiment, LoadedConfig, state_defaults
from .execution.backends import LocalBackend, TileJob
from .points import PointResults
from .problem import Problem, build_problem
from .result import RefineRun, SampleRun, SurveyResult, category_fractions
from .sampling import SampleDesign, round_sizes

if TYPE_CHECKING:
    from .config import GridConfig, SampleConfig
    from .refine import Refined

#: Points per tile of a survey (the unit of progress, partial-file writes, resume and Ctrl-C).
#: Each tile ends with the lanes kernel draining its lanes; at 2048 points that drain cost ~30%
#: on the hybrid 201 x 201 survey (8.3 s against 6.3 s in one tile), at 8192 about 1%.
DEFAULT_TILE = 8192
#: a tile's worst case, in RK4 steps (points x horizon): Ctrl-C and SIGTERM are answered between
#: tiles, so a long horizon gets smaller tiles (at 30000 steps, the paper's, tiles stay 8192)
TILE_STEP_BUDGET = 2e9


def default_tile_size(n_steps: int) -> int:
    """:data:`DEFAULT_TILE` points, fewer when that many trajectories of ``n_steps`` steps would
    exceed :data:`TILE_STEP_BUDGET` (never fewer than one lane block, 64 points)."""
    return int(max(64, min(DEFAULT_TILE, TILE_STEP_BUDGET // max(1, n_steps))))


@dataclass(frozen=True)
class Grid:
    """Swept axes (names and values, config order), the fixed state values and the shape.

    ``directions[k]`` is the unit vector (in state coordinates) of axis k: a coordinate axis sets
    that coordinate to its value, a line axis (``along``) adds value * direction to the base state.
    """

    names: tuple[str, ...]
    values: tuple[np.ndarray, ...]
    base_state: np.ndarray
    axis_index: tuple[int, ...]          # state index of a coordinate axis, -1 for a line axis
    directions: tuple[np.ndarray, ...] = ()
    units: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.values)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape))

    def points(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Initial states of flat points ``start:stop`` (C order over the grid), shape (m, n)."""
        stop = self.n_points if stop is None else stop
        return self.points_at(np.arange(start, stop))

    def points_at(self, flat: np.ndarray) -> np.ndarray:
        """Initial states of the flat points ``flat`` (indices, C order over the grid), shape (m, n)."""
        flat = np.asarray(flat, dtype=np.int64)
        idx = np.unravel_index(flat, self.shape)
        x0 = np.tile(self.base_state, (len(flat), 1))
        for k, (j, vals) in enumerate(zip(self.axis_index, self.values)):
            if j >= 0:
                x0[:, j] = vals[idx[k]]
        for k, (j, vals) in enumerate(zip(self.axis_index, self.values)):
            if j < 0:
                x0 += vals[idx[k]][:, None] * self.directions[k][None, :]
        return np.ascontiguousarray(x0)

    def target_on_axes(self, target: np.ndarray) -> dict[str, float]:
        """Axis coordinates of ``target`` for the axes on which it can be placed: a coordinate
        axis always; a line axis when target - base lies along it."""
        out = {}
        for name, j, u in zip(self.names, self.axis_index, self.directions):
            if j >= 0:
                out[name] = float(target[j])
            else:
                d = np.asarray(target, dtype=float) - self.base_state
                s = float(d @ u)
                if np.allclose(d, s * u, atol=1e-12):
                    out[name] = s
        return out


def make_grid(exp: Experiment) -> Grid:
    """The grid of ``exp``: ``n`` evenly spaced values per axis from min to max inclusive."""
    plant = exp.plant_model
    return grid_of(exp.grid, plant.state_names, plant.state_units, state_defaults(exp))


def grid_of(cfg: "GridConfig", state_names: Sequence[str], state_units: Sequence[str],
            defaults: Mapping[str, float]) -> Grid:
    """The grid of a ``grid:`` config over the states ``state_names`` (with ``state_units``);
    coordinates neither swept nor fixed take ``defaults`` (the target). Plain data only: a stored
    result's grid is rebuilt with this, without its plant. ValueError naming the axis when one
    is not a state coordinate."""
    names_of_states = list(state_names)
    base = {k: float(v) for k, v in defaults.items()}
    base.update(cfg.fixed)
    names = tuple(cfg.axes)
    values = tuple(np.linspace(a.min, a.max, a.n) for a in cfg.axes.values())
    index, directions, units = [], [], []
    for name, a in cfg.axes.items():
        u = np.zeros(len(names_of_states))
        if a.along is None:
            j = _state_index(names_of_states, name, f"grid.axes.{name}")
            u[j] = 1.0
            index.append(j)
            units.append(state_units[j])
        else:
            for k, w in a.along.items():
                u[_state_index(names_of_states, k, f"grid.axes.{name}.along.{k}")] = w
            u /= math.hypot(*u)           # |u| without overflow or underflow of the squares
            index.append(-1)
            involved = {state_units[j] for j in np.flatnonzero(u)}
            units.append(involved.pop() if len(involved) == 1 else "")
        directions.append(u)
    return Grid(names, values, np.array([base[s] for s in names_of_states], dtype=float),
                tuple(index), tuple(directions), tuple(units))


def _state_index(state_names: list[str], name: str, key: str) -> int:
    if name not in state_names:
        raise ValueError(f"key {key}: {name[:40]!r} is not one of the states ({', '.join(state_names)[:200]})")
    return state_names.index(name)


def make_design(exp: Experiment, n_points: int | None = None) -> SampleDesign:
    """The sample design of ``exp`` (its ``sample:``), sized ``n_points`` (default: the first
    round, ``n`` rounded up to whole replicates; see :func:`hybridstab.sampling.round_sizes`)."""
    plant = exp.plant_model
    if n_points is None:
        n_points = sample_rounds(exp)[0]
    return sample_design_of(exp.sample, plant.state_names, plant.state_units, state_defaults(exp), n_points)


def sample_design_of(cfg: "SampleConfig", state_names: Sequence[str], state_units: Sequence[str],
                     defaults: Mapping[str, float], n_points: int) -> SampleDesign:
    """The design of a ``sample:`` config of ``n_points`` points over the states ``state_names``
    (plain data only, like :func:`grid_of`)."""
    names_of_states = list(state_names)
    base = {k: float(v) for k, v in defaults.items()}
    base.update(cfg.fixed)
    names = tuple(cfg.region)
    index = tuple(_state_index(names_of_states, k, f"sample.region.{k}") for k in names)
    law = tuple("normal" if spec.normal is not None else "uniform" for spec in cfg.region.values())
    a = np.array([spec.normal.mean if spec.normal is not None else spec.min for spec in cfg.region.values()])
    b = np.array([spec.normal.std if spec.normal is not None else spec.max for spec in cfg.region.values()])
    return SampleDesign(cfg.method, cfg.seed, names, index, law, a, b,
                        np.array([base[s] for s in names_of_states], dtype=float), cfg.scramblings,
                        int(n_points), tuple(state_units[j] for j in index))


#: points of precision mode when ``n_max`` is not given
DEFAULT_N_MAX = 1_000_000


def sample_rounds(exp: Experiment) -> list[int]:
    """Sizes of the rounds of a sampled survey: one, or doubling up to ``n_max`` with ``precision``."""
    cfg = exp.sample
    n_max = None if cfg.precision is None else (cfg.n_max if cfg.n_max is not None else max(cfg.n, DEFAULT_N_MAX))
    return round_sizes(cfg.method, cfg.n, cfg.scramblings, n_max)


#: keys of ``sample`` that size a run without changing any of its points
SIZE_KEYS = ("n", "precision", "n_max")


def points_sha256(loaded: LoadedConfig) -> str:
    """What fixes the per-point results: a grid survey's config hash; for a sampled survey the hash
    of its config without the size keys (:data:`SIZE_KEYS`) and, for scipy's quasi-random designs,
    with scipy's version, so that runs differing only in size share their points (extension)."""
    exp = loaded.experiment
    if not exp.sampled:
        return loaded.sha256
    import hashlib

    import yaml

    data = exp.model_dump(mode="json")
    data["sample"] = {k: v for k, v in data["sample"].items() if k not in SIZE_KEYS}
    if exp.sample.method != "uniform":
        import scipy

        data["sample"]["scipy"] = scipy.__version__
    return hashlib.sha256(yaml.safe_dump(data, sort_keys=False).encode()).hexdigest()


def initial_conditions(exp: Experiment) -> "Grid | SampleDesign":
    """The grid, or the (first round of the) sample, of ``exp``."""
    return make_design(exp) if exp.sample is not None else make_grid(exp)


def set_threads(threads: int | None) -> int:
    """Set numba's thread count (None: all available); returns the count in force."""
    limit = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        threads = limit
    if not 1 <= threads <= limit:
        raise ConfigError(f"--threads: expected an integer from 1 to {limit} (this machine's limit), got {threads}.")
    numba.set_num_threads(threads)
    return threads


def tile_spans(n_points: int, tile_size: int, todo: np.ndarray | None = None) -> list[tuple[int, int]]:
    """Tiles ``(start, stop)`` of consecutive flat points, at most ``tile_size`` long.

    Without ``todo`` the grid ``0 .. n_points`` is cut into consecutive tiles. With ``todo`` (a
    bool mask over the flat points) only the points it marks are covered: each maximal run of
    marked points is cut into tiles, so a resumed survey computes exactly the points not done.
    """
    if tile_size < 1:
        raise ConfigError(f"--tile-size: expected a positive integer, got {tile_size}.")
    if todo is None:
        runs = [(0, n_points)] if n_points else []
    else:
        todo = np.asarray(todo, dtype=bool)
        edges = np.flatnonzero(np.diff(np.concatenate(([0], todo.view(np.int8), [0]))))
        runs = list(zip(edges[0::2].tolist(), edges[1::2].tolist()))
    return [(s, min(stop, s + tile_size)) for start, stop in runs for s in range(start, stop, tile_size)]


def precision_met(points: PointResults, target_names: tuple[str, ...], design: SampleDesign,
                  confidence: float, precision: float) -> bool:
    """Whether every fraction of ``points`` (outcomes and targets) has a half-width <= ``precision``."""
    by_outcome, by_target = category_fractions(points, target_names, design, confidence)
    return all(f.half_width <= precision for f in (*by_outcome.values(), *by_target.values()))


def assemble(loaded: LoadedConfig, problem: Problem, design: "Grid | SampleDesign", arrays: PointResults, *,
             wall_seconds: float, threads: int, sample_run: SampleRun | None = None,
             refined: "Refined | None" = None) -> SurveyResult:
    """The :class:`SurveyResult` of a finished survey from its flat per-point arrays (of a refined
    grid: the computed points' values; the inferred points are filled here from ``refined``)."""
    exp = loaded.experiment
    refine_run = None
    if refined is not None:
        from .refine import fill_inferred

        arrays = fill_inferred(arrays, refined, len(problem.target_names))
        refine_run = RefineRun(levels=exp.grid.refine.levels, computed=refined.computed, by_level=refined.by_level)
    return SurveyResult(
        name=exp.name, config_yaml=loaded.yaml_text, config_sha256=loaded.sha256, design=design,
        state_names=problem.plant.state_names, state_units=problem.plant.state_units,
        target=problem.target,
        gains=problem.gains if exp.controller.linear is not None else None,
        normal=problem.normal if exp.controller.barriers is not None else None,
        points=arrays.reshaped(design.shape), wall_seconds=wall_seconds, threads=threads,
        target_names=problem.target_names, targets=problem.all_targets,
        mode_names=tuple(f"patch_{i}" for i in range(len(problem.levels))) + (("linear",) if problem.has_linear else ()),
        sample_run=sample_run, points_sha256=points_sha256(loaded), refine=refine_run,
    )


def sample_run_info(exp: Experiment, rounds, met: bool | None) -> SampleRun:
    """The :class:`SampleRun` of a sampled survey of ``exp`` that ran ``rounds``."""
    cfg = exp.sample
    return SampleRun(n_requested=cfg.n, rounds=tuple(int(r) for r in rounds), confidence=cfg.confidence,
                     precision=cfg.precision, precision_met=met,
                     n_max=None if cfg.precision is None else sample_rounds(exp)[-1])


def round_done(exp: Experiment, points: PointResults, target_names: tuple[str, ...], size: int) -> bool | None:
    """After a round of ``size`` points: None without precision (a fixed n), else whether it is met."""
    cfg = exp.sample
    if cfg.precision is None:
        return None
    return precision_met(points, target_names, make_design(exp, size), cfg.confidence, cfg.precision)


class SurveyInterrupted(Exception):
    """An in-memory survey stopped by its ``should_stop`` before every point was computed."""


def refine_in_memory(job: TileJob, exp: Experiment, arrays: PointResults, tile_size: int, backend, *,
                     progress: Callable[[int], None] | None = None,
                     should_stop: Callable[[], bool] | None = None) -> "Refined | None":
    """The refinement recursion of :mod:`hybridstab.refine` over the grid of ``job``, its computed
    points written into ``arrays`` (flat over the grid) by ``backend``; None when stopped."""
    from .refine import index_tiles, labels, refine

    def compute(level: int, indices: np.ndarray) -> bool:
        return backend.run_tiles(job, index_tiles(indices, tile_size), arrays.fill, progress=progress,
                                 should_stop=should_stop)

    n_targets = len(job.problem.target_names)
    return refine(job.design.shape, exp.grid.refine.levels, compute,
                  lambda indices: labels(arrays.outcome[indices], arrays.target[indices], n_targets))


def run_survey(loaded: LoadedConfig, *, threads: int | None = None, tile_size: int = DEFAULT_TILE,
               progress: Callable[[int], None] | None = None, problem: Problem | None = None,
               backend=None, should_stop: Callable[[], bool] | None = None) -> SurveyResult:
    """Integrate every point of ``loaded`` (its grid, or its sample in rounds) in memory.

    ``progress(k)`` is called as tiles run with the number of points finished. ``backend`` is
    where the tiles run (:mod:`hybridstab.execution`; default this process). When
    ``should_stop()`` turns true the survey ends with :class:`SurveyInterrupted`. (``hybridstab run``
    uses :func:`hybridstab.workflows.run.run_to_file` instead, which writes each tile to disk.)
    """
    exp = loaded.experiment
    backend = backend or LocalBackend()
    problem = problem or build_problem(exp)
    threads = backend.set_threads(threads)
    t0 = time.perf_counter()
    if not exp.sampled and exp.grid.refine is not None:
        grid = make_grid(exp)
        arrays = PointResults.empty(grid.n_points, problem.plant.n_states)
        refined = refine_in_memory(TileJob(problem, grid, loaded.yaml_text, exp.name), exp, arrays,
                                   backend.tile_size(grid.n_points, tile_size), backend, progress=progress,
                                   should_stop=should_stop)
        if refined is None:
            raise SurveyInterrupted(f"{exp.name}: stopped on request")
        return assemble(loaded, problem, grid, arrays, wall_seconds=time.perf_counter() - t0, threads=threads,
                        refined=refined)
    sizes = sample_rounds(exp) if exp.sampled else [make_grid(exp).n_points]
    arrays = PointResults.empty(0, problem.plant.n_states)
    rounds, met = [], None
    for size in sizes:
        done = arrays.size
        arrays = arrays.resized(size)
        design = make_design(exp, size) if exp.sampled else make_grid(exp)
        job = TileJob(problem, design, loaded.yaml_text, exp.name)
        if not backend.run_tiles(job, tile_spans(size, backend.tile_size(size, tile_size),
                                                 todo=np.arange(size) >= done),
                                 arrays.fill, progress=progress, should_stop=should_stop):
            raise SurveyInterrupted(f"{exp.name}: stopped on request")
        rounds.append(size)
        if exp.sampled:
            met = round_done(exp, arrays, problem.target_names, size)
            if met is not False:
                break
    return assemble(loaded, problem, design, arrays, wall_seconds=time.perf_counter() - t0, threads=threads,
                    sample_run=sample_run_info(exp, rounds, met) if exp.sampled else None)
