"""Sampled surveys (``sample:``): intervals against closed forms and by coverage, points against
scipy.stats.qmc and their stratification, determinism, extension, precision mode, the file layout
and the refusal of bad specs."""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import numpy as np
import pytest
import yaml
from scipy import stats
from scipy.stats import qmc

from hybridstab.config import ConfigError, load_experiment
from hybridstab.kernel import run_batch
from hybridstab.problem import build_problem
from hybridstab.sampling import LATIN_BLOCK, planned_size, replicate_t, round_sizes, wilson
from hybridstab.sampling.intervals import fraction_of
from hybridstab.initial_conditions import make_design
from hybridstab.surveys import run_survey

from .conftest import REPO, write_yaml

#: a flow whose captured fraction is exactly pi / 6.25 (see the config's description)
DISK = yaml.safe_load((REPO / "configs" / "examples" / "unit_disk_sample.yaml").read_text()) | {"name": "disk"}
DISK_FRACTION = math.pi / 6.25
Z95 = stats.norm.ppf(0.975)


def _disk(tmp_path, name="disk.yaml", **sample):
    tree = copy.deepcopy(DISK)
    tree["sample"].update(sample)
    return write_yaml(tmp_path / name, tree)


# ----------------------------------------------------------------------------- intervals


@pytest.mark.parametrize("count, n", [(0, 10), (10, 10), (3, 10), (81, 263), (500, 1000), (1, 100000)])
def test_wilson_ends_solve_the_score_equation(count, n):
    """The Wilson interval is the set of p with |p_hat - p| <= z sqrt(p (1 - p) / n): its ends are
    the roots of (p_hat - p)^2 = z^2 p (1 - p) / n (or 0 and 1 at the edges)."""
    f = wilson(count, n)
    p_hat = count / n
    a, b, c = 1 + Z95 ** 2 / n, -(2 * p_hat + Z95 ** 2 / n), p_hat ** 2       # the quadratic in p
    roots = np.sort(np.roots([a, b, c]).real)
    assert f.fraction == p_hat and f.method == "wilson"
    assert f.low == pytest.approx(max(0.0, roots[0]), abs=1e-12)
    assert f.high == pytest.approx(min(1.0, roots[1]), abs=1e-12)
    assert f.low <= p_hat <= f.high


def test_wilson_closed_forms_at_the_edges():
    n = 400
    assert wilson(0, n).low == 0.0 and wilson(0, n).high == pytest.approx(Z95 ** 2 / (n + Z95 ** 2), rel=1e-12)
    assert wilson(n, n).high == 1.0 and wilson(n, n).low == pytest.approx(n / (n + Z95 ** 2), rel=1e-12)
    w = wilson(8, 10)                                      # the textbook example: [0.490, 0.943]
    assert (round(w.low, 3), round(w.high, 3)) == (0.490, 0.943)


def test_wilson_coverage_by_simulation_and_exactly():
    """At p = 0.3, n = 200 the 95% Wilson interval covers p in about 95% of samples: by simulation
    over 20000 seeds, and by summing the binomial probabilities of the covering counts."""
    p, n = 0.3, 200
    counts = np.random.default_rng(7).binomial(n, p, size=20000)
    table = {x: wilson(int(x), n) for x in np.unique(counts)}
    covered = np.mean([table[x].low <= p <= table[x].high for x in counts])
    exact = sum(stats.binom.pmf(x, n, p) for x in range(n + 1) if wilson(x, n).low <= p <= wilson(x, n).high)
    assert 0.935 <= exact <= 0.965
    assert abs(covered - exact) < 4 * math.sqrt(exact * (1 - exact) / counts.size)


