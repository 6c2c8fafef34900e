"""Surveys written to disk tile by tile, resumable after any interruption (``hybridstab run``).

:func:`run_to_file` computes a survey into ``DIR/<name>.h5.partial`` (layout and kill -9
robustness: :mod:`hybridstab.io.partial`), one tile at a time, and when every
point is done writes the finished ``DIR/<name>.h5`` in the contract layout and deletes the partial
file. With ``resume=True`` an existing partial file of the *same* resolved config (same
``config_sha256``) and the same hybridstab version is continued: only the points not flagged done
are computed, and the finished file holds exactly the datasets an uninterrupted run would have
written (every point is independent of the others and of the tiling). The partial file is deleted
only once the finished file is in place: when writing that fails (a full disk, any exception), the
partial file keeps every point, and a resume writes the finished file without computing any.

Stopping: ``should_stop()`` is asked before each tile and, while a tile runs in this process, four
times a second (the CLI answers it from its SIGINT / SIGTERM handlers; the kernel then stops within
1024 steps and the tile's finished points are written, :func:`hybridstab.kernel.run_batch`); the
partial file is closed consistent and the returned :class:`FileRun` has ``interrupted=True``.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..arguments import positive_int_argument
from ..config import LoadedConfig
from ..kernel import load_kernel
from ..problem import Problem, build_problem
from ..io.atomic import refuse_unreplaceable
from ..io.identity import identity_from_attrs
from ..io.lock import remove_stale_temporaries, run_lock
from ..io.partial import PartialFile, PartialResultError, partial_path
from ..io.results import ResultExistsError, open_survey, read_sample_points, read_stored_identity, write_result
from ..execution.backends import LocalBackend, TileJob
from ..surveying import (SurveyResult, assemble, default_tile_size, make_design, make_grid, points_sha256, round_done,
                         sample_rounds, sample_run_info, tile_spans)


#: loading the kernel from numba's cache takes well under this; longer means it is being compiled
SLOW_LOAD_SECONDS = 1.0


class PartialExistsError(PartialResultError):
    """A partial result is in the way of a fresh run (neither resume nor force was asked for)."""


class ResultWriteError(OSError):
    """The finished result could not be written (e.g. the disk is full); the partial file keeps
    every computed point, and ``resume`` writes the result from it without computing them again."""


@dataclass(frozen=True)
class FileRun:
    """How :func:`run_to_file` ended."""

    output: Path                   # DIR/<name>.h5
    partial: Path                  # DIR/<name>.h5.partial
    n_points: int                  # points of the run (of its last round, for a sample)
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
    #: ``resume`` found the finished result of this config already there (nothing was computed)
    already_complete: bool = False


def run_to_file(loaded: LoadedConfig, output: str | Path, *, resume: bool = False, force: bool = False,
                threads: int | None = None, tile_size: int | None = None,
                progress: Callable[[int], None] | None = None,
                on_start: Callable[[int, int], None] | None = None,
                should_stop: Callable[[], bool] | None = None, problem: Problem | None = None,
                on_slow_load: Callable[[], None] | None = None, backend=None) -> FileRun:
    """Compute the survey of ``loaded`` into ``output`` (an ``.h5`` path) through a partial file.

    * ``output`` exists and not ``force``: :class:`ResultExistsError` (before any work), except
      that a sampled result is *extended* with ``resume``: a finished run of the same sample
      (same :func:`~hybridstab.surveying.points_sha256`, e.g. only ``sample.n`` raised) lends its
      points, and the new result replaces it.
    * A partial file exists: with ``resume`` it is continued (its config_sha256, or for a sample
      its points_sha256, and its hybridstab version must match, else :class:`PartialResultError`);
      with ``force`` (and no ``resume``) it is discarded; with neither, :class:`PartialExistsError`.
    * ``tile_size``: points per tile (default: the partial file's when resuming, else
      :func:`~hybridstab.surveying.default_tile_size`: fewer points for long horizons, so that a
      stop request is answered within a bounded number of steps). Results do not depend on it.
    * A sampled survey runs in rounds (:func:`~hybridstab.surveying.sample_rounds`; one without
      ``precision``): each round grows the partial file, keeping the points done, and the run
      ends after the first round whose intervals all meet the precision (or the last).
    * A refined grid (``grid.refine``) runs its levels (:mod:`hybridstab.refine`) in the partial
      file of the final grid: each level's points are chosen from the stored outcomes of the
      points before, computed in tiles of gathered points, and flagged done; the inferred points
      are filled in the finished file only.
    * ``on_start(done, total)`` is called at the start of each round with the points already done
      and the round's size (for a progress bar; for a refined grid at each level, with the points
      needed so far), ``progress(k)`` while each tile runs, with the points
      it finished since the last call (they add up to the tile)
    * ``on_slow_load()`` is called (from a timer thread) when loading the compiled kernel takes
      longer than :data:`SLOW_LOAD_SECONDS`, i.e. when numba compiles it (the first run only).
    * ``backend``: where the tiles run (:mod:`hybridstab.execution`; default this process). This
      process writes every tile into the partial file as it arrives, so a distributed run resumes
      (with or without the cluster) like a local one, and its finished file is the same.
    * The whole call holds the run lock of ``output`` (:mod:`hybridstab.io.lock`): while another
      live process holds it, :class:`~hybridstab.io.lock.RunLockedError` (before anything is
      touched, whatever ``force`` says). Under the lock, temporaries that an interrupted write of
      these files left behind are removed.
    """
    output = Path(output)
    for path in (output, partial_path(output)):
        refuse_unreplaceable(path)
    tile_size = positive_int_argument(tile_size, "--tile-size")
    with run_lock(output):
        notes = [f"removed {t}, a temporary left by an interrupted run" for t in
                 remove_stale_temporaries(output, partial_path(output))]
        return _run_locked(loaded, output, resume=resume, force=force, threads=threads, tile_size=tile_size,
                           progress=progress, on_start=on_start, should_stop=should_stop, problem=problem,
                           on_slow_load=on_slow_load, notes=notes, backend=backend or LocalBackend())


def _run_locked(loaded: LoadedConfig, output: Path, *, resume, force, threads, tile_size, progress, on_start,
                should_stop, problem, on_slow_load, notes: list[str], backend) -> FileRun:
    """:func:`run_to_file`'s work, under the run lock."""
    partial = partial_path(output)
    exp = loaded.experiment
    identity = points_sha256(loaded)
    earlier = None                      # (points, done, seconds) of a finished run being extended
    overwrite = force
    if output.exists() and not force:
        stored = read_stored_identity(output) if resume else None
        if stored is not None and stored.same_config(loaded.sha256, __version__):
            result = open_survey(output)          # nothing to do: the finished result of this very config
            return FileRun(output, partial, result.points.size, result.points.size, 0, True, False, result,
                           (*notes, f"{output} is already complete for this config; nothing computed"), {},
                           already_complete=True)
        earlier = _extensible(output, loaded, identity) if resume else None
        if earlier is None:
            hint = (" (or --resume to extend it, if it is a run of this sample with a smaller n)"
                    if exp.sampled and not resume else "")
            raise ResultExistsError(f"{output} already exists; pass --force to overwrite it{hint}.")
        notes.append(f"extending {output}: reusing its {earlier[0].size} points")
        overwrite = True
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    problem = problem or build_problem(exp)
    timings["build_problem"] = time.perf_counter() - clock
    if not backend.distributed:            # workers load their own kernel
        clock = time.perf_counter()
        timer = threading.Timer(SLOW_LOAD_SECONDS, on_slow_load) if on_slow_load is not None else None
        if timer is not None:
            timer.start()
        try:
            load_kernel(problem)
        finally:
            if timer is not None:
                timer.cancel()
        timings["load_kernel"] = time.perf_counter() - clock
    clock = time.perf_counter()
    sizes = sample_rounds(exp) if exp.sampled else [make_grid(exp).n_points]
    threads = backend.set_threads(threads)
    pf: PartialFile | None = None
    resumed = earlier is not None
    if partial.exists():
        if resume:
            pf = PartialFile.open(partial)
            try:
                _check_resumable(pf, loaded, identity)
            except BaseException:
                pf.close()
                raise
            resumed = True
            bad = pf.invalid_done(n_targets=len(problem.target_names),
                                  n_modes=len(problem.levels) + int(problem.has_linear), n_steps=problem.n_steps)
            if bad.any():
                pf.clear_done(bad)
                notes.append(f"{int(bad.sum())} points flagged done in {partial} hold impossible values (a damaged "
                             "file?); they are computed again")
            if pf.config_sha256 != loaded.sha256:
                notes.append(f"reusing the {pf.done_points} points done in {partial} (a run of the same sample "
                             "with other sizes)")
        elif force:
            partial.unlink()
            notes.append(f"discarded the partial result {partial}")
        else:
            raise PartialExistsError(
                f"{partial} holds an unfinished run of {exp.name}. Pass --resume to continue it "
                "(same config and --set flags), or --force to discard it and start over.")
    elif resume and earlier is None:
        notes.append(f"no partial result {partial} to resume; starting from scratch")
    if tile_size is None:
        tile_size = (int(pf.f.attrs["tile_size"]) if pf is not None else
                     backend.tile_size(sizes[0], default_tile_size(problem.n_steps)))
    done_before = None
    t0 = time.perf_counter()
    timings["write"] = t0 - clock
    rounds: list[int] = []
    met = None
    refining = not exp.sampled and exp.grid.refine is not None
    refined = None
    try:
        for size in sizes:
            design = make_design(exp, size) if exp.sampled else make_grid(exp)
            if pf is None or pf.n_points < size or pf.config_sha256 != loaded.sha256:
                source = earlier
                if pf is not None:
                    source = (pf.read_points(), pf.done.copy(), pf.compute_seconds)
                    pf.close()
                pf = _create_partial(partial, loaded, problem, design, identity, tile_size, source, size)
                earlier = None
            if done_before is None:
                done_before = int(pf.done[:sizes[-1]].sum())
            seconds_before = pf.compute_seconds
            t_round = time.perf_counter()

            def write(where, r):
                pf.write(where, r, seconds_before + time.perf_counter() - t_round)

            job = TileJob(problem, design, loaded.yaml_text, exp.name)
            if refining:
                refined = _refine_levels(job, exp, pf, tile_size, write, backend, on_start=on_start,
                                         progress=progress, should_stop=should_stop)
                completed = refined is not None
            else:
                if on_start is not None:
                    on_start(int(pf.done[:size].sum()), size)
                completed = backend.run_tiles(job, tile_spans(size, tile_size, todo=~pf.done[:size]), write,
                                              progress=progress, should_stop=should_stop) and pf.done[:size].all()
            if not completed:
                timings["integration"] = time.perf_counter() - t0
                done = int(pf.done[:size].sum())
                return FileRun(output, partial, size, done, max(0, done - done_before), resumed, True, None,
                               tuple(notes), timings)
            rounds.append(size)
            if exp.sampled:
                met = round_done(exp, pf.read_points(size), problem.target_names, size)
                if met is not False:
                    break
        timings["integration"] = time.perf_counter() - t0
        final = rounds[-1]
        arrays = pf.read_points(final)
        wall = pf.compute_seconds
        integrated = int(pf.done[:final].sum())       # all points, but a refined grid's inferred ones
    finally:
        if pf is not None:
            pf.close()
    computed = slice(None) if refined is None else refined.computed.reshape(-1)
    if (arrays.outcome[computed] < 0).any():       # cannot happen with every point flagged done
        raise PartialResultError(f"{partial}: points flagged done without an outcome; pass --force "
                                 "to start over.")
    result = assemble(loaded, problem, design, arrays, wall_seconds=wall, threads=threads,
                      sample_run=sample_run_info(exp, rounds, met) if exp.sampled else None, refined=refined)
    clock = time.perf_counter()
    _write_final(output, partial, result, force=overwrite)
    partial.unlink(missing_ok=True)
    timings["write"] += time.perf_counter() - clock
    return FileRun(output, partial, final, final, max(0, integrated - done_before), resumed, False, result,
                   tuple(notes), timings)


