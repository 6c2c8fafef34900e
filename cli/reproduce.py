"""``hybridstab reproduce``: every number and figure of the reproduction of claims C1-C11, and its report."""

from __future__ import annotations

import time
from pathlib import Path

import click

from .common import echo_json, json_option, output_folder, quiet_option, user_errors


@click.command("reproduce")
@click.option("--out", "-o", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True, help="Folder for every result, figure and reproduction.json.")
@click.option("--quick", is_flag=True,
              help="Tiny grids (seconds; the test suite's smoke run). Its report says so and goes to "
                   "OUT/REPRODUCTION.md unless --report is given.")
@click.option("--threads", type=int, default=None, help="Worker threads (default: all cores).")
@click.option("--report", "report", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Report path [default: REPRODUCTION.md in the current folder, the repository root; "
                   "with --quick: OUT/REPRODUCTION.md].")
@quiet_option
@json_option
@user_errors
def reproduce_command(out_dir, quick, threads, report, quiet, as_json):
    """Regenerate every number and figure of the reproduction of the paper's claims C1-C11.

    Runs each claim through the same configs, --set overrides and library calls as the hybridstab
    commands the report lists beside its numbers; writes the results and figures into OUT, all
    measured numbers into OUT/reproduction.json, and the report (REPRODUCTION.md) from them, with
    small copies of its figures in docs/figures/ beside the report (not with --quick). The full
    run takes one to several minutes on two cores, depending on the load; the report gives its time.
    """
    from hybridstab.workflows.reproduce import CLAIM_IDS, reproduce

    output_folder(out_dir)
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        if not quiet:
            click.echo(f"[{time.perf_counter() - t0:7.1f} s] {msg}", err=True)

    doc = reproduce(out_dir, quick=quick, threads=threads, report=report, log=log)
    claims = doc["claims"]
    meta = doc["meta"]
    if as_json:
        echo_json({"claims": {cid: {"verdict": claims[cid]["verdict"], "key": claims[cid]["key"]} for cid in CLAIM_IDS},
                   "report": meta["report"], "json": meta["json"], "total_seconds": meta["total_seconds"],
                   "quick": meta["quick"]})
        return
    width = max(len(claims[c]["verdict"]) for c in CLAIM_IDS)
    for cid in CLAIM_IDS:
        click.echo(f"{cid:<4} {claims[cid]['verdict']:<{width}}  {claims[cid]['key']}")
    click.echo(f"wrote {meta['report']} and {meta['json']} in {meta['total_seconds']:.1f} s"
               + (" (quick mode: tiny grids, not the reproduction's numbers)" if meta["quick"] else ""))