def test_replicate_t_interval_matches_scipy_and_falls_back_when_replicates_agree():
    f = np.array([0.48, 0.51, 0.50, 0.47, 0.53, 0.49, 0.52, 0.50])
    r = replicate_t(f)
    lo, hi = stats.t.interval(0.95, len(f) - 1, loc=f.mean(), scale=stats.sem(f))
    assert r.method == "student_t" and r.fraction == pytest.approx(f.mean())
    assert (r.low, r.high) == (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    same = replicate_t(np.zeros(8), pooled=(0, 800))
    assert same.method == "wilson" and same.low == 0.0 and same.high == pytest.approx(wilson(0, 800).high)


def test_fraction_of_groups_by_replicate():
    rng = np.random.default_rng(3)
    hits = rng.random(800) < 0.4
    rep = np.arange(800) % 8
    per = np.array([hits[rep == r].mean() for r in range(8)])
    assert fraction_of(hits, rep, 8, 0.95) == replicate_t(per, 0.95, pooled=(int(hits.sum()), 800))
    assert fraction_of(hits, None, 8, 0.95) == wilson(int(hits.sum()), 800, 0.95)


# ----------------------------------------------------------------------------- points


def _design(tmp_path, **sample):
    return make_design(load_experiment(_disk(tmp_path, **sample)).experiment)


@pytest.mark.parametrize("method, engine", [("sobol", qmc.Sobol), ("halton", qmc.Halton)])
def test_qmc_points_are_scipy_scrambled_sequences_interleaved(tmp_path, method, engine):
    d = _design(tmp_path, method=method, n=512, seed=11, scramblings=4)
    x0 = d.points()
    for r in range(4):
        ref = engine(2, scramble=True, rng=np.random.default_rng([11, r])).random(128)
        np.testing.assert_array_equal(x0[r::4], -1.25 + 2.5 * ref)


def test_sobol_replicates_are_balanced(tmp_path):
    """Each scrambled Sobol replicate of 2^m points has one point in each of the 2^m intervals
    [j / 2^m, (j + 1) / 2^m) of every coordinate."""
    d = _design(tmp_path, method="sobol", n=8 * 256, seed=2)
    u = d.unit_points(0, d.n_points)
    for r in range(8):
        for k in range(2):
            cells = np.floor(u[r::8, k] * 256).astype(int)
            assert np.array_equal(np.sort(cells), np.arange(256))


def test_latin_blocks_are_latin_hypercubes(tmp_path):
    d = _design(tmp_path, method="latin", n=8 * 3 * LATIN_BLOCK, seed=5)
    u = d.unit_points(0, d.n_points)
    for r in range(8):
        rep = u[r::8]
        for b in range(3):
            block = rep[b * LATIN_BLOCK:(b + 1) * LATIN_BLOCK]
            for k in range(2):
                assert np.array_equal(np.sort(np.floor(block[:, k] * LATIN_BLOCK).astype(int)), np.arange(LATIN_BLOCK))


def test_uniform_points_are_uniform_and_independent_of_the_seed_only(tmp_path):
    d = _design(tmp_path, method="uniform", n=20000, seed=9)
    u = d.unit_points(0, d.n_points)
    assert np.all((u > 0) & (u < 1))
    for k in range(2):
        assert stats.kstest(u[:, k], "uniform").pvalue > 1e-4
    assert abs(np.corrcoef(u[:, 0], u[:, 1])[0, 1]) < 4 / math.sqrt(u.shape[0])
    other = dataclasses.replace(d, seed=10).unit_points(0, 100)
    assert not np.array_equal(other, u[:100])


def test_normal_coordinates(tmp_path):
    d = _design(tmp_path, method="uniform", n=20000, region={"x": {"normal": {"mean": 0.5, "std": 0.2}},
                                                             "y": {"min": 0.0, "max": 1.0}})
    x = d.points()[:, 0]
    assert stats.kstest(x, "norm", args=(0.5, 0.2)).pvalue > 1e-4


@pytest.mark.parametrize("method", ["uniform", "sobol", "halton", "latin"])
def test_points_are_a_pure_function_of_seed_and_index(tmp_path, method):
    """Any cut into tiles gives the same points, and a larger run starts with the smaller one's."""
    small = _design(tmp_path, method=method, n=1024)
    big = small.with_size(4096)
    whole = big.points()
    cuts = [0, 1, 7, 64, 500, 1023, 1024, 3000, 4096]
    np.testing.assert_array_equal(np.concatenate([big.points(a, b) for a, b in zip(cuts, cuts[1:])]), whole)
    np.testing.assert_array_equal(small.points(), whole[:1024])


def test_sizes_are_rounded_to_whole_replicates():
    assert planned_size("uniform", 10000, 8) == 10000
    assert planned_size("sobol", 10000, 8) == 8 * 2048
    assert planned_size("halton", 10001, 8) == 10008
    assert planned_size("latin", 10000, 8) == 8 * LATIN_BLOCK * 20
    assert round_sizes("sobol", 10000, 8, 200000) == [16384, 32768, 65536, 131072]
    assert round_sizes("uniform", 100, 8, 1000) == [100, 200, 400, 800, 1000]


# ----------------------------------------------------------------------------- surveys


def test_the_disk_fraction_is_estimated_within_its_interval(tmp_path):
    for method in ("uniform", "sobol", "halton", "latin"):
        r = run_survey(load_experiment(_disk(tmp_path, method=method, n=4096)))
        f = r.summary()["fractions"]["captured"]
        assert f["low"] <= DISK_FRACTION <= f["high"], (method, f)
        assert r.counts["bounded"] == r.counts["diverged"] == 0


@pytest.mark.parametrize("method, replicated", [("uniform", False), ("sobol", True)])
def test_interval_coverage_through_the_pipeline(tmp_path, method, replicated):
    """Over 400 seeds, the 95% interval of the disk's captured fraction (256 points each) covers
    pi / 6.25 in 92% to 98% of the runs (a 95% coverage gives 95 +- 1.1%)."""
    exp = load_experiment(_disk(tmp_path, method=method, n=256)).experiment
    problem = build_problem(exp)
    design = make_design(exp)
    covered = 0
    for seed in range(400):
        d = dataclasses.replace(design, seed=seed)
        hits = run_batch(problem, d.points()).outcome == 0
        f = fraction_of(hits, d.replicate(0, d.n_points) if replicated else None, d.replicates, 0.95)
        covered += f.low <= DISK_FRACTION <= f.high
    assert 0.92 <= covered / 400 <= 0.98


def test_results_do_not_depend_on_threads_or_tiles(tmp_path):
    import numba

    cfg = _disk(tmp_path, method="latin", n=700)
    loaded = load_experiment(cfg, ["noise.sigma=0.01", "noise.seed=4"])
    a = run_survey(loaded, threads=1, tile_size=37)
    b = run_survey(loaded, threads=numba.config.NUMBA_NUM_THREADS, tile_size=5000)
    for f, array in a.points.items():
        np.testing.assert_array_equal(array, getattr(b.points, f.name))
    assert a.summary()["fractions"] == b.summary()["fractions"]


def test_precision_mode_stops_at_the_closed_form_size(tmp_path):
    """Every point of a stable linear flow is captured, so each fraction is 0 or 1 and its Wilson
    half-width z^2 / (2 (n + z^2)): with precision 0.005 the first size of 100, 200, 400, ... with
    n >= z^2 (1 / (2 * 0.005) - 1) = 380.3 is 400; with precision 1e-4 and n_max 1000 it stops
    unmet at 1000."""
    tree = {"name": "stable", "plant": {"model": "linear_2d", "params": {"a11": -1.0, "a12": 0.0, "a21": 0.0,
                                                                         "a22": -2.0, "b1": 0.0, "b2": 1.0}},
            "integrator": {"dt": 0.05, "t_max": 30.0}, "classify": {"capture_radius2": 1e-6},
            "sample": {"n": 100, "region": {"x1": {"min": -1, "max": 1}, "x2": {"min": -1, "max": 1}},
                       "precision": 0.005}}
    need = Z95 ** 2 * (1 / (2 * 0.005) - 1)
    assert 200 < need <= 400
    r = run_survey(load_experiment(write_yaml(tmp_path / "s.yaml", tree)))
    s = r.summary()["sample"]
    assert (s["rounds"], s["n"], s["precision_met"]) == ([100, 200, 400], 400, True)
    assert r.counts["captured"] == 400
    tree["sample"].update(precision=1e-4, n_max=1000)
    s = run_survey(load_experiment(write_yaml(tmp_path / "s.yaml", tree))).summary()["sample"]
    assert (s["rounds"], s["n"], s["precision_met"], s["n_max"]) == ([100, 200, 400, 800, 1000], 1000, False, 1000)


# ----------------------------------------------------------------------------- files and CLI


def test_extension_reuses_the_earlier_points_bitwise(tmp_path):
    from hybridstab.io.results import ResultExistsError, read_sample_points
    from hybridstab.surveys import run_to_file

    out = tmp_path / "out" / "disk.h5"
    first = run_to_file(load_experiment(_disk(tmp_path, method="sobol", n=512)), out)
    before, _ = read_sample_points(out)
    with pytest.raises(ResultExistsError, match="--resume to extend"):
        run_to_file(load_experiment(_disk(tmp_path, method="sobol", n=1024)), out)
    second = run_to_file(load_experiment(_disk(tmp_path, method="sobol", n=1024)), out, resume=True)
    assert (first.computed_points, second.computed_points, second.n_points) == (512, 512, 1024)
    after, _ = read_sample_points(out)
    for f, array in before.items():
        np.testing.assert_array_equal(getattr(after, f.name)[:512], array)
    fresh = run_survey(load_experiment(_disk(tmp_path, method="sobol", n=1024)))
    for f, array in fresh.points.items():
        np.testing.assert_array_equal(getattr(after, f.name), array)
    # another sample (seed) is not extended from it
    with pytest.raises(ResultExistsError, match="already exists"):
        run_to_file(load_experiment(_disk(tmp_path, method="sobol", n=2048, seed=2)), out, resume=True)


def test_an_interrupted_precision_run_resumes_to_the_same_result(tmp_path):
    from hybridstab.surveys import run_to_file

    cfg = _disk(tmp_path, method="uniform", n=300, precision=0.02)
    out = tmp_path / "out" / "disk.h5"
    asked = {"n": 0}

    def stop():
        asked["n"] += 1
        return asked["n"] > 3

    part = run_to_file(load_experiment(cfg), out, tile_size=100, should_stop=stop)
    assert part.interrupted and not out.exists()
    done = run_to_file(load_experiment(cfg), out, resume=True)
    fresh = run_survey(load_experiment(cfg))
    assert done.result.summary()["sample"] == fresh.summary()["sample"]
    for f, array in fresh.points.items():
        np.testing.assert_array_equal(getattr(done.result.points, f.name), array)


def test_hdf5_layout_of_a_sampled_result(tmp_path):
    import h5py
    import xarray as xr

    from hybridstab.io.results import write_result

    tree = copy.deepcopy(DISK)
    tree["classify"]["targets"] = {"far": [3.0, 3.0]}
    tree["sample"].update(method="halton", n=256, scramblings=4)
    loaded = load_experiment(write_yaml(tmp_path / "t.yaml", tree))
    r = run_survey(loaded)
    path = write_result(tmp_path / "t.h5", r)
    summary = r.summary()
    with h5py.File(path, "r") as f:
        g = f["samples"]
        assert "basin" not in f
        np.testing.assert_array_equal(g["x0"][()], make_design(loaded.experiment).points())
        np.testing.assert_array_equal(g["replicate"][()], np.arange(256) % 4)
        for name in ("outcome", "time_to_capture", "final_mode", "switches", "steps", "target"):
            assert g[name].shape == (256,)
        assert g["final_state"].shape == (256, 2)
        assert (g.attrs["method"], int(g.attrs["n"]), int(g.attrs["replicates"])) == ("halton", 256, 4)
        assert json.loads(g.attrs["region"])["x"] == {"min": -1.25, "max": 1.25}
    ds = xr.open_dataset(path, group="samples", engine="h5netcdf")
    cats = [str(c) for c in ds["category"].values]
    assert cats == ["captured", "bounded", "escaped", "diverged", "captured_by_target", "captured_by_far"]
    assert float(ds["fraction"].sel(category="captured")) == summary["fractions"]["captured"]["fraction"]
    assert float(ds["fraction_high"].sel(category="escaped")) == summary["fractions"]["escaped"]["high"]
    assert int((ds["outcome"] == 0).sum()) == summary["counts"]["captured"]
    assert float(ds["fraction"].sel(category="captured_by_far")) == 0.0


def test_cli_run_show_json_and_note(tmp_path):
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    cfg = _disk(tmp_path, method="sobol", n=1000)
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path / "o"), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["n_points"] == 1024 and doc["sample"]["n_requested"] == 1000
    assert set(doc["fractions"]["captured"]) == {"fraction", "low", "high", "method"}
    assert doc["fractions"]["captured"]["method"] == "student_t"
    shown = CliRunner().invoke(cli, ["show", str(tmp_path / "o" / "disk.h5")])
    assert shown.exit_code == 0
    assert "rounded up to 1024" in shown.output and "[" in shown.output and "student_t" in shown.output
    grid = CliRunner().invoke(cli, ["run", str(_grid_disk(tmp_path)), "--out", str(tmp_path / "o"), "--no-plot"])
    assert grid.exit_code == 0, grid.output
    assert "deterministic area estimate" in grid.output


