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
from hybridstab.config import load_experiment
from hybridstab.workflows.reproduce import CLAIM_IDS, default_report_path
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


def _runs(tree):
    """Every entry of the JSON tree that records a survey file (``output``, an .h5) and its ``counts``."""
    if isinstance(tree, dict):
        if str(tree.get("output", "")).endswith(".h5") and "counts" in tree:
            yield tree
        for value in tree.values():
            yield from _runs(value)
    elif isinstance(tree, list):
        for value in tree:
            yield from _runs(value)


def test_json_numbers_are_those_of_the_files_the_runs_wrote(quick):
    """Each survey's counts and captured fraction in the JSON are those of its HDF5 file, read
    here with h5py; the trajectory's capture time is its file's last sample; the derived numbers
    follow from the recorded ones (multiplier = half-map multiplier squared, worst fraction = the
    smallest row)."""
    import h5py

    claims = quick["doc"]["claims"]
    runs = list(_runs(claims))
    assert len(runs) >= 20
    for run in runs:
        with h5py.File(run["output"], "r") as f:
            outcome = f["basin/outcome"] if "basin" in f else f["samples/outcome"]     # a grid's, a sample's
            names = [str(n) for n in outcome.attrs["names"]]
            codes = outcome[()].ravel()
        assert run["counts"] == {n: int(np.count_nonzero(codes == k)) for k, n in enumerate(names)}, run["output"]
        assert run["n_points"] == codes.size, run["output"]
        if "captured_fraction" in run:
            assert run["captured_fraction"] == run["counts"]["captured"] / codes.size, run["output"]
    hybrid = claims["C11"]["hybrid"]
    with h5py.File(hybrid["output"], "r") as f:
        t = f["trajectory/t"][()]
        assert str(f.attrs["outcome"]) == hybrid["outcome"] == "captured"
    assert hybrid["t_capture"] == hybrid["t_end"] == pytest.approx(t[-1], abs=1e-9)
    phase = claims["C2"]["phase"]["library"]
    assert 0 < phase["multiplier"] < 1
    assert phase["multiplier"] == pytest.approx(phase["half_multiplier"] ** 2, rel=1e-9)
    robust = claims["robustness"]
    assert robust["worst_fraction"] == min(r["captured_fraction"] for r in robust["rows"])
    for band in (claims["C5"]["width"], claims["C5"]["length"]):      # one run of points around the centre
        assert band["runs"] == 1 and band["length"] == pytest.approx(band["hi"] - band["lo"], abs=1e-12)
        assert band["length"] == pytest.approx((band["n_points"] - 1) * band["spacing"], abs=1e-12)


def _pixels_of(image, colour) -> int:
    """How many pixels of an RGB(A) float image have ``colour`` (a matplotlib colour), to 1.5/255."""
    from matplotlib.colors import to_rgb

    return int(np.count_nonzero(np.all(np.abs(image[..., :3] - to_rgb(colour)) <= 1.5 / 255, axis=-1)))


def test_figures_are_images_of_their_data(quick):
    """Every figure decodes as a PNG with content; the three basin maps side by side show the
    captured colour on the share of their area that the three surveys captured."""
    import matplotlib.image as mpimg

    from hybridstab.plots.style import OUTCOME_COLORS

    out = quick["out"]
    for name in ("basin_linear_vs_hybrid.png", "normal_form_phase.png", "double_pendulum_hybrid_trajectory.png",
                 "double_pendulum_literal_trajectory.png", "double_pendulum_barriers_only_trajectory.png"):
        image = mpimg.imread(out / name)
        assert image.shape[:2][::-1] == _png_size(out / name), name
        assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50, f"{name} is (nearly) blank"
    claims = quick["doc"]["claims"]
    panels = (claims["C5"]["map_big"], claims["C6"]["literal_big"], claims["C6"]["hybrid_big"])
    captured = sum(p["counts"]["captured"] for p in panels) / sum(p["n_points"] for p in panels)
    image = mpimg.imread(out / "basin_linear_vs_hybrid.png")
    green, grey = _pixels_of(image, OUTCOME_COLORS["captured"]), _pixels_of(image, OUTCOME_COLORS["escaped"])
    assert green / (green + grey) == pytest.approx(captured, abs=0.005)
    assert 0 < captured < 1          # both colours are there to count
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


