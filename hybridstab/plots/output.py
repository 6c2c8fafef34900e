"""Writing a figure: the one place figures become files (PNG), atomically."""

from __future__ import annotations

import pathlib

from matplotlib import rc_context
from matplotlib.figure import Figure

from ..io.atomic import atomic_path

DPI = 150


#: the figure formats a path's suffix may ask for
FORMATS = ("png", "svg", "pdf")

#: metadata that would differ between runs of the same figure (a creation date) or between
#: library versions (the software string), left out so the same figure gives the same file
STABLE_METADATA = {"png": {"Software": None}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}
#: SVG element ids are random unless salted: a fixed salt makes them a function of the figure
SVG_HASH_SALT = "hybridstab"


def save_png(fig: Figure, path) -> pathlib.Path:
    """Render ``fig`` as a PNG at ``path`` atomically (a temporary file in the same folder, then a
    rename), so a reader never sees a partial image. Returns the path written."""
    return save_figure(fig, path, format="png")


def save_figure(fig: Figure, path, *, format: str | None = None) -> pathlib.Path:
    """Render ``fig`` at ``path`` atomically in ``format`` (default: from the suffix, one of
    :data:`FORMATS`; ValueError for another), without a time stamp or version string
    (:data:`STABLE_METADATA`): the same figure gives the same bytes."""
    path = pathlib.Path(path)
    fmt = format or path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise ValueError(f"{path}: cannot tell the figure format from the suffix {path.suffix!r}; "
                         f"expected one of {', '.join('.' + f for f in FORMATS)}")
    with atomic_path(path, suffix=f".{fmt}") as tmp, rc_context({"svg.hashsalt": SVG_HASH_SALT}):
        fig.savefig(tmp, format=fmt, dpi=DPI, bbox_inches="tight", pad_inches=0.15, metadata=STABLE_METADATA[fmt])
    return path
