"""Maps of a per-point number of a survey: the time to capture (log colour scale) or the number of
mode switches, over the grid or the sampled points.

A 1-D grid gives a curve; a 2-D grid a map; a 3-D or 4-D grid the map over its first two axes at
the middle value of the others (said in the title). A sample gives its points on the first two
sampled coordinates, coloured by the value. Points without a value (time to capture of a point
never captured, or captured at t = 0 where the log scale has no colour; any value of a point a
refined grid inferred) are drawn in light grey, and the title counts each kind of grey point
among the points shown (:func:`grey_counts`).

A grid's map is drawn at the points of :func:`~hybridstab.plots.basin.display_picks` along its
first two axes (every cell the value of one grid point), read alone from the result's file; the
colour scale and the grey counts come from every point, read block by block.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from ..points import block_spans
from .basin import display_axis, display_picks, shown_grid
from .style import quantity_label

#: what a value map can show: (per-point field, colour-bar label, log scale)
QUANTITIES = {
    "time": ("time_to_capture", "time to capture", True),
    "switches": ("switches", "mode switches", False),
}
_MISSING = "0.85"


def _norm(blocks, log: bool):
    """The colour scale of the values of ``blocks`` (arrays, NaN where a point has no value): from
    their least to their greatest finite value (positive ones on a log scale)."""
    lo, hi = np.inf, -np.inf
    for values in blocks:
        finite = values[np.isfinite(values)]
        if log:
            finite = finite[finite > 0]
        if finite.size:
            lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if lo > hi:
        return Normalize(0.0, 1.0)
    if hi <= lo:
        hi = lo * 1.01 + 1e-12
    return LogNorm(lo, hi) if log else Normalize(lo, hi)


def _quantity(what: str, config_yaml: str) -> tuple[str, str, bool]:
    """(per-point field, label, log) of ``what``."""
    if what not in QUANTITIES:
        raise ValueError(f"expected one of {', '.join(QUANTITIES)}, got {what!r}")
    field, label, log = QUANTITIES[what]
    if what == "time":
        from ..result import time_unit

        label = quantity_label(label, time_unit(config_yaml))
    return field, label, log


def _with_missing(values, computed, log: bool) -> np.ndarray:
    """``values`` as float64, NaN where a point has no value: inferred (``computed`` False; None:
    every point computed) or, on a log scale, <= 0."""
    values = np.asarray(values, dtype=np.float64)
    if computed is not None:
        values = np.where(computed, values, np.nan)
    return np.where(values > 0, values, np.nan) if log else values


def _computed(result) -> np.ndarray | None:
    """A refined grid's computed mask (None: every point computed)."""
    refine = getattr(result, "refine", None)
    return None if refine is None else np.asarray(refine.computed, dtype=bool)


def _values(result, what: str) -> tuple[np.ndarray, str, bool]:
    """(values of every point, label, log) of ``what`` (:func:`_with_missing`)."""
    field, label, log = _quantity(what, result.config_yaml)
    return _with_missing(getattr(result.points, field), _computed(result), log), label, log


def _value_blocks(result, field: str, log: bool):
    """The values of ``field`` of every point (:func:`_with_missing`), flat, block by block."""
    computed = _computed(result)
    flat = None if computed is None else computed.reshape(-1)
    for start, stop in block_spans(result.points.size):
        yield _with_missing(result.points.peek(field, start, stop), None if flat is None else flat[start:stop], log)


def _shown_plane(result, field: str, log: bool, plane_at: tuple[int, ...]) -> np.ndarray:
    """The values of ``field`` (:func:`_with_missing`) that a grid's map draws: at the points of
    :func:`~hybridstab.plots.basin.display_picks` along the first two axes, in the plane of the
    indices ``plane_at`` along the others; only those points are read."""
    shape = tuple(result.grid.shape)
    picks = (display_picks(shape[0]), display_picks(shape[1])) + tuple(np.array([i]) for i in plane_at)
    plane = (picks[0].size, picks[1].size)
    computed = _computed(result)
    return _with_missing(result.points.selected(field, shape, picks).reshape(plane), None if computed is None
                         else computed[np.ix_(*picks)].reshape(plane), log)


