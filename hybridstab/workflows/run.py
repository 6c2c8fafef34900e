"""Surveys written to disk tile by tile, resumable after any interruption (``hybridstab run``).

:func:`run_to_file` computes a survey into ``DIR/<name>.h5.partial`` (layout and kill -9
robustness: :mod:`hybridstab.io.partial`), one tile at a time, and when every
point is done writes the finished ``DIR/<name>.h5`` in the contract layout and deletes the partial
file. With ``resume=True`` an existing partial file of the *same* resolved config (same
``config_sha256``) and the same hybridstab version is continued: only the points not flagged done
are computed, and the finished file holds exactly the datasets an uninterrupted run would have
written (every point is independent of the others and of the tiling).

Stopping: ``should_stop()`` is asked before each tile (the CLI answers it from its SIGINT /
SIGTERM handlers); when it says so the partial file is closed consistent and the returned
:class:`FileRun` has ``interrupted=True``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .. import __version__
from ..config import ConfigError, LoadedConfig
from ..kernel import load_kernel
from ..points import PointResults
from ..problem import Problem, build_problem
from ..io.partial import PartialFile, PartialResultError, partial_path
from ..io.results import ResultExistsError, write_result
from ..survey import DEFAULT_TILE, SurveyResult, assemble, compute_tiles, make_grid, set_threads, tile_spans


class PartialExistsError(PartialResultError):
    """A partial result is in the way of a fresh run (neither resume nor force was asked for)."""


@dataclass(frozen=True)
class FileRun:
    """How :func:`run_to_file` ended."""

    output: Path                   # DIR/<name>.h5
    partial: Path                  # DIR/<name>.h5.partial
    n_points: int
    done_points: int               # points done when the call returned
    computed_points: int           # points computed by this call
    resumed: bool                  # continued an existing partial file
    interrupted: bool              # stopped early by should_stop(); the partial file remains
    result: SurveyResult | None    # the finished survey (None when interrupted)
    notes: tuple[str, ...] = ()
    #: wall seconds of this call's phases: build_problem, load_kernel (numba cache load or
    #: compile), integration (the tiles, their writes to the partial file included), write (the
    #: partial file's set-up and the finished file)
    timings: dict[str, float] = field(default_factory=dict)


def run_to_file(loaded: LoadedConfig, output: str | Path, *, resume: bool = False, force: bool = False,
                threads: int | None = None, tile_size: int | None = None,
                progress: Callable[[int], None] | None = None, on_start: Callable[[int], None] | None = None,
                should_stop: Callable[[], bool] | None = None, problem: Problem | None = None) -> FileRun:
    """Compute the survey of ``loaded`` into ``output`` (an ``.h5`` path) through a partial file.

    * ``output`` exists and not ``force``: :class:`ResultExistsError` (before any work).
    * A partial file exists: with ``resume`` it is continued (its config_sha256 and hybridstab
      version must match, else :class:`PartialResultError`); with ``force`` (and no ``resume``)
      it is discarded; with neither, :class:`PartialExistsError`.
    * ``tile_size``: points per tile (default: the partial file's when resuming, else
      ``DEFAULT_TILE``). Results do not depend on it.
    * ``on_start(done)`` is called once with the number of points already done (for a progress
      bar), ``progress(k)`` after each tile with its number of points.
    """
    output = Path(output)
    partial = partial_path(output)
    if tile_size is not None and tile_size < 1:
        raise ConfigError(f"--tile-size: expected a positive integer, got {tile_size}.")
    if output.exists() and not force:
        raise ResultExistsError(f"{output} already exists; pass --force to overwrite it.")
    exp = loaded.experiment
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    problem = problem or build_problem(exp)
    timings["build_problem"] = time.perf_counter() - clock
    clock = time.perf_counter()
    load_kernel(problem)
    timings["load_kernel"] = time.perf_counter() - clock
    clock = time.perf_counter()
    grid = make_grid(exp)
    threads = set_threads(threads)
    notes: list[str] = []
    pf: PartialFile | None = None
    resumed = False
    if partial.exists():
        if resume:
            pf = PartialFile.open(partial)
            try:
                _check_resumable(pf, loaded)
            except BaseException:
                pf.close()
                raise
            resumed = True
        elif force:
            partial.unlink()
            notes.append(f"discarded the partial result {partial}")
        else:
            raise PartialExistsError(
                f"{partial} holds an unfinished run of {exp.name}. Pass --resume to continue it "
                "(same config and --set flags), or --force to discard it and start over.")
    elif resume:
        notes.append(f"no partial result {partial} to resume; starting from scratch")
    if tile_size is None:
        tile_size = int(pf.f.attrs["tile_size"]) if pf is not None else DEFAULT_TILE
    if pf is None:
        spans = tile_spans(grid.n_points, tile_size)
        pf = PartialFile.create(
            partial, name=exp.name, config_yaml=loaded.yaml_text, config_sha256=loaded.sha256,
            grid_shape=grid.shape, axes=dict(zip(grid.names, grid.values)),
            state_names=problem.plant.state_names, state_units=problem.plant.state_units,
            target=problem.target,
            gains=problem.gains if exp.controller.linear is not None else None,
            normal=problem.normal if exp.controller.barriers is not None else None,
            tile_size=tile_size)
    else:
        spans = tile_spans(grid.n_points, tile_size, todo=~pf.done)
    done_before = pf.done_points
    if on_start is not None:
        on_start(done_before)
    seconds_before = pf.compute_seconds
    t0 = time.perf_counter()
    timings["write"] = t0 - clock
    try:
        completed = compute_tiles(
            problem, grid, spans,
            lambda start, stop, r: pf.write_tile(start, stop, r, seconds_before + time.perf_counter() - t0),
            progress=progress, should_stop=should_stop)
        timings["integration"] = time.perf_counter() - t0
        done = pf.done_points
        if not completed or done < grid.n_points:
            return FileRun(output, partial, grid.n_points, done, done - done_before, resumed, True, None,
                           tuple(notes), timings)
        points = pf.read_points()
        wall = pf.compute_seconds
    finally:
        pf.close()
    arrays = PointResults.from_mapping(points)
    if (arrays.outcome < 0).any():       # cannot happen with every point flagged done
        raise PartialResultError(f"{partial}: points flagged done without an outcome; pass --force "
                                 "to start over.")
    result = assemble(loaded, problem, grid, arrays, wall_seconds=wall, threads=threads)
    clock = time.perf_counter()
    write_result(output, result, force=force)
    partial.unlink(missing_ok=True)
    timings["write"] += time.perf_counter() - clock
    return FileRun(output, partial, grid.n_points, grid.n_points, grid.n_points - done_before, resumed,
                   False, result, tuple(notes), timings)


def _check_resumable(pf: PartialFile, loaded: LoadedConfig) -> None:
    if pf.config_sha256 != loaded.sha256:
        raise PartialResultError(
            f"{pf.path} was started from a different config (config_sha256 {pf.config_sha256[:12]}..., "
            f"the current config {loaded.experiment.name} with these --set flags has "
            f"{loaded.sha256[:12]}...). Resume with the same config file contents and --set flags, "
            "or pass --force without --resume to discard it and start over.")
    if pf.version != __version__:
        raise PartialResultError(
            f"{pf.path} was started by hybridstab {pf.version}, this is {__version__}; results of "
            "two versions are not mixed. Pass --force without --resume to start over.")
    if pf.n_points != make_grid(loaded.experiment).n_points:     # implied by the hash; belt and braces
        raise PartialResultError(f"{pf.path}: grid size differs from the config's. Pass --force to start over.")
