"""``hybridstab trajectory`` (one trajectory, Fig. 4) and ``hybridstab phase`` (normal form, Fig. 1)."""

from __future__ import annotations

import math
from pathlib import Path

import click

from .common import checked_figure_path, echo_json, json_option, set_option, user_errors

_MAX_RUNS_SHOWN = 20


def _fmt_time(v) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:g}"


def _refuse_existing(paths, force: bool) -> None:
    from hybridstab.io.atomic import refuse_existing

    for p in paths:
        if p is not None:
            refuse_existing(p, force=force)


@click.command("trajectory")
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--x0", "x0_text", required=True, metavar="X1,X2,...",
              help="Initial state: one comma-separated number per state coordinate (e.g. 2.5,3.6,0,0).")
@set_option
@click.option("--out", "-o", "png", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Figure path, .png, .svg or .pdf [default: the HDF5 path with suffix .png].")
@click.option("--h5", "h5", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="HDF5 path [default: results/<name>_trajectory.h5].")
@click.option("--t-max", "t_max", type=float, default=None, help="Horizon (overrides integrator.t_max).")
@click.option("--force", is_flag=True, help="Overwrite existing output files.")
@click.option("--no-plot", is_flag=True, help="Skip the figure.")
@json_option
@user_errors
def trajectory_command(config, x0_text, overrides, png, h5, t_max, force, no_plot, as_json):
    """Integrate one trajectory of CONFIG from --x0, store it (HDF5) and draw it (like the paper's Fig. 4)."""
    from hybridstab.config import load_experiment
    from hybridstab.arguments import parse_x0
    from hybridstab.io.trajectories import write_trajectory
    from hybridstab.trajectory import record_trajectory

    if t_max is not None and not (math.isfinite(t_max) and t_max > 0):
        from hybridstab.config import ConfigError

        raise ConfigError(f"--t-max: expected a finite horizon > 0 (the plant's time units), got {t_max!r}.")
    overrides = list(overrides) + ([f"integrator.t_max={t_max!r}"] if t_max is not None else [])
    loaded = load_experiment(config, overrides)
    exp = loaded.experiment
    x0 = parse_x0(x0_text, exp.plant_model.state_names)
    h5 = h5 if h5 is not None else Path("results") / f"{exp.name}_trajectory.h5"
    png = None if no_plot else (checked_figure_path(png) if png is not None else h5.with_suffix(".png"))
    _refuse_existing([h5, png], force)
    rec = record_trajectory(loaded, x0)
    write_trajectory(h5, rec, force=force)
    if png is not None:
        from hybridstab.plots.trajectory import plot_trajectory

        plot_trajectory(png, rec)
    summary = rec.summary(max_runs=_MAX_RUNS_SHOWN) | {"output": str(h5), "figure": None if png is None else str(png)}
    if as_json:
        echo_json(summary)
        return
    x0s = ", ".join(f"{n} = {v:g}" for n, v in zip(rec.state_names, rec.x0))
    click.echo(f"{rec.name}: trajectory from {x0s}")
    by = f" by {rec.captured_by}" if rec.captured_by and rec.captured_by != "target" else ""
    click.echo(f"  outcome        {rec.outcome_name}" + (f"{by} at t = {rec.t_capture:g}" if rec.outcome_name == "captured"
                                                        else f" (t = {rec.t[-1]:g})"))
    click.echo(f"  capture time   {_fmt_time(summary['t_capture'])}")
    click.echo(f"  switches       {rec.switches} ({len(rec.runs)} mode runs)")
    click.echo(f"  final distance {rec.final_distance:.6g} (closest {summary['min_distance']:.6g})"
               if summary["min_distance"] is not None else f"  final distance {rec.final_distance}")
    shown = summary["mode_runs"]
    more = len(rec.runs) - len(shown)
    click.echo("  mode sequence" + (f" (first {len(shown)} of {len(rec.runs)} runs)" if more > 0 else "") + ":")
    for r in shown:
        click.echo(f"    t = {r['start_time']:>9.3f}  for {r['duration']:>9.3f}  {r['label']}")
    click.echo(f"wrote {h5}" + ("" if png is None else f" and {png}"))


@click.command("phase")
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@set_option
@click.option("--out", "-o", "png", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Figure path, .png, .svg or .pdf [default: results/<name>_phase.png].")
@click.option("--force", is_flag=True, help="Overwrite an existing figure.")
@json_option
@user_errors
def phase_command(config, overrides, png, force, as_json):
    """Phase portrait of the §II normal form with one symmetric barrier pair (like the paper's Fig. 1).

    CONFIG must use plant normal_form with one symmetric barrier pair and no linear patch. Draws the
    barriers, sample trajectories, the limit cycle (from the design library, checked by simulation),
    the equilibria and the trapping region R of Corollary 2.1. Below the threshold c/e there is no
    cycle: the command says so, draws the portrait without it, and exits 0.
    """
    from hybridstab.config import load_experiment
    from hybridstab.workflows.normal_form_study import normal_form_pair, phase_portrait_data
    from hybridstab.plots.phase import phase_caption, plot_phase

    loaded = load_experiment(config, overrides)
    exp = loaded.experiment
    normal_form_pair(exp)  # validate before any work
    png = checked_figure_path(png) if png is not None else Path("results") / f"{exp.name}_phase.png"
    _refuse_existing([png], force)
    pp = phase_portrait_data(exp)
    plot_phase(png, pp)
    summary = pp.summary() | {"figure": str(png), "config_sha256": loaded.sha256, "caption": phase_caption(pp)}
    if as_json:
        echo_json(summary)
        return
    p = pp.pair
    click.echo(f"{p.name}: normal form lambda1 = {p.lambda1:g}, lambda2 = {p.lambda2:g} (lambda = {p.lam:g}), "
               f"e = {p.e:g}, c = {p.c:g}")
    click.echo(f"  c/e = {p.c_over_e:.4f}; Table I bound {pp.bound:.4f} (sufficient), threshold {pp.threshold:.4f} "
               "(least c/e with an attracting cycle)")
    if not pp.cycle_exists:
        click.echo(f"  no attracting barrier cycle: c/e = {p.c_over_e:.4f} is below the threshold "
                   f"{pp.threshold:.4f}; every orbit through the barriers escapes. Drawn without a cycle.")
    else:
        lib = summary["library"]
        click.echo(f"  cycle (library):    enters L+ at ({lib['fixed_point'][0]:.8f}, {lib['fixed_point'][1]:.8f}), "
                   f"period {lib['period']:.8f}, multiplier {lib['multiplier']:.8f}")
        sim = summary["simulation"]
        if sim is not None and sim["fixed_point"] is not None:
            click.echo(f"  cycle (simulation): enters L+ at ({sim['fixed_point'][0]:.8f}, {sim['fixed_point'][1]:.8f}), "
                       f"period {sim['period']:.8f}, multiplier {sim['multiplier']:.8f}")
            lim = [v for v in sim["iterate_limits_u"] if v is not None]
            click.echo(f"  uniqueness: P(u) - u changes sign {sim['sign_changes_of_P_minus_u']}x on "
                       f"u in [{sim['segment_u'][0]:.4f}, {sim['segment_u'][1]:.4f}], slope of P in "
                       f"[{sim['slope_range'][0]:.4f}, {sim['slope_range'][1]:.4f}]; {len(lim)} of "
                       f"{len(sim['iterate_limits_u'])} iterated starts converge, limits spread "
                       f"{(max(lim) - min(lim)) if lim else float('nan'):.2e}")
    reg = summary["trapping_region"]
    click.echo("  trapping region R (Cor. 2.1): " + ("trapping" if reg["trapping"] else
                                                   "exists, NOT trapping" if reg["exists"] else "does not exist"))
    rc = reg["check"]
    if rc is not None:
        click.echo(f"  R by simulation (t <= {rc['horizon']:g}): {rc['n_tube']} starts in the flow tubes of s+/s- stay "
                   f"in R (worst {rc['tube_worst_steps']:.2f} steps outside); {rc['any_leaving']} of {rc['n_any']} "
                   f"uniform starts in R (initial_patch: {rc['rule']}) leave it by up to "
                   f"{rc['any_worst_distance']:.3f} before their first switch; "
                   + ("all end on the cycle" if rc["any_all_bounded"] else "NOT all end on the cycle"))
    click.echo(f"wrote {png}")
