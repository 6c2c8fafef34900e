"""``hybridstab batch``: one table for several configs, failures isolated, unchanged results skipped."""

from __future__ import annotations

import csv
import json

import yaml
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import load_experiment
from hybridstab.io.partial import partial_path
from hybridstab.io.results import read_result
from hybridstab.surveys import run_to_file

from .conftest import write_yaml


def nf(name: str, t_max: float = 5.0) -> dict:
    return {"name": name, "plant": {"model": "normal_form"},
            "controller": {"barriers": {"normal": [-1.0, 1.0], "levels": [-1.0, 1.0], "controls": [7.0, -7.0]}},
            "integrator": {"dt": 0.01, "t_max": t_max},
            "grid": {"axes": {"x1": {"min": -4.0, "max": 4.0, "n": 8}, "x2": {"min": -4.0, "max": 4.0, "n": 8}}},
            "classify": {"escape_radius": 50.0}}


def batch(*args):
    res = CliRunner().invoke(cli, ["batch", *map(str, args), "--threads", "1", "--no-plot"])
    return res


def statuses(out) -> dict[str, str]:
    doc = json.loads((out / "batch_summary.json").read_text())
    return {r["name"] or r["config"]: r["status"] for r in doc["experiments"]}


def test_one_bad_config_is_reported_and_the_others_run(tmp_path, tiny_pendulum_config):
    good = write_yaml(tmp_path / "good.yaml", nf("good"))
    bad_yaml = tmp_path / "broken.yaml"
    bad_yaml.write_text("name: broken\nplant: [unclosed\n")
    invalid = write_yaml(tmp_path / "invalid.yaml", nf("invalid") | {"integrator": {"dt": -0.01, "t_max": 5.0}})
    out = tmp_path / "out"
    res = batch(good, bad_yaml, tiny_pendulum_config, invalid, "--out", out)
    assert res.exit_code == 1, res.output
    assert (out / "good.h5").exists() and (out / "tiny.h5").exists()
    # the table, and each failure's one-paragraph message naming file and key
    assert "failed: " + str(bad_yaml) in res.stdout and "malformed YAML" in res.stdout
    assert "key integrator.dt" in res.stdout
    assert "4 experiment(s): 2 ran, 0 skipped, 2 failed" in res.stdout
    rows = list(csv.DictReader((out / "batch_summary.csv").open()))
    assert [r["status"] for r in rows] == ["ran", "failed", "ran", "failed"]
    assert rows[0]["name"] == "good" and int(rows[0]["n_points"]) == 64
    stored = read_result(out / "good.h5").summary
    assert int(rows[0]["bounded"]) == stored["counts"]["bounded"]
    assert float(rows[0]["captured_fraction"]) == stored["captured_fraction"]
    doc = json.loads((out / "batch_summary.json").read_text())
    assert doc["totals"]["failed"] == 2 and "malformed YAML" in doc["experiments"][1]["message"]


def test_unchanged_results_are_skipped_force_and_changes_rerun(tmp_path):
    a = write_yaml(tmp_path / "a.yaml", nf("a"))
    b = write_yaml(tmp_path / "b.yaml", nf("b"))
    out = tmp_path / "out"
    first = batch(a, b, "--out", out)
    assert first.exit_code == 0, first.output
    assert statuses(out) == {"a": "ran", "b": "ran"}
    mtime = (out / "a.h5").stat().st_mtime_ns

    second = CliRunner().invoke(cli, ["batch", str(a), str(b), "--out", str(out), "--json"])
    assert second.exit_code == 0, second.output
    doc = json.loads(second.stdout)                 # --json: one object on stdout, nothing else
    assert [r["status"] for r in doc["experiments"]] == ["skipped", "skipped"]
    assert doc["experiments"][0]["counts"] == read_result(out / "a.h5").summary["counts"]   # stored summary
    assert (out / "a.h5").stat().st_mtime_ns == mtime

    forced = batch(a, b, "--out", out, "--force")
    assert forced.exit_code == 0 and statuses(out) == {"a": "ran", "b": "ran"}

    tree = yaml.safe_load(b.read_text())
    tree["integrator"]["t_max"] = 6.0
    write_yaml(b, tree)
    changed = batch(a, b, "--out", out)
    assert changed.exit_code == 0, changed.output
    assert statuses(out) == {"a": "skipped", "b": "ran"}
    assert read_result(out / "b.h5").config_sha256 == load_experiment(b).sha256
    assert "replaced a stale result" in changed.stderr


def test_batch_continues_an_interrupted_run_and_rejects_name_clashes(tmp_path):
    a = write_yaml(tmp_path / "a.yaml", nf("a", t_max=8.0))
    clash = write_yaml(tmp_path / "a2.yaml", nf("a", t_max=9.0))
    out = tmp_path / "out"
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        return calls["n"] > 2

    fr = run_to_file(load_experiment(a), out / "a.h5", threads=1, tile_size=16, should_stop=stop)
    assert fr.interrupted and fr.done_points == 32
    res = batch(a, clash, "--out", out)
    assert res.exit_code == 1, res.output
    doc = json.loads((out / "batch_summary.json").read_text())
    assert [r["status"] for r in doc["experiments"]] == ["ran", "failed"]
    assert "resumed: 32 of 64 points computed now" in res.stderr
    assert "also the name of" in res.stdout
    assert not partial_path(out / "a.h5").exists()
    fresh = CliRunner().invoke(cli, ["run", str(a), "--out", str(tmp_path / "ref"), "--no-plot", "--threads", "1"])
    assert fresh.exit_code == 0
    assert (read_result(out / "a.h5").outcome == read_result(tmp_path / "ref" / "a.h5").outcome).all()
