"""HDF5 result files (layout in DESIGN.md, "HDF5 result layout"), written atomically.

    /basin/outcome            int8, grid shape (axis order as in the config); attr names
    /basin/time_to_capture    float64, NaN where not captured
    /basin/final_state        float64, grid shape + (n_states,); attr state_names
    /basin/final_mode         int32 (barrier patch index, K = linear patch, -1 open loop)
    /basin/switches           int32, number of mode changes
    /basin/steps              int64, RK4 steps taken
    /axes/<name>              float64 1-D per swept axis, attached as dimension scales
    /controller/gains, /controller/normal   resolved values actually run (when present)
    /  attrs: config, config_sha256, hybridstab_version, created, wall_seconds, summary, ...

A file is written to a temporary name in the destination folder and renamed into place, so a
crash never leaves a half-written result under the final name.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .kernel import OUTCOME_NAMES
from .survey import SurveyResult


class ResultExistsError(FileExistsError):
    """The destination exists and overwriting was not asked for."""


def _atomic_target(path: Path, force: bool) -> Path:
    if path.exists() and not force:
        raise ResultExistsError(f"{path} already exists; pass --force to overwrite it.")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(tmp)


def write_result(path: str | Path, result: SurveyResult, *, force: bool = False,
                 extra_summary: dict | None = None) -> Path:
    """Write ``result`` to ``path`` (temporary file, then rename). Refuses to overwrite unless ``force``."""
    path = Path(path)
    tmp = _atomic_target(path, force)
    summary = result.summary() | (extra_summary or {})
    try:
        with h5py.File(tmp, "w") as f:
            basin = f.create_group("basin")
            ds_out = basin.create_dataset("outcome", data=result.outcome.astype(np.int8), compression="gzip")
            ds_out.attrs["names"] = list(OUTCOME_NAMES)
            ds_out.attrs["codes"] = np.arange(len(OUTCOME_NAMES), dtype=np.int8)
            ds_t = basin.create_dataset("time_to_capture", data=result.time_to_capture.astype(np.float64))
            ds_t.attrs["units"] = "time units of the plant (g = 1 for the pendulum)"
            ds_fs = basin.create_dataset("final_state", data=result.final_state)
            ds_fs.attrs["state_names"] = list(result.state_names)
            basin.create_dataset("final_mode", data=result.final_mode.astype(np.int32))
            basin.create_dataset("switches", data=result.switches.astype(np.int32))
            basin.create_dataset("steps", data=result.steps.astype(np.int64))
            axes = f.create_group("axes")
            for i, (name, values) in enumerate(zip(result.grid.names, result.grid.values)):
                ds_ax = axes.create_dataset(name, data=np.asarray(values, dtype=np.float64))
                ds_ax.make_scale(name)
                unit = result.state_units[result.state_names.index(name)]
                ds_ax.attrs["units"] = unit
                for ds in (ds_out, ds_t, ds_fs, basin["final_mode"], basin["switches"], basin["steps"]):
                    ds.dims[i].attach_scale(ds_ax)
                    ds.dims[i].label = name
            ctrl = f.create_group("controller")
            if result.gains is not None:
                ctrl.create_dataset("gains", data=result.gains)
            if result.normal is not None:
                ctrl.create_dataset("normal", data=result.normal)
            f.attrs["config"] = result.config_yaml
            f.attrs["config_sha256"] = result.config_sha256
            f.attrs["hybridstab_version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            f.attrs["wall_seconds"] = float(result.wall_seconds)
            f.attrs["summary"] = json.dumps(summary)
            f.attrs["name"] = result.name
            f.attrs["state_names"] = list(result.state_names)
            f.attrs["state_units"] = list(result.state_units)
            f.attrs["target"] = np.asarray(result.target, dtype=np.float64)
            f.attrs["threads"] = int(result.threads)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


@dataclass(frozen=True)
class StoredResult:
    """What ``show`` and later tools read back from a result file."""

    path: Path
    summary: dict
    config_yaml: str
    config_sha256: str
    version: str
    created: str
    axes: dict[str, np.ndarray]
    outcome: np.ndarray
    time_to_capture: np.ndarray
    attrs: dict


def read_result(path: str | Path) -> StoredResult:
    """Read a result file written by :func:`write_result` (OSError / KeyError if it is not one)."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        labels = [d.label for d in f["basin/outcome"].dims]
        axes = {name: f["axes"][name][()] for name in labels}
        return StoredResult(
            path=path,
            summary=json.loads(f.attrs["summary"]),
            config_yaml=str(f.attrs["config"]),
            config_sha256=str(f.attrs["config_sha256"]),
            version=str(f.attrs["hybridstab_version"]),
            created=str(f.attrs["created"]),
            axes=axes,
            outcome=f["basin/outcome"][()],
            time_to_capture=f["basin/time_to_capture"][()],
            attrs={k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()},
        )
