"""``hybridstab check``: the CI regression of basin sizes against results/baselines.yaml.

``test_check_passes_on_the_committed_baselines`` is how CI guards the basin sizes of the paper
configs: if a change moves a count out of its tolerance, this test fails with the drift.
"""

from __future__ import annotations

import json
import math

import pytest
import yaml
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.workflows.baselines import DEFAULT_TOLERANCE, allowed_deviation, load_baselines

from .conftest import REPO

BASELINES = REPO / "results" / "baselines.yaml"
PAPER = ["configs/paper/double_pendulum_linear.yaml", "configs/paper/double_pendulum_literal.yaml",
         "configs/paper/normal_form.yaml", "configs/paper/double_pendulum_hybrid.yaml"]
SAMPLED = ["configs/examples/unit_disk_sample.yaml", "configs/examples/double_pendulum_hybrid_4d_sample.yaml",
           "configs/examples/double_pendulum_synthesized_u5.yaml", "configs/examples/cart_pole_synthesized_f12.yaml"]


def test_the_baselines_file_covers_the_paper_configs():
    text = BASELINES.read_text()
    assert "The default is `{kind: exact}`" in text                    # the tolerance and why, in the header
    assert "max(floor, sigmas * sqrt(N * p * (1 - p)))" in text       # the binomial rule, an opt-in
    b = load_baselines(BASELINES)
    assert b.tolerance == DEFAULT_TOLERANCE == {"kind": "exact"}
    assert sorted(e.path for e in b.entries) == sorted((REPO / p).resolve() for p in PAPER + SAMPLED)
    for e in b.entries:
        if str(e.path).endswith(tuple(PAPER)):
            assert e.resolution == 21 and e.n_points == 441 and sum(e.counts.values()) == 441
        else:                      # a sampled config: resolution is its number of points
            assert e.n_points == e.resolution and sum(e.counts.values()) == e.n_points


def test_allowed_deviation_is_the_binomial_bound():
    tol = {"kind": "binomial", "sigmas": 3.0, "floor": 2}
    assert allowed_deviation(0, 441, tol) == 2.0
    assert allowed_deviation(100, 400, tol) == pytest.approx(3 * math.sqrt(400 * 0.25 * 0.75))
    assert allowed_deviation(1, 441, tol) == pytest.approx(max(2.0, 3 * math.sqrt(441 * (1 / 441) * (440 / 441))))
    assert allowed_deviation(7, 100, {"kind": "absolute", "count": 4}) == 4.0


def test_check_passes_on_the_committed_baselines():
    res = CliRunner().invoke(cli, ["check", "--baselines", str(BASELINES), "--threads", "2"])
    assert res.exit_code == 0, res.output
    n = len(PAPER + SAMPLED)
    assert f"ok: {n} config(s), {4 * n} counts within tolerance" in res.stdout


def _altered_copy(tmp_path, edit) -> tuple:
    data = yaml.safe_load(BASELINES.read_text())
    for entry in data["baselines"]:
        entry["config"] = str((BASELINES.parent / entry["config"]).resolve())
    edit(data)
    path = tmp_path / "baselines.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path, data


def test_check_fails_naming_the_drift(tmp_path):
    def edit(data):
        e = data["baselines"][0]                          # double_pendulum_linear
        e["counts"]["captured"] += 25
        e["counts"]["escaped"] -= 25

    path, data = _altered_copy(tmp_path, edit)
    expected = data["baselines"][0]["counts"]["captured"]
    res = CliRunner().invoke(cli, ["check", "--baselines", str(path), "--threads", "2"])
    assert res.exit_code == 1, res.output
    drift = [line for line in res.stdout.splitlines() if line.startswith("DRIFT")]
    assert drift[0].startswith("DRIFT double_pendulum_linear (") and "double_pendulum_linear.yaml): " in drift[0]
    assert f"captured {expected - 25} vs expected {expected} (-25, allowed" in drift[0]
    assert "escaped" in res.stdout and "FAILED: 2 drift(s) in 1 config(s)" in res.stdout
    # only the other configs: they pass
    ok = CliRunner().invoke(cli, ["check", "--baselines", str(path), str(REPO / PAPER[2]), "--json"])
    assert ok.exit_code == 0, ok.output
    assert json.loads(ok.stdout)["ok"] is True


