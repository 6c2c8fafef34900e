"""The survey driver: one way through a survey, whatever keeps its points.

:class:`SurveyDriver` owns everything a survey does between its config and its result: the
problem and the compiled kernel, the thread count, the initial conditions (a grid, a refined
grid's levels, or a sample's rounds up to a precision), the tiles, where they run (the backend:
this process or a cluster, :mod:`hybridstab.execution`), progress and stop requests. The points
go to a *sink* (:mod:`hybridstab.surveys.sinks`), which keeps them and says which are done:

* ``done``: bool flags over the points of the round (flat), true where a point is finished;
* ``preferred_tile_size``: the tile size to use when none is asked for (None: the default);
* ``start_round(design, size, tile_size)``: make room for the ``size`` points of ``design``
  (the points done so far stay done);
* ``write(where, results)``: keep a finished tile (``where``: a slice or gathered flat indices;
  a tile cut short by a stop holds outcome -1 at its unfinished points, which stay to do);
* ``labels(indices, n_targets)``: :func:`hybridstab.refine.labels` of computed points;
* ``points_at(indices)``: the results of computed points (flat, increasing indices), in memory;
* ``final_points(size, refined)``: the flat results of the first ``size`` points, checked, a
  refined grid's inferred points filled (:class:`~hybridstab.points.PointResults` in memory, or
  :class:`~hybridstab.points.StoredPoints` read on demand);
* ``wall_seconds()``: the compute time of the survey's points;
* ``finish(result)`` with the assembled :class:`SurveyResult`, returning the result to hand back
  (its points where the sink keeps them), then ``close()`` (also when the survey stops or fails).

Each point is independent of the others and of the tiling (with noise its random stream is
chosen by its flat index), so the results are identical for every sink, tile size, thread count
and backend, and a sink that already holds some points done (a resumed partial file) gets the
same result as one that computes them all.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from ..attractors.group import find_attractors, name_by_templates
from ..config import LoadedConfig
from ..execution.backends import LocalBackend, TileJob
from ..execution.tiles import default_tile_size, tile_spans
from ..initial_conditions import Grid, make_design, make_grid, points_sha256, sample_rounds
from ..kernel import load_kernel
from ..points import PointResults, StoredPoints
from ..problem import Problem, build_problem
from ..refine import Refined, attractor_labels, index_tiles, refine
from ..result import RefineRun, SampleRun, SurveyResult, category_fractions
from ..sampling import SampleDesign

#: loading the kernel from numba's cache takes well under this; longer means it is being compiled
SLOW_LOAD_SECONDS = 1.0


class Sink(Protocol):
    """Where a survey's points are kept (see the module docstring)."""

    done: np.ndarray
    preferred_tile_size: int | None

    def start_round(self, design: "Grid | SampleDesign", size: int, tile_size: int) -> None: ...
    def write(self, where: "slice | np.ndarray", results: PointResults) -> None: ...
    def labels(self, indices: np.ndarray, n_targets: int) -> np.ndarray: ...
    def points_at(self, indices: np.ndarray) -> PointResults: ...
    def final_points(self, size: int, refined: Refined | None) -> "PointResults | StoredPoints": ...
    def wall_seconds(self) -> float: ...
    def close(self) -> None: ...
    def finish(self, result: SurveyResult) -> SurveyResult: ...


@dataclass(frozen=True)
class DriveOutcome:
    """How :meth:`SurveyDriver.run` ended: the result, or None when a stop request ended it."""

    result: SurveyResult | None
    n_points: int                  # points of the survey (of its last round started, for a sample)
    done_points: int               # points done in the sink when the run returned
    computed_points: int           # points computed by this run (not already done in the sink)

    @property
    def interrupted(self) -> bool:
        return self.result is None