# --------------------------------------------------------------------------------------------
# verdicts: the JSON's verdict is its criterion applied to its inputs
# --------------------------------------------------------------------------------------------

def test_each_verdict_is_its_function_of_the_recorded_inputs(quick):
    from hybridstab.workflows.reproduce.verdicts import CRITERIA, decide

    for cid in CLAIM_IDS:
        c = quick["doc"]["claims"][cid]
        assert c["criterion"] == CRITERIA[cid]
        assert decide(cid, c["verdict_inputs"]) == c["verdict"], cid


def test_report_has_the_criteria_table(quick):
    from hybridstab.workflows.reproduce.report import inputs_text

    text = quick["report"].read_text()
    section = text.split("## Criteria", 1)[1].split("\n## ", 1)[0]
    for cid in CLAIM_IDS:
        c = quick["doc"]["claims"][cid]
        row = re.search(rf"^\| \[{cid}\]\(#{cid.lower()}\) \| (.*) \| (.*) \| (.*) \|$", section, re.M)
        assert row, f"no criteria row for {cid}"
        assert row.group(1) == c["criterion"].replace("|", "\\|")
        assert row.group(2) == inputs_text(c["verdict_inputs"]).replace("|", "\\|")
        assert c["verdict"] in row.group(3)


# --------------------------------------------------------------------------------------------
# interpretive sentences follow the numbers: change a number, the sentence changes
# --------------------------------------------------------------------------------------------

def _claim(quick, cid):
    import copy

    return copy.deepcopy(quick["doc"]["claims"][cid])


def _text(lines) -> str:
    return "\n".join(lines)


def test_c8_survey_sentence_follows_the_counts(quick, tmp_path):
    from hybridstab.workflows.reproduce.report import Links, sec_c8

    c = _claim(quick, "C8")
    assert c["survey"]["counts"]["escaped"] == 0 and c["survey"]["counts"]["captured"] == 0
    assert "none captured" in _text(sec_c8(c, Links(tmp_path))) and "none escaped" in _text(sec_c8(c, Links(tmp_path)))
    c["survey"]["counts"] |= {"escaped": 3, "captured": 2}
    text = _text(sec_c8(c, Links(tmp_path)))
    assert "none escaped" not in text and "3 escaped or diverged" in text
    assert "none captured" not in text and "2 captured" in text


def test_c2_contraction_and_stability_follow_the_numbers(quick, tmp_path):
    from hybridstab.workflows.reproduce.report import Links, sec_c2

    c = _claim(quick, "C2")
    text = _text(sec_c2(c, Links(tmp_path)))
    assert "a contraction" in text and "both of modulus < 1" in text
    c["phase"]["simulation"]["slope_range"] = [0.9, 1.2]
    c["phase"]["simulation"]["multiplier"] = 1.05
    c["stable"] = False
    text = _text(sec_c2(c, Links(tmp_path)))
    assert "a contraction," not in text and "not a contraction" in text
    assert "not both of modulus < 1" in text and "Stability NOT shown" in text


def test_c6_below_threshold_is_checked(quick, tmp_path):
    from hybridstab.workflows.reproduce.report import Links, sec_c6

    c = _claim(quick, "C6")
    assert not c["variants_reproducing"]
    assert "even below the actual threshold" in _text(sec_c6(c, Links(tmp_path)))
    pairs = c["variants"][0]["pairs"]
    for p in pairs:                      # between the actual threshold and the Table I bound
        p["c_over_e"] = (p["threshold"] + c["table1_bound"]) / 2
    text = _text(sec_c6(c, Links(tmp_path)))
    assert "below the bound" in text and "even below the actual threshold" not in text
    for p in pairs:
        p["c_over_e"] = c["table1_bound"] * 1.5
    text = _text(sec_c6(c, Links(tmp_path)))
    assert "below the bound 5" not in text and "every barrier pair is below" not in text


