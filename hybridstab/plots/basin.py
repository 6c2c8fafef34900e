"""Basin-of-attraction maps as PNG files.

Figures are built with matplotlib's object-oriented API on a bare :class:`~matplotlib.figure.Figure`
attached to an Agg canvas, so nothing here touches pyplot's global state or the interactive backend
(safe in worker threads, in notebooks and on headless machines alike).

Public API
----------
``cell_edges(values)``  cell boundaries centred on grid points (for ``pcolormesh``).
``basin_figure(outcome, axes, ...) -> Figure``  the map, not written anywhere (tests, notebooks).
``plot_basin(path, outcome, axes, ...) -> Path``  the map, written atomically as a PNG.

Layouts: a 1-D grid is a strip of coloured cells along its axis; a 2-D grid one map over
(axis 0 horizontal, axis 1 vertical); 3-D and 4-D grids small multiples of 2-D slices over the
first two axes at up to four evenly spaced values of the third axis (and the middle value of the
fourth). Legend counts are always over the *whole* grid, not only the slices shown.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..outcomes import OUTCOME_NAMES
from ..points import BLOCK_POINTS
from ..result import block_counts
from .output import save_png
from .attractor_marks import AttractorMark, attractor_legend, attractor_marks, draw_attractors
from .style import (BASIN_OF, CAPTURED_BY, OUTCOME_COLORS, TARGET_COLORS, attractor_categories, in_plane,
                    outcomes_by_target, quantity_label)

__all__ = ["basin_figure", "cell_edges", "plot_basin"]

# for outcome names outside the contract: further Okabe-Ito colours, by code
_FALLBACK_COLORS = ("#0072B2", "#CC79A7", "#56B4E9", "#F0E442", "#D55E00", "#000000")

_TARGET_STYLE = dict(marker="*", markersize=15, markerfacecolor="black", markeredgecolor="white",
                     markeredgewidth=1.3, linestyle="none", zorder=5)
# the target's projection, when it does not lie in the plotted plane (or slice)
_PROJECTION_STYLE = dict(marker="*", markersize=15, markerfacecolor="none", markeredgecolor="black",
                         markeredgewidth=1.3, linestyle="none", zorder=5)
#: the marker of each target, in target order (the controller's first): the star, then shapes
#: that stay apart from it and from each other
TARGET_MARKERS = ("*", "P", "X", "D", "^", "v", "s", "p", "h", "<", ">")
#: inferred points of a refined grid (``computed`` False) are drawn under a white veil this opaque
INFERRED_VEIL_ALPHA = 0.5
INFERRED_GID = "inferred"
_DPI = 150
_MAX_SLICES = 4
#: cells drawn along an axis at most: more than a panel has pixels; a finer grid is drawn at every
#: k-th point (:func:`display_axis`), its legend still counting every point
DISPLAY_CELLS = 1024


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------

def cell_edges(values) -> np.ndarray:
    """Boundaries of cells centred on the (monotone) grid points ``values``: ``len(values) + 1``.

    Interior edges are midpoints; the end cells extend half a spacing beyond the end points, so
    non-uniform grids work too. A single point gets a cell of width 1 (or 10% of its magnitude).
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        raise ValueError("an axis needs at least one value")
    if v.size == 1:
        half = 0.05 * abs(v[0]) if v[0] != 0 else 0.5
        return np.array([v[0] - half, v[0] + half])
    mid = 0.5 * (v[:-1] + v[1:])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def display_picks(n: int) -> np.ndarray:
    """The indices of the grid points drawn along an axis of ``n`` points: all of them, or
    :data:`DISPLAY_CELLS` evenly spread ones (the nearest to evenly spaced positions), the first
    and the last included."""
    if n <= DISPLAY_CELLS:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, DISPLAY_CELLS)).astype(np.int64))


