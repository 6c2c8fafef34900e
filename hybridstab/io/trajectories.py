"""The HDF5 file of one recorded trajectory (``hybridstab trajectory``; the record is
:class:`hybridstab.kernel.record.Trajectory`).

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
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..kernel.record import ModeRuns, Trajectory
from ..outcomes import OUTCOME_NAMES
from .atomic import atomic_hdf5
from .netcdf import CONVENTIONS, coordinate, flags

__all__ = ["read_trajectory", "write_trajectory"]

FORMAT_KIND = "trajectory"


def write_trajectory(path, rec: Trajectory, *, force: bool = False) -> Path:
    """Write ``rec`` to ``path`` (temporary file in the same folder, then ``os.replace``).

    Refuses to overwrite an existing file unless ``force`` (``ResultExistsError``).
    """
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


def read_trajectory(path) -> Trajectory:
    """Read a file written by :func:`write_trajectory` (OSError / KeyError / ValueError if it is not one)."""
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
        return Trajectory(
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
