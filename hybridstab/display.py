"""Short views of configs and results for a Python prompt or a notebook: a one-line ``repr`` and
an HTML table (``_repr_html_``), of bounded length whatever the size of the config or the result
(the config itself is never shown; ``.yaml_text`` / ``.config_yaml`` hold it)."""

from __future__ import annotations

import html
import math
from typing import Iterable

from .excerpts import excerpt

#: the longest text of one field (a name, a plant, the axes) in a repr or a table
FIELD_LIMIT = 60
#: the most targets a table lists one by one
TARGETS_LISTED = 8


def clip(text: str, limit: int = FIELD_LIMIT) -> str:
    """``text`` in at most ``limit`` characters on one line (:func:`hybridstab.excerpts.excerpt`,
    without its quotes)."""
    shown = excerpt(str(text), limit + 2)
    return shown[1:-1] if shown.endswith(("'", '"')) else shown[1:]


def stored_plant(config_yaml: str) -> dict:
    """The ``plant`` mapping of a resolved config's text ({} when it has none or is not YAML)."""
    import yaml

    try:
        plant = (yaml.safe_load(config_yaml) or {}).get("plant")
    except (yaml.YAMLError, AttributeError):
        return {}
    return plant if isinstance(plant, dict) else {}


def plant_label(config_yaml: str) -> str:
    """What the plant of a resolved config is called: its ``name``, its ``model``, or the Python
    file it comes from (``"?"`` when the text has no plant)."""
    plant = stored_plant(config_yaml)
    label = plant.get("name") or plant.get("model") or (f"python {plant['python']}" if plant.get("python") else "?")
    return clip(label)


def grid_text(names: Iterable[str], shape: Iterable[int]) -> str:
    """``"grid q1 x q2 = 41 x 41"``."""
    return clip(f"grid {' x '.join(names)} = {' x '.join(str(n) for n in shape)}")


def sample_text(method: str, names: Iterable[str]) -> str:
    """``"sobol sample of q1, q2"``."""
    return clip(f"{method} sample of {', '.join(names)}")


def one_line(kind: str, fields: dict[str, str]) -> str:
    """``<kind key=value key=value ...>``."""
    return f"<{kind} " + " ".join(f"{k}={v}" for k, v in fields.items()) + ">"


def html_table(kind: str, rows: Iterable[tuple[str, str]]) -> str:
    """An HTML table headed ``kind`` with one (label, value) row each, every text escaped."""
    body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td style='text-align:left'>"
                   f"{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<table><caption style='text-align:left'><b>{html.escape(kind)}</b></caption>{body}</table>"


def percent(count: int, total: int) -> str:
    """``"120 (12.5%)"``."""
    return f"{count} ({100.0 * count / total:.1f}%)" if total else str(count)


def interval(fraction) -> str:
    """``"0.412 [0.398, 0.427]"`` for a :class:`~hybridstab.sampling.Fraction`."""
    return f"{fraction.fraction:.3g} [{fraction.low:.3g}, {fraction.high:.3g}]"



def config_fields(loaded) -> dict[str, str]:
    """The short view of a :class:`~hybridstab.config.LoadedConfig`: name, plant, points (grid
    or sample), where it came from and its hash."""
    exp = loaded.experiment
    if exp.sampled:
        spec = exp.sample
        points = f"{spec.n} ({sample_text(spec.method, spec.region)}"
        points += f", in rounds to a half-width {spec.precision:g})" if spec.precision is not None else ")"
    else:
        sizes = [a.n for a in exp.grid.axes.values()]
        points = f"{math.prod(sizes)} ({grid_text(exp.grid.axes, sizes)}"
        points += f", refined in {exp.grid.refine.levels} levels)" if exp.grid.refine is not None else ")"
    return {"name": clip(exp.name), "plant": plant_label(loaded.yaml_text), "points": points,
            "path": clip(str(loaded.path)), "sha256": loaded.sha256[:16]}
