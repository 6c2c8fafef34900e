"""One hybrid trajectory as a figure in the spirit of the paper's Fig. 4.

Top row: (a) the projection of the trajectory on the plane of the first two state coordinates,
coloured by mode (each barrier patch its own colour, the linear patch black), start and target
marked, the barriers h = level drawn where they cut that plane with the other coordinates at
their target values (for the pendulum: at p1 = p2 = 0), and the linear patch's enter/exit
circles; (b), (c) the same near the target at two magnifications (3x and 0.3x the exit radius).
Below, against time: h(t) with the levels, the control, the distance to the target (log axis)
with the enter/exit radii, and the mode.

Same conventions as :mod:`hybridstab.plots.basin`: a bare :class:`~matplotlib.figure.Figure` on an Agg
canvas (no pyplot state), PNGs written atomically.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from ..outcomes import Outcome
from .output import save_figure, save_png
from ..kernel.record import Trajectory
from .style import quantity_label

__all__ = ["LINEAR_COLOR", "OPEN_LOOP_COLOR", "mode_colors", "plot_trajectory", "save_png",
           "symbol", "trajectory_figure"]

_DPI = 150
#: barrier patches are coloured by their control on ColorBrewer's diverging red-blue map (safe for
#: the common colour-vision deficiencies): blue for a positive push, red for a negative one, the
#: lightness by its size, never lighter than a quarter of the way to white (visible on white)
_CONTROL_CMAP = "RdBu"
LINEAR_COLOR = "#000000"
OPEN_LOOP_COLOR = "#888888"
_TARGET_STYLE = dict(marker="*", markersize=15, markerfacecolor="black", markeredgecolor="white",
                     markeredgewidth=1.3, linestyle="none", zorder=6)
_START_STYLE = dict(marker="o", markersize=8, markerfacecolor="white", markeredgecolor="black",
                    markeredgewidth=1.6, linestyle="none", zorder=6)
_END_STYLE = dict(marker="X", markersize=9, markerfacecolor="#c8202d", markeredgecolor="white",
                  markeredgewidth=1.0, linestyle="none", zorder=6)
_SYMBOLS = {"alpha": "α", "lambda": "λ", "lambda1": "λ1", "lambda2": "λ2"}


def symbol(name: str) -> str:
    """Display form of a variable name (``alpha`` -> ``α``)."""
    return _SYMBOLS.get(name, name)


def mode_colors(controls) -> dict[int, str]:
    """Colour of every mode: barrier patch i by the sign and size of ``controls[i]`` (see
    ``_CONTROL_CMAP``), the linear patch K = len(controls) black, open loop -1 grey."""
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    controls = np.asarray(controls, dtype=float).ravel()
    k = controls.size
    scale = float(np.max(np.abs(controls))) if k else 0.0
    cmap = colormaps[_CONTROL_CMAP]
    colors = {}
    for i, u in enumerate(controls):
        size = abs(u) / scale if scale > 0 else 0.0
        colors[i] = to_hex(cmap(0.5 + np.sign(u) * 0.5 * (0.25 + 0.75 * size))) if u else OPEN_LOOP_COLOR
    colors[k] = LINEAR_COLOR
    colors[-1] = OPEN_LOOP_COLOR
    return colors


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------

def _fmt(v: float, digits: int = 4) -> str:
    return f"{float(v):.{digits}g}"


def colored_line(ax, xs, ys, modes, colors, *, lw=1.6, zorder=3):
    """Segments (xs[k], ys[k]) -> (xs[k+1], ys[k+1]) coloured by ``colors[modes[k]]``."""
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    if xs.size < 2:
        return None
    pts = np.column_stack([xs, ys])
    segs = np.stack([pts[:-1], pts[1:]], axis=1)
    ok = np.isfinite(segs).all(axis=(1, 2))
    cols = [colors.get(int(m), OPEN_LOOP_COLOR) for m in np.asarray(modes)[:-1][ok]]
    lc = LineCollection(segs[ok], colors=cols, linewidths=lw, zorder=zorder, capstyle="round")
    ax.add_collection(lc)
    return lc


def _barrier_line(ax, normal2, level, xlim, ylim, center, **style):
    """The line n1 (a - ca) + n2 (b - cb) = level across the window."""
    n1, n2 = float(normal2[0]), float(normal2[1])
    ca, cb = center
    if abs(n2) >= abs(n1) and n2 != 0:
        xa = np.array(xlim)
        ax.plot(xa, cb + (level - n1 * (xa - ca)) / n2, **style)
    elif n1 != 0:
        yb = np.array(ylim)
        ax.plot(ca + (level - n2 * (yb - cb)) / n1, yb, **style)


def _window(center, half):
    return (center[0] - half, center[0] + half), (center[1] - half, center[1] + half)


def _draw_plane(ax, rec: Trajectory, colors, xlim, ylim, *, lw, show_grid=None):
    """Trajectory projection, barriers, radii, start, target on one (x0, x1) panel."""
    x, y = rec.x[:, 0], rec.x[:, 1]
    tx, ty = float(rec.target[0]), float(rec.target[1])
    if rec.normal is not None:
        for i, level in enumerate(rec.levels):
            col = colors[i]
            _barrier_line(ax, rec.normal[:2], level, xlim, ylim, (tx, ty), color=col, lw=0.9,
                          ls=(0, (5, 3)), alpha=0.85, zorder=1)
    for r2, ls in ((rec.enter_radius2, "-"), (rec.exit_radius2, "--")):
        if math.isfinite(r2) and r2 > 0:
            ax.add_patch(Circle((tx, ty), math.sqrt(r2), fill=False, ec="0.35", lw=0.9, ls=ls, zorder=2))
    if show_grid is not None:
        (g0, g1), (h0, h1) = show_grid
        ax.add_patch(Rectangle((g0, h0), g1 - g0, h1 - h0, fill=False, ec="0.6", lw=0.8, ls=":", zorder=1))
    colored_line(ax, x, y, rec.mode, colors, lw=lw)
    ax.plot([x[0]], [y[0]], **_START_STYLE)
    if rec.outcome != Outcome.CAPTURED and np.isfinite(rec.x[-1, :2]).all():
        ax.plot([x[-1]], [y[-1]], **_END_STYLE)
    ax.plot([tx], [ty], **_TARGET_STYLE)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(quantity_label(rec.state_names[0], rec.state_units[0]))
    ax.set_ylabel(quantity_label(rec.state_names[1], rec.state_units[1]))


def _main_window(rec: Trajectory, grid_box):
    pts = rec.x[:, :2][np.isfinite(rec.x[:, :2]).all(axis=1)]
    pts = np.vstack([pts, rec.target[None, :2]])
    if grid_box is not None:
        (g0, g1), (h0, h1) = grid_box
        pts = np.vstack([pts, [[g0, h0], [g1, h1]]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = max(float(np.max(hi - lo)), 1e-6)
    mid = 0.5 * (lo + hi)
    half = 0.55 * span
    return (mid[0] - half, mid[0] + half), (mid[1] - half, mid[1] + half)


def _grid_box(rec: Trajectory):
    """The config's survey square when its first two axes are the plotted coordinates."""
    import yaml

    grid = (yaml.safe_load(rec.config_yaml) or {}).get("grid", {}).get("axes", {})
    a, b = rec.state_names[:2]
    if a in grid and b in grid:
        return (grid[a]["min"], grid[a]["max"]), (grid[b]["min"], grid[b]["max"])
    return None


