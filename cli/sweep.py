"""``hybridstab sweep``: captured fraction over the cartesian product of config overrides."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .common import (Progress, echo_json, execution_options, json_option, output_folder, quiet_option, set_option,
                     user_errors)
from .signals import EXIT_SIGINT


def format_sweep_table(sweep) -> str:
    from hybridstab.outcomes import OUTCOME_NAMES
    from hybridstab.workflows.sweep import value_label

    sampled = any(r.captured is not None for r in sweep.rows)
    head = ["#", *sweep.keys, "points", "captured frac", *(["interval"] if sampled else []), *OUTCOME_NAMES, "wall s"]

    def interval(r):
        if not sampled:
            return []
        return ["-" if r.captured is None else f"[{r.captured['low']:.4f}, {r.captured['high']:.4f}]"]

    table = [[str(r.index), *[value_label(r.values[k]) for k in sweep.keys], str(r.n_points),
              f"{r.captured_fraction:.4f}", *interval(r), *[str(r.counts[k]) for k in OUTCOME_NAMES],
              f"{r.wall_seconds:.2f}"]
             for r in sweep.rows]
    widths = [max(len(h), *(len(t[i]) for t in table)) for i, h in enumerate(head)]
    left = set(range(1, 1 + len(sweep.keys)))

    def line(cells):
        return "  ".join(c.ljust(w) if i in left else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(head), line(["-" * w for w in widths]), *map(line, table)])


@click.command("sweep")
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--vary", "vary", multiple=True, required=True, metavar="KEY=V1,V2,...",
              help="Values of one config key (dotted path; a YAML list without its brackets); repeatable, "
                   "the combinations are the cartesian product.")
@click.option("--resolution", type=int, default=None,
              help="Points per grid axis for every combination (default: the config's grid); for a "
                   "sampled config, the number of points (sample.n).")
@click.option("--out", "-o", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True, help="Folder for <name>_sweep.csv / .json / .png.")
@set_option
@click.option("--threads", type=int, default=None, help="Worker threads (default: all cores).")
@json_option
@quiet_option
@click.option("--save-results", is_flag=True,
              help="Also write each combination's result as DIR/<name>_sweep/<index>.h5 (off: faster).")
@execution_options
@user_errors
def sweep_command(config, vary, resolution, out_dir, overrides, threads, as_json, quiet, save_results, scheduler,
                  cluster):
    """Run CONFIG once per combination of the --vary values and tabulate the captured fraction.

    --set overrides apply to every combination (before the --vary values). Writes
    DIR/<name>_sweep.csv and .json (replacing earlier ones) and DIR/<name>_sweep.png: a curve of
    the captured fraction when one key varies, a heat map when two do (none, and an earlier one
    removed, for more). With --scheduler or --cluster (or the config's execution: block) the
    combinations run at once on the cluster.
    """
    from hybridstab.execution.cluster import open_backend
    from hybridstab.config import execution_for
    from hybridstab.workflows.sweep import prepare_sweep, run_sweep, write_sweep

    output_folder(out_dir)
    bars = []

    def factory(total):
        bars.append(Progress(total, "sweep", quiet or as_json))
        return bars[-1]

    prepared = prepare_sweep(config, vary, resolution, overrides)
    execution = execution_for(prepared[2][0][1].execution, scheduler, cluster)
    try:
        with open_backend(execution, threads) as backend:
            sweep = run_sweep(config, vary, resolution=resolution, overrides=overrides, threads=threads,
                              progress_factory=factory, save_dir=out_dir if save_results else None,
                              backend=backend, prepared=prepared)
    except KeyboardInterrupt:
        click.echo("interrupted; no sweep table written", err=True)
        sys.exit(EXIT_SIGINT)
    finally:
        for b in bars:
            b.close()
    paths = write_sweep(sweep, out_dir)
    if as_json:
        echo_json(sweep.to_json() | {"csv": str(paths["csv"]), "json": str(paths["json"]),
                                     "figure": None if paths["figure"] is None else str(paths["figure"])})
        return
    res = f" at {resolution} points per axis" if resolution else ""
    click.echo(f"{sweep.name}: {len(sweep.rows)} combination(s){res} in {sweep.wall_seconds:.2f} s")
    click.echo(format_sweep_table(sweep))
    written = [str(paths["csv"]), str(paths["json"])] + ([str(paths["figure"])] if paths["figure"] else [])
    click.echo("wrote " + ", ".join(written))
