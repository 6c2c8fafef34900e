"""``hybridstab plot`` and ``hybridstab export``: figures and tables from stored files, without
recomputing anything."""

from __future__ import annotations

from pathlib import Path

import click

from .common import checked_figure_path, echo_json, json_option, user_errors

#: hybridstab.plots.output.FORMATS, spelled here so that loading the CLI imports no matplotlib
#: (tests/test_results_cli.py checks the two agree)
FIGURE_FORMATS = ("png", "svg", "pdf")


def _figure_path(file: Path, out: Path | None, fmt: str | None, what: str) -> Path:
    """``--out`` as given, else ``FILE`` with the format's suffix (``_time`` etc. for other maps)."""
    from hybridstab.config import ConfigError

    if out is not None:
        if fmt is not None and out.suffix.lstrip(".").lower() != fmt:
            raise ConfigError(f"--out {out} and --format {fmt} disagree; give a file name ending in .{fmt}.")
        return checked_figure_path(out)
    stem = file.name.removesuffix(".h5") + ("" if what == "outcome" else f"_{what}")
    return file.with_name(f"{stem}.{fmt or 'png'}")


@click.command("plot")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "-o", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Figure file (.png, .svg or .pdf) [default: FILE with the format's suffix].")
@click.option("--what", type=click.Choice(["outcome", "time", "switches"]), default=None,
              help="For a survey result: the outcome map, the time to capture (log scale) or the switches "
                   "[default: a 2-D grid where anything was captured gets both maps side by side, "
                   "anything else its outcome figure].")
@click.option("--format", "fmt", type=click.Choice(FIGURE_FORMATS), default=None,
              help="Figure format [default: from --out's suffix, else png].")
@click.option("--force", is_flag=True, help="Overwrite an existing figure.")
@json_option
@user_errors
def plot_command(file, out, what, fmt, force, as_json):
    """Redraw the figure of a stored result FILE.h5 (a survey, a sample or a trajectory), or of a
    sweep from its <name>_sweep.json.

    Nothing is recomputed: the figure comes from the stored per-point results (or the recorded
    trajectory). Exit 2 on a file that is not a hybridstab result or an unknown figure format.
    """
    import h5py

    from hybridstab.config import ConfigError
    from hybridstab.io.atomic import refuse_existing
    from hybridstab.plots.output import save_figure

    if file.suffix == ".json":
        return _plot_sweep(file, out, fmt, what or "outcome", force, as_json)
    path = _figure_path(file, out, fmt, what or "outcome")
    refuse_existing(path, force=force)
    try:
        with h5py.File(file, "r") as f:
            kind = str(f.attrs.get("kind", ""))
    except FileNotFoundError:
        raise ConfigError(f"{file}: no such file.") from None
    except OSError as exc:
        raise ConfigError(f"{file}: not a readable HDF5 file ({exc}).") from None
    from hybridstab.io.trajectories import FORMAT_KIND

    side_by_side = False
    if kind == FORMAT_KIND:
        if what not in (None, "outcome"):
            raise ConfigError(f"--what {what}: a trajectory file has one figure (leave --what out).")
        from hybridstab.plots.trajectory import trajectory_figure
        from hybridstab.io.trajectories import read_trajectory

        fig = trajectory_figure(read_trajectory(file))
    else:
        from hybridstab.io.results import open_survey

        result = open_survey(file)
        side_by_side = (what is None and not result.sampled and len(result.grid.names) == 2
                        and result.counts["captured"] > 0)
        if side_by_side:
            from hybridstab.plots.values import outcome_and_time_figure

            fig = outcome_and_time_figure(result)
        elif what in (None, "outcome"):
            from hybridstab.plots.basin import result_figure

            fig = result_figure(result)
        else:
            from hybridstab.plots.values import value_figure

            fig = value_figure(result, what)
    save_figure(fig, path)
    if as_json:
        echo_json({"input": str(file), "figure": str(path),
                   "what": "outcome+time" if side_by_side else (what or "outcome")})
    else:
        click.echo(f"wrote {path}")


def _plot_sweep(file: Path, out, fmt, what, force, as_json) -> None:
    """Redraw a sweep's figure from its ``<name>_sweep.json``."""
    import json

    from hybridstab.config import ConfigError
    from hybridstab.io.atomic import refuse_existing
    from hybridstab.plots.output import save_figure
    from hybridstab.workflows.sweep import SweepResult

    if what != "outcome":
        raise ConfigError(f"--what {what}: a sweep has one figure (leave --what out).")
    try:
        doc = json.loads(file.read_text())
        sweep = SweepResult.from_json(doc)
    except FileNotFoundError:
        raise ConfigError(f"{file}: no such file.") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{file}: not a sweep table written by hybridstab sweep ({type(exc).__name__}: "
                          f"{str(exc)[:80]}).") from None
    path = out if out is not None else file.with_suffix(f".{fmt or 'png'}")
    if out is not None:
        checked_figure_path(out)
    refuse_existing(path, force=force)
    try:
        fig = sweep.figure()
    except ValueError as exc:
        raise ConfigError(f"{file}: {exc}.") from None
    save_figure(fig, path)
    if as_json:
        echo_json({"input": str(file), "figure": str(path), "what": "sweep"})
    else:
        click.echo(f"wrote {path}")


@click.command("export")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the point table as CSV here.")
@click.option("--parquet", "parquet_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the point table as Parquet here (needs pyarrow).")
@click.option("--attractors", "attractors_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the attractor table as CSV here: one row per attractor (name, kind, period, count, "
                   "fraction, interval, point), then the unresolved points.")
@click.option("--force", is_flag=True, help="Overwrite existing files.")
@json_option
@user_errors
def export_command(file, csv_path, parquet_path, attractors_path, force, as_json):
    """Write the point table of a stored result FILE.h5: one row per point with its initial state,
    outcome, time to capture, final state, final mode, switches, steps and capturing target (and,
    with attractors, the attractor and the orbit's period); and, with --attractors, the table of
    its attractors. The CSV and the Parquet file are written block by block (a huge grid's table
    is never whole in memory; Parquet in row groups of 2^18 rows)."""
    from hybridstab.config import ConfigError
    from hybridstab.io.atomic import atomic_path, refuse_existing
    from hybridstab.io.frames import attractors_dataframe, points_frame, write_points_csv, write_points_parquet
    from hybridstab.io.results import open_survey

    if csv_path is None and parquet_path is None and attractors_path is None:
        raise ConfigError("export: give --csv FILE, --parquet FILE and/or --attractors FILE.")
    for target in (csv_path, parquet_path, attractors_path):
        if target is not None:
            refuse_existing(target, force=force)
    result = open_survey(file)
    if attractors_path is not None and result.attractors is None:
        raise ConfigError(f"{file}: --attractors: the result has no attractors (its config has no "
                          "classify.attractors); give a result of a survey that looked for them.")
    try:
        columns = list(points_frame(result, 0, min(1, result.points.size)).columns)
        attractors = attractors_dataframe(result) if attractors_path is not None else None
    except ImportError as exc:
        raise ConfigError(f"export: {exc}.") from None
    if parquet_path is not None:
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise ConfigError("--parquet needs pyarrow (pip install pyarrow); --csv needs nothing more.")
    rows = result.points.size
    writers = (("csv", csv_path, lambda tmp: write_points_csv(result, tmp), (rows, len(columns))),
               ("parquet", parquet_path, lambda tmp: write_points_parquet(result, tmp), (rows, len(columns))),
               ("attractors", attractors_path, lambda tmp: attractors.to_csv(tmp, index=False),
                None if attractors is None else attractors.shape))
    written = {}
    for kind, target, write, shape in writers:
        if target is not None:
            with atomic_path(target, force=True, suffix=target.suffix) as tmp:
                write(tmp)
            written[kind] = str(target)
            if not as_json:
                click.echo(f"wrote {target} ({shape[0]} rows, {shape[1]} columns)")
    if as_json:
        head = {} if csv_path is None and parquet_path is None else {"rows": rows, "columns": columns}
        if attractors is not None:
            head["attractor_rows"] = len(attractors)
        echo_json({"input": str(file), **head, **written})
