"""``hybridstab reproduce --quick``: one smoke run (tiny grids), its report, JSON, figures and commands."""

from __future__ import annotations

import json
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.workflows.reproduce import CLAIM_IDS, VERDICTS, default_report_path
from hybridstab.workflows.reproduce.claims import interval_around
from hybridstab.workflows.reproduce.steps import fmt_value

REPO = Path(__file__).resolve().parents[1]

# independent references (not read from the package): Table I at lambda = 3 is exactly 4 (b / (b - 1)^3 =
# 2^2 / 3^3 at b = 4) and at lambda = 2 it is 3 + 2 sqrt(2); the paper's gains (§IV).
TABLE1_LAMBDA3 = 4.0
TABLE1_LAMBDA2 = 3.0 + 2.0 * math.sqrt(2.0)
PAPER_GAINS = (-3.395, 2.416, -1.1, 1.2595)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    report = out / "REPRODUCTION.md"
    repo_report = REPO / "REPRODUCTION.md"
    before = repo_report.stat().st_mtime_ns if repo_report.exists() else None
    result = CliRunner().invoke(cli, ["reproduce", "--quick", "--out", str(out), "--report", str(report), "--quiet"])
    after = repo_report.stat().st_mtime_ns if repo_report.exists() else None
    doc = json.loads((out / "reproduction.json").read_text()) if (out / "reproduction.json").exists() else None
    return {"out": out, "report": report, "result": result, "doc": doc, "repo_report_untouched": before == after}


def test_exits_0_and_writes_report_and_json(quick):
    assert quick["result"].exit_code == 0, quick["result"].output + repr(quick["result"].exception)
    assert quick["report"].is_file()
    assert quick["doc"] is not None
    assert quick["repo_report_untouched"], "the quick run must not touch the repository's REPRODUCTION.md"
    assert quick["doc"]["meta"]["quick"] is True
    for cid in CLAIM_IDS:
        assert re.search(rf"^{cid}\s+(reproduced|partly|not reproduced)\s", quick["result"].output, re.M)


def test_report_has_a_row_and_a_section_per_claim(quick):
    text = quick["report"].read_text()
    assert "Quick mode" in text
    for cid in CLAIM_IDS:
        row = re.search(rf"^\| \[{cid}\]\(#{cid.lower()}\) \|(.*)\|$", text, re.M)
        assert row, f"no summary row for {cid}"
        assert row.group(1).count("|") - row.group(1).count("\\|") == 2, f"summary row of {cid} has the wrong cells"
        assert f"## {cid} — " in text
    assert text.count("Regenerate:") >= len(CLAIM_IDS)
    assert "results/" in text or "is not committed" in text


def test_json_has_numeric_entries(quick):
    claims = quick["doc"]["claims"]
    for cid in CLAIM_IDS:
        c = claims[cid]
        assert c["verdict"] in VERDICTS
        assert c["commands"] and all(cmd.startswith("hybridstab ") for cmd in c["commands"])
    numbers = [claims["C1"]["rows"][0]["computed"], claims["C2"]["phase"]["library"]["multiplier"],
               claims["C5"]["width"]["length"], claims["C5"]["length"]["length"],
               claims["C6"]["literal_big"]["captured_fraction"],
               claims["C7"]["width_ratio"], claims["C8"]["late"]["period"], claims["C9"]["paper_row"]["captured_fraction"],
               claims["C10"]["rows"][0]["captured_fraction"], claims["C11"]["hybrid"]["t_capture"],
               claims["robustness"]["worst_fraction"], quick["doc"]["meta"]["total_seconds"]]
    for x in numbers:
        assert isinstance(x, (int, float)) and math.isfinite(x)


def test_figures_exist(quick):
    out = quick["out"]
    for name in ("basin_linear_vs_hybrid.png", "normal_form_phase.png", "double_pendulum_hybrid_trajectory.png",
                 "double_pendulum_literal_trajectory.png", "double_pendulum_barriers_only_trajectory.png"):
        path = out / name
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    text = quick["report"].read_text()
    assert "](basin_linear_vs_hybrid.png)" in text          # linked relative to the report