def display_axis(values) -> tuple[np.ndarray, np.ndarray]:
    """(picks, edges): the indices of the grid points drawn along an axis of ``values``
    (:func:`display_picks`) and the edges of their cells (midpoints between the picks; the ends
    those of :func:`cell_edges`)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    edges = cell_edges(v)
    picks = display_picks(v.size)
    if picks.size == v.size:
        return picks, edges
    return picks, np.concatenate([[edges[0]], 0.5 * (v[picks[:-1]] + v[picks[1:]]), [edges[-1]]])


def display_selection(shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """Per axis of a grid of ``shape``, the indices of the points its basin map draws: along the
    first two axes (a strip's one) :func:`display_picks`, along a third the slices' indices, along
    a fourth its middle. Every drawn cell shows the value of one grid point, so a grid finer than
    the display is drawn at every k-th point without reading the others."""
    selection = [display_picks(n) for n in shape[:2]]
    if len(shape) > 2:
        selection.append(np.array(_slice_indices(shape[2]), dtype=np.int64))
    if len(shape) > 3:
        selection.append(np.array([shape[3] // 2], dtype=np.int64))
    return tuple(selection)


@dataclass(frozen=True)
class ShownGrid:
    """What a basin map draws of a grid of ``shape``: the category ``codes`` at the points of
    :func:`display_selection` (shaped by it), each code's ``counts`` over the whole grid (for the
    legend), and of a refined grid ``computed`` at the same points and the whole grid's
    ``inferred`` count (None without refinement)."""

    codes: np.ndarray
    shape: tuple[int, ...]
    counts: np.ndarray
    computed: np.ndarray | None = None
    inferred: int | None = None

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))


def _colors_for(names: Sequence[str]) -> list[str]:
    colors = []
    n_targets = 0
    for i, name in enumerate(names):
        if name.startswith((CAPTURED_BY, BASIN_OF)):
            colors.append(TARGET_COLORS[n_targets % len(TARGET_COLORS)])
            n_targets += 1
        elif name in ("divergence", "unresolved"):
            colors.append(OUTCOME_COLORS["escaped" if name == "divergence" else "bounded"])
        else:
            colors.append(OUTCOME_COLORS.get(name, _FALLBACK_COLORS[i % len(_FALLBACK_COLORS)]))
    return colors


def _fmt(v: float) -> str:
    return f"{float(v):.4g}"


def _unit(name: str, units: Mapping[str, str] | None) -> str:
    return (units or {}).get(name, "")


def _value_text(name: str, value: float, units: Mapping[str, str] | None, span: float = 0.0) -> str:
    """``"p1 = 0.1 rad/s"``; a value within 1e-9 of ``span`` from zero (linspace rounding) prints 0."""
    unit = _unit(name, units)
    if abs(value) <= 1e-9 * span:
        value = 0.0
    return f"{name} = {_fmt(value)}" + (f" {unit}" if unit else "")


def _percent(fraction: float) -> str:
    pct = 100.0 * float(fraction)
    if pct == 0.0 or pct == 100.0:
        return f"{pct:.0f}%"
    if pct < 0.1:
        return f"{pct:.2g}%"
    if pct > 99.9:
        return f"{pct:.3f}%"
    return f"{pct:.1f}%"


def _validate(outcome, axes, outcome_names):
    arr = np.asarray(outcome)
    if arr.ndim < 1 or arr.ndim > 4:
        raise ValueError(f"outcome must have 1 to 4 dimensions, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"outcome must hold integer codes, got dtype {arr.dtype}")
    names = list(axes)
    if len(names) != arr.ndim:
        raise ValueError(f"{len(names)} axes {names} for an outcome array of shape {arr.shape}")
    values = []
    for k, name in enumerate(names):
        v = np.asarray(axes[name], dtype=np.float64).ravel()
        if v.size != arr.shape[k]:
            raise ValueError(f"axis {name!r} has {v.size} values but outcome dimension {k} has "
                             f"{arr.shape[k]}")
        values.append(v)
    k = len(outcome_names)
    if arr.size and (arr.min() < 0 or arr.max() >= k):
        raise ValueError(f"outcome codes must lie in 0..{k - 1} (one per name in {tuple(outcome_names)}), "
                         f"found {int(arr.min())}..{int(arr.max())}")
    return arr.astype(np.int8, copy=False), names, values


def _equal_aspect(xname, yname, xv, yv, units) -> bool:
    """Equal aspect when both axes share a unit and their extents are comparable (ratio <= 10)."""
    if units is None or xname not in units or yname not in units or units[xname] != units[yname]:
        return False
    xe, ye = np.ptp(cell_edges(xv)), np.ptp(cell_edges(yv))
    return xe > 0 and ye > 0 and 0.1 <= xe / ye <= 10.0


def _in_range(value, edges) -> bool:
    return bool(np.isfinite(value) and min(edges[0], edges[-1]) <= value <= max(edges[0], edges[-1]))


def target_marks(target: Mapping[str, float] | None = None,
                 targets: Mapping[str, Mapping[str, float]] | None = None) -> list[tuple[str, str, Mapping]]:
    """(label, marker, coordinates) of each target to mark: every one of ``targets`` (name ->
    coordinates, the controller's first), labelled ``target: <name>`` with the markers of
    :data:`TARGET_MARKERS` in turn; without ``targets`` the one ``target``, labelled ``target``."""
    if targets:
        return [(f"target: {name}", TARGET_MARKERS[k % len(TARGET_MARKERS)], coords)
                for k, (name, coords) in enumerate(targets.items()) if coords]
    return [("target", TARGET_MARKERS[0], target)] if target else []


def _target_style(marker: str, in_plane: bool) -> dict:
    """:data:`_TARGET_STYLE` (in the plane) or :data:`_PROJECTION_STYLE` with ``marker``."""
    style = dict(_TARGET_STYLE if in_plane else _PROJECTION_STYLE, marker=marker)
    if marker != "*":            # the star is thin: the other shapes look as large a size smaller
        style["markersize"] = 10
    return style


def _draw_target(ax, x, y, in_plane, order: int, label: str, marker: str) -> tuple:
    """One target marker; returns its legend key ``(order, in_plane, label, marker)``."""
    ax.plot([x], [y], label=label if in_plane else f"{label} (projection)", **_target_style(marker, in_plane))
    return (order, not in_plane, label, marker)


def _draw_targets(ax, marks, plotted, edges, sliced, fixed, y_strip: float | None = None) -> set:
    """Mark every target of ``marks`` (:func:`target_marks`) that has the ``plotted`` coordinates
    inside the panel's ``edges``; on a 1-D strip at height ``y_strip``. Returns the legend keys."""
    drawn = set()
    for order, (label, marker, coords) in enumerate(marks):
        if not all(name in coords for name in plotted):
            continue
        point = [float(coords[name]) for name in plotted]
        if not all(_in_range(v, e) for v, e in zip(point, edges)):
            continue
        x, y = (point[0], y_strip) if y_strip is not None else point
        drawn.add(_draw_target(ax, x, y, in_plane(coords, plotted, sliced, fixed), order, label, marker))
    return drawn


def _veil_inferred(ax, xe, ye, computed2d) -> None:
    """A white veil (:data:`INFERRED_VEIL_ALPHA`) over the cells whose outcome was inferred."""
    veil = np.ma.masked_where(np.asarray(computed2d, dtype=bool).T, np.ones(np.shape(computed2d)[::-1]))
    ax.pcolormesh(xe, ye, veil, cmap=ListedColormap(["white"]), vmin=0.0, vmax=1.0, alpha=INFERRED_VEIL_ALPHA,
                  shading="flat", rasterized=True, gid=INFERRED_GID)


def _map_panel(ax, shown2d, xname, yname, xv, yv, cmap, norm, units, marks, sliced, fixed, computed2d=None) -> set:
    """One 2-D map of the grid with axis values ``xv``, ``yv``: ``shown2d`` holds the values at the
    points of :func:`display_axis` along each axis (all of them, on a grid no finer than
    :data:`DISPLAY_CELLS`), ``shown2d[i, j]`` drawn in the cell of the i-th x pick and the j-th y
    pick; the inferred cells (``computed2d`` False, at the same points) veiled, the targets of
    ``marks`` (:func:`target_marks`) marked. Returns the legend keys of the target markers drawn."""
    (_, xe), (_, ye) = display_axis(xv), display_axis(yv)
    ax.pcolormesh(xe, ye, np.asarray(shown2d).T, cmap=cmap, norm=norm, shading="flat", rasterized=True)
    if computed2d is not None:
        _veil_inferred(ax, xe, ye, computed2d)
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xlabel(quantity_label(xname, _unit(xname, units)))
    ax.set_ylabel(quantity_label(yname, _unit(yname, units)))
    if _equal_aspect(xname, yname, xv, yv, units):
        ax.set_aspect("equal")
    return _draw_targets(ax, marks, (xname, yname), (xe, ye), sliced, fixed)


def _legend_handles(counts, outcome_names, colors, drawn, inferred: int | None = None):
    """The legend: each outcome with its count (``counts``, by code), the ``inferred`` points of a
    refined grid (None: not refined), then each target marker drawn (``drawn``: keys of
    :func:`_draw_target`)."""
    handles = [Patch(facecolor=c, edgecolor="0.3", linewidth=0.5, label=f"{n} ({int(k)})")
               for n, c, k in zip(outcome_names, colors, counts)]
    if inferred is not None:
        veiled_grey = 1.0 - INFERRED_VEIL_ALPHA * (1.0 - 0.55)          # a mid grey (0.55) under the veil
        handles.append(Patch(facecolor=str(veiled_grey), edgecolor="0.3", linewidth=0.5,
                             label=f"inferred, drawn lighter ({inferred})"))
    for _, projection, label, marker in sorted(k for k in drawn if k):
        handles.append(Line2D([], [], label=f"{label} (projection)" if projection else label,
                              **_target_style(marker, not projection)))
    return handles


def _single_panel_titles(fig, ax, sub, main, counts, outcome_names, colors, drawn, inferred=None,
                         shown_attractors=frozenset()) -> Figure:
    """Subtitle, title and legend of a one-panel (1-D strip or 2-D map) figure (the attractors'
    entries last: ``shown_attractors``, keys of :func:`~hybridstab.plots.attractor_marks.draw_attractors`)."""
    if sub:
        ax.set_title(sub, fontsize="small")
    fig.suptitle(main, fontsize="medium")
    fig.legend(handles=_legend_handles(counts, outcome_names, colors, drawn, inferred) + attractor_legend(shown_attractors),
               loc="outside right center", fontsize="small", frameon=False)
    return fig


def _slice_indices(n: int) -> list[int]:
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, min(_MAX_SLICES, n))})


