"""Python face of the numba kernel: allocate outputs, call the compiled sweep / observed sweep / trajectory."""

from __future__ import annotations

import dataclasses
import math
import threading
from typing import Callable

import numba
import numpy as np

from ..orbits import OrbitSummary
from ..points import PointResults
from . import engine
from .engine import BOUNDED, CAPTURED, DIVERGED, ESCAPED
from .record import Trajectory, mode_runs


def lane_chunks(n_points: int, lanes: int = engine.LANES) -> int:
    """Chunks the lanes kernel deals ``n_points`` into: one per thread (each chunk is a sample of
    the whole grid, so the threads finish together, and each drains its lanes only once at its
    end), fewer when there are not ``lanes`` points per chunk. Results do not depend on it."""
    return max(1, min(-(-n_points // lanes), numba.get_num_threads()))


def point_chunks(n_points: int) -> int:
    """Chunks a kernel that integrates one point at a time deals ``n_points`` into: one per
    thread (chunk c: points c, c + chunks, ..., a sample of the whole grid, so the threads finish
    together), never more than the points. Results do not depend on it."""
    return max(1, min(n_points, numba.get_num_threads()))


def noise_lanes(args: engine.KernelProblem):
    """The lanes kernel's noise pass for the problem ``args`` (a ``KernelProblem``), compiled or
    loaded on first use: ``engine.add_noise_lanes`` when it has noise (``args.has_noise``),
    ``engine.no_noise_lanes`` otherwise, so that a survey without noise never compiles the noise pass."""
    return (engine.add_noise_lanes if args.has_noise else engine.no_noise_lanes).get()


def load_kernel(problem) -> None:
    """Compile, or load from numba's cache, the kernel and right-hand side ``problem`` runs with
    (otherwise the first ``run_batch`` does it), so that timing a survey can leave it out: the
    observing kernel of :func:`run_observed_batch` when the problem looks for attractors; a
    map's kernels (``engine.sweep_map``, ``engine.sweep_map_observed``) for a map."""
    if problem.plant.discrete and problem.observation is None:
        problem.plant.rhs.get()
        engine.sweep_map.get()
    elif problem.observation is not None:
        problem.plant.rhs.get()
        (engine.sweep_map_observed if problem.plant.discrete else engine.sweep_observed).get()
    elif problem.kernel == "lanes" and problem.draws is None:      # uncertain: run the per-point sweep
        engine.sweep_lanes.compiled_chunk()     # on a first run, a helper process compiles its functions meanwhile
        problem.plant.rhs_lanes.get()
        noise_lanes(problem.kernel_args())
        engine.sweep_lanes.compiled_functions()
    else:
        problem.plant.rhs.get()
        engine.sweep.get()


#: seconds between two looks at a running batch: the points it has finished (its progress) and
#: whether a stop was requested
PROGRESS_POLL_SECONDS = 0.25


def run_batch(problem, x0: np.ndarray, first_index: int = 0,
              progress: Callable[[int], None] | None = None,
              should_stop: Callable[[], bool] | None = None) -> PointResults:
    """Integrate each row of ``x0`` with the compiled parallel kernel (threads as set in numba).

    Row i is grid point ``first_index + i``; with noise that index selects its random stream, and
    with ``uncertain:`` its plant's parameters (``problem.point_parameters``): such a problem runs
    through the reference sweep, whose trajectories each take their own parameter vector (the
    lanes kernel's ``rhs_lanes`` takes one for all lanes).

    With ``progress`` or ``should_stop`` the kernel runs in a thread of its own (it releases the
    GIL) while this thread looks at it every :data:`PROGRESS_POLL_SECONDS`: ``progress(k)`` gets
    the number k of points finished since the last call (a point's outcome is written when its
    trajectory ends, so counting the outcomes set so far is enough), and when ``should_stop()``
    turns true the kernel is told to stop (it looks every few milliseconds of work) and the
    points it had not finished keep outcome :data:`~hybridstab.kernel.engine.NOT_FINISHED`
    (-1). Signal handlers run in this thread meanwhile, so Ctrl-C is answered within a poll.
    The progress calls add up to the points finished.

    A problem that looks for attractors (``problem.observation``) runs through the observing
    kernel (:func:`run_observed_batch`), and the results carry each point's orbit summary
    (``orbits``). A map (``problem.plant.discrete``) is iterated by ``engine.sweep_map``,
    whatever ``problem.kernel`` says.
    """
    if problem.observation is not None:
        out, orbits = run_observed_batch(problem, problem.observation.spec, x0, first_index, progress, should_stop)
        out.orbits = orbits
        return out
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    n_points = x0.shape[0]
    out = PointResults.empty(n_points, x0.shape[1], filled=False)
    out.outcome.fill(engine.NOT_FINISHED)
    outputs = tuple(array for _, array in out.items())
    stop = np.zeros(1, dtype=np.uint8)
    if problem.plant.discrete:
        def kernel():
            engine.sweep_map(problem.plant.rhs.get(), x0, problem.kernel_args(), int(first_index),
                             point_chunks(n_points), stop, *outputs)
    elif problem.kernel == "lanes" and problem.draws is None:      # uncertain parameters: the sweep below
        args = problem.kernel_args()

        def kernel():
            engine.sweep_lanes(problem.plant.rhs_lanes.get(), noise_lanes(args), x0, args, int(first_index),
                               engine.LANES, lane_chunks(n_points), stop, *outputs)
    else:
        point_params = problem.point_parameters(int(first_index), n_points)

        def kernel():
            engine.sweep(problem.plant.rhs.get(), x0, problem.kernel_args(), point_params, int(first_index),
                         point_chunks(n_points), stop, *outputs)
    if progress is None and should_stop is None:
        kernel()
    else:
        _watched(kernel, out.outcome, stop, progress, should_stop)
    return out


def run_observed_batch(problem, spec: engine.ObserveSpec, x0: np.ndarray, first_index: int = 0,
                       progress: Callable[[int], None] | None = None,
                       should_stop: Callable[[], bool] | None = None) -> tuple[PointResults, OrbitSummary]:
    """:func:`run_batch` through the observing kernel (``engine.sweep_observed``, whatever
    ``problem.kernel`` says): the points' results and their orbit summaries under the
    observation settings ``spec`` (see ``engine.integrate_observed`` and :mod:`hybridstab.orbits`);
    a map's through ``engine.sweep_map_observed``.

    A point not finished (a stop request) keeps outcome NOT_FINISHED (-1) and an empty summary
    (kind -1, NaN). Raises ValueError for settings the kernel cannot run (``observe_record``).
    """
    spec = observe_record(spec)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    n_points, n_states = x0.shape
    out = PointResults.empty(n_points, n_states, filled=False)
    out.outcome.fill(engine.NOT_FINISHED)
    orbits = OrbitSummary.empty(n_points, n_states)
    outputs = tuple(array for _, array in out.items())
    stop = np.zeros(1, dtype=np.uint8)

    sweep = engine.sweep_map_observed if problem.plant.discrete else engine.sweep_observed

    def kernel():
        sweep(problem.plant.rhs.get(), x0, problem.kernel_args(), spec, int(first_index), point_chunks(n_points), stop,
              *outputs, *orbits.arrays())

    if progress is None and should_stop is None:
        kernel()
    else:
        _watched(kernel, out.outcome, stop, progress, should_stop)
    return out, orbits


def observe_record(spec: engine.ObserveSpec) -> engine.ObserveSpec:
    """``spec`` with the field types of ``engine.OBSERVE_TYPE`` (the kernel's signature refuses
    an integer tolerance); ValueError unless it is an ``engine.ObserveSpec`` the observing kernel
    can run: integer step counts (transient_steps, section_steps >= 0; repeats, max_period,
    probe_steps >= 1), a positive finite tolerance, early_stop 0 or 1."""
    if not isinstance(spec, engine.ObserveSpec):
        raise ValueError(f"expected an engine.ObserveSpec, got {type(spec).__name__}")
    least = {"transient_steps": 0, "section_steps": 0, "repeats": 1, "max_period": 1, "probe_steps": 1,
             "early_stop": 0}
    for name, low in least.items():
        value = getattr(spec, name)
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < low:
            raise ValueError(f"ObserveSpec.{name}: expected an integer >= {low}, got {value!r}")
    if spec.early_stop > 1:
        raise ValueError(f"ObserveSpec.early_stop: expected 0 or 1, got {spec.early_stop!r}")
    if not (isinstance(spec.tolerance, (float, int, np.floating)) and 0.0 < spec.tolerance < np.inf):
        raise ValueError(f"ObserveSpec.tolerance: expected a positive finite number, got {spec.tolerance!r}")
    return spec._replace(tolerance=float(spec.tolerance), **{name: int(getattr(spec, name)) for name in least})


def _watched(kernel: Callable[[], None], outcome: np.ndarray, stop: np.ndarray,
             progress: Callable[[int], None] | None, should_stop: Callable[[], bool] | None) -> None:
    """Run ``kernel`` in a thread with this thread's numba thread count; report the outcomes it
    writes and pass on a stop request (see :func:`run_batch`)."""
    threads = numba.get_num_threads()          # thread-local in numba: the kernel's thread sets it too
    failure: list[BaseException] = []

    def body():
        try:
            numba.set_num_threads(threads)
            kernel()
        except BaseException as exc:          # re-raised in the caller's thread
            failure.append(exc)

    worker = threading.Thread(target=body, name="hybridstab-kernel", daemon=True)
    reported = 0

    def report():
        nonlocal reported
        done = int(np.count_nonzero(outcome >= 0))
        if progress is not None and done > reported:
            progress(done - reported)
        reported = done

    worker.start()
    try:
        while True:
            worker.join(PROGRESS_POLL_SECONDS)
            if not worker.is_alive():
                break
            if should_stop is not None and should_stop():
                stop[0] = 1
            report()
    except BaseException:                     # e.g. a second Ctrl-C: stop the kernel, then leave
        stop[0] = 1
        worker.join()
        raise
    if failure:
        raise failure[0]
    report()


def run_trajectory(problem, x0, n_steps: int | None = None, index: int = 0) -> Trajectory:
    """Integrate and record one trajectory (up to ``n_steps`` steps, default the horizon) as a
    :class:`~hybridstab.kernel.record.Trajectory` of ``problem``'s controller.

    With noise it uses the random stream of grid point ``index``, with ``uncertain:`` the plant
    parameters drawn for it. A map's orbit is recorded by ``engine.map_trajectory`` (one row per
    iteration).
    """
    n_steps = problem.n_steps if n_steps is None else int(n_steps)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    rec_x = np.full((n_steps + 1, x0.shape[0]), np.nan)
    rec_mode = np.full(n_steps + 1, -9, dtype=np.int32)
    rec_u = np.full(n_steps + 1, np.nan)
    info_i = np.zeros(5, dtype=np.int64)
    info_f = np.zeros(1)
    args = dataclasses.replace(problem, n_steps=n_steps).kernel_args()
    if problem.draws is not None:
        args = args._replace(params=problem.point_parameters(int(index), 1)[0])
    record = engine.map_trajectory if problem.plant.discrete else engine.trajectory
    record(problem.plant.rhs.get(), x0, args, int(index), rec_x, rec_mode, rec_u, info_i, info_f)
    k = int(info_i[3])
    x = rec_x[: k + 1]
    h = np.empty(k + 1)
    r2 = np.empty(k + 1)
    engine.switching_series(x, args, h, r2)
    t = np.arange(k + 1) * problem.dt
    mode = rec_mode[: k + 1]
    has_barriers = problem.levels.shape[0] > 0
    handover = problem.has_linear and has_barriers
    plant = problem.plant
    target = int(info_i[4])
    return Trajectory(
        x0=x0.copy(), t=t, x=x, mode=mode, u=rec_u[: k + 1], h=h if has_barriers else np.full(k + 1, np.nan),
        distance=np.sqrt(r2), outcome=int(info_i[0]), t_capture=float(info_f[0]), switches=int(info_i[2]),
        steps=k, final_mode=int(info_i[1]), state_names=tuple(plant.state_names),
        state_units=tuple(plant.state_units), control_name=plant.control_names[0] if plant.control_names else "u",
        target=problem.target.copy(), normal=problem.normal.copy() if has_barriers else None,
        levels=problem.levels.copy(), controls=problem.controls.copy(),
        gains=problem.gains.copy() if problem.has_linear else None,
        enter_radius2=float(problem.enter_r2) if handover else math.nan,
        exit_radius2=float(problem.exit_r2) if handover else math.nan,
        wrap_angles=bool(problem.wrap), dt=float(problem.dt), t_max=n_steps * float(problem.dt),
        runs=mode_runs(t, mode), captured_by=problem.target_names[target] if target >= 0 else None)


__all__ = ["OrbitSummary", "PointResults", "Trajectory", "load_kernel", "noise_lanes", "observe_record", "run_batch",
           "run_observed_batch", "run_trajectory",
           "CAPTURED", "BOUNDED", "ESCAPED", "DIVERGED", "engine"]
