"""Writing a figure: the one place figures become files (PNG), atomically."""

from __future__ import annotations

import pathlib

from matplotlib.figure import Figure

from ..io.atomic import atomic_path

DPI = 150


#: the figure formats a path's suffix may ask for
FORMATS = ("png", "svg", "pdf")


def save_png(fig: Figure, path) -> pathlib.Path:
    """Render ``fig`` as a PNG at ``path`` atomically (a temporary file in the same folder, then a
    rename), so a reader never sees a partial image. Returns the path written."""
    return save_figure(fig, path, format="png")


def save_figure(fig: Figure, path, *, format: str | None = None) -> pathlib.Path:
    """Render ``fig`` at ``path`` atomically in ``format`` (default: from the suffix, one of
    :data:`FORMATS`; ValueError for another)."""
    path = pathlib.Path(path)
    fmt = format or path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise ValueError(f"{path}: cannot tell the figure format from the suffix {path.suffix!r}; "
                         f"expected one of {', '.join('.' + f for f in FORMATS)}")
    with atomic_path(path, suffix=f".{fmt}") as tmp:
        fig.savefig(tmp, format=fmt, dpi=DPI, bbox_inches="tight", pad_inches=0.15)
    return path