def _others_text(rec: Trajectory) -> str:
    others = [f"{n} = {_fmt(v)}" for n, v in zip(rec.state_names[2:], rec.target[2:])]
    return ", ".join(others)


# --------------------------------------------------------------------------------------------
# public
# --------------------------------------------------------------------------------------------

def trajectory_figure(rec: Trajectory) -> Figure:
    """The Fig. 4-like figure of ``rec`` (see the module docstring)."""
    colors = mode_colors(rec.controls)
    labels = rec.mode_labels()
    names = rec.state_names
    tx, ty = float(rec.target[0]), float(rec.target[1])
    r_exit = math.sqrt(rec.exit_radius2) if math.isfinite(rec.exit_radius2) else math.nan
    r_enter = math.sqrt(rec.enter_radius2) if math.isfinite(rec.enter_radius2) else math.nan
    ctl = symbol(rec.control_name)

    fig = Figure(figsize=(14.0, 11.5), layout="constrained", dpi=_DPI)
    FigureCanvasAgg(fig)
    top, bottom = fig.subfigures(2, 1, height_ratios=[4.9, 6.6])
    ax_a, ax_b, ax_c = top.subplots(1, 3, width_ratios=[1.35, 1.0, 1.0])

    # (a) the whole trajectory
    grid_box = _grid_box(rec)
    xlim, ylim = _main_window(rec, grid_box)
    _draw_plane(ax_a, rec, colors, xlim, ylim, lw=1.5, show_grid=grid_box)
    others = _others_text(rec)
    ax_a.set_title("(a) projection on the " + f"({names[0]}, {names[1]}) plane", fontsize="medium")

    # (b), (c) magnifications around the target
    base = r_exit if math.isfinite(r_exit) and r_exit > 0 else 0.05 * (xlim[1] - xlim[0])
    for ax, factor, tag in ((ax_b, 3.0, "(b)"), (ax_c, 0.3, "(c)")):
        half = factor * base
        wx, wy = _window((tx, ty), half)
        _draw_plane(ax, rec, colors, wx, wy, lw=1.2)
        what = f"{factor:g} × exit radius" if math.isfinite(r_exit) else f"half-width {_fmt(half, 3)}"
        ax.set_title(f"{tag} magnified near the target ({what})", fontsize="medium")
        inside = ((np.abs(rec.x[:, 0] - tx) <= half) & (np.abs(rec.x[:, 1] - ty) <= half)).any()
        if not inside:
            dmin = np.nanmin(np.hypot(rec.x[:, 0] - tx, rec.x[:, 1] - ty))
            ax.text(0.5, 0.06, f"the trajectory does not enter this window\n"
                               f"(closest approach |x − target| = {_fmt(np.nanmin(rec.distance), 3)}, "
                               f"in this plane {_fmt(dmin, 3)})",
                    transform=ax.transAxes, ha="center", va="bottom", fontsize="x-small",
                    bbox=dict(boxstyle="round", fc="white", ec="0.7"))
        ax.ticklabel_format(useOffset=False)
        if factor < 1:
            ax.tick_params(axis="both", labelsize="x-small")

    # legend for the top row
    handles = [Line2D([], [], color=colors[m], lw=2.5, label=labels[m]) for m in labels]
    if rec.normal is not None:
        at = f" at {others}" if others else ""
        handles.append(Line2D([], [], color="0.3", lw=0.9, ls=(0, (5, 3)),
                              label=f"barriers h = level{at}\n(colour of the patch of that level)"))
    if math.isfinite(r_enter):
        handles.append(Line2D([], [], color="0.35", lw=0.9, ls="-",
                              label=f"enter radius {_fmt(r_enter, 3)} (linear on)"))
        handles.append(Line2D([], [], color="0.35", lw=0.9, ls="--",
                              label=f"exit radius {_fmt(r_exit, 3)} (linear off)"))
    if grid_box is not None:
        handles.append(Line2D([], [], color="0.6", lw=0.8, ls=":", label="survey grid of the config"))
    handles.append(Line2D([], [], label="start x0", **_START_STYLE))
    if rec.outcome != Outcome.CAPTURED:
        handles.append(Line2D([], [], label=f"end ({rec.outcome_name})", **_END_STYLE))
    handles.append(Line2D([], [], label="target", **_TARGET_STYLE))
    top.legend(handles=handles, loc="outside right center", fontsize="small", frameon=False)

    # time panels
    ax_h, ax_u, ax_d, ax_m = bottom.subplots(4, 1, sharex=True, height_ratios=[1.1, 1.0, 1.1, 0.8])
    t = rec.t
    if rec.normal is not None and np.isfinite(rec.h).any():
        for i, level in enumerate(rec.levels):
            ax_h.axhline(level, color=colors[i], lw=0.8, ls=(0, (5, 3)), zorder=1)
        colored_line(ax_h, t, rec.h, rec.mode, colors, lw=1.3)
        hv = np.concatenate([rec.h[np.isfinite(rec.h)], rec.levels])
        pad = 0.08 * max(np.ptp(hv), 1e-9)
        ax_h.set_ylim(hv.min() - pad, hv.max() + pad)
        ax_h.set_ylabel("h = n · (x − target)")
    else:
        ax_h.text(0.5, 0.5, "no barriers", transform=ax_h.transAxes, ha="center", va="center")
        ax_h.set_ylabel("h")
    ax_h.set_title("switching function h(t) and the levels (dashed)", fontsize="small", loc="left")

    ax_u.step(t, rec.u, where="post", color="0.75", lw=0.8, zorder=1)
    colored_line(ax_u, np.repeat(t, 2)[1:-1], np.repeat(rec.u[:-1], 2), np.repeat(rec.mode[:-1], 2),
                 colors, lw=1.5)
    uv = rec.u[np.isfinite(rec.u)]
    if uv.size:
        pad = 0.08 * max(np.ptp(uv), 1.0)
        ax_u.set_ylim(uv.min() - pad, uv.max() + pad)
    ax_u.set_ylabel(f"control {ctl}")
    ax_u.set_title(f"control {ctl}(t), held over each step", fontsize="small", loc="left")

    dist = np.where(rec.distance > 0, rec.distance, np.nan)
    ax_d.set_yscale("log")
    colored_line(ax_d, t, dist, rec.mode, colors, lw=1.3)
    dv = dist[np.isfinite(dist)]
    lo_hi = [dv.min(), dv.max()] if dv.size else [1e-3, 1.0]
    for r, ls, name in ((r_enter, "-", "enter"), (r_exit, "--", "exit")):
        if math.isfinite(r):
            ax_d.axhline(r, color="0.35", lw=0.9, ls=ls, zorder=1)
            ax_d.annotate(f"{name} {_fmt(r, 3)}", (1.0, r), xycoords=("axes fraction", "data"),
                          xytext=(3, 0), textcoords="offset points", va="center", fontsize="x-small")
            lo_hi += [r]
    ax_d.set_ylim(min(lo_hi) / 2.0, max(lo_hi) * 2.0)
    ax_d.set_ylabel("|x − target|")
    wrap = " (angles wrapped)" if rec.wrap_angles else ""
    radii = ", with the linear patch's enter/exit radii" if math.isfinite(r_enter) else ""
    ax_d.set_title(f"distance to the target{wrap}{radii}", fontsize="small", loc="left")

    modes_present = sorted(labels)
    ax_m.step(t, rec.mode, where="post", color="0.5", lw=0.8, zorder=1)
    colored_line(ax_m, np.repeat(t, 2)[1:-1], np.repeat(rec.mode[:-1], 2), np.repeat(rec.mode[:-1], 2),
                 colors, lw=2.5)
    ax_m.set_yticks(modes_present, [labels[m] for m in modes_present], fontsize="x-small")
    ax_m.set_ylim(min(modes_present) - 0.6, max(modes_present) + 0.6)
    ax_m.set_ylabel("mode")
    ax_m.set_xlabel("t")
    ax_m.set_title(f"mode ({len(rec.runs)} runs, {rec.switches} switches)", fontsize="small", loc="left")
    ax_m.set_xlim(t[0], max(t[-1], t[0] + rec.dt))
    for ax in (ax_h, ax_u, ax_d, ax_m):
        ax.grid(True, lw=0.4, color="0.88")
        if math.isfinite(rec.t_capture):
            ax.axvline(rec.t_capture, color="#009E73", lw=0.9, ls=":")

    # title: readable without the config
    if rec.outcome == Outcome.CAPTURED:
        verdict = f"captured at t = {_fmt(rec.t_capture)}"
    elif rec.outcome == Outcome.ESCAPED:
        verdict = f"escaped at t = {_fmt(t[-1])} (left the bounds)"
    elif rec.outcome == Outcome.BOUNDED:
        verdict = f"bounded, not captured by the horizon t = {_fmt(t[-1])}"
    else:
        verdict = f"diverged at t = {_fmt(t[-1])}"
    x0_text = ", ".join(f"{n} = {_fmt(v)}" for n, v in zip(names, rec.x0))
    if rec.n_patches and rec.has_linear:
        ctrl_text = f"{rec.n_patches} barrier patches + linear patch"
    elif rec.n_patches:
        ctrl_text = f"{rec.n_patches} barrier patches, no linear patch"
    else:
        ctrl_text = "linear controller everywhere" if rec.has_linear else "open loop (no controller)"
    fig.suptitle(f"{rec.name}: trajectory from {x0_text} — {verdict}\n{ctrl_text}; RK4 dt = {_fmt(rec.dt)}; "
                 f"final |x − target| = {_fmt(rec.final_distance, 3)}", fontsize="medium")
    return fig


def plot_trajectory(path, rec: Trajectory) -> pathlib.Path:
    """Write :func:`trajectory_figure` of ``rec`` as a PNG at ``path``, atomically."""
    return save_figure(trajectory_figure(rec), path)
