"""Writing a figure: the one place figures become files (PNG), atomically."""

from __future__ import annotations

import pathlib

from matplotlib.figure import Figure

from ..io.atomic import atomic_path

DPI = 150


def save_png(fig: Figure, path) -> pathlib.Path:
    """Render ``fig`` as a PNG at ``path`` atomically (a temporary file in the same folder, then a
    rename), so a reader never sees a partial image. Returns the path written."""
    path = pathlib.Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, bbox_inches="tight", pad_inches=0.15)
    return path