def _write_final(output: Path, partial: Path, result: SurveyResult, *, force: bool) -> None:
    """Write the finished ``result`` to ``output``; the partial file is left as it is, whatever
    happens, and an I/O failure is a :class:`ResultWriteError` saying how to finish from it."""
    try:
        write_result(output, result, force=force)
    except ResultExistsError:
        raise
    except OSError as exc:
        raise ResultWriteError(
            exc.errno, f"{exc.strerror or exc}; the computed points are kept in {partial}: make room (or fix the "
                       "cause), then run again with --resume to write the result without computing them again",
            str(output)) from exc


def _refine_levels(job: TileJob, exp, pf: PartialFile, tile_size: int, write, backend, *, on_start, progress,
                   should_stop):
    """The refinement recursion (:mod:`hybridstab.refine`) into the partial file ``pf``: each
    level computes its points not flagged done; the labels that choose the next level's points are
    read back from the file, so a resumed run chooses the same points. None when stopped."""
    from ..refine import index_tiles, refine

    n_targets = len(job.problem.target_names)
    needed = 0

    def compute(level: int, indices: np.ndarray) -> bool:
        nonlocal needed
        todo = indices[~pf.done[indices]]
        needed += indices.size
        if on_start is not None:          # the bar counts the points needed so far
            on_start(needed - todo.size, needed)
        return backend.run_tiles(job, index_tiles(todo, tile_size), write, progress=progress,
                                 should_stop=should_stop)

    return refine(job.design.shape, exp.grid.refine.levels, compute,
                  lambda indices: pf.read_labels(n_targets)[indices])


