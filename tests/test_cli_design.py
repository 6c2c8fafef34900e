"""``hybridstab bound`` and ``hybridstab design`` through the CLI (numbers checked in test_design_*)."""

import json
import math

import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli

from .conftest import PAPER_CONFIGS


def test_bound_json_reproduces_table_one():
    res = CliRunner().invoke(cli, ["bound", "2", "3", "2.5", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["rows"]
    assert [r["lambda"] for r in rows] == [2.0, 3.0, 2.5]
    assert math.isclose(rows[0]["bound"], 3 + 2 * math.sqrt(2), rel_tol=1e-10)
    assert math.isclose(rows[1]["bound"], 4.0, rel_tol=1e-10)
    assert round(rows[2]["bound"], 3) == 4.613          # the paper prints 4.614
    assert all(r["threshold"] < r["bound"] and 0 < r["multiplier_at_bound"] < 1 for r in rows)


def test_bound_rejects_lambda_not_above_one():
    res = CliRunner().invoke(cli, ["bound", "0.5"])
    assert res.exit_code == 2 and "LAMBDA must be a ratio lambda1/lambda2 from 1.01" in res.stderr


def test_design_of_the_literal_config():
    """The literal config's design against the paper (docs/paper.md): the linearization's
    eigenvalues +-1, +-2, the placed poles, the paper's gains and switching normal, and its three
    symmetric barrier pairs (levels +-0.1, +-0.3, +-0.5 with controls -+1, -+3, -+5), each with
    c / e = 1 / 0.6 below the Table I bound 3 + 2 sqrt(2) at lambda = 2."""
    res = CliRunner().invoke(cli, ["design", str(PAPER_CONFIGS / "double_pendulum_literal.yaml"), "--json"])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    assert sorted(re for re, _ in rep["eigenvalues"]) == pytest.approx([-2, -1, 1, 2], abs=1e-9)
    assert all(im == 0 for _, im in rep["eigenvalues"])
    assert sorted(re for re, _ in rep["closed_loop_eigenvalues"]) == pytest.approx([-0.7, -0.6, -0.5, -0.4], abs=1e-9)
    assert [round(g, 4) for g in rep["gains"]] == [-3.395, 2.416, -1.1, 1.2595]
    assert rep["switching_normal"]["angle_deg"] < 1e-6
    assert rep["switching_normal"]["computed"] == pytest.approx([0.25, -0.25, 1 / 12, -1 / 6], abs=1e-9)
    assert rep["normal_form"]["lambda"] == pytest.approx(2.0)
    pairs = sorted(rep["barrier_pairs"], key=lambda p: p["level"])
    assert [(p["levels"], p["controls"]) for p in pairs] == [([-0.1, 0.1], [1.0, -1.0]), ([-0.3, 0.3], [3.0, -3.0]),
                                                          ([-0.5, 0.5], [5.0, -5.0])]
    for p in pairs:
        assert p["c_over_e"] == pytest.approx(1 / 0.6, rel=1e-6) and p["c"] / p["e"] == pytest.approx(p["c_over_e"])
        assert p["bound"] == pytest.approx(3 + 2 * math.sqrt(2), rel=1e-12) and p["ok"] is False
    text = CliRunner().invoke(cli, ["design", str(PAPER_CONFIGS / "double_pendulum_literal.yaml")])
    assert text.exit_code == 0 and "below the bound" in text.stdout