def test_c1_threshold_sentence_follows_the_rows(quick, tmp_path):
    from hybridstab.workflows.reproduce.report import Links, sec_c1

    c = _claim(quick, "C1")
    assert "In every row it is below the Table I bound" in _text(sec_c1(c, Links(tmp_path)))
    c["rows"][0]["threshold"] = c["rows"][0]["computed"] + 1.0
    text = _text(sec_c1(c, Links(tmp_path)))
    assert "In every row" not in text and f"not for λ = {c['rows'][0]['lambda']:g}" in text


def test_c9_and_c10_sentences_follow_the_numbers(quick, tmp_path):
    from hybridstab.workflows.reproduce.report import Links, sec_c9, sec_c10

    c9 = _claim(quick, "C9")
    c9["larger_exits_work"] = []
    assert "Yes: no tested exit radius² above 0.005" in _text(sec_c9(c9, Links(tmp_path)))
    for r in c9["no_hysteresis_rows"]:
        r["captured_fraction"] = 1.0
    assert "hand-over fails" not in _text(sec_c9(c9, Links(tmp_path)))
    c10 = _claim(quick, "C10")
    assert c10["never_escaped"]
    assert "No trajectory escaped at any σ" in _text(sec_c10(c10, Links(tmp_path)))
    c10["never_escaped"] = False
    c10["rows"][-1]["escaped_fraction"] = 0.5
    c10["rows"][-1]["counts"]["escaped"] = 4
    text = _text(sec_c10(c10, Links(tmp_path)))
    assert "No trajectory escaped" not in text and f"σ = {c10['rows'][-1]['sigma']:g}: 4" in text


def test_refinement_sentence_follows_the_spreads():
    from hybridstab.workflows.reproduce.report import _refinement_text

    def rows(widths, dts=(0.01, 0.005, 0.002, 0.001)):
        return [{"dt": dt, "period": 0.35, "cycle_max_distance": [0.07, 0.07 + w]} for dt, w in zip(dts, widths)]

    assert "switching jitter" in _refinement_text(rows([0.0113, 0.0066, 0.0024, 0.0011]))
    assert "does not shrink" in _refinement_text(rows([0.0144, 0.026, 0.028, 0.0312]))
    less = _refinement_text(rows([0.0144, 0.012, 0.011, 0.010]))
    assert "less than in proportion" in less and "jitter" not in less
    assert "not at every refinement" in _refinement_text(rows([0.0144, 0.016, 0.011, 0.001]))


def test_c4_control_direction_sentence_follows_the_number(quick, tmp_path):
    from hybridstab.workflows.reproduce.report import Links, sec_c4

    c = _claim(quick, "C4")
    assert "not v itself" in _text(sec_c4(c, Links(tmp_path)))
    c["on_control_direction"] = 1e-12
    text = _text(sec_c4(c, Links(tmp_path)))
    assert "not v itself" not in text and "h contains v as well" in text


# --------------------------------------------------------------------------------------------
# figures: small, stable copies
# --------------------------------------------------------------------------------------------

def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", path
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def test_small_copy_is_small_stable_and_not_rewritten(quick, tmp_path):
    import os

    from hybridstab.workflows.reproduce.figures import COPY_MAX_WIDTH, write_small_copy

    src = quick["out"] / "double_pendulum_hybrid_trajectory.png"
    assert _png_size(src)[0] > COPY_MAX_WIDTH
    dst = write_small_copy(src, tmp_path / "docs" / "figures" / "t.png")
    w, h = _png_size(dst)
    sw, sh = _png_size(src)
    assert w == COPY_MAX_WIDTH and abs(h - sh * w / sw) <= 1
    assert dst.stat().st_size <= 150_000
    data, mtime = dst.read_bytes(), dst.stat().st_mtime_ns
    os.utime(dst, ns=(mtime - 10**9, mtime - 10**9))
    write_small_copy(src, dst)
    assert dst.read_bytes() == data and dst.stat().st_mtime_ns == mtime - 10**9, "an unchanged copy was rewritten"
    assert b"tIME" not in data and b"Software" not in data


def test_figures_carry_no_time_stamp_or_version(quick):
    data = (quick["out"] / "basin_linear_vs_hybrid.png").read_bytes()
    assert b"Matplotlib version" not in data and b"tIME" not in data


def test_quick_report_writes_no_copies_and_links_its_own_figures(quick):
    assert "figure_copies" not in quick["doc"]
    assert not (quick["out"] / "docs").exists()


