"""Checks written once and shared: the --tile-size of ``run`` and ``batch``."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import ConfigError, load_experiment
from hybridstab.workflows.batch import run_batch_configs
from hybridstab.workflows.run import run_to_file

from .conftest import write_yaml
from .test_batch import nf


@pytest.mark.parametrize("command", ["run", "batch"])
def test_tile_size_below_one_is_refused_before_any_work(tmp_path, command):
    config = write_yaml(tmp_path / "a.yaml", nf("a"))
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, [command, str(config), "--out", str(out), "--tile-size", "0", "--no-plot"])
    assert res.exit_code == 2, res.output
    assert "--tile-size: expected a positive integer" in res.output
    assert "Traceback" not in res.output
    assert not out.exists() or not any(out.iterdir())        # nothing computed, nothing written


@pytest.mark.parametrize("value", [0, -3, 2.5, "8", True])
def test_library_tile_size_is_one_check(tmp_path, value):
    config = write_yaml(tmp_path / "a.yaml", nf("a"))
    with pytest.raises(ConfigError, match="--tile-size: expected a positive integer") as run_error:
        run_to_file(load_experiment(config), tmp_path / "a.h5", tile_size=value)
    with pytest.raises(ConfigError, match="--tile-size: expected a positive integer") as batch_error:
        run_batch_configs([config], tmp_path / "b", tile_size=value)
    assert str(run_error.value) == str(batch_error.value)
    assert not (tmp_path / "a.h5").exists() and not (tmp_path / "b").exists()
