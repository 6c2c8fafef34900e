"""``--set`` naming a file at an includable key (``plant``, ``controller.linear``,
``controller.barriers``, ``plant.model``, ``plant.python``): the file is read and inlined like a
path written in the config, but a relative path on the command line is relative to the working
folder."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import hybridstab as hs
from hybridstab.config import ConfigError, experiment_from_yaml_text
from hybridstab.problem import build_problem

from .adversarial.test_hangs import assert_refused, cli
from .conftest import write_yaml

_LINEAR = {"a11": 0.0, "a12": 1.0, "a21": -1.0, "a22": 0.0, "b1": 0.0, "b2": 1.0}
_OTHER = {"a11": -1.0, "a12": 0.5, "a21": 0.0, "a22": -2.0, "b1": 0.0, "b2": 1.0}


@pytest.fixture
def layout(tmp_path):
    """tmp/configs/lin.yaml (its own plant inline) and tmp/plants/other.yaml, tmp/gains/g.yaml:
    from tmp, the files are plants/other.yaml and gains/g.yaml; from the config's folder they
    would be ../plants/other.yaml."""
    (tmp_path / "configs").mkdir()
    (tmp_path / "plants").mkdir()
    (tmp_path / "gains").mkdir()
    config = write_yaml(tmp_path / "configs" / "lin.yaml", {
        "name": "lin", "plant": {"model": "linear_2d", "params": _LINEAR},
        "integrator": {"dt": 0.05, "t_max": 0.5}, "grid": {"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}}}})
    write_yaml(tmp_path / "plants" / "other.yaml", {"model": "linear_2d", "params": _OTHER})
    write_yaml(tmp_path / "gains" / "g.yaml", {"gains": [-1.0, -2.0]})
    return tmp_path, config


def test_the_api_reads_a_plant_file_named_by_set_relative_to_the_working_folder(layout, monkeypatch):
    root, config = layout
    monkeypatch.chdir(root)
    loaded = hs.load_config(config, set={"plant": "plants/other.yaml"})
    np.testing.assert_array_equal(build_problem(loaded.experiment).params, list(_OTHER.values()))
    assert loaded.experiment.plant.model == "linear_2d"
    # the same plant written inline gives the same experiment (and hash)
    inline = hs.load_config(config, set={"plant": {"model": "linear_2d", "params": _OTHER}})
    assert inline.sha256 == loaded.sha256


def test_the_api_reads_a_gains_file_named_by_set(layout, monkeypatch):
    root, config = layout
    monkeypatch.chdir(root)
    loaded = hs.load_config(config, set={"controller.linear": "gains/g.yaml"})
    np.testing.assert_array_equal(build_problem(loaded.experiment).gains, [-1.0, -2.0])


def test_a_plant_file_named_by_set_keeps_params_set_beside_it(layout, monkeypatch):
    root, config = layout
    monkeypatch.chdir(root)
    loaded = hs.load_config(config, set=["plant={model: plants/other.yaml, params: {a11: -3.0}}"])
    np.testing.assert_array_equal(build_problem(loaded.experiment).params, [-3.0, *list(_OTHER.values())[1:]])


def test_a_relative_path_in_set_is_not_taken_from_the_configs_folder(layout, monkeypatch):
    """From the config's folder, ../plants/other.yaml exists; from the working folder it does not."""
    root, config = layout
    monkeypatch.chdir(root)
    with pytest.raises(ConfigError, match=r"--set plant: key plant: file .*other\.yaml does not exist"):
        hs.load_config(config, set={"plant": "../plants/other.yaml"})
    monkeypatch.chdir(root / "configs")
    assert hs.load_config(config, set={"plant": "../plants/other.yaml"}).experiment.plant.params == _OTHER


def test_the_cli_runs_with_a_plant_file_from_set(layout):
    root, config = layout
    res = cli("run", config, "--set", "plant=plants/other.yaml", "--out", root / "out", "--no-plot", "-q",
              cwd=root)
    assert res.returncode == 0, res.stderr[-2000:]
    with h5py.File(root / "out" / "lin.h5", "r") as f:
        stored = experiment_from_yaml_text(f.attrs["config"])
        outcome = f["basin/outcome"][()]
    assert stored.plant.params == _OTHER and stored.plant.model == "linear_2d" and outcome.shape == (3,)


def test_the_cli_refuses_a_missing_file_from_set_naming_the_flag(layout):
    root, config = layout
    res = cli("run", config, "--set", "plant=plants/none.yaml", "--out", root / "out", "--no-plot", "-q", cwd=root)
    assert_refused(res, "--set plant: key plant:", "none.yaml does not exist")
