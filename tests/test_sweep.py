"""``hybridstab sweep``: bracket-aware value lists, the table against individual runs, the heat map."""

from __future__ import annotations

import csv
import json

import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import ConfigError, load_experiment, parse_override
from hybridstab.surveys import run_survey
from hybridstab.arguments import override_text
from hybridstab.workflows.sweep import parse_vary

from .conftest import PAPER_CONFIGS


def test_vary_values_split_on_commas_outside_brackets():
    key, values = parse_vary("controller.barriers.controls=[5,3,1,-1,-3,-5],[4,2,1,-1,-2,-4]")
    assert key == "controller.barriers.controls"
    assert values == [[5, 3, 1, -1, -3, -5], [4, 2, 1, -1, -2, -4]]
    assert parse_vary("a.b=1,2.5,auto,{x: [1, 2]}")[1] == [1, 2.5, "auto", {"x": [1, 2]}]
    for v in (1e-8, "yes", [1, 2.5], {"a": [1, 2]}, None, True, "a: b"):
        assert parse_override(override_text("k", v))[1] == v
    for bad in ("novalue", "a.b=", "a.b=[1,2", "bad key=1"):
        with pytest.raises(ConfigError):
            parse_vary(bad)


def test_sweep_table_matches_individual_runs(tmp_path, tiny_pendulum_config):
    vary = ["controller.barriers.controls=[5,3,1,-1,-3,-5],[4,2,1,-1,-2,-4]",
            "controller.linear.enter_radius2=0.002,0.004"]
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["sweep", str(tiny_pendulum_config), "--vary", vary[0], "--vary", vary[1],
                                   "--resolution", "6", "--out", str(out), "--threads", "1", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["n_combinations"] == 4 and doc["resolution"] == 6
    combos = [(c, r) for c in ([5, 3, 1, -1, -3, -5], [4, 2, 1, -1, -2, -4]) for r in (0.002, 0.004)]
    for row, (controls, radius) in zip(doc["rows"], combos):
        assert row["values"] == {"controller.barriers.controls": controls, "controller.linear.enter_radius2": radius}
        loaded = load_experiment(tiny_pendulum_config, [f"controller.barriers.controls={controls}",
                                                        f"controller.linear.enter_radius2={radius}",
                                                        "grid.axes.q1.n=6", "grid.axes.q2.n=6"])
        single = run_survey(loaded, threads=1)
        assert row["counts"] == single.counts and row["n_points"] == 36
        assert row["captured_fraction"] == single.captured_fraction
        assert row["config_sha256"] == loaded.sha256
    rows = list(csv.DictReader((out / "tiny_sweep.csv").open()))
    assert [int(r["captured"]) for r in rows] == [r["counts"]["captured"] for r in doc["rows"]]
    assert rows[0]["controller.barriers.controls"] == "[5, 3, 1, -1, -3, -5]"
    assert json.loads((out / "tiny_sweep.json").read_text())["rows"] == doc["rows"]
    assert (out / "tiny_sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.h5"))                 # per-combination results are not written by default


def test_sweep_of_one_key_text_table_and_bad_input(tmp_path):
    runner = CliRunner()
    cfg = PAPER_CONFIGS / "normal_form.yaml"
    out = tmp_path / "out"
    res = runner.invoke(cli, ["sweep", str(cfg), "--vary", "plant.params.lambda1=1.5,2,3", "--resolution", "5",
                              "--out", str(out), "--threads", "1", "--save-results"])
    assert res.exit_code == 0, res.output
    assert "3 combination(s) at 5 points per axis" in res.stdout and "plant.params.lambda1" in res.stdout
    assert (out / "normal_form_sweep.png").exists()           # one key: a curve of the captured fraction
    assert sorted(p.name for p in (out / "normal_form_sweep").iterdir()) == ["000.h5", "001.h5", "002.h5"]
    bad = runner.invoke(cli, ["sweep", str(cfg), "--vary", "controller.barriers.controls=[1,2,3]", "--out", str(out)])
    assert bad.exit_code == 2 and "levels and controls must have equal length" in bad.stderr
    assert "sweep combination controller.barriers.controls=[1, 2, 3]" in bad.stderr
    dup = runner.invoke(cli, ["sweep", str(cfg), "--vary", "a=1", "--vary", "a=2"])
    assert dup.exit_code == 2 and "more than once" in dup.stderr
    low = runner.invoke(cli, ["sweep", str(cfg), "--vary", "integrator.dt=0.01", "--resolution", "1"])
    assert low.exit_code == 2 and "--resolution" in low.stderr


def test_sweep_axis_labels_name_the_key_and_the_unit_of_state_values():
    from hybridstab.config import load_experiment
    from hybridstab.plots.sweep import axis_label
    from hybridstab.workflows.sweep import key_units

    plant = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml").experiment.plant_model
    units = key_units(["grid.fixed.p1", "grid.axes.q1.min", "grid.axes.q1.n", "plant.params.m1",
                       "sample.region.q2.max"], plant)
    assert units == {"grid.fixed.p1": "rad/s", "grid.axes.q1.min": "rad", "grid.axes.q1.n": "",
                     "plant.params.m1": "", "sample.region.q2.max": "rad"}
    assert axis_label("grid.fixed.p1", "rad/s") == "p1 [rad/s] (grid.fixed)"
    assert axis_label("controller.linear.enter_radius2") == "enter_radius2 (controller.linear)"
