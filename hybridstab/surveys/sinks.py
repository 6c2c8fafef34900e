"""Where a survey's points go (the sinks of :class:`hybridstab.surveys.driver.SurveyDriver`).

:class:`MemorySink` keeps them in arrays (``hs.survey``, ``sweep``, ``check``, ``reproduce``).
:class:`PartialFileSink` writes each tile into ``DIR/<name>.h5.partial`` (layout and kill -9
robustness: :mod:`hybridstab.io.partial`) and, when every point is done, writes the finished
``DIR/<name>.h5`` in the contract layout and deletes the partial file (``run``, ``batch``). It is
opened by :meth:`PartialFileSink.open` under the run lock of its output
(:func:`hybridstab.surveys.run_to_file` takes it): a partial file of the *same* resolved config
(same ``config_sha256``; for a sample the same ``points_sha256``) and hybridstab version is
continued, only its points not flagged done are computed, and the finished file holds exactly the
datasets an uninterrupted run would have written. The partial file is deleted only once the
finished file is in place: when writing that fails (a full disk, any exception), the partial file
keeps every point, and a resume writes the finished file without computing any.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..config import LoadedConfig
from ..initial_conditions import make_grid
from ..io.identity import identity_from_attrs
from ..io.partial import PartialFile, PartialResultError, partial_path
from ..io.results import ResultExistsError, read_sample_points, stored_points, write_result
from ..points import PointResults, StoredPoints
from ..problem import Problem
from ..refine import InferredPoints, Refined, fill_inferred, labels
from ..result import SurveyResult


class PartialExistsError(PartialResultError):
    """A partial result is in the way of a fresh run (neither resume nor force was asked for)."""


class ResultWriteError(OSError):
    """The finished result could not be written (e.g. the disk is full); the partial file keeps
    every computed point, and ``resume`` writes the result from it without computing them again."""


class MemorySink:
    """The points in memory (flat :class:`~hybridstab.points.PointResults`); a point is done once
    its outcome is set. ``wall_seconds`` counts from the sink's creation."""

    preferred_tile_size = None

    def __init__(self, n_states: int, *, orbits: bool = False):
        self.arrays = PointResults.empty(0, n_states, orbits=orbits)
        self.started = time.perf_counter()

    @property
    def done(self) -> np.ndarray:
        return self.arrays.outcome >= 0

    def start_round(self, design, size: int, tile_size: int) -> None:
        if self.arrays.size != size:
            self.arrays = self.arrays.resized(size)

    def write(self, where, results: PointResults) -> None:
        self.arrays.fill(where, results)

    def labels(self, indices: np.ndarray, n_targets: int) -> np.ndarray:
        return labels(self.arrays.outcome[indices], self.arrays.target[indices], n_targets)

    def points_at(self, indices: np.ndarray) -> PointResults:
        return self.arrays.taken(indices)

    def final_points(self, size: int, refined: Refined | None) -> PointResults:
        """The points ``:size``; of a refined grid with its inferred points filled in place."""
        arrays = self.arrays if self.arrays.size == size else self.arrays.resized(size)
        return arrays if refined is None else fill_inferred(arrays, refined)

    def wall_seconds(self) -> float:
        return time.perf_counter() - self.started

    def close(self) -> None:
        """Nothing to release: the points are arrays of this process."""

    def finish(self, result: SurveyResult) -> SurveyResult:
        """Nothing to write: the result is returned to the caller as it is."""
        return result