def grey_counts(result, log: bool, plane_at: tuple[int, ...] = ()) -> list[tuple[str, int]]:
    """What the grey points among the points of a map are, each kind with its count (kinds
    without points left out): every point, or of a grid the plane of the indices ``plane_at``
    along its axes after the first two; on the log scale of the time to capture the points ``not
    captured`` and those ``captured at t = 0`` (starting on a target, a time the log scale cannot
    show); of a refined grid the points ``inferred``. Counted block by block."""
    computed_all = _computed(result)
    shape = (result.points.size,) if result.sampled else tuple(result.grid.shape)
    names = (("not captured", "captured at t = 0 (on a target)") if log else ()) + ("inferred",)
    totals = dict.fromkeys(names, 0)
    for start, stop in block_spans(result.points.size):
        counted = np.ones(stop - start, dtype=bool)
        if plane_at:
            index = np.unravel_index(np.arange(start, stop), shape)
            for k, i in enumerate(plane_at):
                counted &= index[2 + k] == i
        computed = counted if computed_all is None else counted & computed_all.reshape(-1)[start:stop]
        if log:
            outcome = result.points.peek("outcome", start, stop)
            time = result.points.peek("time_to_capture", start, stop)
            totals["not captured"] += int(np.count_nonzero(computed & (outcome != 0)))
            totals["captured at t = 0 (on a target)"] += int(np.count_nonzero(computed & (outcome == 0) & ~(time > 0)))
        totals["inferred"] += int(np.count_nonzero(counted & ~computed))
    return [(what, n) for what, n in totals.items() if n]


def grey_note(result, log: bool, plane_at: tuple[int, ...] = ()) -> str:
    """``"grey: 12 not captured, 2 captured at t = 0 (on a target)"`` (:func:`grey_counts`), or ""."""
    counts = grey_counts(result, log, plane_at)
    return ("grey: " + ", ".join(f"{n} {what}" for what, n in counts)) if counts else ""


def _plane_map(fig, ax, grid, shown: np.ndarray, label: str, log: bool, norm) -> None:
    """A map over the first two grid axes of the values ``shown`` at the points of
    :func:`~hybridstab.plots.basin.display_axis` along each, missing values grey, with its colour
    bar on the scale ``norm``."""
    units = dict(zip(grid.names, grid.units))
    cmap = colormaps["viridis"].with_extremes(bad=_MISSING)
    (_, xe), (_, ye) = display_axis(grid.values[0]), display_axis(grid.values[1])
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(shown).T, cmap=cmap, norm=norm, shading="flat",
                         rasterized=True)
    fig.colorbar(mesh, ax=ax, label=label + (" (log scale)" if log else ""))
    ax.set_xlabel(quantity_label(grid.names[0], units[grid.names[0]]))
    ax.set_ylabel(quantity_label(grid.names[1], units[grid.names[1]]))


