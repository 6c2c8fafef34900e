"""Entry point: ``hybridstab`` (console script) and ``python -m hybridstab``."""

from __future__ import annotations

import click

from hybridstab import __version__

from .batch import batch_command
from .check import check_command
from .design import bound_command, design_command
from .reproduce import reproduce_command
from .run import run_command, show_command
from .sweep import sweep_command
from .trajectory import phase_command, trajectory_command


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="hybridstab")
def cli():
    """Basin-of-attraction surveys for hybrid stabilization of equilibria (Guckenheimer 1995)."""


cli.add_command(run_command)
cli.add_command(show_command)
cli.add_command(design_command)
cli.add_command(bound_command)
cli.add_command(trajectory_command)
cli.add_command(phase_command)
cli.add_command(batch_command)
cli.add_command(sweep_command)
cli.add_command(check_command)
cli.add_command(reproduce_command)


def main() -> None:
    cli(prog_name="hybridstab")


if __name__ == "__main__":
    main()
