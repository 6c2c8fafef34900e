"""Reading a stored result never runs code, and a damaged or forged file is refused in one
paragraph (exit 2) by every reader: show, plot, export, verify and hs.open_result."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import hybridstab as hs
from hybridstab_cli.main import cli

from ..conftest import write_yaml

PLANT_FILE = Path(__file__).resolve().parents[1] / "plant_files" / "pendulum_plant.py"


def _marking_plant(tmp_path: Path) -> tuple[Path, Path]:
    """A copy of the test pendulum plant that creates a marker file when it is imported."""
    marker = tmp_path / "IMPORTED"
    plant = tmp_path / "marking_plant.py"
    plant.write_text(f"import pathlib\npathlib.Path({str(marker)!r}).touch()\n" + PLANT_FILE.read_text())
    return plant, marker


@pytest.fixture
def python_plant_result(tmp_path) -> tuple[Path, Path, Path]:
    """A finished 3 x 2 result of a Python plant, then the plant file replaced by one that marks
    its import (the file a hostile result would name): (result, plant file, marker)."""
    cfg = write_yaml(tmp_path / "py.yaml", {
        "name": "py", "plant": {"python": str(PLANT_FILE)},
        "controller": {"linear": {"gains": [-2.0, -1.0]}},
        "integrator": {"dt": 0.05, "t_max": 2.0},
        "grid": {"axes": {"theta": {"min": -0.5, "max": 0.5, "n": 3}, "omega": {"min": -0.2, "max": 0.2, "n": 2}}}})
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path), "--threads", "1", "--no-plot"])
    assert res.exit_code == 0, res.output
    h5 = tmp_path / "py.h5"
    plant, marker = _marking_plant(tmp_path)
    with h5py.File(h5, "r+") as f:
        tree = yaml.safe_load(f.attrs["config"])
        tree["plant"]["python"] = str(plant)
        f.attrs["config"] = yaml.safe_dump(tree, sort_keys=False)
    return h5, plant, marker


def test_case_01_reading_a_result_never_imports_the_plant_it_names(python_plant_result, tmp_path):
    """show, plot, export and hs.open_result read a result whose config names a Python plant
    without importing it; verify refuses (exit 2) unless the user names the plant file."""
    h5, plant, marker = python_plant_result
    runner = CliRunner()
    for args in (["show", str(h5)], ["plot", str(h5), "--out", str(tmp_path / "p.png")],
                 ["export", str(h5), "--csv", str(tmp_path / "p.csv")]):
        res = runner.invoke(cli, args)
        assert res.exit_code == 0, (args, res.output)
        assert not marker.exists(), f"{args[0]} imported the plant named in the file"
    result = hs.open_result(h5)
    assert result.outcome.shape == (3, 2) and result.grid.names == ("theta", "omega")
    assert not marker.exists()
    refused = runner.invoke(cli, ["verify", str(h5), "--sample", "2", "--no-store"])
    assert refused.exit_code == 2 and not marker.exists()
    assert "--plant-python" in refused.stderr and "Traceback" not in refused.output
    consented = runner.invoke(cli, ["verify", str(h5), "--sample", "2", "--no-store", "--plant-python", str(plant)])
    assert consented.exit_code in (0, 1), consented.output      # it ran (pass or fail is the map's business)
    assert marker.exists()                                         # the file the user named, imported on request


def _result(tmp_path) -> Path:
    cfg = write_yaml(tmp_path / "lin.yaml", {
        "name": "lin", "plant": {"model": "linear_2d", "params": {"a11": 0.0, "a12": 1.0, "a21": -1.0, "a22": -1.0,
                                                                   "b1": 0.0, "b2": 1.0}},
        "integrator": {"dt": 0.05, "t_max": 1.0},
        "grid": {"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}, "x2": {"min": -1.0, "max": 1.0, "n": 2}}}})
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path), "--threads", "1", "--no-plot"])
    assert res.exit_code == 0, res.output
    return tmp_path / "lin.h5"


def _damage_outcome_missing(f):
    del f["basin/outcome"]


def _damage_summary_not_json(f):
    f.attrs["summary"] = "{not json"


def _damage_summary_wrong_types(f):
    s = json.loads(f.attrs["summary"])
    s["counts"] = "many"
    f.attrs["summary"] = json.dumps(s)


def _damage_summary_list(f):
    f.attrs["summary"] = json.dumps([1, 2, 3])


def _damage_outcome_shape(f):
    data = f["basin/outcome"][()]
    del f["basin/outcome"]
    f["basin"].create_dataset("outcome", data=data.reshape(-1))


def _damage_outcome_codes(f):
    f["basin/outcome"][0, 0] = 9


def _damage_final_state_shape(f):
    del f["basin/final_state"]
    f["basin"].create_dataset("final_state", data=np.zeros((3, 2, 5)))


def _damage_state_names(f):
    f.attrs["state_names"] = 7


def _damage_config(f):
    f.attrs["config"] = "grid: [unclosed"


def _damage_verify(f):
    g = f.create_group("verify")
    g.attrs["report"] = "{broken"


DAMAGES = {name.removeprefix("_damage_"): fn for name, fn in globals().items() if name.startswith("_damage_")}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_case_20_a_damaged_result_is_refused_by_every_reader(tmp_path, damage):
    """Each reader answers a damaged file with one paragraph naming it, exit 2, no traceback;
    the API raises ConfigError."""
    good = _result(tmp_path)
    bad = tmp_path / f"bad_{damage}.h5"
    shutil.copyfile(good, bad)
    with h5py.File(bad, "r+") as f:
        DAMAGES[damage](f)
    runner = CliRunner()
    readers = [["show", str(bad)], ["show", str(bad), "--json"], ["plot", str(bad), "--out", str(tmp_path / "x.png")],
               ["export", str(bad), "--csv", str(tmp_path / "x.csv")], ["verify", str(bad), "--sample", "2", "--no-store"]]
    if damage in ("config",):              # show reads no config: it answers from the arrays and the summary
        readers = readers[2:]
    if damage == "verify":                 # only readers of the report see it
        readers = readers[:2]
    for args in readers:
        res = runner.invoke(cli, args)
        assert res.exit_code == 2, (args, res.output[-500:])
        assert str(bad) in res.stderr and "Traceback" not in res.output and len(res.stderr) < 600, res.stderr
        assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), res.exception
    if damage != "verify":
        with pytest.raises(hs.ConfigError, match="not a valid hybridstab result"):
            hs.open_result(bad)
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("value", [123, None, 1.5])
def test_case_23_open_result_of_a_non_path_is_a_config_error(value):
    """hs.open_result(123) / (None): ConfigError naming what was expected, not a TypeError."""
    with pytest.raises(hs.ConfigError, match="expected a path"):
        hs.open_result(value)