# --------------------------------------------------------------------------------------------
# public
# --------------------------------------------------------------------------------------------

def basin_figure(outcome, axes: Mapping[str, Sequence[float]], *,
                 outcome_names: Sequence[str] = OUTCOME_NAMES,
                 units: Mapping[str, str] | None = None,
                 target: Mapping[str, float] | None = None,
                 title: str | None = None,
                 captured_fraction: float | None = None,
                 fixed: Mapping[str, float] | None = None,
                 targets: Mapping[str, Mapping[str, float]] | None = None,
                 computed=None, attractors: Sequence[AttractorMark] = ()) -> Figure:
    """Build the basin map of ``outcome`` as a matplotlib Figure (on an Agg canvas).

    Parameters
    ----------
    outcome : integer array, 1 to 4 dims, the shape of the grid; codes index ``outcome_names``.
    axes : name -> 1-D array of grid values, in the order of ``outcome``'s dimensions.
    outcome_names : name of each code (default ``OUTCOME_NAMES``); each gets a legend entry with
        its count over the whole grid, zero counts included.
    units : name -> unit string ("" for none), used for axis labels and fixed/slice values; axes
        sharing a unit (and of comparable extent) are drawn with equal aspect.
    target : state name -> value; marked on every panel whose plotted coordinates it has and
        whose plotted range contains it: a black, white-edged star ("target") when it lies in the
        panel's plane (its other coordinates agree with ``fixed`` and fall in the panel's slice
        cell), a hollow star ("target (projection)") when the panel only shows its projection.
    title : first part of the title (e.g. the experiment name).
    captured_fraction : fraction in [0, 1]; appended as "captured 3.2% of 1681 points".
    fixed : the non-swept coordinates and their values, shown as a subtitle.
    targets : name -> coordinates of several targets (the controller's first), instead of
        ``target``: each marked as ``target`` is, labelled "target: <name>", with its own marker
        (:data:`TARGET_MARKERS`).
    computed : bool array of ``outcome``'s shape (a refined grid): the cells where it is False,
        whose outcome was inferred, are drawn lighter (under a white veil), with a legend entry
        counting them.
    attractors : the attractors to draw on every panel
        (:mod:`hybridstab.plots.attractor_marks`: a marker at the point, a periodic orbit's or
        set's box; hollow and faded where the panel shows only their projection), with a legend
        entry per kind drawn.
    """
    arr, names, values = _validate(outcome, axes, outcome_names)
    inferred = None
    if computed is not None:
        computed = np.asarray(computed, dtype=bool)
        if computed.shape != arr.shape:
            raise ValueError(f"computed has shape {computed.shape}, the outcome {arr.shape}")
        inferred = int(computed.size - np.count_nonzero(computed))
    selection = np.ix_(*display_selection(arr.shape))
    counts = block_counts((arr.reshape(-1)[i:i + BLOCK_POINTS] for i in range(0, arr.size, BLOCK_POINTS)),
                          len(outcome_names))
    shown = ShownGrid(arr[selection], arr.shape, counts, None if computed is None else computed[selection], inferred)
    return shown_basin_figure(shown, dict(zip(names, values)), outcome_names=outcome_names, units=units,
                              target=target, title=title, captured_fraction=captured_fraction, fixed=fixed,
                              targets=targets, attractors=attractors)