class SurveyDriver:
    """The survey of ``loaded`` (see the module docstring).

    ``backend``: where the tiles run (default this process). ``tile_size``: points per tile
    (default the sink's preference, else :func:`~hybridstab.execution.tiles.default_tile_size`;
    a distributed backend may cut it to balance its workers). ``progress(k)`` is called while each
    tile runs with the points it finished since the last call; ``on_start(done, total)`` at the
    start of each round (a refined grid: each level, with the points needed so far);
    ``should_stop()`` is asked before each tile and, in this process, while one runs;
    ``on_slow_load(started)`` is called (from a timer thread) when loading the compiled kernel
    takes longer than :data:`SLOW_LOAD_SECONDS` (numba compiles it), with the
    ``time.perf_counter()`` at which the load began; it may return a function, called with no
    arguments once the load has ended (to end a display of the compile). ``timings`` collects the wall
    seconds of its phases: build_problem, load_kernel, integration, write (finishing the sink).
    """

    def __init__(self, loaded: LoadedConfig, *, backend=None, problem: Problem | None = None,
                 threads: int | None = None, tile_size: int | None = None,
                 progress: Callable[[int], None] | None = None,
                 on_start: Callable[[int, int], None] | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 on_slow_load: Callable[[float], Callable[[], None] | None] | None = None):
        self.loaded = loaded
        self.exp = loaded.experiment
        self.backend = backend or LocalBackend()
        self.problem = problem
        self.requested_threads = threads
        self.threads = 0
        self.requested_tile_size = tile_size
        self.progress, self.on_start, self.should_stop, self.on_slow_load = progress, on_start, should_stop, on_slow_load
        self.timings: dict[str, float] = {}

    def prepare(self) -> "SurveyDriver":
        """Build the problem, load the kernel (not for a distributed backend: its workers load their
        own) and set the thread count; returns the driver."""
        clock = time.perf_counter()
        self.problem = self.problem or build_problem(self.exp)
        self.timings["build_problem"] = time.perf_counter() - clock
        if not self.backend.distributed:
            clock = time.perf_counter()
            self._load_kernel()
            self.timings["load_kernel"] = time.perf_counter() - clock
        self.threads = self.backend.set_threads(self.requested_threads)
        return self

    def _load_kernel(self) -> None:
        if self.on_slow_load is None:
            load_kernel(self.problem)
            return
        started = time.perf_counter()
        ended: list[Callable[[], None] | None] = []
        timer = threading.Timer(SLOW_LOAD_SECONDS, lambda: ended.append(self.on_slow_load(started)))
        timer.start()
        try:
            load_kernel(self.problem)
        finally:
            timer.cancel()
            timer.join()                      # a call of on_slow_load under way has returned
            if ended and ended[0] is not None:
                ended[0]()

    @property
    def round_sizes(self) -> list[int]:
        """The points of each round: a sample's :func:`~hybridstab.initial_conditions.sample_rounds`,
        a grid's one round of all its points."""
        return sample_rounds(self.exp) if self.exp.sampled else [make_grid(self.exp).n_points]

    def design(self, size: int) -> "Grid | SampleDesign":
        return make_design(self.exp, size) if self.exp.sampled else make_grid(self.exp)

    def tile_size(self, size: int, sink: Sink) -> int:
        """Points per tile of a round of ``size`` points (see the class docstring)."""
        wanted = self.requested_tile_size or sink.preferred_tile_size or default_tile_size(self.problem.n_steps)
        return self.backend.tile_size(size, wanted)

    def run(self, sink: Sink) -> DriveOutcome:
        """Compute the survey's points not done in ``sink`` and finish it (see the module docstring)."""
        exp, sizes = self.exp, self.round_sizes
        clock = time.perf_counter()
        rounds: list[int] = []
        met = refined = done_before = None
        try:
            for size in sizes:
                design = self.design(size)
                sink.start_round(design, size, self.tile_size(size, sink))
                if done_before is None:
                    done_before = int(sink.done[:sizes[-1]].sum())
                job = TileJob(self.problem, design, self.loaded.yaml_text, exp.name)
                if not exp.sampled and exp.grid.refine is not None:
                    refined = self._refine(job, sink, self.tile_size(size, sink))
                    completed = refined is not None
                else:
                    completed = self._run_round(job, sink, size)
                if not completed:
                    self.timings["integration"] = time.perf_counter() - clock
                    done = int(sink.done[:size].sum())
                    return DriveOutcome(None, size, done, max(0, done - done_before))
                rounds.append(size)
                if exp.sampled:
                    met = self._precision_met(sink.final_points(size, None), size)
                    if met is not False:
                        break
            self.timings["integration"] = time.perf_counter() - clock
            final = rounds[-1]
            integrated = int(sink.done[:final].sum())      # all points, but a refined grid's inferred ones
            result = assemble(self.loaded, self.problem, design, sink.final_points(final, refined),
                              wall_seconds=sink.wall_seconds(), threads=self.threads,
                              sample_run=sample_run_info(self.loaded, rounds, met) if exp.sampled else None,
                              refined=refined)
            refined = None             # its grid-sized source index is not needed to write the file
            clock = time.perf_counter()
            result = sink.finish(result)
            self.timings["write"] = self.timings.get("write", 0.0) + time.perf_counter() - clock
        finally:
            sink.close()
        return DriveOutcome(result, final, final, max(0, integrated - done_before))

    def _run_round(self, job: TileJob, sink: Sink, size: int) -> bool:
        """The tiles of the points of a round not done in ``sink``; whether every point is done."""
        if self.on_start is not None:
            self.on_start(int(sink.done[:size].sum()), size)
        spans = tile_spans(size, self.tile_size(size, sink), todo=~sink.done[:size])
        return (self.backend.run_tiles(job, spans, sink.write, progress=self.progress, should_stop=self.should_stop)
                and bool(sink.done[:size].all()))

    def _refine(self, job: TileJob, sink: Sink, tile_size: int) -> Refined | None:
        """The refinement recursion (:mod:`hybridstab.refine`) into ``sink``: each level computes
        its points not done; the labels that choose the next level's points are read from the
        sink (:meth:`_level_labels`), so a resumed run chooses the same points. None when stopped."""
        needed = 0

        def compute(level: int, indices: np.ndarray) -> bool:
            nonlocal needed
            todo = indices[~sink.done[indices]]
            needed += indices.size
            if self.on_start is not None:          # the bar counts the points needed so far
                self.on_start(needed - todo.size, needed)
            return self.backend.run_tiles(job, index_tiles(todo, tile_size), sink.write, progress=self.progress,
                                          should_stop=self.should_stop)

        return refine(job.design.shape, self.exp.grid.refine.levels, compute,
                      lambda indices: self._level_labels(sink, job.design.n_points, indices))

    def _level_labels(self, sink: Sink, size: int, indices: np.ndarray) -> np.ndarray:
        """The refinement labels of the computed points ``indices`` (every point computed so far):
        outcome and capturing target (:func:`~hybridstab.refine.labels`), or, when the survey looks
        for attractors, outcome and the attractor of the grouping of exactly these points
        (:func:`~hybridstab.refine.attractor_labels`; the grouping depends only on the set of their
        orbit summaries, so neither tiles nor threads change it)."""
        if self.problem.observation is None:
            return sink.labels(indices, len(self.problem.target_names))
        points = sink.points_at(indices)
        _, labels, _ = group_attractors(self.problem, points)
        return attractor_labels(points.outcome, labels)

    def _precision_met(self, points: PointResults, size: int) -> bool | None:
        """After a round of ``size`` points: None without precision (a fixed n), else whether every
        fraction (outcomes and targets) has a half-width <= ``precision``."""
        cfg = self.exp.sample
        if cfg.precision is None:
            return None
        by_outcome, by_target = category_fractions(points, self.problem.target_names, make_design(self.exp, size),
                                                   cfg.confidence)
        return all(f.half_width <= cfg.precision for f in (*by_outcome.values(), *by_target.values()))


