"""HDF5 result files (layout in docs/results.md), written atomically.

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
import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..orbits import ORBIT_KIND_NAMES, OrbitSummary
from ..outcomes import OUTCOME_NAMES
from ..points import BLOCK_POINTS, FIELD_NAMES, FIELDS_BY_NAME, POINT_FIELDS, PointResults, StoredPoints
from ..result import fraction_table, time_unit
from ..result import SurveyResult
from .atomic import ResultExistsError, atomic_hdf5, atomic_write_text
from .attractors import read_attractor_labels, read_attractors, write_attractor_labels, write_attractors
from .identity import FileIdentity, identity_from_attrs
from .netcdf import (COMPUTED_ATTRS, CONVENTIONS, ORBIT_VARIABLES, compressed, coordinate, flags, mode_flags,
                     time_attrs, udunits)
from .stored import StoredFile, StoredResultError, inspect_open, inspect_result, open_hdf5

__all__ = ["ResultExistsError", "StoredResult", "StoredResultError", "atomic_write_text", "open_survey", "read_result",
           "read_stored_identity", "write_result"]


#: the result file's layout version (root attribute ``format``); files without it are version 1
RESULT_FORMAT = "hybridstab-result/2"


def write_result(path: str | Path, result: SurveyResult, *, force: bool = False,
                 extra_summary: dict | None = None) -> Path:
    """Write ``result`` to ``path`` (written to a temporary file, then renamed:
    :func:`~hybridstab.io.atomic.atomic_hdf5`). Refuses to overwrite unless ``force``. The
    per-point variables are written block by block (slabs of whole chunks along the first axis,
    :func:`_write_blocks`) from ``result.points`` (:class:`~hybridstab.points.PointBlocks`: arrays in
    memory, or a file read on demand), so no whole-grid copy of a field is made.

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
        if result.attractors is not None:
            write_attractors(f, result.attractors, result.state_names, time_unit=time_unit(result.config_yaml))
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


def _write_points(group, result: SurveyResult, shape: tuple[int, ...], scales, state) -> None:
    """The per-point variables of :data:`POINT_FIELDS` in ``group`` (the points shaped ``shape``),
    their dimensions the coordinate variables ``scales`` and ``state``, with CF attributes; and the
    targets (``target_name``, ``target_state``). No dimension carries a label (HDF5's
    ``DIMENSION_LABELS``, a stray attribute to netCDF readers): a reader finds an axis by its
    coordinate variable."""
    n_states = len(result.state_names)
    for fld in POINT_FIELDS:
        fill = {"fillvalue": np.nan} if fld.name in ("time_to_capture", "final_state") else {}
        full = shape + ((n_states,) if fld.per_state else ())
        ds = group.create_dataset(fld.name, shape=full, dtype=fld.dtype,
                                  **compressed(full, fld.dtype, int(fld.per_state)), **fill)
        _write_blocks(ds, len(shape), lambda start, stop, name=fld.name: result.points.block(name, start, stop))
        ds.attrs["long_name"] = fld.long_name
        for k, sc in enumerate(scales):
            for scale in sc:
                ds.dims[k].attach_scale(scale)
        if fld.per_state:
            ds.dims[len(scales)].attach_scale(state)
    if result.attractors is not None:
        write_attractor_labels(group, result.attractor_labels, result.attractors, scales)
        _write_orbits(group, result, shape, scales, state)
    out = group["outcome"]
    out.attrs["names"] = list(OUTCOME_NAMES)
    out.attrs["codes"] = np.arange(len(OUTCOME_NAMES), dtype=np.int8)
    flags(out, range(len(OUTCOME_NAMES)), OUTCOME_NAMES)
    group["time_to_capture"].attrs.update(time_attrs(time_unit(result.config_yaml)))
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


_ORBIT_LONG_NAMES = {
    "kind": "what the trajectory's steady state was established to be",
    "period": "period of the trajectory's periodic orbit (NaN unless one)",
    "point": "canonical point of the trajectory's orbit (a fixed point, a section point, or a mean)",
    "spread": "standard deviation of the trajectory's observed states",
    "lower": "lower corner of the box of the trajectory's observed states",
    "upper": "upper corner of the box of the trajectory's observed states"}