def test_the_default_tolerance_catches_a_one_point_basin_vanishing(tmp_path):
    """The literal design captures exactly 1 of its 441 baseline points: a run in which that point
    were lost must fail (the former binomial default, floor 2, let it pass)."""
    literal = next(i for i, e in enumerate(yaml.safe_load(BASELINES.read_text())["baselines"])
                   if e["config"].endswith("double_pendulum_literal.yaml"))

    def edit(data):
        e = data["baselines"][literal]
        assert e["counts"]["captured"] == 1
        e["counts"]["captured"] += 1                  # as if one point more were expected ...
        e["counts"]["escaped"] -= 1                   # ... the same one-point difference as 1 -> 0

    path, _ = _altered_copy(tmp_path, edit)
    res = CliRunner().invoke(cli, ["check", "--baselines", str(path), str(REPO / PAPER[1]), "--json"])
    assert res.exit_code == 1, res.output
    bad = [c for c in json.loads(res.stdout)["entries"][0]["comparisons"] if not c["ok"]]
    assert [(c["outcome"], c["delta"], c["allowed"]) for c in bad] == [("captured", -1, 0.0), ("escaped", 1, 0.0)]
    data = yaml.safe_load(path.read_text())
    data["tolerance"] = {"kind": "binomial", "sigmas": 3.0, "floor": 2}          # the opt-in rule lets it pass
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    assert CliRunner().invoke(cli, ["check", "--baselines", str(path), str(REPO / PAPER[1])]).exit_code == 0


def test_update_creates_and_rewrites_baselines(tmp_path, tiny_pendulum_config):
    path = tmp_path / "b" / "baselines.yaml"
    runner = CliRunner()
    created = runner.invoke(cli, ["check", "--baselines", str(path), "--update", str(tiny_pendulum_config),
                                  "--resolution", "4"])
    assert created.exit_code == 0, created.output
    data = yaml.safe_load(path.read_text())
    assert data["baselines"][0]["config"] == "../tiny.yaml" and data["baselines"][0]["n_points"] == 16
    assert runner.invoke(cli, ["check", "--baselines", str(path)]).exit_code == 0
    data["baselines"][0]["counts"]["escaped"] += 10
    data["baselines"][0]["set"] = {"integrator.t_max": 5.0}
    path.write_text(yaml.safe_dump(data))
    drift = runner.invoke(cli, ["check", "--baselines", str(path)])
    assert drift.exit_code == 1 and "escaped" in drift.stdout
    updated = runner.invoke(cli, ["check", "--baselines", str(path), "--update"])
    assert updated.exit_code == 0, updated.output
    again = yaml.safe_load(path.read_text())
    assert again["baselines"][0]["set"] == {"integrator.t_max": 5.0}      # kept
    assert again["baselines"][0]["counts"]["escaped"] == data["baselines"][0]["counts"]["escaped"] - 10
    assert runner.invoke(cli, ["check", "--baselines", str(path)]).exit_code == 0
    assert [p.name for p in path.parent.iterdir()] == ["baselines.yaml"]      # no temporary left


@pytest.mark.parametrize("content, message", [
    (None, "does not exist"),
    ("format: [", "malformed YAML"),
    ("format: other\n", "not a baselines file"),
    ("format: hybridstab-baselines/1\nbaselines:\n- {config: x.yaml, counts: {caught: 1}}\n", "unknown outcome"),
    ("format: hybridstab-baselines/1\ntolerance: {kind: binomial, sigmas: -1, floor: 2}\n", "tolerance.sigmas"),
])
def test_bad_baselines_are_bad_input(tmp_path, content, message):
    path = tmp_path / "b.yaml"
    if content is not None:
        path.write_text(content)
    res = CliRunner().invoke(cli, ["check", "--baselines", str(path)])
    assert res.exit_code == 2 and message in res.stderr, res.output
