"""The steps of a reproduction: each is one ``hybridstab`` command, run through the same library calls.

Every step knows its shell command (:meth:`command`) and computes its numbers with exactly the
library calls that command makes, on the same config and ``--set`` overrides, so the command
printed in REPRODUCTION.md regenerates the number printed beside it:

========================  ===========================================================================
step                      library calls (as the command)
========================  ===========================================================================
``hybridstab run``        ``load_experiment(config, overrides)`` -> ``ExperimentRun(...).run()``
                          (``DIR/<name>.h5`` and ``DIR/<name>.png``)
``hybridstab sweep``      ``run_sweep(config, vary, resolution=..)`` -> ``write_sweep``
``hybridstab trajectory`` ``record_trajectory`` -> ``write_trajectory`` and ``plot_trajectory``
``hybridstab phase``      ``phase_portrait_data`` -> ``plot_phase``
``hybridstab design``     ``design_from_experiment``
``hybridstab bound``      ``cycle_threshold`` per lambda
========================  ===========================================================================

Outputs are always overwritten (the printed commands carry ``--force``): a reproduction regenerates
everything.
"""

from __future__ import annotations

import math
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ...config import load_experiment

DEFAULT_OUT = Path("results")


def shell(args: Sequence[str]) -> str:
    """One shell command line, each argument quoted when it needs it."""
    return " ".join(shlex.quote(str(a)) for a in args)


def fmt_value(x: float) -> str:
    """A number as short text that YAML reads back as the same float (``0.0005``, never ``5e-4``,
    which PyYAML reads as a string); integers without a decimal point."""
    x = float(x)
    if x.is_integer():
        return str(int(x))
    return np.format_float_positional(x, trim="-")


