"""The side-by-side basin maps of the reproduction (linear, literal hybrid, working hybrid).

Same conventions as :mod:`hybridstab.plots.basin`: a bare Figure on an Agg canvas (no pyplot state), the
outcome colours of :data:`hybridstab.plots.basin.OUTCOME_COLORS`, and an atomic PNG write.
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

from ...outcomes import OUTCOME_NAMES
from ...plots.basin import OUTCOME_COLORS, cell_edges
from ...plots.output import save_png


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
        ax.set_xlabel(f"{r.grid.names[0]} [{units[r.grid.names[0]]}]" if units[r.grid.names[0]] else r.grid.names[0])
        ax.label_outer()
        if ax is axes[0]:
            ax.set_ylabel(f"{r.grid.names[1]} [{units[r.grid.names[1]]}]" if units[r.grid.names[1]]
                          else r.grid.names[1])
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


#: the committed copies of the report's figures: at most this wide (pixels), as PNG
COPY_MAX_WIDTH = 900


def small_copy_bytes(src: str | Path, max_width: int = COPY_MAX_WIDTH) -> bytes:
    """A small PNG of the image at ``src``: flattened onto white, scaled down to at most ``max_width``
    pixels wide (Lanczos), 256 colours without dithering, no metadata (no time stamp), so the same
    input gives the same bytes."""
    import io

    from PIL import Image

    with Image.open(src) as im:
        rgba = im.convert("RGBA")
    flat = Image.alpha_composite(Image.new("RGBA", rgba.size, (255, 255, 255, 255)), rgba).convert("RGB")
    if flat.width > max_width:
        flat = flat.resize((max_width, max(1, round(flat.height * max_width / flat.width))), Image.Resampling.LANCZOS)
    small = flat.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    buf = io.BytesIO()
    small.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def write_small_copy(src: str | Path, dst: str | Path, max_width: int = COPY_MAX_WIDTH) -> Path:
    """Write :func:`small_copy_bytes` of ``src`` at ``dst`` (atomically), unless ``dst`` already holds
    exactly those bytes: an unchanged figure leaves its committed copy untouched."""
    from ...io.atomic import atomic_path

    dst = Path(dst)
    data = small_copy_bytes(src, max_width)
    if dst.is_file() and dst.read_bytes() == data:
        return dst
    dst.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(dst, suffix=".png") as tmp:
        Path(tmp).write_bytes(data)
    return dst


def write_small_copies(figures: Sequence[str | Path], folder: str | Path,
                       max_width: int = COPY_MAX_WIDTH) -> dict[str, str]:
    """:func:`write_small_copy` of each figure into ``folder`` under its own file name (the parent
    folder's name prepended when two figures share a name); returns {figure: copy}."""
    folder = Path(folder)
    names: dict[str, str] = {}
    out: dict[str, str] = {}
    for f in figures:
        p = Path(f)
        name = p.name if p.name not in names.values() else f"{p.parent.name}_{p.name}"
        names[str(f)] = name
        out[str(f)] = str(write_small_copy(p, folder / name, max_width))
    return out
