"""``hybridstab check``: the CI regression of basin sizes against ``results/baselines.yaml``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .common import EXIT_FAILED, echo_json, execution_options, json_option, output_folder, user_errors


@click.command("check")
@click.argument("configs", nargs=-1, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--baselines", "baselines_file", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("results/baselines.yaml"), show_default=True, help="The baselines file.")
@click.option("--update", is_flag=True,
              help="Recompute and rewrite the stored counts (of CONFIG..., or of every entry); adds "
                   "entries for configs not in the file yet.")
@click.option("--resolution", type=int, default=None,
              help="With --update: points per grid axis of entries added now (default 21), or the number "
                   "of points of a sampled config (default its own n).")
@click.option("--threads", type=int, default=None, help="Worker threads (default: all cores).")
@click.option("--junit", "junit_file", type=click.Path(path_type=Path), default=None, metavar="FILE",
              help="Also write a JUnit XML report to FILE (one test case per entry; a drift is a failure "
                   "naming the measured and expected counts), whether the check passes or fails.")
@click.option("--figures", "figures_dir", type=click.Path(path_type=Path), default=None, metavar="DIR",
              help="Write the basin figure of each failing entry to DIR/<name>.png (for CI artifacts; a "
                   "figure of that name is replaced).")
@json_option
@execution_options
@user_errors
def check_command(configs, baselines_file, update, resolution, threads, junit_file, figures_dir, as_json,
                  scheduler, cluster):
    """Recompute basin sizes and compare them with the stored baselines.

    Checks every entry of the baselines file, or those of CONFIG... . Exit 0 when every count is
    within its tolerance, 1 when one drifts (naming the config, the outcome and by how much),
    2 on bad input. --update rewrites the counts instead (deliberately; review the diff).
    --junit FILE and --figures DIR leave a report and the failing entries' figures for CI.
    """
    from hybridstab.execution.cluster import open_backend
    from hybridstab.config import execution_for
    from hybridstab.workflows.baselines import load_baselines, measure_all, select
    from hybridstab.workflows.baselines import update as write_update
    from hybridstab.config import ConfigError
    from hybridstab.io.atomic import refuse_unreplaceable
    from hybridstab.execution.backends import set_threads
    from hybridstab.surveys import SurveyInterrupted
    from hybridstab.workflows.check_reports import comparison_text, size_change_text, write_failure_figures, write_junit

    from .signals import graceful_stop

    if resolution is not None and not update:
        raise ConfigError("--resolution: only used with --update (for entries added to the baselines file).")
    if resolution is not None and resolution < 2:
        raise ConfigError(f"--resolution: expected an integer >= 2, got {resolution}.")
    for option, value in (("--junit", junit_file), ("--figures", figures_dir)):
        if value is not None and update:
            raise ConfigError(f"{option}: only used without --update (it reports a check against the baselines).")
    if junit_file is not None:
        refuse_unreplaceable(junit_file)
        output_folder(junit_file.parent, "--junit")
    if figures_dir is not None:
        output_folder(figures_dir, "--figures")
    execution = execution_for(None, scheduler, cluster)
    if not execution.distributed:
        set_threads(threads)
    baselines = load_baselines(baselines_file, missing_ok=update and bool(configs))
    entries = select(baselines, configs, add_missing=update,
                     resolution=resolution)
    if not entries:
        raise ConfigError(f"{baselines_file}: no baselines to check (the file lists none).")
    measured = []
    with graceful_stop() as stop:
        try:
            with open_backend(execution, threads) as backend:
                for m in measure_all(entries, baselines.tolerance, threads=threads, backend=backend,
                                     should_stop=stop.requested):
                    measured.append(m)
                    if not as_json:
                        _print_entry(m, update)
        except (SurveyInterrupted, KeyboardInterrupt):
            signame = stop.name if stop.requested() else "SIGINT (twice)"
            click.echo(f"interrupted by {signame} after {len(measured)} of {len(entries)} config(s); "
                       f"{baselines_file} is unchanged", err=True)
            sys.exit(stop.exit_code)
    drifts = [(m, c) for m in measured for c in m.comparisons if not c.ok]
    size_changes = [m for m in measured if m.entry.n_points is not None and m.entry.n_points != m.n_points]
    doc = {"baselines": str(baselines_file), "updated": update,
           "ok": update or (not drifts and not size_changes),
           "entries": [{"config": m.entry.config, "name": m.name, "n_points": m.n_points, "expected_n_points": m.entry.n_points,
                        "counts": m.counts, "expected": m.entry.counts, "ok": m.ok,
                        "wall_seconds": m.wall_seconds,
                        "comparisons": [{"outcome": c.outcome, "expected": c.expected, "got": c.got,
                                         "delta": c.delta, "allowed": c.allowed, "ok": c.ok}
                                        for c in m.comparisons]} for m in measured]}
    if update:
        path = write_update(baselines, measured)
        if as_json:
            echo_json(doc | {"written": str(path)})
        else:
            click.echo(f"updated {len(measured)} baseline(s) in {path}")
        return
    figures = write_failure_figures(figures_dir, measured) if figures_dir is not None else {}
    if junit_file is not None:
        write_junit(junit_file, measured, str(baselines_file), figures)
    for i, path in figures.items():
        doc["entries"][i]["figure"] = str(path)
    if junit_file is not None:
        doc["junit"] = str(junit_file)
    if as_json:
        echo_json(doc)
    else:
        n_comp = sum(len(m.comparisons) for m in measured)
        if not drifts and not size_changes:
            click.echo(f"ok: {len(measured)} config(s), {n_comp} counts within tolerance ({baselines_file})")
        else:
            for m in size_changes:
                click.echo(f"DRIFT {m.label}: {size_change_text(m)}")
            for m, c in drifts:
                click.echo(f"DRIFT {m.label}: {comparison_text(c)}")
            click.echo(f"FAILED: {len(drifts) + len(size_changes)} drift(s) in "
                       f"{len({id(m) for m, _ in drifts} | {id(m) for m in size_changes})} config(s); if the "
                       f"change is intended, rerun with --update and commit the new {baselines_file}")
        for path in figures.values():
            click.echo(f"figure of a failing entry: {path}")
        if junit_file is not None:
            click.echo(f"JUnit report: {junit_file}")
    if drifts or size_changes:
        sys.exit(EXIT_FAILED)


def _print_entry(m, update: bool) -> None:
    e = m.entry
    shape = " x ".join(map(str, m.shape))
    sha_note = ""
    if e.config_sha256 and e.config_sha256 != m.config_sha256:
        sha_note = " (config changed since the baseline was written)"
    click.echo(f"{m.label}: {shape} = {m.n_points} points, {m.wall_seconds:.2f} s{sha_note}")
    if not m.comparisons:
        click.echo("  new baseline: " + ", ".join(f"{k} {v}" for k, v in m.counts.items()))
        return
    for c in m.comparisons:
        status = "ok   " if c.ok else ("was  " if update else "DRIFT")
        click.echo(f"  {status} {c.outcome:<9} {c.got:>7d}  expected {c.expected:>7d}  "
                   f"({c.delta:+d}, allowed ±{c.allowed:.1f})")