def shown_basin_figure(shown: ShownGrid, axes: Mapping[str, Sequence[float]], *,
                       outcome_names: Sequence[str] = OUTCOME_NAMES,
                       units: Mapping[str, str] | None = None,
                       target: Mapping[str, float] | None = None,
                       title: str | None = None,
                       captured_fraction: float | None = None,
                       fixed: Mapping[str, float] | None = None,
                       targets: Mapping[str, Mapping[str, float]] | None = None,
                       attractors: Sequence[AttractorMark] = ()) -> Figure:
    """:func:`basin_figure` drawn from what it shows of the grid (:class:`ShownGrid`: the codes at
    the points of :func:`display_selection`, the whole grid's counts), so that a result too large
    to hold whole is drawn from the points shown alone; the other arguments as there."""
    names = list(axes)
    values = [np.asarray(axes[name], dtype=np.float64).ravel() for name in names]
    arr, computed, counts = shown.codes, shown.computed, shown.counts
    marks = target_marks(target, targets)
    outcome_names = tuple(outcome_names)
    colors = _colors_for(outcome_names)
    k = len(outcome_names)
    cmap = ListedColormap(colors, name="outcomes")
    norm = BoundaryNorm(np.arange(k + 1) - 0.5, k)

    main = title or "basin of attraction"
    if captured_fraction is not None:
        main += f" — captured {_percent(captured_fraction)} of {shown.n_points} points"
    sub = ", ".join(_value_text(n, v, units) for n, v in (fixed or {}).items())
    sub = f"fixed: {sub}" if sub else ""

    fig = Figure(layout="constrained", dpi=_DPI)
    FigureCanvasAgg(fig)
    drawn: set = set()
    shown_attractors: set = set()

    if arr.ndim == 1:
        fig.set_size_inches(8.0, 2.6)
        ax = fig.add_subplot()
        _, xe = display_axis(values[0])
        ax.pcolormesh(xe, [0.0, 1.0], arr[None, :], cmap=cmap, norm=norm, shading="flat",
                      rasterized=True)
        if computed is not None:
            _veil_inferred(ax, xe, [0.0, 1.0], computed[:, None])
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(0.0, 1.0)
        ax.set_yticks([])
        ax.set_xlabel(quantity_label(names[0], _unit(names[0], units)))
        drawn |= _draw_targets(ax, marks, (names[0],), (xe,), {}, fixed, y_strip=0.5)
        shown_attractors |= draw_attractors(ax, attractors, (names[0],), (xe,), {}, fixed, y_strip=0.5)
        return _single_panel_titles(fig, ax, sub, main, counts, outcome_names, colors, drawn, shown.inferred,
                                    shown_attractors)

    if arr.ndim == 2:
        fig.set_size_inches(6.6, 5.2)
        ax = fig.add_subplot()
        drawn |= _map_panel(ax, arr, names[0], names[1], values[0], values[1],
                            cmap, norm, units, marks, {}, fixed, computed)
        shown_attractors |= draw_attractors(ax, attractors, names[:2], (cell_edges(values[0]), cell_edges(values[1])),
                                            {}, fixed)
        return _single_panel_titles(fig, ax, sub, main, counts, outcome_names, colors, drawn, shown.inferred,
                                    shown_attractors)

    # 3-D / 4-D: small multiples over the first two axes
    idx3 = _slice_indices(shown.shape[2])
    idx4 = shown.shape[3] // 2 if arr.ndim == 4 else None
    n = len(idx3)
    nrows, ncols = (2, 2) if n == 4 else (1, n)
    fig.set_size_inches(3.4 * ncols + 2.0, 3.3 * nrows + 0.9)
    panels = fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False).ravel()
    e3 = cell_edges(values[2])
    e4 = cell_edges(values[3]) if idx4 is not None else None
    for k3, (ax, i3) in enumerate(zip(panels, idx3)):
        sliced = {names[2]: (e3[i3], e3[i3 + 1])}
        label = _value_text(names[2], values[2][i3], units, np.ptp(e3))
        where = (slice(None), slice(None), k3) + (() if idx4 is None else (0,))
        if idx4 is not None:
            sliced[names[3]] = (e4[idx4], e4[idx4 + 1])
            label += ", " + _value_text(names[3], values[3][idx4], units, np.ptp(e4))
        drawn |= _map_panel(ax, arr[where], names[0], names[1], values[0], values[1], cmap, norm, units, marks,
                            sliced, fixed, None if computed is None else computed[where])
        shown_attractors |= draw_attractors(ax, attractors, names[:2], (cell_edges(values[0]), cell_edges(values[1])),
                                            sliced, fixed)
        ax.set_title(label, fontsize="small")
        ax.label_outer()
    slice_note = f"slices over {names[2]}" + (f" at the middle {names[3]}" if idx4 is not None else "")
    counts_note = "legend counts over the whole grid"
    second = "; ".join(s for s in (sub, slice_note, counts_note) if s)
    fig.suptitle(f"{main}\n{second}", fontsize="medium")
    fig.legend(handles=_legend_handles(counts, outcome_names, colors, drawn, shown.inferred)
               + attractor_legend(shown_attractors),
               loc="outside right center", fontsize="small", frameon=False)
    return fig


