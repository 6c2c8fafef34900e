"""A survey result as the tables of the scientific Python stack: an xarray Dataset laid out like
the result file's group, and a pandas DataFrame with one row per point.

Both are built from the :class:`~hybridstab.result.SurveyResult` in memory (no file needed);
the point table is also written block by block, as CSV or Parquet (:func:`write_points_csv`,
:func:`write_points_parquet`). xarray and pandas are imported only here (``pip install
'hybridstab[xarray]'``; Parquet needs pyarrow). With attractors, :func:`attractors_dataframe` is
their summary table, one row per attractor.
"""

from __future__ import annotations

import numpy as np

from ..outcomes import OUTCOME_NAMES
from ..points import BLOCK_POINTS, POINT_FIELDS, block_spans
from ..result import fraction_table, time_unit
from .netcdf import COMPUTED_ATTRS, CONVENTIONS, flag_attrs, mode_flags, time_attrs, udunits


def _require(module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"this needs {module}: pip install 'hybridstab[xarray]' (xarray and pandas)") from None


def to_dataset(result):
    """The result as an xarray Dataset: the variables of the file's ``/basin`` (grid dimensions
    and ``state``) or ``/samples`` (``sample``, ``state``, the coordinate ``x0``, and ``replicate``,
    the fractions over ``category``), with the same CF attributes, and the summary as attributes."""
    xr = _require("xarray")
    state = list(result.state_names)
    if result.sampled:
        design, n = result.design, result.points.size
        dims = ("sample",)
        coords = {"sample": ("sample", np.arange(n, dtype=np.int64), {"long_name": "index of the sampled point"}),
                  "state": ("state", state)}
    else:
        grid = result.grid
        dims = tuple(grid.names)
        coords = {name: (name, np.asarray(values, dtype=np.float64),
                         {"units": udunits(grid.units[i]), "long_name": f"initial {name}"})
                  for i, (name, values) in enumerate(zip(grid.names, grid.values))}
        coords["state"] = ("state", state)
    data = {}
    for fld, array in result.points.items():
        attrs = {"long_name": fld.long_name}
        data[fld.name] = (dims + (("state",) if fld.per_state else ()), np.asarray(array, dtype=fld.dtype), attrs)
    data["time_to_capture"][2].update(time_attrs(time_unit(result.config_yaml)))
    data["outcome"][2].update(flag_attrs(range(len(OUTCOME_NAMES)), OUTCOME_NAMES, np.int8))
    data["final_mode"][2].update(flag_attrs(*mode_flags(result), np.int32))
    if not result.sampled and result.refine is not None:
        data["computed"] = (dims, result.refine.computed.astype(np.uint8),
                            COMPUTED_ATTRS | flag_attrs((0, 1), ("inferred", "computed"), np.uint8))
    data["target"][2].update(flag_attrs(range(-1, len(result.target_names)), ["none", *result.target_names], np.int8))
    if result.attractors is not None:
        names = [a.name for a in result.attractors]
        data["attractor"] = (dims, np.asarray(result.attractor_labels, dtype=np.int16),
                             {"long_name": "attractor the trajectory reaches; -1 where unresolved"}
                             | flag_attrs(range(-1, len(names)), ["unresolved", *names], np.int16))
    coords["target_name"] = ("target_name", list(result.target_names))
    if result.targets is not None:
        data["target_state"] = (("target_name", "state"), np.asarray(result.targets, dtype=np.float64),
                                {"long_name": "state of each target (row 0: the controller's target)"})
    summary = result.summary()
    if result.sampled:
        coords["x0"] = (("sample", "state"), design.points(0, n), {"long_name": "initial state"})
        if design.replicated:
            data["replicate"] = (("sample",), design.replicate(0, n), {"long_name": "replicate of the point"})
        cats, values = fraction_table(summary)
        coords["category"] = ("category", cats)
        for key, name in (("fraction", "fraction"), ("low", "fraction_low"), ("high", "fraction_high")):
            data[name] = (("category",), np.array([v[key] for v in values]), {"units": "1"})
    attrs = {"name": result.name, "config": result.config_yaml, "config_sha256": result.config_sha256,
             "Conventions": CONVENTIONS}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def to_dataframe(result):
    """One row per point (C order over a grid, index order over a sample): the initial state
    (one column per state coordinate, and each line axis of a grid), ``replicate`` (quasi-random
    samples), ``outcome``, ``time_to_capture``, ``final_<state>``, ``final_mode``, ``switches``,
    ``steps`` and ``target`` (categoricals for the codes; ``target`` is missing where nothing
    captured the point), for a refined grid ``computed`` (False where the outcome was
    inferred; ``final_mode`` is missing there), and with attractors ``attractor`` (categorical of
    their names; missing where unresolved) and ``orbit_period`` (NaN unless a periodic orbit)."""
    return points_frame(result, 0, result.points.size)


