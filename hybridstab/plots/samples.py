"""The figure of a sampled survey: the points, and the fractions with their intervals.

Left, the sampled initial states on the first two sampled coordinates (the first one against
its index when only one is sampled), coloured by outcome (by capturing target when there are
several); with more than two sampled coordinates this is a projection, and says so. Right, a bar
per outcome (and target) at its fraction, with the confidence interval as an error bar. Drawn
on a bare Agg figure like :mod:`hybridstab.plots.basin`.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..outcomes import OUTCOME_NAMES, Outcome
from .style import CAPTURED_BY, OUTCOME_COLORS, TARGET_COLORS, outcomes_by_target

#: at most this many points are drawn (an evenly spaced subset of indices; the bars use all)
MAX_DRAWN = 20000
#: the basin maps' light "escaped" (a background there) is too faint for scattered points
SCATTER_COLORS = {Outcome.ESCAPED.label: "#7F8FA6"}


def _category_colors(names) -> list[str]:
    out, k = [], 0
    for name in names:
        if name.startswith(CAPTURED_BY):
            out.append(TARGET_COLORS[k % len(TARGET_COLORS)])
            k += 1
        else:
            out.append(SCATTER_COLORS.get(name, OUTCOME_COLORS.get(name, "#000000")))
    return out


def samples_figure(result) -> Figure:
    """The two-panel figure of a sampled :class:`~hybridstab.result.SurveyResult`."""
    design, summary = result.design, result.summary()
    codes, names = np.asarray(result.outcome), OUTCOME_NAMES
    if len(result.target_names) > 1:
        codes, names = outcomes_by_target(result.outcome, result.target_index, result.target_names)
    colors = _category_colors(names)
    fig = Figure(figsize=(11.0, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax, bars = fig.subplots(1, 2, width_ratios=[1.15, 1.0])
    n = codes.size
    shown = np.unique(np.linspace(0, n - 1, min(n, MAX_DRAWN)).astype(np.int64))
    x0 = design.points(0, n)[shown]
    units = dict(zip(design.names, design.units))

    def label(name):
        return f"{name} [{units[name]}]" if units.get(name) else name

    if design.dim >= 2:
        xs, ys = x0[:, design.axis_index[0]], x0[:, design.axis_index[1]]
        ax.set_xlabel(label(design.names[0]))
        ax.set_ylabel(label(design.names[1]))
    else:
        xs, ys = x0[:, design.axis_index[0]], shown
        ax.set_xlabel(label(design.names[0]))
        ax.set_ylabel("sample index")
    size = max(1.5, min(12.0, 4000.0 / len(shown)))
    drawn = np.bincount(codes[shown].astype(np.int64), minlength=len(names))
    for code in np.argsort(-drawn, kind="stable"):        # the most common first, the rare on top
        sel = codes[shown] == code
        if sel.any():
            ax.scatter(xs[sel], ys[sel], s=size, c=colors[code], linewidths=0, rasterized=True)
    handles = [Line2D([], [], marker="o", linestyle="none", markerfacecolor=c, markeredgecolor="none", label=nm)
               for code, (nm, c) in enumerate(zip(names, colors)) if (codes == code).any()]
    ax.legend(handles=handles, fontsize="small", loc="best", framealpha=0.85)
    spec = summary["sample"]
    note = f"{spec['method']} sample of {n} points"
    if design.dim > 2:
        note += f"; projection of {design.dim} sampled coordinates"
    if len(shown) < n:
        note += f"; {len(shown)} drawn"
    ax.set_title(note, fontsize="medium")

    conf = f"{100 * spec['confidence']:g}%"
    entries = list(summary["fractions"].items())
    bar_colors = [OUTCOME_COLORS[k] for k, _ in entries]
    if len(result.target_names) > 1:
        by_target = list(summary["fractions_by_target"].items())
        entries += [(CAPTURED_BY + t, f) for t, f in by_target]
        bar_colors += [TARGET_COLORS[k % len(TARGET_COLORS)] for k in range(len(by_target))]
    value = np.array([f["fraction"] for _, f in entries])
    low = np.array([f["low"] for _, f in entries])
    high = np.array([f["high"] for _, f in entries])
    pos = np.arange(len(entries))
    bars.bar(pos, value, color=bar_colors, edgecolor="0.3", linewidth=0.6)
    bars.errorbar(pos, value, yerr=np.vstack([value - low, high - value]), fmt="none", ecolor="black",
                  capsize=4, linewidth=1.0)
    for p, v, hi in zip(pos, value, high):
        bars.annotate(f"{v:.3f}", (p, hi), xytext=(0, 3), textcoords="offset points", ha="center", fontsize="small")
    bars.set_xticks(pos, [k for k, _ in entries], rotation=20, ha="right", fontsize="small")
    bars.set_ylim(0, 1.08)
    bars.set_ylabel("fraction of the sampled points")
    methods = sorted({f["method"] for _, f in entries})
    bars.set_title(f"fractions with {conf} intervals ({', '.join(methods)})", fontsize="medium")
    fig.suptitle(result.name, fontsize="large")
    return fig