def plot_basin(path, outcome, axes: Mapping[str, Sequence[float]], *,
               outcome_names: Sequence[str] = OUTCOME_NAMES,
               units: Mapping[str, str] | None = None,
               target: Mapping[str, float] | None = None,
               title: str | None = None,
               captured_fraction: float | None = None,
               fixed: Mapping[str, float] | None = None) -> pathlib.Path:
    """Write the basin map (see :func:`basin_figure`) as a PNG at ``path``, atomically.

    The image is rendered to a temporary file in the destination directory and moved into place
    with ``os.replace``, so a reader never sees a partial file. Returns the path written.
    """
    path = pathlib.Path(path)
    fig = basin_figure(outcome, axes, outcome_names=outcome_names, units=units, target=target,
                       title=title, captured_fraction=captured_fraction, fixed=fixed)
    return save_png(fig, path)


def result_figure(result) -> Figure:
    """The figure of a :class:`~hybridstab.result.SurveyResult`: its basin map, or for a sampled
    survey the figure of :mod:`hybridstab.plots.samples`."""
    if result.sampled:
        from .samples import samples_figure

        return samples_figure(result)
    names, grid = result.state_names, result.grid
    swept = {names[j] for j in grid.axis_index if j >= 0}
    fixed = {n: float(v) for n, v in zip(names, grid.base_state) if n not in swept}
    title = result.name
    for name, j, u in zip(grid.names, grid.axis_index, grid.directions):
        if j < 0:        # a line axis: say along which direction, from the fixed state
            title += f"\n{name} along (" + ", ".join(f"{w:+.3g} {n}" for n, w in zip(names, u) if w) + ")"
    shown, outcome_names = shown_grid(result)
    captured = None if result.attractors is not None else result.captured_fraction
    drawn_attractors = []
    if result.attractors is not None:
        basin_colors = dict(zip((a.name for a in result.attractors), _colors_for(outcome_names)[1:]))
        drawn_attractors = attractor_marks(result.attractors, basin_colors, lambda s: target_coordinates(result, s),
                                           skip=result.target_names, boxes=all(j >= 0 for j in grid.axis_index))
    return shown_basin_figure(shown, dict(zip(grid.names, grid.values)), outcome_names=outcome_names,
                              units=dict(zip(grid.names, grid.units)), target=target_coordinates(result, result.target),
                              targets=result_targets(result), title=title, captured_fraction=captured,
                              fixed=fixed, attractors=drawn_attractors)