def points_frame(result, start: int, stop: int):
    """The rows ``start:stop`` of :func:`to_dataframe` (the flat points ``start:stop``), read block
    by block from the result's points."""
    pd = _require("pandas")
    design, n, points = result.design, result.points.size, result.points
    x0 = design.points(start, stop)
    columns: dict[str, object] = {}
    if not result.sampled:
        idx = np.unravel_index(np.arange(start, stop), design.shape)
        for k, (name, j) in enumerate(zip(design.names, design.axis_index)):
            if j < 0:
                columns[name] = design.values[k][idx[k]]
    for j, s in enumerate(result.state_names):
        columns[s] = x0[:, j]
    if result.sampled and design.replicated:
        columns["replicate"] = design.replicate(start, stop)
    flat = {f.name: points.block(f.name, start, stop) for f in POINT_FIELDS}
    columns["outcome"] = pd.Categorical.from_codes(flat["outcome"].astype(np.int64), categories=list(OUTCOME_NAMES))
    columns["time_to_capture"] = flat["time_to_capture"]
    for j, s in enumerate(result.state_names):
        columns[f"final_{s}"] = flat["final_state"][:, j]
    modes = ["open_loop", *result.mode_names]
    columns["final_mode"] = pd.Categorical.from_codes(flat["final_mode"].astype(np.int64) + 1, categories=modes)
    columns["switches"] = flat["switches"]
    columns["steps"] = flat["steps"]
    columns["target"] = pd.Categorical.from_codes(flat["target"].astype(np.int64), categories=list(result.target_names))
    if not result.sampled and result.refine is not None:
        columns["computed"] = result.refine.computed.reshape(n)[start:stop]
    if result.attractors is not None:
        labels = np.asarray(result.attractor_labels).reshape(n)[start:stop].astype(np.int64)
        columns["attractor"] = pd.Categorical.from_codes(labels, categories=[a.name for a in result.attractors])
        columns["orbit_period"] = points.orbit_block("period", start, stop)
    return pd.DataFrame(columns, index=pd.RangeIndex(start, stop))


def write_points_csv(result, path, block: int = BLOCK_POINTS) -> tuple[int, int]:
    """:func:`to_dataframe` of ``result`` written to ``path`` as CSV (no index column), ``block``
    rows at a time (the table is never whole in memory); the same bytes as
    ``to_dataframe(result).to_csv(path, index=False)``. Returns (rows, columns)."""
    n, columns = result.points.size, 0
    with open(path, "w", newline="") as out:
        for start, stop in block_spans(n, block) if n else [(0, 0)]:
            frame = points_frame(result, start, stop)
            frame.to_csv(out, index=False, header=start == 0)
            columns = len(frame.columns)
    return n, columns


def write_points_parquet(result, path, block: int = BLOCK_POINTS) -> tuple[int, int]:
    """:func:`to_dataframe` of ``result`` written to ``path`` as Parquet (pyarrow), one row group
    of ``block`` rows at a time (the table is never whole in memory); read back
    (``pyarrow.parquet.read_table``) it is the table ``to_dataframe(result).to_parquet(path,
    index=False)`` writes. Returns (rows, columns)."""
    import pyarrow
    import pyarrow.parquet

    n, columns = result.points.size, 0
    writer = None
    try:
        for start, stop in block_spans(n, block) if n else [(0, 0)]:
            frame = points_frame(result, start, stop)
            table = pyarrow.Table.from_pandas(frame, preserve_index=False)
            if writer is None:
                writer = pyarrow.parquet.ParquetWriter(path, table.schema)
            writer.write_table(table)
            columns = len(frame.columns)
    finally:
        if writer is not None:
            writer.close()
    return n, columns


def attractors_dataframe(result):
    """One row per attractor of ``result`` (canonical order), then one for the ``unresolved``
    points: ``name``, ``kind`` (empty for unresolved), ``period`` (NaN unless a periodic orbit),
    ``count``, ``fraction`` with its interval ``low`` .. ``high`` and ``method`` (a grid's: the
    fraction itself, method ``grid``), and the canonical point, ``point_<state>`` (NaN for
    divergence and unresolved). ValueError when the result has no attractors."""
    pd = _require("pandas")
    if result.attractors is None:
        raise ValueError("the result has no attractors (its config has no classify.attractors)")
    rows = []
    nan_point = {f"point_{s}": np.nan for s in result.state_names}
    for entry in result.attractor_summary():
        f = entry["fraction"]
        point = entry.get("point")
        rows.append({"name": entry["name"], "kind": entry["kind"] or "",
                     "period": np.nan if entry.get("period") is None else entry["period"], "count": entry["count"],
                     "fraction": f["fraction"], "low": f["low"], "high": f["high"], "method": f["method"],
                     **(nan_point if point is None else {f"point_{s}": np.nan if v is None else v
                                                         for s, v in zip(result.state_names, point)})})
    return pd.DataFrame(rows)