class PartialFileSink:
    """The points in the partial file of ``output``, finished into ``output`` (module docstring).

    Made by :meth:`open`; ``earlier`` is ``(points, done, seconds)`` of a finished sampled result
    being extended (its points prefill the partial file), ``overwrite`` whether the finished file
    may replace one in the way.
    """

    def __init__(self, loaded: LoadedConfig, output: Path, problem: Problem, identity: str, *,
                 pf: PartialFile | None, earlier, overwrite: bool):
        self.loaded, self.output, self.partial, self.problem = loaded, output, partial_path(output), problem
        self.identity, self.pf, self.earlier, self.overwrite = identity, pf, earlier, overwrite
        self.preferred_tile_size = int(pf.f.attrs["tile_size"]) if pf is not None else None
        #: whether the sink continues earlier points (a partial file, or a result being extended)
        self.resumed = pf is not None or earlier is not None
        self.seconds_before = 0.0
        self.round_started = time.perf_counter()

    @classmethod
    def open(cls, loaded: LoadedConfig, output: Path, problem: Problem, identity: str, *, resume: bool, force: bool,
             earlier, overwrite: bool, notes: list[str]) -> "PartialFileSink":
        """The sink of ``output`` (under its run lock): with ``resume`` its partial file is continued
        (its config_sha256, or for a sample its points_sha256, and its hybridstab version must
        match, else :class:`PartialResultError`; points flagged done with impossible values are
        computed again); with ``force`` (and no ``resume``) it is discarded; with neither,
        :class:`PartialExistsError`. What it did is appended to ``notes``."""
        partial = partial_path(output)
        exp = loaded.experiment
        pf = None
        if partial.exists():
            if resume:
                pf = PartialFile.open(partial)
                try:
                    _check_resumable(pf, loaded, identity)
                except BaseException:
                    pf.close()
                    raise
                bad = pf.invalid_done(n_targets=len(problem.target_names),
                                      n_modes=len(problem.levels) + int(problem.has_linear), n_steps=problem.n_steps)
                if bad.any():
                    pf.clear_done(bad)
                    notes.append(f"{int(bad.sum())} points flagged done in {partial} hold impossible values (a "
                                 "damaged file?); they are computed again")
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
        return cls(loaded, output, problem, identity, pf=pf, earlier=earlier, overwrite=overwrite)

    @property
    def done(self) -> np.ndarray:
        return self.pf.done

    def start_round(self, design, size: int, tile_size: int) -> None:
        """Create the partial file, or grow it to ``size`` points keeping the points done."""
        pf = self.pf
        if pf is None or pf.n_points < size or pf.config_sha256 != self.loaded.sha256:
            source = self.earlier
            if pf is not None:
                source = (pf.read_points(), pf.done.copy(), pf.compute_seconds)
                pf.close()
            self.pf = self._create(design, tile_size, source, size)
            self.earlier = None
        self.seconds_before = self.pf.compute_seconds
        self.round_started = time.perf_counter()

    def write(self, where, results: PointResults) -> None:
        self.pf.write(where, results, self.seconds_before + time.perf_counter() - self.round_started)

    def labels(self, indices: np.ndarray, n_targets: int) -> np.ndarray:
        return self.pf.read_labels(indices, n_targets)

    def points_at(self, indices: np.ndarray) -> PointResults:
        return self.pf.points().taken(indices)

    def final_points(self, size: int, refined: Refined | None) -> StoredPoints:
        """The stored points ``:size``, read on demand from the open partial file (a refined grid's
        inferred points filled as they are read: :class:`~hybridstab.refine.InferredPoints`);
        PartialResultError when a computed one has no outcome (which cannot happen with every point
        flagged done; every outcome of a refined grid's is a computed point's)."""
        points = self.pf.points(size)
        if refined is not None:
            points = InferredPoints(points, refined, points.n_states, points.has_orbits)
        if size and points.block("outcome", 0, size).min() < 0:
            raise PartialResultError(f"{self.partial}: points flagged done without an outcome; pass --force "
                                     "to start over.")
        return points

    def wall_seconds(self) -> float:
        return self.pf.compute_seconds

    def close(self) -> None:
        if self.pf is not None:
            self.pf.close()

    def finish(self, result: SurveyResult) -> SurveyResult:
        """Write the finished ``result`` (its points read from the partial file block by block) to
        the output, then delete the partial file, and return the result with its points read on
        demand from the output (:func:`~hybridstab.io.results.stored_points`); the partial file is
        left as it is when writing fails, and an I/O failure is a :class:`ResultWriteError` saying
        how to finish from it."""
        try:
            write_result(self.output, result, force=self.overwrite)
        except ResultExistsError:
            raise
        except OSError as exc:
            raise ResultWriteError(
                exc.errno, f"{exc.strerror or exc}; the computed points are kept in {self.partial}: make room (or fix "
                           "the cause), then run again with --resume to write the result without computing them again",
                str(self.output)) from exc
        self.close()
        self.partial.unlink(missing_ok=True)
        return dataclasses.replace(result, points=stored_points(self.output))

    def _create(self, design, tile_size: int, source, size: int) -> PartialFile:
        loaded, problem = self.loaded, self.problem
        exp = loaded.experiment
        return PartialFile.create(
            self.partial, name=exp.name, config_yaml=loaded.yaml_text, config_sha256=loaded.sha256,
            grid_shape=(size,) if exp.sampled else design.shape,
            axes={} if exp.sampled else dict(zip(design.names, design.values)),
            state_names=problem.plant.state_names, state_units=problem.plant.state_units,
            target=problem.target,
            gains=problem.gains if exp.controller.linear is not None else None,
            normal=problem.normal if exp.controller.barriers is not None else None,
            tile_size=tile_size, points_sha256=self.identity, sampled=exp.sampled, prefill=source,
            orbits=problem.observation is not None)


def extensible_result(output: Path, loaded: LoadedConfig, identity: str):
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
