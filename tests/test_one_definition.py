"""Checks written once and shared: the --tile-size of ``run`` and ``batch``."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import ConfigError, load_experiment
from hybridstab.workflows.batch import run_batch_configs
from hybridstab.surveys import run_to_file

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


def test_identity_of_a_result_and_its_partial_come_from_one_reader(tmp_path):
    from hybridstab import __version__
    from hybridstab.io.identity import identity_from_attrs
    from hybridstab.io.partial import PartialFile, partial_path, read_partial_identity
    from hybridstab.io.results import read_stored_identity

    config = write_yaml(tmp_path / "a.yaml", nf("a", t_max=0.5))
    loaded = load_experiment(config)
    stops = iter([False, True])
    fr = run_to_file(loaded, tmp_path / "a.h5", threads=1, tile_size=16, should_stop=lambda: next(stops, True))
    assert fr.interrupted                      # a partial file is left, its result not written
    partial = partial_path(tmp_path / "a.h5")
    identity = read_partial_identity(partial)
    assert identity is not None and identity.same_config(loaded.sha256, __version__)
    assert identity.points_sha256 == loaded.sha256 or not loaded.experiment.sampled
    pf = PartialFile.open(partial)
    try:
        assert (pf.config_sha256, pf.points_sha256, pf.version) == (
            identity.config_sha256, identity.points_sha256, identity.version)
    finally:
        pf.close()
    assert read_stored_identity(partial) is None          # a partial file is no finished result
    assert read_partial_identity(config) is None          # nor is a YAML file a partial one
    fr = run_to_file(loaded, tmp_path / "a.h5", threads=1, resume=True)
    finished = read_stored_identity(tmp_path / "a.h5")
    assert finished == identity and read_partial_identity(tmp_path / "a.h5") is None
    # a file without points_sha256 is identified by its config's sha
    assert identity_from_attrs({"config_sha256": "c", "hybridstab_version": "v"}).same_points("c", "v")


def test_workflows_leave_hdf5_access_to_io():
    from pathlib import Path

    import hybridstab.workflows as workflows

    sources = sorted(Path(workflows.__file__).parent.rglob("*.py"))
    assert sources
    assert [p.name for p in sources if "h5py" in p.read_text()] == []