def value_figure(result, what: str = "time") -> Figure:
    """The map of ``what`` (a key of :data:`QUANTITIES`) for a SurveyResult."""
    field, label, log = _quantity(what, result.config_yaml)
    cmap = colormaps["viridis"].with_extremes(bad=_MISSING)
    fig = Figure(figsize=(7.2, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    design = result.design
    note, plane_at = "", ()
    if result.sampled or len(design.names) == 1:
        values = _values(result, what)[0]
        norm = _norm([values], log)
    if result.sampled:
        n = values.size
        x0 = design.points(0, n)
        j0 = design.axis_index[0]
        xs = x0[:, j0]
        ys = x0[:, design.axis_index[1]] if design.dim > 1 else np.arange(n)
        have = np.isfinite(values)
        size = max(1.5, min(12.0, 4000.0 / n))
        ax.scatter(xs[~have], ys[~have], s=size, c=_MISSING, linewidths=0, rasterized=True)
        mappable = ax.scatter(xs[have], ys[have], s=size, c=values[have], cmap=cmap, norm=norm, linewidths=0,
                              rasterized=True)
        units = dict(zip(design.names, design.units))
        ax.set_xlabel(quantity_label(design.names[0], units[design.names[0]]))
        ax.set_ylabel(quantity_label(design.names[1], units[design.names[1]]) if design.dim > 1 else "sample index")
        note = f"{n} sampled points" + (f", projection of {design.dim} coordinates" if design.dim > 2 else "")
    else:
        grid = design
        units = dict(zip(grid.names, grid.units))
        if len(grid.names) == 1:
            ax.plot(grid.values[0], values, "o-", ms=3, lw=1.0, color="#0072B2")
            ax.set_xlabel(quantity_label(grid.names[0], units[grid.names[0]]))
            ax.set_ylabel(label)
            if log:
                ax.set_yscale("log")
            mappable = None
        else:
            plane_at = tuple(len(v) // 2 for v in grid.values[2:])
            if len(grid.names) > 2:
                note = "at " + ", ".join(f"{name} = {grid.values[k][len(grid.values[k]) // 2]:.4g}"
                                         for k, name in enumerate(grid.names) if k >= 2)
            _plane_map(fig, ax, grid, _shown_plane(result, field, log, plane_at), label, log,
                       _norm(_value_blocks(result, field, log), log))
            mappable = None
    if mappable is not None:
        fig.colorbar(mappable, ax=ax, label=label + (" (log scale)" if log else ""))
    grey = grey_note(result, log, plane_at)
    note += ("; " if note and grey else "") + grey
    ax.set_title(note, fontsize="small")
    fig.suptitle(f"{result.name}: {label}", fontsize="medium")
    return fig


def outcome_and_time_figure(result) -> Figure:
    """A 2-D grid's outcome map beside its time-to-capture map (log colour scale): the default of
    ``hybridstab plot`` for a 2-D survey in which anything was captured."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    from .basin import (_colors_for, _legend_handles, _map_panel, _percent, result_targets,
                        target_coordinates, target_marks)

    grid = result.grid
    if len(grid.names) != 2:
        raise ValueError("the side-by-side figure is drawn for 2-D grids")
    shown, names = shown_grid(result, by_attractor=False)
    colors = _colors_for(names)
    norm_o = BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names))
    units = dict(zip(grid.names, grid.units))
    fig = Figure(figsize=(13.0, 5.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax_o, ax_t = fig.subplots(1, 2)
    swept = {result.state_names[j] for j in grid.axis_index if j >= 0}
    fixed = {n: float(v) for n, v in zip(result.state_names, grid.base_state) if n not in swept}
    marks = target_marks(target_coordinates(result, result.target), result_targets(result))
    drawn = _map_panel(ax_o, shown.codes, grid.names[0], grid.names[1], grid.values[0], grid.values[1],
                       ListedColormap(colors), norm_o, units, marks, {}, fixed, shown.computed)
    ax_o.legend(handles=_legend_handles(shown.counts, names, colors, drawn, shown.inferred), fontsize="small",
                loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax_o.set_title(f"outcome: captured {_percent(result.captured_fraction)} of {shown.n_points} points",
                   fontsize="medium")
    field, label, log = _quantity("time", result.config_yaml)
    _plane_map(fig, ax_t, grid, _shown_plane(result, field, log, ()), label, log,
               _norm(_value_blocks(result, field, log), log))
    grey = grey_note(result, log)
    ax_t.set_title("time to capture" + (f" ({grey})" if grey else ""), fontsize="medium")
    fig.suptitle(result.name, fontsize="large")
    return fig
