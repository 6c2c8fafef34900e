"""The figure of a parameter sweep (:class:`hybridstab.workflows.sweep.SweepResult`): a curve of the
captured fraction over one varied key, a heat map over two. A bare Figure on an Agg canvas (no
pyplot state), written atomically as a PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .output import save_png
from .style import quantity_label

__all__ = ["axis_label", "curve_figure", "heatmap_figure", "plot_curve", "plot_heatmap"]


def axis_label(key: str, unit: str = "") -> str:
    """A varied key as an axis label: its last part, its unit when it has one, then the path it
    sits in (``enter_radius2 (controller.linear)``, ``min [rad] (grid.axes.q1)``)."""
    head, _, last = key.rpartition(".")
    label = quantity_label(last, unit)
    return f"{label} ({head})" if head else label


def _short(label: str, limit: int = 22) -> str:
    return label if len(label) <= limit else label[: limit - 1] + "…"


def heatmap_figure(sweep):
    """Captured fraction over the two varied keys (first key across, second up), one Agg Figure."""
    if len(sweep.keys) != 2:
        raise ValueError(f"a heat map needs exactly two varied keys, got {len(sweep.keys)}")
    kx, ky = sweep.keys
    data = sweep.fraction_grid()                 # [ix, iy]
    nx, ny = data.shape
    fig = Figure(layout="constrained", dpi=150)
    FigureCanvasAgg(fig)
    fig.set_size_inches(max(4.5, 1.1 * nx + 2.8), max(3.5, 0.6 * ny + 2.0))
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(np.arange(nx + 1) - 0.5, np.arange(ny + 1) - 0.5, data.T, cmap="viridis",
                         vmin=0.0, vmax=1.0, shading="flat")
    half = {(r.index // ny, r.index % ny): 0.5 * (r.captured["high"] - r.captured["low"])
            for r in sweep.rows if r.captured is not None}
    for ix in range(nx):
        for iy in range(ny):
            v = data[ix, iy]
            label = "<0.1%" if 0 < v < 0.0005 else f"{100 * v:.1f}%"
            if (ix, iy) in half:
                label += f"\n±{100 * half[ix, iy]:.1f}"
            ax.text(ix, iy, label, ha="center", va="center", fontsize="small",
                    color="black" if v > 0.6 else "white")
    ax.set_xticks(range(nx), [_short(label) for label in sweep.value_labels(kx)],
                  rotation=30 if nx > 3 else 0, ha="right" if nx > 3 else "center")
    ax.set_yticks(range(ny), [_short(label) for label in sweep.value_labels(ky)])
    ax.set_xlabel(axis_label(kx, sweep.units.get(kx, "")))
    ax.set_ylabel(axis_label(ky, sweep.units.get(ky, "")))
    res = f", {sweep.resolution} points per axis" if sweep.resolution else ""
    intervals = " (± the half-width of its interval)" if half else ""
    ax.set_title(f"{sweep.name}: captured fraction{res}{intervals}", fontsize="medium")
    fig.colorbar(mesh, ax=ax, label="captured fraction")
    return fig


def curve_figure(sweep):
    """Captured fraction against the one varied key: a curve, with the confidence intervals as
    error bars when the surveys are sampled; numeric values on a numeric axis, others in order."""
    if len(sweep.keys) != 1:
        raise ValueError(f"a curve needs exactly one varied key, got {len(sweep.keys)}")
    (key,) = sweep.keys
    raw = sweep.values[key]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)
    x = np.array(raw, dtype=float) if numeric else np.arange(len(raw), dtype=float)
    y = np.array([r.captured_fraction for r in sweep.rows])
    fig = Figure(figsize=(6.4, 4.2), layout="constrained", dpi=150)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    sampled = all(r.captured is not None for r in sweep.rows)
    if sampled:
        lo = np.array([r.captured["low"] for r in sweep.rows])
        hi = np.array([r.captured["high"] for r in sweep.rows])
        ax.errorbar(x, y, yerr=np.vstack([y - lo, hi - y]), fmt="o-", color="#009E73", ecolor="black",
                    capsize=3, lw=1.2, ms=4)
    else:
        ax.plot(x, y, "o-", color="#009E73", lw=1.2, ms=4)
    if not numeric:
        ax.set_xticks(x, [_short(label) for label in sweep.value_labels(key)], rotation=30 if len(raw) > 3 else 0)
    ax.set_xlabel(axis_label(key, sweep.units.get(key, "")))
    ax.set_ylabel("captured fraction")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, lw=0.4, color="0.9")
    if sampled:
        methods = sorted({r.captured["method"] for r in sweep.rows})
        levels = "/".join(sorted({f"{100 * r.confidence:g}%" for r in sweep.rows}))
        what = f"basin stability with {levels} intervals ({', '.join(methods)})"
    else:
        what = "captured fraction of the grid"
    ax.set_title(f"{sweep.name}: {what}", fontsize="medium")
    return fig


def plot_curve(path: str | Path, sweep) -> Path:
    """Write :func:`curve_figure` as a PNG at ``path`` (temporary file + rename)."""
    return save_png(curve_figure(sweep), path)


def plot_heatmap(path: str | Path, sweep) -> Path:
    """Write :func:`heatmap_figure` as a PNG at ``path`` (temporary file + rename)."""
    return save_png(heatmap_figure(sweep), path)
