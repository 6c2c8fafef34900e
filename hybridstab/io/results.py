"""HDF5 result files (layout in README.md, "Results (HDF5)"), written atomically.

    /basin/outcome            int8, grid shape (axis order as in the config); attr names
    /basin/time_to_capture    float64, NaN where not captured
    /basin/final_state        float64, grid shape + (n_states,); attr state_names
    /basin/final_mode         int32 (barrier patch index, K = linear patch, -1 open loop)
    /basin/switches           int32, number of mode changes
    /basin/steps              int64, RK4 steps taken
    /basin/target             int8, index of the capturing target (-1 none); attr names
    /basin/computed           uint8, a refined grid's only: 1 integrated, 0 inferred (grid.refine)
    /axes/<name>              float64 1-D per swept axis, attached as dimension scales
    /controller/gains, /controller/normal   resolved values actually run (when present)
    /  attrs: config, config_sha256, hybridstab_version, created, wall_seconds, summary, ...

A file is written to a temporary name in the destination folder and renamed into place, so a
crash never leaves a half-written result under the final name.

``hybridstab run`` first computes into a *partial* result ``<name>.h5.partial`` (flat per-point
datasets and a ``/progress/done`` mask, written tile by tile; see "partial results" below and
:mod:`hybridstab.io.partial`, :mod:`hybridstab.workflows.run`) and then writes the finished file
with :func:`write_result`.
"""


from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..kernel import OUTCOME_NAMES
from ..points import FIELD_NAMES, PointResults
from ..result import fraction_table
from ..surveying import SurveyResult
from .atomic import ResultExistsError, atomic_hdf5, atomic_write_text
from .netcdf import COMPUTED_ATTRS, CONVENTIONS, coordinate, flags, mode_flags, udunits

__all__ = ["ResultExistsError", "StoredResult", "atomic_write_text", "open_survey", "read_result", "read_stored_identity",
           "write_result"]


#: the result file's layout version (root attribute ``format``); files without it are version 1
RESULT_FORMAT = "hybridstab-result/2"


def write_result(path: str | Path, result: SurveyResult, *, force: bool = False,
                 extra_summary: dict | None = None) -> Path:
    """Write ``result`` to ``path`` (built in memory, written to a temporary file, then renamed:
    :func:`~hybridstab.io.atomic.atomic_hdf5`). Refuses to overwrite unless ``force``.

    The layout is netCDF-4 (and so xarray, ``ncdump``) readable with CF attributes. A grid survey
    goes to ``/basin``: the swept axes and ``state`` are coordinate variables (dimension scales) of
    the per-point variables, the codes carry ``flag_values`` / ``flag_meanings``; ``/axes/<name>``
    keeps the swept values for readers of format 1 (attached first to each dimension, as format 1
    had it; netCDF-4 uses the second, ``/basin``'s own). A sampled survey goes to ``/samples``
    instead (:func:`_write_samples`). ``/controller`` has its own ``state``.
    """
    path = Path(path)
    summary = result.summary() | (extra_summary or {})
    with atomic_hdf5(path, force=force) as f:
        if result.sampled:
            _write_samples(f, result, summary)
        else:
            _write_basin(f, result)
        ctrl = f.create_group("controller")
        if result.gains is not None or result.normal is not None:
            cstate = coordinate(ctrl, "state", np.array(result.state_names, dtype=h5py.string_dtype()))
            for key, value in (("gains", result.gains), ("normal", result.normal)):
                if value is not None:
                    ds = ctrl.create_dataset(key, data=value)
                    ds.dims[0].attach_scale(cstate)
        f.attrs["Conventions"] = CONVENTIONS
        f.attrs["format"] = RESULT_FORMAT
        f.attrs["title"] = f"hybridstab basin {'stability sample' if result.sampled else 'survey'} {result.name}"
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
        if result.points_sha256:
            f.attrs["points_sha256"] = result.points_sha256
    return path


