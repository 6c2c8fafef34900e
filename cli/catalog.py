"""``hybridstab plants``: the plants a config can name, with states, units and parameters."""

from __future__ import annotations

from pathlib import Path

import click

from .common import echo_json, json_option, user_errors


@click.command("plants")
@click.option("--dir", "folder", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Also list the plant files (*.yaml) of this folder [default: configs/plants if it exists].")
@json_option
@user_errors
def plants_command(folder, as_json):
    """List every registered plant (built in or installed) and the plant files of a folder, with
    their states and units, control input, and parameters with their values."""
    from hybridstab.config import ConfigError
    from hybridstab.workflows.catalog import plant_catalog

    if folder is None:
        default = Path("configs/plants")
        folder = default if default.is_dir() else None
    elif not folder.is_dir():
        raise ConfigError(f"--dir {folder}: no such folder.")
    entries = plant_catalog(folder)
    if as_json:
        echo_json({"plants": entries})
        return
    for e in entries:
        states = ", ".join(f"{s['name']} [{s['unit']}]" if s["unit"] else s["name"] for s in e["states"])
        params = ", ".join(f"{k}={v:g}" for k, v in e["params"].items()) or "none"
        click.echo(f"{e['name']}  ({e['source']})")
        if e["description"]:
            text = e["description"]
            click.echo(f"  {text if len(text) <= 100 else text[:97] + '...'}")
        click.echo(f"  states: {states}" + (f"; angles: {', '.join(e['angles'])}" if e["angles"] else ""))
        click.echo(f"  control: {e['control'] or 'none (uncontrolled)'}; params: {params}")


@click.command("examples")
@click.option("--copy", "destination", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Copy the shipped configs (experiments and the files they include) into this folder.")
@click.option("--force", is_flag=True, help="With --copy: overwrite existing files.")
@json_option
@user_errors
def examples_command(destination, force, as_json):
    """List the shipped experiments (the paper's and the examples), or copy them with --copy DIR
    so that `hybridstab run DIR/paper/double_pendulum_hybrid.yaml` works from any folder."""
    from hybridstab.workflows.catalog import configs_folder, copy_configs, example_catalog

    entries = example_catalog()
    copied = copy_configs(destination, force=force) if destination is not None else []
    if as_json:
        echo_json({"configs": str(configs_folder()), "examples": entries,
                   "copied": [str(p) for p in copied]})
        return
    width = max(len(e["config"]) for e in entries)
    for e in entries:
        text = e["description"]
        text = text if len(text) <= 90 else text[:87] + "..."
        click.echo(f"{e['config']:<{width}}  {e['kind']:<6}  {text}")
    if destination is not None:
        click.echo(f"copied {len(copied)} files into {destination}; run one with: hybridstab run "
                   f"{destination / 'paper' / 'double_pendulum_hybrid.yaml'}")
    else:
        click.echo(f"(in {configs_folder()}; copy them with: hybridstab examples --copy DIR)")
