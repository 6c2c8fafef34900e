"""The committed small copies of the reproduction's figures (``docs/figures/``): scaled-down PNGs that
are the same bytes for the same figure. The figures themselves are drawn by
:mod:`hybridstab.plots.reproduction` and the other plot modules.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence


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
