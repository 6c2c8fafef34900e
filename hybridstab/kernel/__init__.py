"""Python face of the numba kernel: allocate outputs, call the compiled sweep / trajectory."""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np

from ..points import PointResults
from . import engine
from .engine import BOUNDED, CAPTURED, DIVERGED, ESCAPED, OUTCOME_NAMES


def lane_chunks(n_points: int, lanes: int = engine.LANES) -> int:
    """Chunks the lanes kernel deals ``n_points`` into: one per thread (each chunk is a sample of
    the whole grid, so the threads finish together, and each drains its lanes only once at its
    end), fewer when there are not ``lanes`` points per chunk. Results do not depend on it."""
    return max(1, min(-(-n_points // lanes), numba.get_num_threads()))


def load_kernel(problem) -> None:
    """Compile, or load from numba's cache, the kernel and right-hand side ``problem`` runs with
    (otherwise the first ``run_batch`` does it), so that timing a survey can leave it out."""
    if problem.kernel == "lanes":
        problem.plant.rhs_lanes.get()
        engine.sweep_lanes.get()
    else:
        problem.plant.rhs.get()
        engine.sweep.get()


#: seconds between two looks at the points a running batch has finished (its progress)
PROGRESS_POLL_SECONDS = 0.25


def run_batch(problem, x0: np.ndarray, first_index: int = 0,
              progress: Callable[[int], None] | None = None) -> PointResults:
    """Integrate each row of ``x0`` with the compiled parallel kernel (threads as set in numba).

    Row i is grid point ``first_index + i``; with noise that index selects its random stream.
    With ``progress``, ``progress(k)`` is called while the kernel runs, every
    :data:`PROGRESS_POLL_SECONDS`, with the number k of points finished since the last call (the
    kernels release the GIL and write a point's outcome when its trajectory ends, so a thread can
    count the outcomes set so far); the calls add up to the batch's size.
    """
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    n_points = x0.shape[0]
    out = PointResults.empty(n_points, x0.shape[1], filled=False)
    outputs = tuple(array for _, array in out.items())
    watcher = _Watcher(out.outcome, progress) if progress is not None else None
    try:
        if problem.kernel == "lanes":
            engine.sweep_lanes(problem.plant.rhs_lanes.get(), x0, *problem.kernel_args(), int(first_index),
                               engine.LANES, lane_chunks(n_points), *outputs)
        else:
            engine.sweep(problem.plant.rhs.get(), x0, *problem.kernel_args(), int(first_index), *outputs)
    finally:
        if watcher is not None:
            watcher.finish()
    return out


class _Watcher:
    """Counts, from a thread, the outcomes a running kernel has written (see :func:`run_batch`)."""

    def __init__(self, outcome: np.ndarray, progress: Callable[[int], None]):
        outcome.fill(-1)                          # no outcome yet: the kernel writes 0..3 at the end
        self.outcome, self.progress, self.reported = outcome, progress, 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._poll, daemon=True)
        self.thread.start()

    def _report(self, done: int) -> None:
        if done > self.reported:
            self.progress(done - self.reported)
            self.reported = done

    def _poll(self) -> None:
        while not self.stop.wait(PROGRESS_POLL_SECONDS):
            self._report(int(np.count_nonzero(self.outcome >= 0)))

    def finish(self) -> None:
        self.stop.set()
        self.thread.join()
        self._report(self.outcome.size)


@dataclass(frozen=True)
class Trajectory:
    """One recorded trajectory: ``t``, ``x`` (steps+1, n), ``mode`` and ``u`` held over each step;
    ``target`` is the capturing target's index (0 the controller's, -1 not captured)."""

    t: np.ndarray
    x: np.ndarray
    mode: np.ndarray
    u: np.ndarray
    outcome: int
    final_mode: int
    switches: int
    steps: int
    t_capture: float
    target: int = -1

    @property
    def outcome_name(self) -> str:
        return OUTCOME_NAMES[self.outcome]


def run_trajectory(problem, x0, n_steps: int | None = None, index: int = 0) -> Trajectory:
    """Integrate and record one trajectory (up to ``n_steps`` steps, default the horizon).

    With noise it uses the random stream of grid point ``index``.
    """
    n_steps = problem.n_steps if n_steps is None else int(n_steps)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    rec_x = np.full((n_steps + 1, x0.shape[0]), np.nan)
    rec_mode = np.full(n_steps + 1, -9, dtype=np.int32)
    rec_u = np.full(n_steps + 1, np.nan)
    info_i = np.zeros(5, dtype=np.int64)
    info_f = np.zeros(1)
    args = dataclasses.replace(problem, n_steps=n_steps).kernel_args()
    engine.trajectory(problem.plant.rhs.get(), x0, *args, int(index), rec_x, rec_mode, rec_u, info_i, info_f)
    k = int(info_i[3])
    return Trajectory(t=np.arange(k + 1) * problem.dt, x=rec_x[: k + 1], mode=rec_mode[: k + 1],
                      u=rec_u[: k + 1], outcome=int(info_i[0]), final_mode=int(info_i[1]),
                      switches=int(info_i[2]), steps=k, t_capture=float(info_f[0]), target=int(info_i[4]))


__all__ = ["PointResults", "Trajectory", "load_kernel", "run_batch", "run_trajectory", "OUTCOME_NAMES",
           "CAPTURED", "BOUNDED", "ESCAPED", "DIVERGED", "engine"]