def test_full_report_links_the_copies(quick, tmp_path):
    """Rendered with copies, every figure the report shows links its copy, none the original."""
    import copy

    from hybridstab.workflows.reproduce.report import relative, render_report, report_figures

    doc = copy.deepcopy(quick["doc"])
    figures = report_figures(doc)
    assert len(figures) >= 6
    doc["figure_copies"] = {f: str(tmp_path / "docs" / "figures" / Path(f).name) for f in figures}
    text = render_report(doc, tmp_path / "REPRODUCTION.md")
    for f in figures:
        assert f"](docs/figures/{Path(f).name})" in text
        assert f"]({relative(f, tmp_path)})" not in text, f"{f} is linked, not its copy"


# --------------------------------------------------------------------------------------------
# the committed REPRODUCTION.md: its figures, its pointers, its numbers
# --------------------------------------------------------------------------------------------

COMMITTED = REPO / "REPRODUCTION.md"
STALE = ("REPRODUCTION.md is stale: {what}. Run `hybridstab reproduce` from the repository root and commit "
         "REPRODUCTION.md together with docs/figures/.")


def _links(text: str) -> list[str]:
    return [m.group(1) for m in re.finditer(r"\]\(([^)\s]+)\)", text) if not m.group(1).startswith("#")]


def test_committed_report_is_a_full_run_whose_links_resolve_inside_the_repository():
    text = COMMITTED.read_text()
    assert "Quick mode" not in text
    links = _links(text)
    assert links
    for target in links:
        assert "://" not in target and not target.startswith("/"), target
        path = (REPO / target).resolve()
        assert path.is_relative_to(REPO), f"{target} points outside the repository"
        assert path.is_file(), f"{target} does not exist"
        assert not path.is_relative_to(REPO / "results"), f"{target} is under results/, which is not committed"


def test_committed_figures_are_small_and_all_linked():
    text = COMMITTED.read_text()
    images = [m.group(1) for m in re.finditer(r"!\[[^\]]*\]\(([^)]+)\)", text)]
    assert len(images) >= 4 and all(i.startswith("docs/figures/") for i in images), images
    figures = sorted((REPO / "docs" / "figures").glob("*.png"))
    assert figures, "no docs/figures/*.png"
    linked = set(_links(text))
    for f in figures:
        assert f.stat().st_size <= 150_000, f"{f.name}: {f.stat().st_size} bytes"
        assert _png_size(f)[0] <= 900, f.name
        assert f"docs/figures/{f.name}" in linked, f"docs/figures/{f.name} is not linked from REPRODUCTION.md"