def _grid_disk(tmp_path):
    tree = copy.deepcopy(DISK)
    del tree["sample"]
    tree["name"] = "disk_grid"
    tree["grid"] = {"axes": {"x": {"min": -1.25, "max": 1.25, "n": 9}, "y": {"min": -1.25, "max": 1.25, "n": 9}}}
    return write_yaml(tmp_path / "grid.yaml", tree)


@pytest.mark.parametrize("change, key", [
    ({"n": 0}, "sample.n"),
    ({"method": "sobel"}, "sample.method"),
    ({"region": {"x": {"min": 1.0, "max": 1.0}}}, "sample.region.x"),
    ({"region": {"x": {"normal": {"mean": 0.0, "std": 0.0}}}}, "sample.region.x.normal.std"),
    ({"fixed": {"x": 0.0}}, "sample.fixed.x"),
    ({"precision": 0.0}, "sample.precision"),
    ({"precision": -1.0}, "sample.precision"),
    ({"n_max": 5000}, "sample"),
    ({"region": {"z": {"min": 0.0, "max": 1.0}}}, "sample.region.z"),
    ({"seed": True}, "sample.seed"),
])
def test_bad_sample_specs_exit_2_naming_the_key(tmp_path, change, key):
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    cfg = _disk(tmp_path, **change)
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    assert f"key {key}" in res.output and str(cfg) in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()