def _write_blocks(ds, point_ndim: int, read) -> None:
    """Fill the per-point variable ``ds`` (its first ``point_ndim`` dimensions the points') from
    ``read(start, stop)``, the values of the flat points ``start:stop``, in slabs of whole chunks
    along the first dimension (about :data:`~hybridstab.points.BLOCK_POINTS` points each)."""
    if ds.size == 0:
        return
    row_points = int(np.prod(ds.shape[1:point_ndim], dtype=np.int64))
    chunk_rows = ds.chunks[0] if ds.chunks else ds.shape[0]
    rows = chunk_rows * max(1, BLOCK_POINTS // (chunk_rows * row_points))
    for r0 in range(0, ds.shape[0], rows):
        r1 = min(ds.shape[0], r0 + rows)
        ds[r0:r1] = np.asarray(read(r0 * row_points, r1 * row_points)).reshape((r1 - r0,) + ds.shape[1:])


#: the dtype of each orbit summary field (:meth:`~hybridstab.orbits.OrbitSummary.empty`'s)
_ORBIT_DTYPES = {key: array.dtype for key, array in zip(ORBIT_VARIABLES.values(), OrbitSummary.empty(0, 1).arrays())}


def _write_orbits(group, result: SurveyResult, shape: tuple[int, ...], scales, state) -> None:
    """Each point's orbit summary (:data:`ORBIT_VARIABLES`), from which its attractor label came."""
    for name, key in ORBIT_VARIABLES.items():
        per_state = key not in ("kind", "period")
        full = shape + ((len(result.state_names),) if per_state else ())
        ds = group.create_dataset(name, shape=full, dtype=_ORBIT_DTYPES[key],
                                  **compressed(full, _ORBIT_DTYPES[key], int(per_state)),
                                  **({} if key == "kind" else {"fillvalue": np.nan}))
        _write_blocks(ds, len(shape), lambda start, stop, key=key: result.points.orbit_block(key, start, stop))
        ds.attrs["long_name"] = _ORBIT_LONG_NAMES[key]
        for k, sc in enumerate(scales):
            for scale in sc:
                ds.dims[k].attach_scale(scale)
        if per_state:
            ds.dims[len(scales)].attach_scale(state)
    flags(group["orbit_kind"], ORBIT_KIND_NAMES.keys(), ORBIT_KIND_NAMES.values())
    group["orbit_period"].attrs.update(time_attrs(time_unit(result.config_yaml)))


def _has_orbits(group, path, n_points: int, n_states: int) -> bool:
    """Whether ``group`` stores orbit summaries, each variable checked to hold one number per point
    (and state)."""
    if "orbit_kind" not in group:
        return False
    for name, key in ORBIT_VARIABLES.items():
        ds = group.get(name)
        shape = (n_points,) if key in ("kind", "period") else (n_points, n_states)
        if not isinstance(ds, h5py.Dataset) or ds.size != int(np.prod(shape)) or ds.dtype.kind not in "iuf":
            raise StoredResultError(f"{path}: not a valid hybridstab result file: /{group.name.strip('/')}/{name} "
                                    "is not one number per point (and state).")
    return True


def _read_orbits(group, path, n_points: int, n_states: int) -> OrbitSummary | None:
    """The flat orbit summaries stored in ``group`` (None when it has none), checked first."""
    if not _has_orbits(group, path, n_points, n_states):
        return None
    points = ResultPoints(path, group.name, (n_points,), n_states, True, frozenset(group))
    return OrbitSummary(*(points.read_orbit(key, 0, n_points) for key in ORBIT_VARIABLES.values()))


class ResultPoints(StoredPoints):
    """The per-point results of the group ``group`` of the result file ``path`` (points shaped
    ``shape``: the grid, or the flat samples), read on demand
    (:class:`~hybridstab.points.StoredPoints`); each read opens the file afresh, so the result
    stays usable after the file that wrote it is closed. A field the file lacks (``target`` in
    files older than it) reads as its fill value."""

    def __init__(self, path, group: str, shape: tuple[int, ...], n_states: int, has_orbits: bool, present):
        super().__init__(shape, n_states, has_orbits)
        self.path, self.group, self.file_shape, self.present = Path(path), group, tuple(shape), frozenset(present)
        #: per variable, the last rows read beyond those asked for: (first row, rows)
        self._chunk_rows: dict[str, tuple[int, np.ndarray]] = {}

    def _flat(self, name: str, start: int, stop: int) -> np.ndarray:
        """Flat points ``start:stop`` of the variable ``name``: the rows (along the first
        dimension) that hold them (:meth:`_rows`), cut."""
        row_points = int(np.prod(self.file_shape[1:], dtype=np.int64))
        r0, r1 = start // row_points, -(-stop // row_points)
        rows = self._rows(name, r0, r1)
        flat = rows.reshape((-1,) + rows.shape[len(self.file_shape):])
        return flat[start - r0 * row_points:stop - r0 * row_points]

    def _rows(self, name: str, r0: int, r1: int) -> np.ndarray:
        """Rows ``r0:r1`` of the variable ``name``, read in whole rows of its chunks (along the
        first dimension): rows read beyond those asked for are kept, one run of chunk rows per
        variable, so that reading a variable block by block decompresses each chunk once."""
        first, kept = self._chunk_rows.get(name, (0, None))
        if kept is not None and first <= r0 and r1 <= first + kept.shape[0]:
            return kept[r0 - first:r1 - first]
        with h5py.File(self.path, "r") as f:
            ds = f[self.group][name]
            step = ds.chunks[0] if ds.chunks else 1
            a0, a1 = r0 // step * step, min(ds.shape[0], -(-r1 // step) * step)
            rows = ds[a0:a1]
        if (a0, a1) != (r0, r1):
            self._chunk_rows[name] = (a0, rows)
        return rows[r0 - a0:r1 - a0]

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        fld = FIELDS_BY_NAME[name]
        if name not in self.present:
            return np.full((stop - start,) + ((self.n_states,) if fld.per_state else ()), fld.fill, dtype=fld.dtype)
        return self._flat(name, start, stop).astype(fld.dtype, copy=False)

    def read_orbit(self, key: str, start: int, stop: int) -> np.ndarray:
        values = self._flat(f"orbit_{key}", start, stop)
        return values.reshape((stop - start,) + ((self.n_states,) if key not in ("kind", "period") else ())) \
            .astype(_ORBIT_DTYPES[key], copy=False)


def _result_points(f, stored: StoredFile, path) -> ResultPoints:
    """The checked per-point results of an open result file, read on demand."""
    group = f[stored.group]
    n_states = len(stored.state_names)
    n_points = int(np.prod(stored.shape, dtype=np.int64))
    return ResultPoints(path, stored.group, stored.shape, n_states, _has_orbits(group, path, n_points, n_states),
                        frozenset(group))


def stored_points(path: str | Path) -> ResultPoints:
    """The per-point results of the result file ``path`` (shaped like its grid, or flat over its
    samples), checked, read on demand (StoredResultError, exit 2, when it is not a valid result)."""
    path = Path(path)
    with open_hdf5(path) as f:
        return _result_points(f, inspect_open(f, path), path)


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
    _write_points(basin, result, tuple(grid.shape), list(zip(old_scales, scales)), state)
    if result.refine is not None:
        computed = result.refine.computed.astype(np.uint8)
        ds = basin.create_dataset("computed", data=computed, **compressed(computed.shape, computed.dtype))
        ds.attrs.update(COMPUTED_ATTRS)
        flags(ds, (0, 1), ("inferred", "computed"))
        for k, (old_scale, scale) in enumerate(zip(old_scales, scales)):
            ds.dims[k].attach_scale(old_scale)
            ds.dims[k].attach_scale(scale)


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
    points = design.points(0, n)
    x0 = group.create_dataset("x0", data=points, **compressed(points.shape, points.dtype, 1))
    x0.attrs["long_name"] = "initial state"
    x0.dims[0].attach_scale(sample)
    x0.dims[1].attach_scale(state)
    if design.replicated:
        replicate = design.replicate(0, n)
        rep = group.create_dataset("replicate", data=replicate, **compressed(replicate.shape, replicate.dtype))
        rep.attrs["long_name"] = "independent scrambling (replicate) the point belongs to"
        rep.attrs["units"] = "1"
        rep.dims[0].attach_scale(sample)
    _write_points(group, result, (n,), [(sample,)], state)
    group["final_state"].attrs["coordinates"] = "x0"    # CF: an auxiliary coordinate (its dims a subset)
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
class StoredResult(StoredFile):
    """What ``show`` and later tools read back from a result file: the checked file
    (:class:`~hybridstab.io.stored.StoredFile`: its summary, config, identity and attributes) and
    its swept axes, outcomes and times to capture."""

    axes: dict[str, np.ndarray] = field(default_factory=dict)
    outcome: np.ndarray | None = None
    time_to_capture: np.ndarray | None = None


def read_result(path: str | Path) -> StoredResult:
    """Read a result file written by :func:`write_result` (StoredResultError, exit 2, when it is
    not a valid one: :func:`hybridstab.io.stored.inspect_result`)."""
    path = Path(path) if isinstance(path, (str, os.PathLike)) else path
    with open_hdf5(path) as f:
        stored = inspect_open(f, path)
        group = f[stored.group]
        labels = _axis_names(f, stored)
        return StoredResult(
            **{f.name: getattr(stored, f.name) for f in fields(StoredFile)},
            axes={name: f["axes"][name][()] for name in labels} if "axes" in f else {},
            outcome=group["outcome"][()],
            time_to_capture=group["time_to_capture"][()] if "time_to_capture" in group else
            np.full(stored.shape, np.nan),
        )


def _axis_names(f, stored: StoredFile) -> list[str]:
    """The swept axes of a stored grid, in order: the coordinate variable attached last to each
    dimension of /basin/outcome (``/basin/<axis>``), or, in files that have none, its label."""
    if stored.sampled:
        return []
    labels = [d[len(d) - 1].name.rsplit("/", 1)[-1] if len(d) else str(d.label) for d in f["basin/outcome"].dims]
    axes = f.get("axes")
    if not all(labels) or axes is None or any(name not in axes or axes[name].shape != (n,)
                                               for name, n in zip(labels, stored.shape)):
        raise StoredResultError(f"{stored.path}: not a valid hybridstab result file: its grid axes (/axes and the "
                                "coordinates of /basin/outcome) do not match /basin/outcome.")
    return labels


def read_sample_points(path: str | Path) -> tuple[PointResults, dict]:
    """The flat per-point results of a finished sampled result and its root attributes
    (StoredResultError when it is not a valid sampled result)."""
    with open_hdf5(path) as f:
        stored = inspect_open(f, path)
        if not stored.sampled:
            raise StoredResultError(f"{path}: a grid result, not a sampled one.")
        group = f["samples"]
        points = PointResults.from_mapping({k: group[k][()] for k in FIELD_NAMES if k in group})
        points.orbits = _read_orbits(group, path, points.size, len(stored.state_names))
        return points, stored.attrs


def _stored_design(stored: StoredFile, config_yaml: str, n_points: int, x0: np.ndarray | None = None):
    """The grid or sample design of a stored result, from the plain data of its stored config
    (``grid:`` or ``sample:``) and its state names, units and target: no plant is built, nothing
    named in the config is imported. A sample of listed points (``sample.points``) takes them
    from the file's initial states ``x0``, not from the points file."""
    from pydantic import ValidationError

    import yaml

    from ..config import ConfigError, GridConfig, SampleConfig, safe_load_unique, yaml_problem
    from ..initial_conditions import grid_of, sample_design_of

    try:
        tree = safe_load_unique(config_yaml)
    except (yaml.YAMLError, ConfigError, RecursionError, ValueError) as exc:
        why = f" ({yaml_problem(exc)})" if isinstance(exc, yaml.YAMLError) else ""
        raise StoredResultError(f"{stored.path}: not a valid hybridstab result file: its stored config is not "
                                f"valid YAML{why}.") from None
    key = "sample" if stored.sampled else "grid"
    spec = tree.get(key) if isinstance(tree, dict) else None
    defaults = dict(zip(stored.state_names, map(float, stored.attrs["target"])))
    try:
        if stored.sampled:
            cfg = SampleConfig.model_validate(spec)
            if cfg.points is not None:
                return _given_design_of(stored, cfg, defaults, x0, n_points)
            return sample_design_of(cfg, stored.state_names, stored.state_units, defaults, n_points)
        grid = grid_of(GridConfig.model_validate(spec), stored.state_names, stored.state_units, defaults)
    except (ValidationError, ValueError, TypeError) as exc:
        first = exc.errors()[0]["msg"] if isinstance(exc, ValidationError) else str(exc)
        raise StoredResultError(f"{stored.path}: not a valid hybridstab result file: its stored config's {key}: "
                                f"{first[:160]}.") from None
    if grid.shape != stored.shape:
        raise StoredResultError(f"{stored.path}: not a valid hybridstab result file: its stored config's grid has "
                                f"shape {grid.shape}, /basin/outcome {stored.shape}.")
    return grid


def _given_design_of(stored: StoredFile, cfg, defaults: dict, x0: np.ndarray | None, n_points: int):
    """The design of a stored sample of listed points, from the result's ``/samples/x0`` (every
    state not in ``sample.fixed`` a coordinate, as in the run)."""
    from ..initial_conditions import given_design

    names = list(stored.state_names)
    if x0 is None or x0.shape != (n_points, len(names)):
        raise StoredResultError(f"{stored.path}: not a valid hybridstab result file: /samples/x0 does not hold one "
                                "initial state per point.")
    base = defaults | dict(cfg.fixed)
    given = [name for name in names if name not in cfg.fixed]
    return given_design(given, x0[:, [names.index(k) for k in given]], names, stored.state_units, base)


def _refine_levels(config_yaml: str) -> int:
    from ..config import safe_load_unique

    levels = safe_load_unique(config_yaml)["grid"]["refine"]["levels"]
    if not isinstance(levels, int) or isinstance(levels, bool) or not 0 < levels <= 30:
        raise ValueError("grid.refine.levels")
    return levels


def open_survey(path: str | Path) -> SurveyResult:
    """The :class:`SurveyResult` of a result file, as the run that wrote it returned it: the
    grid or the sample from the plain data of the stored config, the per-point results (read on
    demand, field by field: :class:`ResultPoints`), attractor labels, targets, modes, controller
    values and timings from the file. Reading never builds the plant and never
    imports or runs anything the file names. StoredResultError (exit 2) when the file is not a
    valid result (:func:`hybridstab.io.stored.inspect_result`)."""
    from ..result import SampleRun

    path = Path(path) if isinstance(path, (str, os.PathLike)) else path
    with open_hdf5(path) as f:
        stored = inspect_open(f, path)
        attrs, summary = stored.attrs, stored.summary
        group = f[stored.group]
        n_states = len(stored.state_names)
        points = _result_points(f, stored, path)
        attractors = labels = None
        if "attractors" in f:
            attractors = read_attractors(f, path, n_states)
            labels = read_attractor_labels(group, path, tuple(stored.shape), len(attractors))
        target_names = tuple(str(t) for t in _plain_list(group["target"].attrs.get("names", ["target"]))) \
            if "target" in group else ("target",)
        targets = group["target_state"][()] if "target_state" in group else None
        if targets is not None and (targets.ndim != 2 or targets.shape != (len(target_names), n_states)):
            raise StoredResultError(f"{path}: not a valid hybridstab result file: /{stored.group}/target_state does "
                                    "not have one row per target and one column per state.")
        meanings = [m for m in str(group["final_mode"].attrs.get("flag_meanings", "open_loop")).split()
                    if m != "inferred"] if "final_mode" in group else ["open_loop"]
        computed = group["computed"][()].astype(bool) if "computed" in group else None
        if computed is not None and computed.shape != stored.shape:
            raise StoredResultError(f"{path}: not a valid hybridstab result file: /basin/computed does not have the "
                                    "grid's shape.")
        ctrl = f.get("controller")
        gains = _state_vector(ctrl, "gains", n_states, path)
        normal = _state_vector(ctrl, "normal", n_states, path)
        x0 = group["x0"][()] if stored.sampled and "x0" in group else None
    design = _stored_design(stored, attrs["config"], points.size, x0)
    sample_run = None
    if stored.sampled:
        spec = summary["sample"]
        sample_run = SampleRun(n_requested=spec["n_requested"], rounds=tuple(spec["rounds"]),
                               confidence=spec["confidence"], precision=spec.get("precision"),
                               precision_met=spec.get("precision_met"), n_max=spec.get("n_max"))
    refine = None
    if computed is not None:
        from ..result import RefineRun

        try:
            levels = _refine_levels(attrs["config"])
        except (KeyError, TypeError, ValueError):
            raise StoredResultError(f"{path}: not a valid hybridstab result file: it has /basin/computed but its "
                                    "stored config has no grid.refine.levels.") from None
        refine = RefineRun(levels=levels, computed=computed,
                           by_level=tuple((summary.get("refine") or {}).get("computed_by_level", ())))

    def text(key: str) -> str:
        return str(attrs.get(key, ""))

    return SurveyResult(
        name=text("name"), config_yaml=text("config"), config_sha256=text("config_sha256"), design=design,
        state_names=stored.state_names, state_units=stored.state_units,
        target=np.asarray(attrs["target"], dtype=np.float64), gains=gains, normal=normal, points=points,
        wall_seconds=_number(attrs.get("wall_seconds", 0.0)), threads=int(_number(attrs.get("threads", 0))),
        target_names=target_names, targets=targets, mode_names=tuple(meanings[1:]),
        sample_run=sample_run, points_sha256=text("points_sha256"), refine=refine,
        attractors=attractors, attractor_labels=labels, templates=_templates(summary, path))


def _templates(summary: dict, path) -> dict | None:
    """The stored summary's template -> attractor name mapping (None when it has none), checked."""
    found = summary.get("templates")
    if found is None:
        return None
    if not isinstance(found, dict) or not all(isinstance(k, str) and (v is None or isinstance(v, str))
                                              for k, v in found.items()):
        raise StoredResultError(f"{path}: not a valid hybridstab result file: the summary's templates are not a "
                                "mapping of template names to attractor names.")
    return dict(found)


def _plain_list(value) -> list:
    return value.tolist() if isinstance(value, np.ndarray) else list(value) if isinstance(value, (list, tuple)) \
        else [value]


def _number(value) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else 0.0


def _state_vector(ctrl, key: str, n_states: int, path) -> np.ndarray | None:
    """``/controller/<key>`` (one number per state), None when absent."""
    if ctrl is None or key not in ctrl:
        return None
    value = ctrl[key]
    if not isinstance(value, h5py.Dataset) or value.shape != (n_states,) or value.dtype.kind != "f":
        raise StoredResultError(f"{path}: not a valid hybridstab result file: /controller/{key} must hold "
                                f"{n_states} numbers.")
    return value[()]


def read_stored_identity(path: str | Path) -> FileIdentity | None:
    """The :class:`~hybridstab.io.identity.FileIdentity` of a finished result, or None if it is
    not a valid one."""
    try:
        stored = inspect_result(path)
    except StoredResultError:
        return None
    return identity_from_attrs(stored.attrs)
