"""The side-by-side basin maps of the reproduction (linear, literal hybrid, working hybrid).

Same conventions as :mod:`hybridstab.plots.basin`: a bare Figure on an Agg canvas (no pyplot state), the
outcome colours of :data:`hybridstab.plots.style.OUTCOME_COLORS`, and an atomic PNG write.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..outcomes import OUTCOME_NAMES
from .basin import cell_edges
from .output import save_png
from .style import OUTCOME_COLORS, quantity_label

__all__ = ["basins_side_by_side", "plot_side_by_side"]


def _percent(fraction: float) -> str:
    pct = 100.0 * fraction
    if pct in (0.0, 100.0):
        return f"{pct:.0f}%"
    return f"{pct:.2g}%" if pct < 1 else f"{pct:.1f}%"


def basins_side_by_side(results: Sequence, titles: Sequence[str]) -> Figure:
    """One row of 2-D basin maps (SurveyResult objects over the same two state axes), shared colours."""
    colors = [OUTCOME_COLORS[n] for n in OUTCOME_NAMES]
    cmap = ListedColormap(colors, name="outcomes")
    norm = BoundaryNorm(np.arange(len(OUTCOME_NAMES) + 1) - 0.5, len(OUTCOME_NAMES))
    fig = Figure(layout="constrained", dpi=150)
    FigureCanvasAgg(fig)
    fig.set_size_inches(4.6 * len(results) + 1.6, 5.0)
    axes = fig.subplots(1, len(results), sharex=True, sharey=True, squeeze=False).ravel()
    total = np.zeros(len(OUTCOME_NAMES), dtype=np.int64)
    for ax, r, title in zip(axes, results, titles):
        if r.outcome.ndim != 2:
            raise ValueError(f"{r.name}: expected a 2-D basin map, got shape {r.outcome.shape}")
        xv, yv = r.grid.values
        xe, ye = cell_edges(xv), cell_edges(yv)
        ax.pcolormesh(xe, ye, r.outcome.T, cmap=cmap, norm=norm, shading="flat", rasterized=True)
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(ye[0], ye[-1])
        ax.set_aspect("equal")
        target = r.grid.target_on_axes(r.target)
        tx, ty = target.get(r.grid.names[0]), target.get(r.grid.names[1])
        if tx is not None and ty is not None:
            ax.plot([tx], [ty], marker="*", markersize=13, markerfacecolor="black", markeredgecolor="white",
                    markeredgewidth=1.2, linestyle="none", zorder=5)
        units = dict(zip(r.grid.names, r.grid.units))
        ax.set_xlabel(quantity_label(r.grid.names[0], units[r.grid.names[0]]))
        ax.label_outer()
        if ax is axes[0]:
            ax.set_ylabel(quantity_label(r.grid.names[1], units[r.grid.names[1]]))
        shape = "×".join(str(n) for n in r.outcome.shape)
        ax.set_title(f"{title}\ncaptured {_percent(r.captured_fraction)} of {shape}", fontsize="medium")
        total += np.bincount(r.outcome.ravel(), minlength=len(OUTCOME_NAMES))[: len(OUTCOME_NAMES)]
    fixed = []
    r0 = results[0]
    swept = {r0.state_names[j] for j in r0.grid.axis_index if j >= 0}
    for n, v in zip(r0.state_names, r0.grid.base_state):
        if n not in swept:
            fixed.append(f"{n} = {0.0 if abs(v) < 1e-12 else v:g}")
    handles = [Patch(facecolor=c, edgecolor="0.3", linewidth=0.5, label=n) for n, c in zip(OUTCOME_NAMES, colors)]
    handles.append(Line2D([], [], marker="*", markersize=13, markerfacecolor="black", markeredgecolor="white",
                          linestyle="none", label="upright (target)"))
    fig.legend(handles=handles, loc="outside right center", fontsize="small", frameon=False)
    fig.suptitle("basins of attraction in the plane " + ", ".join(fixed), fontsize="medium")
    return fig


def plot_side_by_side(path: str | Path, results: Sequence, titles: Sequence[str]) -> Path:
    """Write :func:`basins_side_by_side` as a PNG at ``path``, atomically."""
    if not results or any(r is None for r in results) or len(results) != len(titles):
        raise ValueError("need one title per result")
    if not all(math.isfinite(r.captured_fraction) for r in results):
        raise ValueError("empty result")
    return save_png(basins_side_by_side(results, titles), path)