def test_grid_and_sample_are_exclusive(tmp_path):
    tree = copy.deepcopy(DISK)
    tree["grid"] = {"axes": {"x": {"min": -1, "max": 1, "n": 3}}}
    with pytest.raises(ConfigError, match="exactly one of grid"):
        load_experiment(write_yaml(tmp_path / "both.yaml", tree))
    del tree["grid"], tree["sample"]
    with pytest.raises(ConfigError, match="exactly one of grid"):
        load_experiment(write_yaml(tmp_path / "none.yaml", tree))


def test_sweep_batch_and_check_of_a_sampled_config(tmp_path):
    """sweep rows carry the interval and draw a curve with error bars; batch tables and CSV show
    the interval; check baselines of a sampled config pass when recomputed and catch a change."""
    import csv

    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    tree = copy.deepcopy(DISK)
    tree["plant"]["params"] = {"R": 1.0}
    tree["plant"]["equations"] = {"x": "-x*(R**2 - x**2 - y**2)", "y": "-y*(R**2 - x**2 - y**2)"}
    cfg = write_yaml(tmp_path / "disk.yaml", tree)
    out = tmp_path / "o"
    runner = CliRunner()
    res = runner.invoke(cli, ["sweep", str(cfg), "--vary", "plant.params.R=0.8,1.0", "--resolution", "2000",
                              "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["rows"]
    for row, radius in zip(rows, (0.8, 1.0)):
        exact = math.pi * radius ** 2 / 6.25
        assert row["n_points"] == 2000 and row["captured"]["method"] == "wilson"
        assert row["captured"]["low"] <= exact <= row["captured"]["high"]
    assert (out / "disk_sweep.png").exists()
    with open(out / "disk_sweep.csv") as fh:
        assert float(next(csv.DictReader(fh))["captured_low"]) == rows[0]["captured"]["low"]

    res = runner.invoke(cli, ["batch", str(cfg), "--out", str(out), "--no-plot"])
    assert res.exit_code == 0, res.output
    with open(out / "batch_summary.csv") as fh:
        row = next(csv.DictReader(fh))
    stored = json.loads(runner.invoke(cli, ["show", str(out / "disk.h5"), "--json"]).stdout)["fractions"]["captured"]
    assert (float(row["captured_low"]), float(row["captured_high"]), row["interval_method"]) == (
        stored["low"], stored["high"], "wilson")
    assert f"[{stored['low']:.4f}, {stored['high']:.4f}]" in res.stdout

    baselines = tmp_path / "baselines.yaml"
    up = runner.invoke(cli, ["check", "--update", "--baselines", str(baselines), str(cfg)])
    assert up.exit_code == 0, up.output
    entry = __import__("yaml").safe_load(baselines.read_text())["baselines"][0]
    assert entry["resolution"] is None and entry["n_points"] == 1024
    assert runner.invoke(cli, ["check", "--baselines", str(baselines)]).exit_code == 0
    tree["plant"]["params"] = {"R": 0.9}                # a smaller basin: 20% fewer captured points
    write_yaml(cfg, tree)
    drift = runner.invoke(cli, ["check", "--baselines", str(baselines)])
    assert drift.exit_code == 1 and "captured" in drift.output


def test_the_shipped_4d_example_is_the_paper_hybrid_design_and_matches_the_configs_page(tmp_path):
    """configs/examples/double_pendulum_hybrid_4d_sample.yaml runs the controller of
    configs/paper/double_pendulum_hybrid.yaml over four sampled coordinates; its first 4096 Sobol
    points give an interval that holds the basin stability docs/configs.md states for the full run."""
    import re

    from .conftest import PAPER_CONFIGS

    cfg = REPO / "configs" / "examples" / "double_pendulum_hybrid_4d_sample.yaml"
    exp = load_experiment(cfg).experiment
    paper = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml").experiment
    assert exp.controller == paper.controller and exp.plant == paper.plant and exp.integrator == paper.integrator
    assert set(exp.sample.region) == {"q1", "q2", "p1", "p2"} and exp.sample.region["p1"].max > 0
    page = (REPO / "docs" / "configs.md").read_text()
    stated = re.search(r"three\s+rounds, 65536 Sobol points.*?: ([0-9.]+)% captured\s+\(95% interval "
                       r"\[([0-9.]+)%, ([0-9.]+)%\]\)", page, re.S)
    assert stated, "docs/configs.md does not state the 4-D example's result"
    value = float(stated.group(1)) / 100
    r = run_survey(load_experiment(cfg, ["sample.n=4096", "sample.precision=null", "sample.n_max=null"]))
    f = r.summary()["fractions"]["captured"]
    assert r.outcome.size == 4096 and f["method"] == "student_t"
    assert f["low"] <= value <= f["high"], (f, value)
    assert float(stated.group(2)) / 100 <= value <= float(stated.group(3)) / 100


def test_a_sweep_without_a_figure_removes_the_stale_one(tmp_path):
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    cfg = _disk(tmp_path, n=256)
    out = tmp_path / "o"
    two = CliRunner().invoke(cli, ["sweep", str(cfg), "--vary", "sample.seed=1,2", "--vary", "integrator.dt=0.05,0.025",
                                   "--out", str(out)])
    assert two.exit_code == 0, two.output
    assert (out / "disk_sweep.png").exists()
    three = CliRunner().invoke(cli, ["sweep", str(cfg), "--vary", "sample.seed=1,2", "--vary", "integrator.dt=0.05",
                                     "--vary", "classify.escape_radius=5,6", "--out", str(out)])
    assert three.exit_code == 0, three.output
    assert not (out / "disk_sweep.png").exists() and (out / "disk_sweep.csv").exists()


def test_plot_redraws_a_sweep_from_its_json(tmp_path):
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    cfg = _disk(tmp_path, n=256)
    out = tmp_path / "o"
    res = CliRunner().invoke(cli, ["sweep", str(cfg), "--vary", "sample.seed=1,2,3", "--out", str(out)])
    assert res.exit_code == 0, res.output
    (out / "disk_sweep.png").unlink()
    redraw = CliRunner().invoke(cli, ["plot", str(out / "disk_sweep.json"), "--out", str(tmp_path / "s.svg")])
    assert redraw.exit_code == 0, redraw.output
    assert b"<svg" in (tmp_path / "s.svg").read_bytes()[:2000]
    (tmp_path / "bad.json").write_text("{}")
    bad = CliRunner().invoke(cli, ["plot", str(tmp_path / "bad.json")])
    assert bad.exit_code == 2 and "not a sweep table" in bad.output
