"""The figure of a continuation (:class:`hybridstab.workflows.continuation.ContinuationResult`):
the fraction of every continued attractor against the varied parameter, stacked, one colour per
attractor (``divergence`` and ``unresolved`` on top, in the colours of the basin figure), with the
intervals of a sampled survey's fractions as error bars at the top of each band; a value whose
survey failed is a gap, marked on the axis. A bare Figure on an Agg canvas, written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .output import save_png
from .style import OUTCOME_COLORS, TARGET_COLORS
from .sweep import axis_label

__all__ = ["category_colors", "continuation_figure", "plot_continuation"]

_FAILED_COLOR = "#8E1B1B"


def category_colors(names) -> dict[str, str]:
    """A colour for every category: the continued attractors in turn from the target colours,
    ``divergence`` that of escaped points, ``unresolved`` that of bounded ones."""
    special = {"divergence": OUTCOME_COLORS["escaped"], "unresolved": OUTCOME_COLORS["bounded"]}
    attractors = [n for n in names if n not in special]
    colors = {n: TARGET_COLORS[k % len(TARGET_COLORS)] for k, n in enumerate(attractors)}
    return colors | {n: special[n] for n in names if n in special}


def _runs(ok: np.ndarray) -> list[np.ndarray]:
    """The indices of each run of consecutive True in ``ok``."""
    idx = np.flatnonzero(ok)
    return [r for r in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if r.size]


def continuation_figure(cont):
    """The stacked fractions of ``cont``'s categories against its varied key (module docstring)."""
    x = np.asarray(cont.values, dtype=float)
    ok = np.array([s.ok for s in cont.steps])
    categories = cont.categories
    colors = category_colors(categories)
    frac = np.zeros((len(categories), x.size))
    low, high = np.zeros_like(frac), np.zeros_like(frac)
    for j, step in enumerate(cont.steps):
        for i, c in enumerate(categories):
            f = step.fraction(c)
            if f is not None:
                frac[i, j], low[i, j], high[i, j] = f.fraction, f.low, f.high
    fig = Figure(figsize=(6.8, 4.2), layout="constrained", dpi=150)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for k, run in enumerate(_runs(ok)):
        ax.stackplot(x[run], frac[:, run], colors=[colors[c] for c in categories],
                     labels=categories if k == 0 else None, alpha=0.9, lw=0.4, edgecolor="white")
        if run.size == 1:                    # a lone value: its bars, as stackplot draws no area
            ax.bar(x[run], frac[:, run[0]], bottom=np.cumsum(frac[:, run[0]]) - frac[:, run[0]],
                   width=0.02 * (np.ptp(x) or 1.0), color=[colors[c] for c in categories])
    if cont.sampled:
        top = np.cumsum(frac, axis=0)
        for i, c in enumerate(categories):
            shown = ok & (high[i] > 0)
            ax.errorbar(x[shown], top[i, shown], yerr=np.vstack([frac[i] - low[i], high[i] - frac[i]])[:, shown],
                        fmt="none", ecolor="black", elinewidth=0.8, capsize=2)
    if (~ok).any():
        ax.plot(x[~ok], np.zeros((~ok).sum()), "x", color=_FAILED_COLOR, ms=7, mew=1.5, clip_on=False,
                label="survey failed")
    if x.max() > x.min():
        ax.set_xlim(x.min(), x.max())
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel(axis_label(cont.key, cont.unit))
    ax.set_ylabel("fraction of the points")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small", frameon=False)
    what = "basin stability with intervals" if cont.sampled else "fraction of the grid"
    ax.set_title(f"{cont.name}: attractors continued in {cont.key.rpartition('.')[2]} ({what})", fontsize="medium")
    return fig


def plot_continuation(path: str | Path, cont) -> Path:
    """Write :func:`continuation_figure` as a PNG at ``path`` (temporary file + rename)."""
    return save_png(continuation_figure(cont), path)
