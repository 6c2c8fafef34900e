"""``hybridstab continue``: the attractors of CONFIG followed across the values of one key."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .common import Progress, echo_json, json_option, output_folder, quiet_option, set_option, user_errors
from .signals import EXIT_SIGINT


def format_continuation_table(cont) -> str:
    """One row per value: the value, its status, each category's fraction (a sampled survey's
    with its interval), the reason of a failed value."""
    sampled = cont.sampled

    def cell(f):
        text = f"{f.fraction:.4f}"
        return f"{text} [{f.low:.3f}, {f.high:.3f}]" if sampled else text

    head = ["#", cont.key.rpartition(".")[2], "status", *cont.categories]
    rows = [[str(s.index), f"{s.value:.6g}", "ok" if s.ok else "failed",
             *([cell(s.fraction(c)) for c in cont.categories] if s.ok else ["-"] * len(cont.categories))]
            for s in cont.steps]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]

    def line(cells):
        return "  ".join(c.rjust(w) for c, w in zip(cells, widths)).rstrip()

    failed = [f"  #{s.index} ({cont.key}={s.value:.6g}): {s.reason}" for s in cont.steps if not s.ok]
    return "\n".join([line(head), line(["-" * w for w in widths]), *map(line, rows),
                      *(["failed values:", *failed] if failed else [])])


@click.command("continue")
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--vary", "vary", required=True, metavar="KEY=a:b:n",
              help="The config key to vary (dotted path) and its n values, evenly spaced from a to b.")
@click.option("--out", "-o", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for continuation.json / .csv / .png (default: results/<name>_continuation).")
@set_option
@click.option("--threads", type=int, default=None, help="Worker threads (default: all cores).")
@click.option("--max-distance", type=float, default=None,
              help="The largest matching distance (in tolerance units) of an attractor continued from one "
                   "value to the next; further is a new attractor (default 100).")
@click.option("--force", is_flag=True, help="Overwrite existing continuation files.")
@json_option
@quiet_option
@user_errors
def continue_command(config, vary, out_dir, overrides, threads, max_distance, force, as_json, quiet):
    """Survey CONFIG at each value of --vary and follow its attractors from one value to the next.

    Each value's attractors (classify.attractors) are matched to the previous value's and keep
    one name through the run; a vanished attractor has fraction 0 from then on. A value whose
    config or survey fails is recorded with its reason and the run goes on. Writes
    continuation.json, continuation.csv and continuation.png into --out.
    """
    from hybridstab.workflows.continuation import (DEFAULT_MAX_DISTANCE, prepare_continuation,
                                                   refuse_existing_outputs, run_continuation, write_continuation)

    plan = prepare_continuation(config, vary, overrides)
    out_dir = out_dir if out_dir is not None else Path("results") / f"{plan.name}_continuation"
    output_folder(out_dir)
    refuse_existing_outputs(out_dir, force=force)
    bars = []

    def factory(total):
        bars.append(Progress(total, "continue", quiet or as_json))
        return bars[-1]

    try:
        cont = run_continuation(plan, threads=threads, progress_factory=factory,
                                max_distance=DEFAULT_MAX_DISTANCE if max_distance is None else max_distance)
    except KeyboardInterrupt:
        click.echo("interrupted; no continuation files written", err=True)
        sys.exit(EXIT_SIGINT)
    finally:
        for b in bars:
            b.close()
    paths = write_continuation(cont, out_dir)
    if as_json:
        echo_json(cont.to_json() | {name: str(path) for name, path in paths.items()})
        return
    failed = sum(not s.ok for s in cont.steps)
    click.echo(f"{cont.name}: {len(cont.steps)} value(s) of {cont.key}, {len(cont.names)} attractor(s) continued"
               f"{f', {failed} value(s) failed' if failed else ''}, in {cont.wall_seconds:.2f} s")
    click.echo(format_continuation_table(cont))
    click.echo("wrote " + ", ".join(str(p) for p in paths.values()))