def _write_points(group, result: SurveyResult, scales, state, labels) -> None:
    """The per-point variables of :data:`POINT_FIELDS` in ``group``, their dimensions the
    coordinate variables ``scales`` (with ``labels``) and ``state``, with CF attributes; and the
    targets (``target_name``, ``target_state``)."""
    for fld, array in result.points.items():
        compression = "gzip" if fld.name == "outcome" else None
        fill = {"fillvalue": np.nan} if fld.name in ("time_to_capture", "final_state") else {}
        ds = group.create_dataset(fld.name, data=array.astype(fld.dtype), compression=compression, **fill)
        ds.attrs["long_name"] = fld.long_name
        for k, sc in enumerate(scales):
            for scale in sc:
                ds.dims[k].attach_scale(scale)
            ds.dims[k].label = labels[k]
        if fld.per_state:
            ds.dims[len(scales)].attach_scale(state)
            ds.dims[len(scales)].label = "state"
    out = group["outcome"]
    out.attrs["names"] = list(OUTCOME_NAMES)
    out.attrs["codes"] = np.arange(len(OUTCOME_NAMES), dtype=np.int8)
    flags(out, range(len(OUTCOME_NAMES)), OUTCOME_NAMES)
    group["time_to_capture"].attrs["units"] = "1"
    group["time_to_capture"].attrs["long_name"] = ("time to capture, in the plant's time unit (g = 1 for "
                                                   "the pendulum); NaN where not captured")
    group["final_state"].attrs["state_names"] = list(result.state_names)
    for key in ("switches", "steps"):
        group[key].attrs["units"] = "1"
    values, meanings = mode_flags(result)
    flags(group["final_mode"], values, meanings)
    tgt = group["target"]
    tgt.attrs["names"] = list(result.target_names)
    flags(tgt, range(-1, len(result.target_names)), ["none", *result.target_names])
    if result.targets is not None:      # netCDF attributes are 1-D: the target states are a variable
        tnames = coordinate(group, "target_name", np.array(result.target_names, dtype=h5py.string_dtype()),
                            long_name="name of the target")
        ts = group.create_dataset("target_state", data=np.asarray(result.targets, dtype=np.float64))
        ts.attrs["long_name"] = "state of each target (row 0: the controller's target)"
        ts.dims[0].attach_scale(tnames)
        ts.dims[1].attach_scale(state)


def _write_basin(f, result: SurveyResult) -> None:
    """``/basin`` (per-point variables over the grid) and ``/axes`` of a grid survey."""
    grid, names = result.grid, result.grid.names
    basin = f.create_group("basin")
    axes = f.create_group("axes")
    old_scales = []
    for i, (name, values) in enumerate(zip(names, grid.values)):
        ds_ax = coordinate(axes, name, np.asarray(values, dtype=np.float64), units=grid.units[i])
        if grid.axis_index[i] < 0:
            ds_ax.attrs["along"] = grid.directions[i]
            ds_ax.attrs["along_state_names"] = list(result.state_names)
        old_scales.append(ds_ax)
    scales = []
    for i, (name, values) in enumerate(zip(names, grid.values)):
        attrs = {"units": udunits(grid.units[i]), "long_name": f"initial {name}"}
        if grid.axis_index[i] < 0:
            attrs.update(long_name=f"initial distance along a line through the base state ({name})",
                         along=grid.directions[i], along_state_names=list(result.state_names))
        scales.append(coordinate(basin, name, np.asarray(values, dtype=np.float64), **attrs))
    state = coordinate(basin, "state", np.array(result.state_names, dtype=h5py.string_dtype()),
                       long_name="state coordinate")
    # /axes first: format-1 readers take dims[k][0]; netCDF-4 finds /basin's own, in the same group
    _write_points(basin, result, list(zip(old_scales, scales)), state, names)
    if result.refine is not None:
        ds = basin.create_dataset("computed", data=result.refine.computed.astype(np.uint8), compression="gzip")
        ds.attrs.update(COMPUTED_ATTRS)
        flags(ds, (0, 1), ("inferred", "computed"))
        for k, (old_scale, scale) in enumerate(zip(old_scales, scales)):
            ds.dims[k].attach_scale(old_scale)
            ds.dims[k].attach_scale(scale)
            ds.dims[k].label = names[k]