def test_c1_against_independent_values(quick):
    rows = {r["lambda"]: r for r in quick["doc"]["claims"]["C1"]["rows"]}
    assert rows[3.0]["computed"] == pytest.approx(TABLE1_LAMBDA3, abs=1e-12)
    assert rows[2.0]["computed"] == pytest.approx(TABLE1_LAMBDA2, abs=1e-12)
    assert rows[2.5]["rounded"] == pytest.approx(4.613) and rows[2.5]["paper"] == pytest.approx(4.614)
    assert not rows[2.5]["matches"]


def test_c3_gains_to_4_decimals(quick):
    gains = quick["doc"]["claims"]["C3"]["gains"]
    assert [round(g, 4) for g in gains] == [round(g, 4) for g in PAPER_GAINS]
    assert quick["doc"]["claims"]["C3"]["verdict"] == "reproduced"


def test_c6_literal_small_and_working_design_full(quick):
    c6 = quick["doc"]["claims"]["C6"]
    assert c6["literal_small"]["captured_fraction"] < 0.2
    assert c6["literal_big"]["captured_fraction"] < 0.2
    assert c6["hybrid_small"]["captured_fraction"] == 1.0
    readings = {v["suffix"] for v in c6["variants"]}
    assert {"", "sign_flipped", "ocr_alpha", "wrap_angles", "normal_form_units"} <= readings
    nf = next(v for v in c6["variants"] if v["suffix"] == "normal_form_units")
    assert all(p["c_over_e"] == pytest.approx(10.0) and p["ok"] for p in nf["pairs"])


def test_stated_commands_regenerate_the_numbers(quick, monkeypatch, tmp_path):
    """Run two of the report's commands as printed: they give the numbers beside them."""
    monkeypatch.chdir(REPO)
    c6 = quick["doc"]["claims"]["C6"]
    cmd = next(v for v in c6["variants"] if v["suffix"] == "wrap_angles")["run"]["command"]
    args = shlex.split(cmd)
    assert args[0] == "hybridstab"
    args[args.index("--out") + 1] = str(tmp_path)          # not the quick run's folder
    res = CliRunner().invoke(cli, args[1:] + ["--json", "--quiet", "--no-plot"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["counts"] == next(v for v in c6["variants"] if v["suffix"] == "wrap_angles")["counts"]
    design = shlex.split(quick["doc"]["claims"]["C3"]["commands"][0])
    res = CliRunner().invoke(cli, design[1:] + ["--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["gains"] == pytest.approx(quick["doc"]["claims"]["C3"]["gains"], abs=0)


def test_default_report_of_quick_is_inside_out():
    assert default_report_path("somewhere", True) == Path("somewhere") / "REPRODUCTION.md"
    assert default_report_path("results", False) == Path("REPRODUCTION.md")


def test_interval_around():
    v = np.linspace(-1.0, 1.0, 21)
    m = np.abs(v) <= 0.3 + 1e-12
    m[-1] = True
    iv = interval_around(v, m)
    assert iv["contains_center"] and iv["lo"] == pytest.approx(-0.3) and iv["hi"] == pytest.approx(0.3)
    assert iv["length"] == pytest.approx(0.6) and iv["runs"] == 2 and iv["outside"] == 1 and not iv["at_end"]
    assert iv["spacing"] == pytest.approx(0.1)
    none = interval_around(v, np.zeros(21, dtype=bool))
    assert not none["contains_center"] and none["length"] == 0.0


@pytest.mark.parametrize("x", [0.0005, 0.001, 5e-6, 0.45, 0.8250000000000001, 2.0, -11.238, 1e-10])
def test_fmt_value_round_trips_through_yaml(x):
    text = fmt_value(x)
    assert "e" not in text.lower()
    assert float(yaml.safe_load(text)) == x


def test_design_neighbourhood_covers_its_grid_and_the_nominal_design_captures(quick):
    """Every (level scale, control scale) pair is run once, and the unscaled design captures the
    whole square (the hybrid baseline of results/baselines.yaml, checked independently there)."""
    nbh = quick["doc"]["claims"]["design_neighbourhood"]
    scales = nbh["scales"]
    pairs = sorted((r["level_scale"], r["control_scale"]) for r in nbh["rows"])
    assert pairs == sorted((a, b) for a in scales for b in scales)
    nominal = next(r for r in nbh["rows"] if r["level_scale"] == r["control_scale"] == 1.0)
    assert nominal["captured_fraction"] == 1.0
