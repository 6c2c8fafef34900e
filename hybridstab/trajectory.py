"""One recorded trajectory of an experiment's hybrid closed loop, and its HDF5 file.

:func:`record_trajectory` integrates one initial state with the experiment's controller
(:func:`hybridstab.kernel.run_trajectory`, the same kernel as the basin survey) and derives the
time series a reader wants: the switching function ``h(t) = normal . d(x)`` and the distance
``|d(x)|`` to the target, where ``d(x) = x - target`` with angle coordinates wrapped into
[-pi, pi) when ``controller.wrap_angles`` is set (exactly what the automaton sees), and the mode
sequence as a run-length table.

Modes (as in :mod:`hybridstab.kernel.engine`): ``0 .. K-1`` barrier patches (patch i holds
``controls[i]``), ``K`` the linear patch, ``-1`` open loop (no controller). ``mode[k]`` and
``u[k]`` are the mode and control held over the step from ``t[k]`` to ``t[k+1]``; the last row
holds the final state, the mode the automaton assigned to it and ``u = NaN``.

HDF5 layout (one trajectory per file; written to a temporary name and renamed into place)::

    /trajectory/t          float64 (N,)
    /trajectory/x          float64 (N, n); attrs state_names, state_units
    /trajectory/mode       int32 (N,); attr labels (JSON: mode -> label)
    /trajectory/u          float64 (N,), NaN on the last row
    /trajectory/h          float64 (N,), h = normal . d(x) (NaN without barriers)
    /trajectory/distance   float64 (N,), |d(x)|
    /modes/start_index     int64 (R,)   run-length table of /trajectory/mode:
    /modes/start_time      float64 (R,) run r covers rows start_index[r] .. start_index[r+1]-1,
    /modes/mode            int32 (R,)   starts at t = start_time[r] and lasts duration[r] (the last
    /modes/duration        float64 (R,) run ends at the final time t[-1]; durations sum to t[-1])
    /controller/gains, normal, levels, controls   the values that ran (when present)
    /  attrs: kind = "trajectory", config (resolved YAML), config_sha256, hybridstab_version,
              created, name, outcome (name), outcome_code, t_capture (NaN unless captured),
              switches, steps, final_mode, x0, target, state_names, state_units, dt,
              enter_radius2, exit_radius2 (NaN without a linear hand-over), wrap_angles,
              summary (JSON)

``switches`` is the kernel's count of mode changes; a jump over several levels in one step counts
once per level crossed, so it can exceed the number of runs minus one.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .config import ConfigError, LoadedConfig, excerpt
from .kernel import run_trajectory
from .outcomes import OUTCOME_NAMES
from .problem import Problem, build_problem

__all__ = ["ModeRuns", "TrajectoryRecord", "mode_label", "mode_runs", "parse_x0", "read_trajectory",
           "record_trajectory", "write_trajectory", "deviation"]

FORMAT_KIND = "trajectory"


# --------------------------------------------------------------------------------------------
# mode runs and labels
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ModeRuns:
    """Run-length table of a per-row mode array (see the module docstring)."""

    start_index: np.ndarray
    start_time: np.ndarray
    mode: np.ndarray
    duration: np.ndarray

    def __len__(self) -> int:
        return int(self.mode.shape[0])

    def expand(self, n_rows: int) -> np.ndarray:
        """The per-row mode array the table encodes (``n_rows`` rows)."""
        counts = np.diff(np.append(self.start_index, n_rows))
        return np.repeat(self.mode, counts).astype(np.int32)


def mode_runs(t, mode) -> ModeRuns:
    """Run-length encode ``mode`` (one entry per row of ``t``)."""
    t = np.asarray(t, dtype=np.float64)
    mode = np.asarray(mode, dtype=np.int32)
    if t.shape != mode.shape or t.ndim != 1:
        raise ValueError(f"t and mode must be 1-D of equal length, got {t.shape} and {mode.shape}")
    if mode.size == 0:
        empty = np.zeros(0)
        return ModeRuns(np.zeros(0, dtype=np.int64), empty, np.zeros(0, dtype=np.int32), empty)
    start = np.concatenate([[0], np.flatnonzero(np.diff(mode)) + 1]).astype(np.int64)
    ends = np.append(t[start[1:]], t[-1])
    return ModeRuns(start_index=start, start_time=t[start], mode=mode[start], duration=ends - t[start])


def mode_label(mode: int, controls, has_linear: bool, control_name: str = "u") -> str:
    """Human-readable name of a mode: ``patch 2 (alpha = 1)``, ``linear``, ``open loop``."""
    k = len(controls)
    mode = int(mode)
    if mode == -1:
        return "open loop"
    if 0 <= mode < k:
        return f"patch {mode} ({control_name} = {float(controls[mode]):g})"
    if mode == k and has_linear:
        return "linear"
    return f"mode {mode}"


# --------------------------------------------------------------------------------------------
# the record
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class TrajectoryRecord:
    """One trajectory with everything needed to plot and store it (see module docstring)."""

    name: str
    x0: np.ndarray
    t: np.ndarray
    x: np.ndarray
    mode: np.ndarray
    u: np.ndarray
    h: np.ndarray
    distance: np.ndarray
    outcome: int
    t_capture: float
    switches: int
    steps: int
    final_mode: int
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    control_name: str
    target: np.ndarray
    normal: np.ndarray | None
    levels: np.ndarray
    controls: np.ndarray
    gains: np.ndarray | None
    enter_radius2: float            # NaN without a linear hand-over (no linear law, or no barriers)
    exit_radius2: float
    wrap_angles: bool
    dt: float
    t_max: float
    config_yaml: str
    config_sha256: str
    runs: ModeRuns
    captured_by: str | None = None  # the capturing target's name (classify.targets), None if not captured

    @property
    def outcome_name(self) -> str:
        return OUTCOME_NAMES[self.outcome]

    @property
    def has_linear(self) -> bool:
        return self.gains is not None

    @property
    def n_patches(self) -> int:
        return int(len(self.levels))

    def label(self, mode: int) -> str:
        return mode_label(mode, self.controls, self.has_linear, self.control_name)

    def mode_labels(self) -> dict[int, str]:
        """Every mode of the controller (open loop only when there is no controller at all)."""
        modes = list(range(self.n_patches))
        if self.has_linear:
            modes.append(self.n_patches)
        if not modes:
            modes = [-1]
        return {m: self.label(m) for m in modes}

    @property
    def final_distance(self) -> float:
        return float(self.distance[-1])

    def summary(self, max_runs: int = 20) -> dict:
        """JSON-ready summary (``mode_runs`` lists the first ``max_runs`` runs)."""
        runs = [{"mode": int(m), "label": self.label(m), "start_time": float(s), "duration": float(d)}
                for m, s, d in zip(self.runs.mode[:max_runs], self.runs.start_time[:max_runs],
                                   self.runs.duration[:max_runs])]
        finite = np.isfinite(self.x[-1]).all()
        return {
            "name": self.name,
            "x0": [float(v) for v in self.x0],
            "state_names": list(self.state_names),
            "outcome": self.outcome_name,
            # the name surveys use; t_capture is its alias for one release
            "time_to_capture": None if math.isnan(self.t_capture) else float(self.t_capture),
            "t_capture": None if math.isnan(self.t_capture) else float(self.t_capture),
            "captured_by": self.captured_by,
            "t_end": float(self.t[-1]),
            "steps": int(self.steps),
            "dt": float(self.dt),
            "switches": int(self.switches),
            "n_mode_runs": len(self.runs),
            "mode_runs": runs,
            "final_mode": int(self.final_mode),
            "final_mode_label": self.label(self.final_mode),
            "final_state": [float(v) for v in self.x[-1]] if finite else None,
            "final_distance": float(self.final_distance) if math.isfinite(self.final_distance) else None,
            "min_distance": float(np.nanmin(self.distance)) if np.isfinite(self.distance).any() else None,
            "config_sha256": self.config_sha256,
        }


def deviation(x, target, angle_mask, wrap: bool) -> np.ndarray:
    """``x - target`` row by row, angle coordinates wrapped into [-pi, pi) when ``wrap`` (as the kernel)."""
    d = np.asarray(x, dtype=np.float64) - np.asarray(target, dtype=np.float64)
    if wrap:
        m = np.asarray(angle_mask, dtype=bool)
        d[..., m] = d[..., m] - 2.0 * math.pi * np.floor((d[..., m] + math.pi) / (2.0 * math.pi))
    return d


def parse_x0(text: str, state_names) -> np.ndarray:
    """``"2.5,3.6,0,0"`` -> array; a ConfigError naming --x0 and the state names otherwise."""
    names = tuple(state_names)
    expect = f"expected {len(names)} comma-separated numbers, one per state coordinate ({', '.join(names)})"
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != len(names) or any(p == "" for p in parts):
        raise ConfigError(f"--x0 {excerpt(text)}: {expect}, got {len([p for p in parts if p])} value(s).")
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise ConfigError(f"--x0 {excerpt(text)}: {expect}; not all of them are numbers.") from None
    if not np.isfinite(values).all():
        raise ConfigError(f"--x0 {excerpt(text)}: {expect}, all finite.")
    return values


def _optional_radius(value) -> float:
    return float(value) if value is not None else math.nan


#: the most memory one recorded trajectory may take
MAX_RECORD_GIB = 2.0


def record_trajectory(loaded: LoadedConfig, x0, problem: Problem | None = None) -> TrajectoryRecord:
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
    tr = run_trajectory(problem, x0)
    lin, bar = exp.controller.linear, exp.controller.barriers
    d = deviation(tr.x, problem.target, problem.angle_mask, problem.wrap)
    h = d @ problem.normal if bar is not None else np.full(tr.t.shape, np.nan)
    handover = lin is not None and bar is not None
    return TrajectoryRecord(
        name=exp.name, x0=x0.copy(), t=tr.t, x=tr.x, mode=tr.mode, u=tr.u, h=h,
        distance=np.sqrt(np.sum(d * d, axis=1)),
        outcome=tr.outcome, t_capture=tr.t_capture, switches=tr.switches, steps=tr.steps,
        final_mode=tr.final_mode, state_names=tuple(plant.state_names),
        state_units=tuple(plant.state_units), control_name=plant.control_names[0] if plant.control_names else "u",
        target=problem.target.copy(),
        normal=problem.normal.copy() if bar is not None else None,
        levels=problem.levels.copy(), controls=problem.controls.copy(),
        gains=problem.gains.copy() if lin is not None else None,
        enter_radius2=_optional_radius(lin.enter_radius2) if handover else math.nan,
        exit_radius2=_optional_radius(lin.exit_radius2) if handover else math.nan,
        wrap_angles=bool(problem.wrap), dt=float(problem.dt), t_max=float(exp.integrator.t_max),
        config_yaml=loaded.yaml_text, config_sha256=loaded.sha256, runs=mode_runs(tr.t, tr.mode),
        captured_by=problem.target_names[tr.target] if tr.target >= 0 else None,
    )


# --------------------------------------------------------------------------------------------
# HDF5
# --------------------------------------------------------------------------------------------

def write_trajectory(path, rec: TrajectoryRecord, *, force: bool = False) -> Path:
    """Write ``rec`` to ``path`` (temporary file in the same folder, then ``os.replace``).

    Refuses to overwrite an existing file unless ``force`` (``ResultExistsError``).
    """
    import h5py

    from .io.atomic import atomic_hdf5
    from .io.netcdf import CONVENTIONS, coordinate, flags

    path = Path(path)
    states = np.array(rec.state_names, dtype=h5py.string_dtype())

    def on(ds, *dims):
        for k, sc in enumerate(dims):
            ds.dims[k].attach_scale(sc)
        return ds

    with atomic_hdf5(path, force=force) as f:
        g = f.create_group("trajectory")
        time = coordinate(g, "time", rec.t, units="1", long_name="time, in the plant's time unit")
        state = coordinate(g, "state", states, long_name="state coordinate")
        on(g.create_dataset("t", data=rec.t), time)
        ds_x = on(g.create_dataset("x", data=rec.x), time, state)
        ds_x.attrs["state_names"] = list(rec.state_names)
        ds_x.attrs["state_units"] = list(rec.state_units)
        ds_m = on(g.create_dataset("mode", data=rec.mode.astype(np.int32)), time)
        ds_m.attrs["labels"] = json.dumps({str(k): v for k, v in rec.mode_labels().items()})
        ds_m.attrs["meaning"] = "0..K-1 barrier patches, K linear patch, -1 open loop; held over the step"
        codes = sorted(set(rec.mode_labels()) | {-1})
        flags(ds_m, codes, ["open_loop" if m < 0 else f"patch_{m}" if m < rec.n_patches else "linear" for m in codes])
        ds_u = on(g.create_dataset("u", data=rec.u), time)
        ds_u.attrs["control_name"] = rec.control_name
        ds_h = on(g.create_dataset("h", data=rec.h), time)
        ds_h.attrs["definition"] = "h = normal . d(x), d(x) = x - target (angles wrapped if wrap_angles)"
        ds_d = on(g.create_dataset("distance", data=rec.distance), time)
        ds_d.attrs["definition"] = "|d(x)|, d(x) = x - target (angles wrapped if wrap_angles)"
        modes = f.create_group("modes")
        run = coordinate(modes, "run", np.arange(len(rec.runs.mode), dtype=np.int64), long_name="index of the mode run")
        on(modes.create_dataset("start_index", data=rec.runs.start_index.astype(np.int64)), run)
        on(modes.create_dataset("start_time", data=rec.runs.start_time), run)
        on(modes.create_dataset("mode", data=rec.runs.mode.astype(np.int32)), run)
        on(modes.create_dataset("duration", data=rec.runs.duration), run)
        ctrl = f.create_group("controller")
        if rec.gains is not None or rec.normal is not None:
            cstate = coordinate(ctrl, "state", states)
        if rec.gains is not None:
            on(ctrl.create_dataset("gains", data=rec.gains), cstate)
        if rec.normal is not None:
            on(ctrl.create_dataset("normal", data=rec.normal), cstate)
            level = coordinate(ctrl, "level", np.arange(len(rec.levels), dtype=np.int64), long_name="barrier level index")
            on(ctrl.create_dataset("levels", data=rec.levels), level)
            on(ctrl.create_dataset("controls", data=rec.controls), level)
        a = f.attrs
        a["Conventions"] = CONVENTIONS
        a["kind"] = FORMAT_KIND
        a["config"] = rec.config_yaml
        a["config_sha256"] = rec.config_sha256
        a["hybridstab_version"] = __version__
        a["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        a["name"] = rec.name
        a["outcome"] = rec.outcome_name
        a["outcome_code"] = np.int8(rec.outcome)
        a["outcome_names"] = list(OUTCOME_NAMES)
        a["t_capture"] = float(rec.t_capture)
        a["switches"] = int(rec.switches)
        a["steps"] = int(rec.steps)
        a["final_mode"] = int(rec.final_mode)
        a["x0"] = rec.x0
        a["target"] = rec.target
        a["state_names"] = list(rec.state_names)
        a["state_units"] = list(rec.state_units)
        a["dt"] = float(rec.dt)
        a["t_max"] = float(rec.t_max)
        a["enter_radius2"] = float(rec.enter_radius2)
        a["exit_radius2"] = float(rec.exit_radius2)
        a["wrap_angles"] = bool(rec.wrap_angles)
        a["summary"] = json.dumps(rec.summary())
    return path


def read_trajectory(path) -> TrajectoryRecord:
    """Read a file written by :func:`write_trajectory` (OSError / KeyError / ValueError if it is not one)."""
    import h5py

    path = Path(path)
    with h5py.File(path, "r") as f:
        if f.attrs.get("kind") != FORMAT_KIND:
            raise ValueError(f"{path} is not a hybridstab trajectory file (attr kind != {FORMAT_KIND!r})")
        g, m, a = f["trajectory"], f["modes"], f.attrs
        ctrl = f["controller"]
        config_yaml = str(a["config"])
        runs = ModeRuns(start_index=m["start_index"][()], start_time=m["start_time"][()],
                        mode=m["mode"][()], duration=m["duration"][()])
        has_bar = "normal" in ctrl
        return TrajectoryRecord(
            name=str(a["name"]), x0=np.asarray(a["x0"], dtype=np.float64), t=g["t"][()], x=g["x"][()],
            mode=g["mode"][()], u=g["u"][()], h=g["h"][()], distance=g["distance"][()],
            outcome=int(a["outcome_code"]), t_capture=float(a["t_capture"]), switches=int(a["switches"]),
            steps=int(a["steps"]), final_mode=int(a["final_mode"]),
            state_names=tuple(str(s) for s in g["x"].attrs["state_names"]),
            state_units=tuple(str(s) for s in g["x"].attrs["state_units"]),
            control_name=str(g["u"].attrs["control_name"]),
            target=np.asarray(a["target"], dtype=np.float64),
            normal=ctrl["normal"][()] if has_bar else None,
            levels=ctrl["levels"][()] if has_bar else np.zeros(0),
            controls=ctrl["controls"][()] if has_bar else np.zeros(0),
            gains=ctrl["gains"][()] if "gains" in ctrl else None,
            enter_radius2=float(a["enter_radius2"]), exit_radius2=float(a["exit_radius2"]),
            wrap_angles=bool(a["wrap_angles"]), dt=float(a["dt"]), t_max=float(a["t_max"]),
            config_yaml=config_yaml, config_sha256=str(a["config_sha256"]), runs=runs,
        )
