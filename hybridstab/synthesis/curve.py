"""The limit curve: one synthesis per actuator limit U, and the best verified captured fraction
(re-measured on fresh points, with its interval) against U, the trade-off that sizes an
actuator (docs/synthesis.md).

Each limit's designs are written as a synthesis under that one limit writes them, with the tag
``_u<U>`` in their names (``<name>_synth_u5.yaml``, ...); the curve itself goes to
``<name>_limit_curve.json`` and ``<name>_limit_curve.png``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ..config import ConfigError, LoadedConfig, excerpt
from ..io.atomic import atomic_write_text, refuse_existing
from .report import actuator_limit, check_budget, check_robust, synthesis_files, synthesize


@dataclass(frozen=True)
class LimitCurve:
    """What a limit curve wrote (``files``: the curve's json and figure) and found (``summary``:
    the json's content, one row per limit in ``summary["curve"]``)."""

    files: dict[str, Path]
    summary: dict


def parse_limits(text: str) -> list[float]:
    """The limits of ``--u-max``: one number or a comma-separated list (``2,3,5,8``), each finite
    and > 0, none repeated; ConfigError naming --u-max otherwise."""
    values = []
    for part in text.split(","):
        try:
            u = float(part)
        except ValueError:
            raise ConfigError(f"--u-max: expected a number or a comma-separated list of numbers (2,3,5), got "
                              f"{excerpt(text)}.") from None
        if not (math.isfinite(u) and u > 0):
            raise ConfigError(f"--u-max: expected finite limits > 0, got {excerpt(part.strip())}.")
        if u in values:
            raise ConfigError(f"--u-max: the limit {u:g} is given twice; expected distinct limits.")
        values.append(u)
    return values


def limit_tag(u: float) -> str:
    """The tag of limit ``u`` in its synthesis's file names: ``_u5``, ``_u2.5``."""
    return f"_u{u:g}"


def curve_files(exp, out_dir: str | Path) -> dict[str, Path]:
    out = Path(out_dir)
    return {"json": out / f"{exp.name}_limit_curve.json", "figure": out / f"{exp.name}_limit_curve.png"}


def limit_curve(loaded: LoadedConfig, out_dir: str | Path, limits: Sequence[float], *, pairs: int = 3,
                budget: int = 200, seed: int = 0, points: int | None = None, force: bool = False,
                progress: Callable[[float, int, float], None] | None = None, robust: bool = False,
                search_linear: bool = False) -> LimitCurve:
    """One :func:`~hybridstab.synthesis.synthesize` per limit in ``limits`` (increasing order,
    the same points, budget and seed for each), every output name refused up front when it
    exists (without ``force``), then the curve's json and figure. ``progress(u, evaluations,
    best)`` reports each search; ``robust`` and ``search_linear`` as for ``synthesize``."""
    exp = loaded.experiment
    limits = sorted(actuator_limit(exp, u) for u in limits)
    if not limits:
        raise ConfigError("--u-max: expected at least one limit.")
    check_budget(budget)
    check_robust(exp, robust)
    files = curve_files(exp, out_dir)
    for path in [*files.values(), *(p for u in limits for p in synthesis_files(exp, out_dir, limit_tag(u)).values())]:
        refuse_existing(path, force=force)
    rows = []
    for u in limits:
        report = synthesize(loaded, out_dir, u_max=u, pairs=pairs, budget=budget, seed=seed, points=points,
                            force=force, tag=limit_tag(u), robust=robust, search_linear=search_linear,
                            progress=None if progress is None else (lambda k, best, u=u: progress(u, k, best)))
        rows.append(_row(u, report))
    s = report.summary
    summary = {"config": str(loaded.path), "pairs": pairs, "budget": budget, "seed": seed, "robust": robust,
               "search_linear": search_linear,
               "points": s["points"],
               "region": s["region"], "normal_form": s["normal_form"],
               "step_check": {k: s["step_check"][k] for k in ("rule", "dt_factor", "max_share", "top")}, "curve": rows}
    atomic_write_text(files["json"], json.dumps(summary, indent=1) + "\n")
    from ..plots.output import save_png
    from ..plots.synthesis import limit_curve_figure

    save_png(limit_curve_figure(rows, exp.plant_model.control_names[0]), files["figure"])
    return LimitCurve(files=files, summary=summary)


def _row(u: float, report) -> dict:
    s = report.summary
    best, fresh, ver = s["best"], s["best"]["fresh"], s["best"]["verify"]
    return {"u_max": u, "search_fraction": best["fraction"], "fraction": fresh["fraction"], "low": fresh["low"],
            "high": fresh["high"], "n": fresh["n"], "method": fresh["method"], "verify_flips": ver["flips"],
            "verify_n": ver["n"], "verify_passed": ver["passed"], "step_rank": best["step_rank"],
            "step_changed": best["step_changed"], "step_passed": s["step_check"]["passed"],
            "evaluations": s["evaluations"],
            "search_seconds": s["search_seconds"], "first_fraction": s["first"]["fraction"],
            "levels": best["levels"], "barrier_controls": best["barrier_controls"],
            "enter_radius2": best["enter_radius2"], "exit_radius2": best["exit_radius2"], "lqr_q": best["lqr_q"],
            "files": {k: p.name for k, p in report.files.items()}}
