"""``hybridstab verify``: does a stored map depend on the step dt?"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .common import EXIT_FAILED, echo_json, json_option, user_errors


def format_verification(doc: dict) -> str:
    """The report as text (also what ``show`` prints of a stored one)."""
    rows = []
    groups = {k: g for k, g in doc["groups"].items() if k != "inferred"}
    if groups:
        rows.append(f"verified at dt = {doc['verified_dt']:g} ({doc['dt_factor']:g} x {doc['dt']:g}):")
    for name, g in groups.items():
        if not g["n"]:
            rows.append(f"  {name:<8} no points (the map has no {name} points)")
            continue
        rows.append(f"  {name:<8} {g['flips']:>6d} of {g['n']:>7d} outcomes changed  ({100 * g['share']:.2f}%, "
                    f"95% interval [{100 * g['low']:.2f}%, {100 * g['high']:.2f}%])")
    for w in doc["worst"][:5]:
        rows.append(f"    point {w['index']}: {w['outcome']} -> {w['new_outcome']} at x0 = "
                    + "(" + ", ".join(f"{v:.4g}" for v in w["x0"]) + ")")
    if "inferred" in doc["groups"]:
        rows += _inferred_rows(doc["groups"]["inferred"])
    state = "PASS" if doc["passed"] else "FAIL"
    allowed = f"(allowed {100 * doc['max_flip']:g}%)"
    checks = [doc["verdict_on"]] + (["inferred"] if "inferred" in doc["groups"] and doc["verdict_on"] != "inferred"
                                    else [])
    said = [f"{100 * (doc['groups'][k]['share'] or 0.0):.2f}% of the "
            + ("inferred points wrong" if k == "inferred" else f"{k} changed") for k in checks]
    rows.append(f"{state}: {', '.join(said)} {allowed}")
    return "\n".join(rows)


def _inferred_rows(g: dict) -> list[str]:
    """The lines of a refined map's inferred-points check."""
    if not g["n"]:
        return ["  inferred no points (every point of the map was computed)"]
    rows = [f"  inferred {g['flips']:>6d} of {g['n']:>7d} inferred points wrong at dt = {g['dt']:g} "
            f"({100 * g['share']:.2f}%, 95% interval [{100 * g['low']:.2f}%, {100 * g['high']:.2f}%])",
            f"           the {g['population']} inferred points are {100 * g['population_share']:.1f}% of the map, so "
            f"{100 * g['map_share']:.3f}% of the map is wrong [{100 * g['map_low']:.3f}%, {100 * g['map_high']:.3f}%]"]
    for w in g["wrong"][:5]:
        rows.append(f"    point {w['index']}: inferred {w['inferred']}, computed {w['computed']} at x0 = "
                    + "(" + ", ".join(f"{v:.4g}" for v in w["x0"]) + ")")
    return rows


@click.command("verify")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--dt-factor", type=float, default=0.5, show_default=True, help="Recompute at dt x this factor.")
@click.option("--sample", type=int, default=None,
              help="Recompute this many random points (seeded) [default 1000, unless only --boundary is given].")
@click.option("--boundary", is_flag=True, help="Recompute every boundary point of a grid (a neighbour differs).")
@click.option("--inferred", type=int, default=None,
              help="Of a refined grid: integrate this many random inferred points (seeded) at the stored dt and "
                   "count those inferred wrong.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the random sample.")
@click.option("--max-flip", type=float, default=0.01, show_default=True,
              help="The largest share of changed outcomes that passes (exit 1 beyond it).")
@click.option("--no-store", is_flag=True, help="Do not write the report into FILE's /verify group.")
@click.option("--plant-python", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The Python plant file to recompute with, for a result of a plant: {python: ...} config (a "
                   "result file never makes hybridstab import code on its own word: name a file you trust).")
@json_option
@user_errors
def verify_command(file, dt_factor, sample, boundary, inferred, seed, max_flip, no_store, plant_python, as_json):
    """Recompute points of a stored result FILE.h5 at a smaller step and report how many outcomes
    change, with a 95% interval; exit 1 when the share exceeds --max-flip. With --inferred (a
    refined grid), check inferred points at the stored step (exit 1 when more than --max-flip of
    them are wrong). The report is stored in FILE as /verify (the file is rewritten atomically,
    under FILE's run lock: while a live run of FILE holds it, exit 2) and shown by `show`."""
    from hybridstab.workflows.verify import verify_file

    if sample is None and not boundary and inferred is None:
        sample = 1000
    report = verify_file(file, store=not no_store, dt_factor=dt_factor, sample=sample, boundary=boundary,
                         inferred=inferred, seed=seed, max_flip=max_flip, plant_python=plant_python)
    doc = report.as_dict() | {"input": str(file), "stored": not no_store}
    if as_json:
        echo_json(doc)
    else:
        click.echo(format_verification(doc))
    if not report.passed:
        sys.exit(EXIT_FAILED)
