"""``hybridstab run`` and ``hybridstab show``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import Progress, echo_json, format_counts, user_errors


def _grid_text(summary: dict) -> str:
    shape = " x ".join(str(n) for n in summary["grid_shape"])
    axes = ", ".join(f"{k} in [{v[0]:g}, {v[1]:g}]" for k, v in summary["axes"].items())
    return f"{shape} grid over {axes}"


@click.command("run")
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True, help="Folder for <name>.h5 and <name>.png.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a config key by dotted path (value parsed as YAML); repeatable.")
@click.option("--threads", type=int, default=None, help="Worker threads (default: all cores).")
@click.option("--force", is_flag=True, help="Overwrite an existing result.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout and nothing else there.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option("--no-plot", is_flag=True, help="Skip the PNG basin map.")
@user_errors
def run_command(config, out_dir, overrides, threads, force, as_json, quiet, no_plot):
    """Sweep the grid of CONFIG, classify every trajectory, write DIR/<name>.h5 and .png."""
    from hybridstab.config import load_experiment
    from hybridstab.results import ResultExistsError, write_result
    from hybridstab.survey import make_grid, run_survey

    loaded = load_experiment(config, overrides)
    h5 = out_dir / f"{loaded.experiment.name}.h5"
    png = h5.with_suffix(".png")
    if h5.exists() and not force:
        raise ResultExistsError(f"{h5} already exists; pass --force to overwrite it.")
    bar = Progress(make_grid(loaded.experiment).n_points, loaded.experiment.name, quiet or as_json)
    try:
        result = run_survey(loaded, threads=threads, progress=bar)
    finally:
        bar.close()
    write_result(h5, result, force=force)
    if not no_plot:
        from hybridstab.plots import plot_result

        plot_result(png, result)
    summary = result.summary() | {"output": str(h5), "figure": None if no_plot else str(png)}
    if as_json:
        echo_json(summary)
        return
    click.echo(f"{summary['name']}: {summary['n_points']} points ({_grid_text(summary)}) "
               f"in {summary['wall_seconds']:.2f} s on {summary['threads']} thread(s)")
    click.echo(format_counts(summary))
    click.echo(f"captured fraction {summary['captured_fraction']:.4f}")
    click.echo(f"wrote {h5}" + ("" if no_plot else f" and {png}"))


@click.command("show")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the stored summary as one JSON object.")
@user_errors
def show_command(file, as_json):
    """Print the summary of a stored result FILE.h5."""
    from hybridstab.config import ConfigError
    from hybridstab.results import read_result

    try:
        stored = read_result(file)
    except FileNotFoundError:
        raise ConfigError(f"{file}: no such file.") from None
    except (OSError, KeyError) as exc:
        raise ConfigError(f"{file}: not a hybridstab result file ({exc}).") from None
    summary = stored.summary | {"output": str(file), "created": stored.created,
                                "hybridstab_version": stored.version}
    if as_json:
        echo_json(summary)
        return
    click.echo(f"{summary['name']}: {summary['n_points']} points ({_grid_text(summary)})")
    click.echo(f"  created {stored.created} by hybridstab {stored.version}, "
               f"{summary['wall_seconds']:.2f} s on {summary['threads']} thread(s)")
    click.echo(format_counts(summary))
    click.echo(f"captured fraction {summary['captured_fraction']:.4f}")
    click.echo(f"config sha256 {stored.config_sha256}")