def assemble(loaded: LoadedConfig, problem: Problem, design: "Grid | SampleDesign",
             arrays: "PointResults | StoredPoints", *, wall_seconds: float, threads: int,
             sample_run: SampleRun | None = None, refined: Refined | None = None) -> SurveyResult:
    """The :class:`SurveyResult` of a finished survey from its flat per-point results (in memory or
    read on demand; of a refined grid with its inferred points filled: ``refined`` says which)."""
    exp = loaded.experiment
    refine_run = None
    if refined is not None:
        refine_run = RefineRun(levels=exp.grid.refine.levels, computed=refined.computed, by_level=refined.by_level)
    attractors = labels = reaches = None
    if problem.observation is not None:
        if refined is None:
            attractors, labels, reaches = group_attractors(problem, arrays.taken(slice(None)))
        else:
            attractors, labels, reaches = refined_attractors(problem, arrays, refined)
        labels = labels.reshape(design.shape)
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
        attractors=attractors, attractor_labels=labels, templates=reaches,
    )


def group_attractors(problem: Problem, arrays: PointResults):
    """(attractors, labels, template -> attractor name or None): the points' orbit summaries grouped
    into attractors (:func:`~hybridstab.attractors.group.find_attractors`); with templates, their
    trajectories (computed here, in this process) are grouped with the points and name the
    attractors they reach (:func:`~hybridstab.attractors.group.name_by_templates`)."""
    obs = problem.observation
    points = arrays
    if obs.template_names:
        from ..kernel import run_batch

        points = arrays.then(run_batch(problem, obs.templates))
    attractors, labels = find_attractors(points.orbits, points.outcome, points.target, problem.target_names,
                                         problem.all_targets, problem.angle_mask, obs.tolerances,
                                         section=obs.section, n_regions=problem.regions.shape[0])
    if not obs.template_names:
        return attractors, labels, None
    return name_by_templates(attractors, labels, obs.template_names)


def refined_attractors(problem: Problem, arrays: PointResults, refined: Refined):
    """:func:`group_attractors` of a refined grid: the computed points alone are grouped (so they
    get exactly the labels and attractors of that grouping), every inferred point takes its
    source's label (:meth:`~hybridstab.refine.Refined.spread`), and each attractor counts the
    grid's points with its label, inferred ones included (as the outcome counts do)."""
    computed = np.flatnonzero(refined.computed.reshape(-1))
    attractors, own, reaches = group_attractors(problem, arrays.taken(computed))
    labels = np.full(arrays.size, -1, dtype=np.int16)
    labels[computed] = own
    labels = refined.spread(labels)
    counts = np.bincount(labels.reshape(-1).astype(np.int64) + 1, minlength=len(attractors) + 1)[1:]
    attractors = tuple(dataclasses.replace(a, count=int(c)) for a, c in zip(attractors, counts))
    return attractors, labels, reaches


def sample_run_info(loaded: LoadedConfig, rounds, met: bool | None) -> SampleRun:
    """The :class:`SampleRun` of a sampled survey of ``loaded`` that ran ``rounds``."""
    exp = loaded.experiment
    cfg = exp.sample
    return SampleRun(n_requested=cfg.n if cfg.n is not None else int(rounds[0]), rounds=tuple(int(r) for r in rounds), confidence=cfg.confidence,
                     precision=cfg.precision, precision_met=met,
                     n_max=None if cfg.precision is None else sample_rounds(exp)[-1])
