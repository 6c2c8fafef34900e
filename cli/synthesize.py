"""``hybridstab synthesize``: the safety net of largest basin under an actuator limit."""

from __future__ import annotations

from pathlib import Path

import click

from .common import echo_json, json_option, set_option, user_errors


@click.command("synthesize")
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--u-max", "u_max", default=None, metavar="U[,U...]",
              help="actuator limit |control| <= U (default: the config's controller.u_max); a comma-separated "
                   "list runs one synthesis per limit and writes the limit curve")
@click.option("--pairs", type=click.IntRange(1, 20), default=3, show_default=True, help="symmetric barrier pairs")
@click.option("--budget", type=click.IntRange(5, None), default=200, show_default=True,
              help="candidate designs evaluated")
@click.option("--seed", type=click.IntRange(0, None), default=0, show_default=True, help="seed of the search")
@click.option("--points", type=click.IntRange(8, None), default=None,
              help="initial conditions judging each candidate (default: sample.n, else 1024)")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True)
@click.option("--robust", is_flag=True,
              help="judge designs over the plants of the config's uncertain: block (default: the nominal plant)")
@click.option("--search-linear", "search_linear", is_flag=True,
              help="search the linear law too: LQR with Q = diag(q), each q in [0.01, 10000], R = 1, on the config's "
                   "features (default: keep the config's linear law)")
@click.option("--force", is_flag=True, help="replace existing output files")
@set_option
@json_option
@user_errors
def synthesize_command(config, u_max, pairs, budget, seed, points, out_dir, robust, search_linear, force, overrides,
                       as_json):
    """Barrier levels, controls and hand-over radii maximizing CONFIG's captured fraction with |control| <= U.

    The paper's construction gives the first design (every pair's c/e 1.25 x the Table I bound);
    differential evolution then searches levels, controls and radii on one fixed set of Sobol
    points. Writes DIR/<name>_synth_barriers.yaml, DIR/<name>_synth.yaml (runs with `hybridstab
    run`), DIR/<name>_synth.json (every candidate) and DIR/<name>_synth.png. With several limits
    (--u-max 2,3,5) each limit's files carry _u<U> in their names, and DIR/<name>_limit_curve.json
    and .png hold the best verified fraction against U. With --robust every candidate is judged over
    the plants the config's uncertain: block draws (each point its own plant, the same for every
    candidate), with the gains and normal designed for the nominal plant. With --search-linear the
    search also chooses the linear law's LQR weights.
    """
    from hybridstab.config import load_experiment
    from hybridstab.synthesis import limit_curve, parse_limits, synthesize

    def progress(evaluations: int, best: float, prefix: str = "synthesize") -> None:
        if evaluations % 10 == 0 or evaluations == budget:
            click.echo(f"{prefix}: {evaluations} candidates evaluated, best captured fraction {best:.4f}", err=True)

    limits = None if u_max is None else parse_limits(u_max)
    loaded = load_experiment(config, overrides)
    out_dir.mkdir(parents=True, exist_ok=True)
    if limits is not None and len(limits) > 1:
        curve = limit_curve(loaded, out_dir, limits, pairs=pairs, budget=budget, seed=seed, points=points,
                            force=force, robust=robust, search_linear=search_linear,
                            progress=lambda u, k, best: progress(k, best, f"synthesize U={u:g}"))
        _echo_curve(curve, as_json)
        return
    report = synthesize(loaded, out_dir, u_max=None if limits is None else limits[0], pairs=pairs, budget=budget,
                        seed=seed, points=points, force=force, progress=progress, robust=robust,
                        search_linear=search_linear)
    s = report.summary
    if as_json:
        echo_json({k: v for k, v in s.items() if k != "candidates"} | {"files": {k: str(p) for k, p in
                                                                                report.files.items()}})
        return
    best, fresh, ver = s["best"], s["best"]["fresh"], s["best"]["verify"]
    click.echo(f"{loaded.experiment.name}: |control| <= {s['u_max']:g}, {s['pairs']} pairs, {s['evaluations']} "
               f"candidates on {s['points']} points ({s['evaluations_per_second']:.2f} per second)"
               + (", each with its own plant drawn from uncertain:" if s["robust"] else ""))
    click.echo(f"  constructed design: captured {s['first']['fraction']:.4f}")
    click.echo(f"  best design: captured {best['fraction']:.4f} on the search's points; on {fresh['n']} fresh points "
               f"{fresh['fraction']:.4f} (95% interval [{fresh['low']:.4f}, {fresh['high']:.4f}])")
    step = s["step_check"]
    click.echo(f"  step check (dt halved, the search's points): kept the candidate ranked {best['step_rank'] + 1} of "
               f"{len(step['checked'])} checked, {best['step_changed']} of {s['points']} outcomes changed "
               f"({'PASS' if step['passed'] else 'FAIL'}: at most {step['max_share']:.0%})")
    click.echo(f"  verify (dt halved, fresh points): {ver['flips']} of {ver['n']} outcomes changed "
               f"({'PASS' if ver['passed'] else 'FAIL'})")
    click.echo(f"  levels {best['levels']}")
    click.echo(f"  controls {best['barrier_controls']}")
    click.echo(f"  radii {best['enter_radius2']:.4g} / {best['exit_radius2']:.4g}")
    if best["lqr_q"] is not None:
        click.echo(f"  linear law: LQR with Q = diag({', '.join(f'{q:.4g}' for q in best['lqr_q'])}), R = 1")
    for path in report.files.values():
        click.echo(f"  wrote {path}")


def _echo_curve(curve, as_json: bool) -> None:
    """The limit curve as JSON, or as a table (one row per limit) and the files written."""
    s = curve.summary
    if as_json:
        echo_json(s | {"files": {k: str(p) for k, p in curve.files.items()}})
        return
    click.echo(f"limit curve: {s['pairs']} pairs, {s['budget']} candidates per limit on {s['points']} points")
    click.echo(f"  {'U':>8}  {'search':>7}  {'verified':>8}  {'95% interval':>17}  {'verify':>6}  evaluations")
    for r in s["curve"]:
        click.echo(f"  {r['u_max']:8g}  {r['search_fraction']:7.4f}  {r['fraction']:8.4f}  "
                   f"[{r['low']:.4f}, {r['high']:.4f}]  {'PASS' if r['verify_passed'] else 'FAIL':>6}  "
                   f"{r['evaluations']}")
    for r in s["curve"]:
        click.echo(f"  wrote U={r['u_max']:g}: {', '.join(r['files'].values())}")
    for path in curve.files.values():
        click.echo(f"  wrote {path}")
