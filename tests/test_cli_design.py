"""``hybridstab bound`` and ``hybridstab design`` through the CLI (numbers checked in test_design_*)."""

import json
import math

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
    res = CliRunner().invoke(cli, ["design", str(PAPER_CONFIGS / "double_pendulum_literal.yaml"), "--json"])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.stdout)
    for key in ("eigenvalues", "gains", "closed_loop_eigenvalues", "switching_normal", "barrier_pairs"):
        assert key in rep
    assert [round(g, 4) for g in rep["gains"]] == [-3.395, 2.416, -1.1, 1.2595]
    assert rep["switching_normal"]["angle_deg"] < 1e-6
    pairs = rep["barrier_pairs"]
    assert len(pairs) == 3
    for p in pairs:
        assert {"level", "control", "c_over_e", "bound", "threshold", "ok"} <= set(p)
        assert math.isclose(p["c_over_e"], 1 / 0.6, rel_tol=1e-6) and p["ok"] is False
    text = CliRunner().invoke(cli, ["design", str(PAPER_CONFIGS / "double_pendulum_literal.yaml")])
    assert text.exit_code == 0 and "below the bound" in text.stdout