@dataclass
class Context:
    """Where a reproduction reads configs and writes results, and its bookkeeping."""

    root: Path                         # repository root: configs/ lives here, commands run from here
    out: Path                          # results folder
    threads: int | None = None
    log: Callable[[str], None] = lambda _msg: None
    timings: list = field(default_factory=list)

    def config(self, rel: str) -> Path:
        return self.root / rel

    def out_args(self) -> list[str]:
        """``--out DIR`` unless DIR is the commands' default ``results``."""
        return [] if Path(self.out) == DEFAULT_OUT else ["--out", str(self.out)]

    def timed(self, label: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        value = fn()
        dt = time.perf_counter() - t0
        self.timings.append({"step": label, "seconds": dt})
        self.log(f"  {label}: {dt:.1f} s")
        return value


def set_args(overrides: Sequence[str]) -> list[str]:
    out: list[str] = []
    for o in overrides:
        out += ["--set", o]
    return out


# --------------------------------------------------------------------------------------------
# hybridstab run
# --------------------------------------------------------------------------------------------

def run_command(ctx: Context, config: str, overrides: Sequence[str]) -> str:
    return shell(["hybridstab", "run", config, *set_args(overrides), *ctx.out_args(), "--force"])


def run_basin(ctx: Context, config: str, overrides: Sequence[str] = (), *, plot: bool = True) -> dict:
    """``hybridstab run CONFIG --set ... --force``: survey, ``DIR/<name>.h5`` and ``.png``, through
    the command's own workflow (:class:`~hybridstab.workflows.run.ExperimentRun`, in this process).

    Returns the survey summary with ``command``, ``output``, ``figure``, ``config``, ``overrides``
    and, under ``_result`` (dropped from the JSON), the :class:`~hybridstab.result.SurveyResult`.
    """
    from ...config import ExecutionOptions
    from ..run import ExperimentRun

    loaded = load_experiment(ctx.config(config), list(overrides))
    run = ExperimentRun(loaded, Path(ctx.out), execution=ExecutionOptions(), force=True, plot=plot,
                        threads=ctx.threads)
    report = ctx.timed(f"run {loaded.experiment.name}", run.run)
    result = report.file_run.result
    exp = loaded.experiment
    return result.summary() | {
        "command": run_command(ctx, config, overrides), "config": config, "overrides": list(overrides),
        "output": str(run.output), "figure": None if report.figure is None else str(report.figure),
        "dt": exp.integrator.dt, "t_max": exp.integrator.t_max, "_result": result, "_loaded": loaded,
    }


def grid_overrides(ctx: Context, config: str, n: int | None, base: Sequence[str] = ()) -> list[str]:
    """``grid.axes.<axis>.n=n`` for every axis whose config value differs from ``n`` (None: none)."""
    if n is None:
        return []
    axes = load_experiment(ctx.config(config), list(base)).experiment.grid.axes
    return [f"grid.axes.{a}.n={int(n)}" for a, spec in axes.items() if spec.n != int(n)]


def named_run(ctx: Context, config: str, overrides: Sequence[str], n: int | None, suffix: str = "",
              *, plot: bool = True) -> dict:
    """A survey at ``n`` points per axis (None: the config's grid) with output name
    ``<config name>[_<suffix>][_<n>]`` (the ``_<n>`` only when the grid is not the config's)."""
    overrides = list(overrides)
    grid = grid_overrides(ctx, config, n, overrides)
    base = load_experiment(ctx.config(config), overrides).experiment.name
    name = base + (f"_{suffix}" if suffix else "") + (f"_{n}" if grid else "")
    extra = grid + ([f"name={name}"] if name != base else [])
    return run_basin(ctx, config, overrides + extra, plot=plot)


# --------------------------------------------------------------------------------------------
# hybridstab sweep
# --------------------------------------------------------------------------------------------

def vary_text(key: str, values: Sequence[Any]) -> str:
    from ...arguments import override_text

    return key + "=" + ",".join(override_text(key, v).partition("=")[2] for v in values)


def sweep_command(ctx: Context, config: str, vary: Sequence[str], resolution: int, out: Path,
                  save_results: bool) -> str:
    args = ["hybridstab", "sweep", config, "--resolution", str(resolution)]
    for v in vary:
        args += ["--vary", v]
    if Path(out) != DEFAULT_OUT:
        args += ["--out", str(out)]
    if save_results:
        args.append("--save-results")
    return shell(args)


def run_sweep_step(ctx: Context, config: str, vary: Sequence[str], resolution: int, *, out: Path | None = None,
                   save_results: bool = False) -> dict:
    """``hybridstab sweep CONFIG --resolution N --vary ...``: the sweep table, CSV / JSON / heat map."""
    from ..sweep import run_sweep, write_sweep

    out = Path(ctx.out) if out is None else Path(out)
    from ..sweep import parse_vary

    label = f"sweep {Path(config).stem} ({' x '.join(str(len(parse_vary(v)[1])) for v in vary)})"
    sweep = ctx.timed(label,
                      lambda: run_sweep(ctx.config(config), list(vary), resolution=resolution, threads=ctx.threads,
                                        save_dir=out if save_results else None))
    paths = write_sweep(sweep, out)
    doc = sweep.to_json()
    doc["config"] = config
    return doc | {"command": sweep_command(ctx, config, vary, resolution, out, save_results),
                  "csv": str(paths["csv"]), "json": str(paths["json"]),
                  "figure": None if paths["figure"] is None else str(paths["figure"])}


# --------------------------------------------------------------------------------------------
# hybridstab trajectory / phase / design / bound
# --------------------------------------------------------------------------------------------

def x0_text(x0: Sequence[float]) -> str:
    return ",".join(f"{float(v):g}" for v in x0)


def run_trajectory_step(ctx: Context, config: str, x0: Sequence[float], overrides: Sequence[str] = (), *,
                        plot: bool = True) -> dict:
    """``hybridstab trajectory CONFIG --x0 ... --force``: ``DIR/<name>_trajectory.h5`` and ``.png``
    (``plot=False``: ``--no-plot``, no figure)."""
    from ...plots.trajectory import plot_trajectory
    from ...arguments import parse_x0
    from ...io.trajectories import write_trajectory
    from ...trajectory import record_trajectory

    loaded = load_experiment(ctx.config(config), list(overrides))
    exp = loaded.experiment
    x0v = parse_x0(x0_text(x0), exp.plant_model.state_names)
    h5 = Path(ctx.out) / f"{exp.name}_trajectory.h5"
    png = h5.with_suffix(".png") if plot else None
    rec = ctx.timed(f"trajectory {exp.name}", lambda: record_trajectory(loaded, x0v))
    write_trajectory(h5, rec, force=True)
    if png is not None:
        plot_trajectory(png, rec)
    args = ["hybridstab", "trajectory", config, "--x0", x0_text(x0), *set_args(overrides)]
    if Path(ctx.out) != DEFAULT_OUT:
        args += ["--h5", str(h5)]
    if not plot:
        args.append("--no-plot")
    args.append("--force")
    return rec.summary(max_runs=0) | {"command": shell(args), "output": str(h5),
                                      "figure": None if png is None else str(png),
                                      "config": config, "t_max": exp.integrator.t_max, "_record": rec}


def run_phase_step(ctx: Context, config: str, overrides: Sequence[str] = ()) -> dict:
    """``hybridstab phase CONFIG --force``: the normal-form portrait ``DIR/<name>_phase.png`` and its numbers."""
    from ..normal_form_study import normal_form_pair, phase_portrait_data
    from ...plots.phase import plot_phase

    loaded = load_experiment(ctx.config(config), list(overrides))
    exp = loaded.experiment
    normal_form_pair(exp)
    png = Path(ctx.out) / f"{exp.name}_phase.png"
    pp = ctx.timed(f"phase {exp.name}", lambda: phase_portrait_data(exp))
    plot_phase(png, pp)
    args = ["hybridstab", "phase", config, *set_args(overrides)]
    if Path(ctx.out) != DEFAULT_OUT:
        args += ["--out", str(png)]
    args.append("--force")
    return pp.summary() | {"command": shell(args), "figure": str(png), "config": config,
                           "config_sha256": loaded.sha256}


def design_command(config: str, overrides: Sequence[str] = ()) -> str:
    return shell(["hybridstab", "design", config, *set_args(overrides)])


def run_design_step(ctx: Context, config: str, overrides: Sequence[str] = ()) -> dict:
    """``hybridstab design CONFIG``: linearization, gains, switching normal, barrier pairs' c/e."""
    from ..design import design_from_experiment

    loaded = load_experiment(ctx.config(config), list(overrides))
    report = design_from_experiment(loaded.experiment)
    return report | {"command": design_command(config, overrides), "config": config,
                     "overrides": list(overrides)}


def run_bound_step(lambdas: Sequence[float]) -> dict:
    """``hybridstab bound LAMBDA...``: Table I bound and the actual threshold per lambda."""
    from ...design import cycle_threshold

    rows = []
    for lam in lambdas:
        ct = cycle_threshold(float(lam))
        rows.append({"lambda": float(lam), "bound": ct.bound, "threshold": ct.threshold,
                     "threshold_origin": ct.threshold_origin, "threshold_edge_point": ct.threshold_edge_point,
                     "multiplier_at_bound": ct.multiplier, "period_at_bound": ct.period})
    return {"rows": rows, "command": shell(["hybridstab", "bound", *[f"{float(v):g}" for v in lambdas]])}


def finite(x) -> float | None:
    """``float(x)``, or None when it is not finite (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None
