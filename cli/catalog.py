"""``hybridstab plants``: the plants a config can name, with states, units and parameters."""

from __future__ import annotations

from pathlib import Path

import click

from .common import echo_json, user_errors


@click.command("plants")
@click.option("--dir", "folder", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Also list the plant files (*.yaml) of this folder [default: configs/plants if it exists].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout and nothing else there.")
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