def _create_partial(partial: Path, loaded: LoadedConfig, problem: Problem, design, identity: str,
                    tile_size: int, source, size: int) -> PartialFile:
    exp = loaded.experiment
    return PartialFile.create(
        partial, name=exp.name, config_yaml=loaded.yaml_text, config_sha256=loaded.sha256,
        grid_shape=(size,) if exp.sampled else design.shape,
        axes={} if exp.sampled else dict(zip(design.names, design.values)),
        state_names=problem.plant.state_names, state_units=problem.plant.state_units,
        target=problem.target,
        gains=problem.gains if exp.controller.linear is not None else None,
        normal=problem.normal if exp.controller.barriers is not None else None,
        tile_size=tile_size, points_sha256=identity, sampled=exp.sampled, prefill=source)


def _extensible(output: Path, loaded: LoadedConfig, identity: str):
    """(points, done, seconds) of the finished sampled result ``output`` when it is a run of the
    same sample by this version (so its points can be reused), else None."""
    if not loaded.experiment.sampled:
        return None
    try:
        points, attrs = read_sample_points(output)
    except (OSError, KeyError):
        return None
    if not identity_from_attrs(attrs).same_points(identity, __version__):
        return None
    return points, np.ones(points.size, dtype=bool), float(attrs.get("wall_seconds", 0.0))


def _check_resumable(pf: PartialFile, loaded: LoadedConfig, identity: str) -> None:
    same = (pf.points_sha256 == identity) if loaded.experiment.sampled else (pf.config_sha256 == loaded.sha256)
    if not same:
        raise PartialResultError(
            f"{pf.path} was started from a different config (config_sha256 {pf.config_sha256[:12]}..., "
            f"the current config {loaded.experiment.name} with these --set flags has "
            f"{loaded.sha256[:12]}...). Resume with the same config file contents and --set flags, "
            "or pass --force without --resume to discard it and start over.")
    if pf.version != __version__:
        raise PartialResultError(
            f"{pf.path} was started by hybridstab {pf.version}, this is {__version__}; results of "
            "two versions are not mixed. Pass --force without --resume to start over.")
    if not loaded.experiment.sampled and pf.n_points != make_grid(loaded.experiment).n_points:
        raise PartialResultError(f"{pf.path}: grid size differs from the config's. Pass --force to start over.")