def _tracked_text_files() -> list[Path]:
    import subprocess

    try:
        out = subprocess.run(["git", "-C", str(REPO), "ls-files"], capture_output=True, text=True, timeout=30)
        names = out.stdout.split() if out.returncode == 0 else []
    except OSError:
        names = []
    if not names:
        skip = {".git", ".venv", "results", "build", "__pycache__"}
        names = [str(p.relative_to(REPO)) for p in REPO.rglob("*") if p.is_file()
                 and not skip & set(p.relative_to(REPO).parts)]
    files = []
    for n in names:
        p = REPO / n
        if p.suffix in {".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".cfg"} and p.is_file():
            files.append(p)
    return files


def test_nothing_points_outside_the_repository():
    # the patterns are assembled so this file does not match itself
    forbidden = ["NOTES" + ".md", "DESIGN" + ".md", "STYLE" + ".md", "../" + "shared", "/" + "work/", "/" + "root/"]
    found = []
    for p in _tracked_text_files():
        text = p.read_text(errors="replace")
        found += [f"{p.relative_to(REPO)}: {f}" for f in forbidden if f in text]
    assert not found, found


def test_paths_named_in_the_docs_exist():
    pattern = re.compile(r"`((?:hybridstab|configs|docs|tests|cli|benchmarks)/[\w./-]+\.(?:py|yaml|md|png))`")
    docs = [REPO / "REPRODUCTION.md", REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    missing = []
    for doc in docs:
        for m in pattern.finditer(doc.read_text()):
            if not (REPO / m.group(1)).exists():
                missing.append(f"{doc.relative_to(REPO)}: {m.group(1)}")
    assert not missing, missing


def _section_of(text: str, heading: str) -> str:
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start:] if end < 0 else text[start:end]


def _agrees(printed: str, value: float) -> bool:
    """``printed`` is ``value`` to the digits printed (half a unit of the last printed digit)."""
    mantissa, _, exponent = printed.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    tol = 0.5 * 10.0 ** (-decimals) * 10.0 ** (int(exponent) if exponent else 0)
    return abs(float(printed) - value) <= tol * (1 + 1e-9) + 1e-15


def _check(printed: str, value: float, what: str) -> None:
    assert _agrees(printed, value), STALE.format(what=f"{what} reads {printed}, a quick run computes {value!r}")


def test_committed_numbers_agree_with_a_quick_run(quick):
    """The numbers of REPRODUCTION.md that do not depend on the grid sizes (the same in --quick and in a
    full run: Table I, the normal-form cycle, the gains, the switching normal, the barrier pairs' c/e,
    the Fig. 4 trajectories, the design neighbourhood's c/e) against the quick run's reproduction.json."""
    text = COMMITTED.read_text()
    claims = quick["doc"]["claims"]
    num = r"(-?\d+(?:\.\d+)?(?:e[+-]?\d+)?)"

    # summary rows: the verdicts of the grid-independent claims, and their key numbers
    for cid in ("C1", "C2", "C3", "C4", "C11"):
        row = re.search(rf"^\| \[{cid}\]\(#{cid.lower()}\) \|.*\| (.*) \| (.*) \|$", text, re.M)
        assert row, STALE.format(what=f"no summary row for {cid}")
        assert claims[cid]["verdict"] in row.group(1), STALE.format(what=f"{cid}'s verdict is {row.group(1)}")
    for cid in ("C1", "C2", "C11"):
        assert f"| {claims[cid]['key'].replace('|', chr(92) + '|')} |" in text, \
            STALE.format(what=f"{cid}'s key number is not \"{claims[cid]['key']}\"")

    # C1: the Table I rows
    c1 = _section_of(text, "## C1 — ")
    for r in claims["C1"]["rows"]:
        row = re.search(rf"^\| {r['lambda']:g} \| [\d.]+ \| {num} \| {num}(?: ≠)? \| \S+ \| {num} \| {num} \|$", c1, re.M)
        assert row, STALE.format(what=f"no Table I row for λ = {r['lambda']:g}")
        _check(row.group(1), r["computed"], f"C1 bound at λ = {r['lambda']:g}")
        _check(row.group(2), r["rounded"], f"C1 rounded bound at λ = {r['lambda']:g}")
        _check(row.group(3), r["threshold"], f"C1 threshold at λ = {r['lambda']:g}")
        _check(row.group(4), r["multiplier_at_bound"], f"C1 multiplier at λ = {r['lambda']:g}")

    # C2: the cycle of the normal form
    c2, phase = _section_of(text, "## C2 — "), claims["C2"]["phase"]
    m = re.search(rf"half map has the fixed point u\* = {num} .*?period {num}; direct simulation .*? u\* = {num}, "
                  rf"period {num}", c2)
    assert m, STALE.format(what="C2's cycle sentence is missing")
    for g, value, what in zip(m.groups(), (phase["library"]["fixed_point_u"], phase["library"]["period"],
                                           phase["simulation"]["fixed_point_u"], phase["simulation"]["period"]),
                              ("u* (library)", "period (library)", "u* (simulation)", "period (simulation)")):
        _check(g, value, f"C2 {what}")
    m = re.search(rf"return-map multiplier {num} \(library\), {num} \(simulation\)", c2)
    assert m, STALE.format(what="C2's multipliers are missing")
    _check(m.group(1), phase["library"]["multiplier"], "C2 multiplier (library)")
    _check(m.group(2), phase["simulation"]["multiplier"], "C2 multiplier (simulation)")

    # C3: the gains
    c3 = _section_of(text, "## C3 — ")
    for label, key in (("computed (§IV formula, `place_poles_paper`)", "gains"),
                       ("`scipy.signal.place_poles` (γ = −K)", "scipy_place_poles_gains")):
        row = re.search(rf"^\| {re.escape(label)} \| (.*) \|$", c3, re.M)
        assert row, STALE.format(what=f"C3 row {label} is missing")
        for printed, value in zip(row.group(1).split(" | "), claims["C3"][key], strict=True):
            _check(printed, value, f"C3 {key}")

    # C4: the switching normal and the control direction
    c4 = _section_of(text, "## C4 — ")
    m = re.search(r"scaled onto the paper's, is \(([^)]*)\)", c4)
    assert m, STALE.format(what="C4's computed normal is missing")
    for printed, value in zip(m.group(1).split(", "), claims["C4"]["computed_normal"], strict=True):
        _check(printed, value, "C4 computed normal")
    m = re.search(rf"control direction\" v = \([^)]*\): {num}", c4)
    assert m, STALE.format(what="C4's |n·v| is missing")
    _check(m.group(1), claims["C4"]["on_control_direction"], "C4 |n·v|")

    # C6: every reading's and the working design's pairs' c/e (from `hybridstab design`)
    c6 = _section_of(text, "## C6 — ")
    for v in claims["C6"]["variants"]:
        row = re.search(rf"^\| {re.escape(v['reading'])} \|.*\| ([^|]*) \|$", c6, re.M)
        assert row, STALE.format(what=f"C6 reading {v['reading']!r} is missing")
        printed = re.findall(num + r" \(", row.group(1))
        assert len(printed) == len(v["pairs"]), STALE.format(what=f"C6 reading {v['reading']!r} has other pairs")
        for p_text, p in zip(printed, v["pairs"]):
            assert f"{p['c_over_e']:.3g}" == p_text, STALE.format(
                what=f"C6 {v['reading']!r}: pair c/e {p_text}, a quick run computes {p['c_over_e']:.3g}")
    hyb = ", ".join(f"{p['c_over_e']:.3g}" for p in claims["C6"]["hybrid_pairs"])
    assert hyb in _section_of(c6, "(c)"), STALE.format(what=f"C6(c) does not list the pairs' c/e {hyb}")

    # C11: the two Fig. 4 trajectories
    c11, h, l = _section_of(text, "## C11 — "), claims["C11"]["hybrid"], claims["C11"]["literal"]
    m = re.search(rf"\*\*Working design\*\*.*?\*\*(\w+)\*\* at t = {num} after (\d+) switches \((\d+) mode runs\); "
                  rf"first entry into the linear patch at t = {num}, (\d+) entr\w+ in all; final distance {num}", c11)
    assert m, STALE.format(what="C11's working-design sentence is missing")
    assert m.group(1) == h["outcome"], STALE.format(what=f"C11 working design {m.group(1)}, quick: {h['outcome']}")
    _check(m.group(2), h["t_capture"] if h["t_capture"] is not None else h["t_end"], "C11 working design t")
    assert (int(m.group(3)), int(m.group(4)), int(m.group(6))) == (h["switches"], h["mode_runs"], h["linear_entries"]), \
        STALE.format(what="C11 working design switches / mode runs / entries")
    _check(m.group(5), h["first_linear_entry"], "C11 first linear entry")
    _check(m.group(7), h["final_distance"], "C11 final distance")
    m = re.search(rf"\*\*Literal design\*\*.*?\*\*(\w+)\*\* at t = {num} after (\d+) switches \(closest approach "
                  rf"to upright {num}\)", c11)
    assert m, STALE.format(what="C11's literal-design sentence is missing")
    assert m.group(1) == l["outcome"] and int(m.group(3)) == l["switches"], STALE.format(what="C11 literal design")
    _check(m.group(2), l["t_end"], "C11 literal t_end")
    _check(m.group(4), l["min_distance"], "C11 literal closest approach")

    # design neighbourhood: the inner pair's c/e of every cell, the bound and threshold
    nbh, dn = _section_of(text, "## Design neighbourhood"), claims["design_neighbourhood"]
    cells = re.findall(r"\(c/e ([\d.]+)\)", nbh)
    by = {(r["level_scale"], r["control_scale"]): r for r in dn["rows"]}
    expected = [by[(fl, fc)]["inner_c_over_e"] for fl in dn["scales"] for fc in dn["scales"]]
    assert len(cells) == len(expected), STALE.format(what="the design neighbourhood has another grid of scales")
    for printed, value in zip(cells, expected):
        _check(printed, value, "design neighbourhood c/e")
    m = re.search(rf"Table I bound {num}, actual threshold {num}\)", nbh)
    assert m, STALE.format(what="the design neighbourhood's bound is missing")
    _check(m.group(1), dn["bound"], "design neighbourhood bound")
    _check(m.group(2), dn["threshold"], "design neighbourhood threshold")


def test_stale_check_catches_a_changed_number(quick):
    """The check above fails on a number one unit off in its last printed digit (and passes the printed one)."""
    assert _agrees("4.613129", quick["doc"]["claims"]["C1"]["rows"][2]["computed"])
    assert not _agrees("4.613130", quick["doc"]["claims"]["C1"]["rows"][2]["computed"])
    assert _agrees("84.19", 84.19) and not _agrees("84.20", 84.19) and _agrees("9.98e-05", 9.9801e-05)
    assert not _agrees("9.97e-05", 9.9801e-05)


def test_designs_the_tool_finds_remeasure_the_shipped_design_and_read_the_committed_limit_curve(quick):
    """The section is written from the run: the shipped synthesized config re-measured (in quick
    mode on its first 16 points) and the limit curve of the committed JSON, row by row, in the
    quick report and in the committed one (the curve does not depend on the grid sizes)."""
    found = quick["doc"]["claims"]["designs_found"]
    assert found["run"]["n_points"] == 16 and found["u_max"] == 5.0
    assert found["largest_control"] <= found["u_max"] < found["working_largest_control"]
    committed = json.loads((REPO / found["curve_file"]).read_text())
    assert found["curve"] == committed
    limits = [r["u_max"] for r in committed["curve"]]
    assert limits == sorted(limits) and len(limits) >= 3
    for text in (quick["report"].read_text(), COMMITTED.read_text()):
        section = _section_of(text, "## Designs the tool finds")
        assert found["curve_file"] in section and "--u-max " + ",".join(f"{u:g}" for u in limits) in section
        for r in committed["curve"]:
            row = re.search(rf"^\| {r['u_max']:g} \| ([\d.]+)% \[([\d.]+)%, ([\d.]+)%\] of {r['n']} \|", section, re.M)
            assert row, STALE.format(what=f"no limit curve row for U = {r['u_max']:g}")
            for printed, value in zip(row.groups(), (r["fraction"], r["low"], r["high"])):
                _check(printed, 100 * value, f"limit curve at U = {r['u_max']:g}")
    section = _section_of(quick["report"].read_text(), "## Designs the tool finds")
    assert f"of 16 {found['sample']['method']} points of the square" in section
    shipped = load_experiment(REPO / "configs/examples/double_pendulum_synthesized_u5.yaml").experiment.controller.linear
    q = np.diag(np.asarray(shipped.lqr.Q, dtype=float))
    for text in (quick["report"].read_text(), COMMITTED.read_text()):
        law = f"the LQR law with Q = diag({', '.join(f'{x:.3g}' for x in q)}) and R = {shipped.lqr.R:g} saturated at 5"
        assert law in _section_of(text, "## Designs the tool finds"), STALE.format(what="the shipped linear law")


def test_the_designs_section_names_the_linear_law_the_config_gives():
    from hybridstab.config.schema import LinearConfig
    from hybridstab.workflows.reproduce.claims import linear_law
    from hybridstab.workflows.reproduce.report import _law_text

    words = lambda **lin: _law_text(linear_law(LinearConfig(**lin)))
    assert words(poles=[-0.4, -0.5, -0.6, -0.7]) == "the paper's linear law"
    assert words(poles=[-1.0, -2.0, -3.0, -4.0]) == "the linear law with poles -1, -2, -3, -4"
    assert words(lqr={"Q": [1.0, 25.5, 0.5, 2.0], "R": 1.0}) == "the LQR law with Q = diag(1, 25.5, 0.5, 2) and R = 1"
    assert words(lqr={"Q": [[1.0, 0.5], [0.5, 1.0]], "R": 1.0}) == words(gains=[1.0, 2.0]) == "its linear law"