def shown_grid(result, by_attractor: bool = True) -> tuple[ShownGrid, tuple[str, ...]]:
    """(what the basin map of a grid result draws, the names of its codes): each point's
    outcome; with several targets, captured split by the capturing target
    (:func:`~hybridstab.plots.style.outcomes_by_target`); with attractors (and ``by_attractor``),
    each point's attractor category (:func:`~hybridstab.plots.style.attractor_categories`). Only the points of
    :func:`display_selection` are read from the result's per-point fields
    (:meth:`~hybridstab.points.PointBlocks.selected`); the counts come from the whole grid, block
    by block."""
    shape = tuple(result.grid.shape)
    picks = display_selection(shape)
    at = np.ix_(*picks)
    computed = inferred = None
    if result.refine is not None:
        computed = np.asarray(result.refine.computed, dtype=bool)[at]
        inferred = result.refine.computed.size - result.refine.computed_points
    if by_attractor and result.attractors is not None:
        labels = np.asarray(result.attractor_labels)
        codes, names = attractor_categories(labels[at], result.attractors)
        flat = labels.reshape(-1)
        counts = block_counts((flat[i:i + BLOCK_POINTS].astype(np.int64) + 1 for i in range(0, flat.size, BLOCK_POINTS)),
                              len(names))
        return ShownGrid(codes, shape, counts, computed, inferred), names
    outcome = result.points.selected("outcome", shape, picks)
    counts = np.array(list(result.counts.values()), dtype=np.int64)
    if len(result.target_names) == 1:
        return ShownGrid(outcome, shape, counts, computed, inferred), OUTCOME_NAMES
    codes, names = outcomes_by_target(outcome, result.points.selected("target", shape, picks), result.target_names)
    counts = np.concatenate([list(result.captured_by_target.values()), counts[1:]]).astype(np.int64)
    return ShownGrid(codes, shape, counts, computed, inferred), names


def target_coordinates(result, state) -> dict[str, float]:
    """A target ``state`` as :func:`basin_figure` marks it: its coordinates on the grid's axes
    (:meth:`Grid.target_on_axes`) and its values of the state coordinates not swept (which decide
    whether it lies in the plotted plane or only projects onto it; a grid with a line axis moves
    those coordinates too, so there the axes' coordinates alone)."""
    grid = result.grid
    if any(j < 0 for j in grid.axis_index):
        return grid.target_on_axes(state)
    swept = set(grid.axis_index)
    rest = {n: float(state[j]) for j, n in enumerate(result.state_names) if j not in swept and n not in grid.names}
    return rest | grid.target_on_axes(state)


def result_targets(result) -> dict[str, dict[str, float]] | None:
    """Name -> :func:`target_coordinates` of every target of a grid survey with several (the
    controller's first); None with one, the controller's."""
    if result.targets is None or len(result.target_names) < 2:
        return None
    return {name: target_coordinates(result, state) for name, state in zip(result.target_names, result.targets)}


def plot_result(path, result) -> pathlib.Path:
    """Write :func:`result_figure` of ``result`` as a PNG at ``path``, atomically."""
    return save_png(result_figure(result), path)