def _write_samples(f, result: SurveyResult, summary: dict) -> None:
    """``/samples`` of a sampled survey (netCDF dimensions ``sample``, ``state``, ``category``):

    * ``x0`` (sample, state): the initial states; ``replicate`` (sample): the replicate of each
      point (quasi-random designs);
    * the per-point variables of :data:`POINT_FIELDS` over ``sample``;
    * ``fraction``, ``fraction_low``, ``fraction_high`` (category): every outcome's fraction and
      ``captured_by_<target>`` for each target, with the interval at the ``confidence`` level;
    * attributes: the design (method, seed, n, n_requested, replicates, confidence, precision,
      n_max, precision_met, rounds; region and fixed as JSON).
    """
    design, n = result.design, result.points.size
    group = f.create_group("samples")
    sample = coordinate(group, "sample", np.arange(n, dtype=np.int64), long_name="index of the sampled point",
                        units="1")
    state = coordinate(group, "state", np.array(result.state_names, dtype=h5py.string_dtype()),
                       long_name="state coordinate")
    x0 = group.create_dataset("x0", data=design.points(0, n))
    x0.attrs["long_name"] = "initial state"
    x0.dims[0].attach_scale(sample)
    x0.dims[1].attach_scale(state)
    if design.replicated:
        rep = group.create_dataset("replicate", data=design.replicate(0, n))
        rep.attrs["long_name"] = "independent scrambling (replicate) the point belongs to"
        rep.attrs["units"] = "1"
        rep.dims[0].attach_scale(sample)
    _write_points(group, result, [(sample,)], state, ("sample",))
    categories, values = fraction_table(summary)
    cat = coordinate(group, "category", np.array(categories, dtype=h5py.string_dtype()),
                     long_name="outcome, or capture by a target")
    conf = summary["sample"]["confidence"]
    for key, what in (("fraction", "fraction of the sampled points"),
                      ("low", f"lower end of the {100 * conf:g}% confidence interval of the fraction"),
                      ("high", f"upper end of the {100 * conf:g}% confidence interval of the fraction")):
        name = "fraction" if key == "fraction" else f"fraction_{key}"
        ds = group.create_dataset(name, data=np.array([v[key] for v in values], dtype=np.float64))
        ds.attrs["long_name"] = what
        ds.attrs["units"] = "1"
        ds.attrs["method"] = " ".join(v["method"] for v in values)
        ds.dims[0].attach_scale(cat)
    spec = summary["sample"]
    for key in ("method", "seed", "n", "n_requested", "replicates", "confidence", "rounds"):
        group.attrs[key] = spec[key]
    for key in ("precision", "n_max", "precision_met"):
        if spec[key] is not None:
            group.attrs[key] = spec[key]
    group.attrs["region"] = json.dumps(spec["region"])
    group.attrs["fixed"] = json.dumps({name: float(design.base_state[j]) for j, name in enumerate(result.state_names)
                                       if j not in design.axis_index})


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
        group = "samples" if "samples" in f else "basin"
        labels = [d.label for d in f["basin/outcome"].dims] if group == "basin" else []
        axes = {name: f["axes"][name][()] for name in labels}
        return StoredResult(
            path=path,
            summary=json.loads(f.attrs["summary"]),
            config_yaml=str(f.attrs["config"]),
            config_sha256=str(f.attrs["config_sha256"]),
            version=str(f.attrs["hybridstab_version"]),
            created=str(f.attrs["created"]),
            axes=axes,
            outcome=f[group]["outcome"][()],
            time_to_capture=f[group]["time_to_capture"][()],
            attrs={k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()},
        )


def read_sample_points(path: str | Path) -> tuple[PointResults, dict]:
    """The flat per-point results of a finished sampled result and its root attributes
    (OSError / KeyError if it is not one)."""
    with h5py.File(path, "r") as f:
        group = f["samples"]
        points = PointResults.from_mapping({k: group[k][()] for k in FIELD_NAMES if k in group})
        return points, {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()}


