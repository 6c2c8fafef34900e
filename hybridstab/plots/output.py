"""Writing a figure: the one place figures become files (PNG), atomically."""

from __future__ import annotations

import functools
import pathlib

from matplotlib import rc_context
from matplotlib.cbook import is_math_text
from matplotlib.figure import Figure
from matplotlib.mathtext import MathTextParser
from matplotlib.text import Text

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
    draw_unparsable_math_verbatim(fig)
    with atomic_path(path, suffix=f".{fmt}") as tmp, rc_context({"svg.hashsalt": SVG_HASH_SALT}):
        fig.savefig(tmp, format=fmt, dpi=DPI, bbox_inches="tight", pad_inches=0.15, metadata=STABLE_METADATA[fmt])
    return path


def draw_unparsable_math_verbatim(fig: Figure) -> list[str]:
    """Mark every text of ``fig`` that matplotlib would read as mathtext (a line with an even
    number of unescaped ``$``) but cannot parse, e.g. a unit ``$x^$`` from a config, to be drawn
    as the plain characters it holds, so a label never keeps a figure from being drawn. Returns
    the texts so marked."""
    verbatim = []
    for text in fig.findobj(Text):
        s = text.get_text()
        if text.get_usetex() or not text.get_parse_math() or all(_parses_as_math(line) for line in s.split("\n")):
            continue
        text.set_parse_math(False)
        verbatim.append(s)
    return verbatim


@functools.lru_cache(maxsize=256)
def _parses_as_math(line: str) -> bool:
    """Whether matplotlib can draw ``line``: plain text, or mathtext its parser accepts."""
    if not is_math_text(line):
        return True
    try:
        MathTextParser("path").parse(line, dpi=72)
    except ValueError:
        return False
    return True