def open_survey(path: str | Path) -> SurveyResult:
    """The :class:`SurveyResult` of a result file, as the run that wrote it returned it: the
    stored config (validated again) gives the grid or the sample, the file the per-point results,
    targets, modes, controller values and timings. ConfigError when the file is not a result or
    its config cannot be rebuilt here (e.g. a Python plant file that moved)."""
    from ..config import ConfigError, experiment_from_yaml_text
    from ..result import SampleRun
    from ..surveying import make_design, make_grid

    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file.") from None
    except OSError as exc:
        raise ConfigError(f"{path}: not a readable HDF5 file ({exc}).") from None
    with f:
        group = f["samples"] if "samples" in f else f["basin"] if "basin" in f else None
        if group is None or "config" not in f.attrs or "summary" not in f.attrs:
            raise ConfigError(f"{path}: not a hybridstab result file (no /basin or /samples and summary).")
        attrs = dict(f.attrs)
        summary = json.loads(attrs["summary"])
        exp = experiment_from_yaml_text(str(attrs["config"]), origin=f"{path} (its stored config)")
        n_states = len(attrs["state_names"])
        flat = {k: group[k][()].reshape((-1, n_states) if group[k].ndim > 1 and k == "final_state" else (-1,))
                for k in FIELD_NAMES if k in group}
        points = PointResults.from_mapping(flat)
        target_names = tuple(str(t) for t in group["target"].attrs.get("names", ["target"])) \
            if "target" in group else ("target",)
        targets = group["target_state"][()] if "target_state" in group else None
        meanings = [m for m in str(group["final_mode"].attrs.get("flag_meanings", "open_loop")).split()
                    if m != "inferred"]
        computed = group["computed"][()].astype(bool) if "computed" in group else None
        ctrl = f.get("controller")
        gains = ctrl["gains"][()] if ctrl is not None and "gains" in ctrl else None
        normal = ctrl["normal"][()] if ctrl is not None and "normal" in ctrl else None
    sample_run = None
    if "sample" in summary:
        spec = summary["sample"]
        design = make_design(exp, points.size)
        sample_run = SampleRun(n_requested=spec["n_requested"], rounds=tuple(spec["rounds"]),
                               confidence=spec["confidence"], precision=spec["precision"],
                               precision_met=spec["precision_met"], n_max=spec["n_max"])
    else:
        design = make_grid(exp)
        points = points.reshaped(design.shape)
    refine = None
    if computed is not None:
        from ..result import RefineRun

        refine = RefineRun(levels=exp.grid.refine.levels, computed=computed,
                           by_level=tuple(summary.get("refine", {}).get("computed_by_level", ())))

    def text(key: str) -> str:
        return str(attrs.get(key, ""))

    return SurveyResult(
        name=text("name"), config_yaml=text("config"), config_sha256=text("config_sha256"), design=design,
        state_names=tuple(str(s) for s in attrs["state_names"]), state_units=tuple(str(s) for s in attrs["state_units"]),
        target=np.asarray(attrs["target"], dtype=np.float64), gains=gains, normal=normal, points=points,
        wall_seconds=float(attrs.get("wall_seconds", 0.0)), threads=int(attrs.get("threads", 0)),
        target_names=target_names, targets=targets, mode_names=tuple(meanings[1:]),
        sample_run=sample_run, points_sha256=text("points_sha256"), refine=refine)


def read_stored_identity(path: str | Path) -> tuple[str, str] | None:
    """``(config_sha256, hybridstab_version)`` of a finished result, or None if it is not one."""
    try:
        with h5py.File(path, "r") as f:
            if "summary" not in f.attrs or ("basin" not in f and "samples" not in f):
                return None
            return str(f.attrs["config_sha256"]), str(f.attrs["hybridstab_version"])
    except (OSError, KeyError):
        return None
