"""``hybridstab trajectory``: one recorded trajectory, its HDF5 file, its mode table and its figure."""

from __future__ import annotations

import functools
import json
import math

import h5py
import matplotlib.image as mpimg
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import ConfigError, load_experiment
from hybridstab.kernel import engine, run_trajectory
from hybridstab.problem import build_problem
from hybridstab.arguments import parse_x0
from hybridstab.io.trajectories import read_trajectory, write_trajectory
from hybridstab.kernel.record import mode_runs
from hybridstab.trajectory import record_trajectory

from .conftest import PAPER_CONFIGS

LITERAL = PAPER_CONFIGS / "double_pendulum_literal.yaml"
X0 = "2.5,3.6,0,0"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _valid_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 400 and img.shape[1] > 400
    assert np.ptp(img[..., :3]) > 0.5          # not a blank canvas


def _run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The CLI on the paper's literal config, 2 time units from (2.5, 3.6, 0, 0), with --json."""
    out = tmp_path_factory.mktemp("traj")
    h5, png = out / "t.h5", out / "t.png"
    res = _run(["trajectory", str(LITERAL), "--x0", X0, "--t-max", "2", "--h5", str(h5), "--out", str(png),
                "--json"])
    assert res.exit_code == 0, res.output
    return h5, png, json.loads(res.output)


def test_cli_json_summary_and_files(short_run):
    h5, png, summary = short_run
    assert summary["name"] == "double_pendulum_literal"
    assert summary["x0"] == [2.5, 3.6, 0.0, 0.0]
    assert summary["output"] == str(h5) and summary["figure"] == str(png)
    assert summary["t_end"] == pytest.approx(2.0)         # --t-max 2 and (2.5, 3.6) does not escape by then
    assert summary["outcome"] == "bounded"                # so it ran to the horizon inside the bounds
    assert summary["n_mode_runs"] == len(summary["mode_runs"]) >= 2
    assert summary["switches"] >= summary["n_mode_runs"] - 1
    assert h5.exists()
    _valid_png(png)


def test_hdf5_round_trip_equals_run_trajectory(short_run):
    h5, _, summary = short_run
    loaded = load_experiment(LITERAL, ["integrator.t_max=2.0"])
    problem = build_problem(loaded.experiment)
    tr = run_trajectory(problem, np.array([2.5, 3.6, 0.0, 0.0]))
    with h5py.File(h5, "r") as f:
        np.testing.assert_array_equal(f["trajectory/x"][()], tr.x)
        np.testing.assert_array_equal(f["trajectory/t"][()], tr.t)
        np.testing.assert_array_equal(f["trajectory/mode"][()], tr.mode)
        np.testing.assert_array_equal(f["trajectory/u"][()], tr.u)
        assert list(f["trajectory/x"].attrs["state_names"]) == ["q1", "q2", "p1", "p2"]
        d = tr.x - problem.target
        np.testing.assert_allclose(f["trajectory/h"][()], d @ problem.normal, rtol=0, atol=1e-15)
        np.testing.assert_allclose(f["trajectory/distance"][()], np.linalg.norm(d, axis=1), rtol=1e-15)
        a = f.attrs
        assert a["config_sha256"] == loaded.sha256 and a["config"] == loaded.yaml_text
        assert a["outcome"] == tr.outcome_name and int(a["switches"]) == tr.switches
        assert (math.isnan(a["t_capture"]) and math.isnan(tr.t_capture)) or a["t_capture"] == tr.t_capture
        np.testing.assert_array_equal(a["x0"], [2.5, 3.6, 0.0, 0.0])
        for key in ("hybridstab_version", "created", "summary", "state_names", "dt"):
            assert key in a
        assert json.loads(a["summary"])["outcome"] == summary["outcome"]
    rec = read_trajectory(h5)
    np.testing.assert_array_equal(rec.x, tr.x)
    assert rec.outcome == tr.outcome and rec.steps == tr.steps and rec.config_sha256 == loaded.sha256
    np.testing.assert_array_equal(rec.normal, problem.normal)
    assert rec.exit_radius2 == 0.005 and rec.enter_radius2 == 0.002


def test_mode_table_consistent_with_per_step_modes(short_run):
    h5, _, summary = short_run
    with h5py.File(h5, "r") as f:
        t, mode = f["trajectory/t"][()], f["trajectory/mode"][()]
        start = f["modes/start_index"][()]
        start_time, run_mode, duration = f["modes/start_time"][()], f["modes/mode"][()], f["modes/duration"][()]
    counts = np.diff(np.append(start, len(mode)))
    np.testing.assert_array_equal(np.repeat(run_mode, counts), mode)        # the table encodes the modes
    assert start[0] == 0 and np.all(counts > 0)
    assert np.all(run_mode[1:] != run_mode[:-1])                            # maximal runs
    np.testing.assert_array_equal(start_time, t[start])
    np.testing.assert_allclose(duration, np.append(t[start[1:]], t[-1]) - t[start], rtol=0, atol=1e-12)
    assert duration.sum() == pytest.approx(t[-1])
    assert [r["mode"] for r in summary["mode_runs"]] == run_mode[:20].tolist()


def test_mode_runs_unit():
    t = np.arange(7) * 0.5
    runs = mode_runs(t, [2, 2, 3, 3, 3, 6, 6])
    assert runs.mode.tolist() == [2, 3, 6] and runs.start_index.tolist() == [0, 2, 5]
    np.testing.assert_allclose(runs.duration, [1.0, 1.5, 0.5])
    assert runs.expand(7).tolist() == [2, 2, 3, 3, 3, 6, 6]


def test_human_summary_and_default_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = _run(["trajectory", str(LITERAL), "--x0", X0, "--t-max", "1"])
    assert res.exit_code == 0, res.output
    for word in ("outcome", "capture time", "switches", "mode sequence", "final distance", "patch 1 (alpha = 3)"):
        assert word in res.output
    assert (tmp_path / "results" / "double_pendulum_literal_trajectory.h5").exists()
    _valid_png(tmp_path / "results" / "double_pendulum_literal_trajectory.png")


@pytest.mark.parametrize("bad", ["2.5,3.6,0", "2.5,3.6,0,0,1", "2.5,x,0,0", "2.5,,0,0", "nan,3,0,0"])
def test_bad_x0_exits_2_naming_the_option_and_states(tmp_path, bad):
    res = CliRunner().invoke(cli, ["trajectory", str(LITERAL), "--x0", bad, "--h5", str(tmp_path / "x.h5")])
    assert res.exit_code == 2
    assert "--x0" in res.output and "q1, q2, p1, p2" in res.output
    assert not (tmp_path / "x.h5").exists()


def test_existing_files_are_not_overwritten_without_force(tmp_path):
    h5, png = tmp_path / "t.h5", tmp_path / "t.png"
    args = ["trajectory", str(LITERAL), "--x0", X0, "--t-max", "0.5", "--h5", str(h5), "--out", str(png)]
    assert _run(args + ["--no-plot"]).exit_code == 0
    before = h5.read_bytes()
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2 and "already exists" in res.output and "--force" in res.output
    assert h5.read_bytes() == before and not png.exists()
    h5.rename(tmp_path / "elsewhere.h5")          # the figure alone existing also blocks
    png.write_bytes(b"keep")
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2 and png.read_bytes() == b"keep" and not h5.exists()
    assert _run(args + ["--force", "--no-plot"]).exit_code == 0
    with h5py.File(h5, "r") as f:
        assert f["trajectory/t"][-1] == pytest.approx(0.5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere.h5", "t.h5", "t.png"]  # no temporaries


def test_parse_x0():
    np.testing.assert_array_equal(parse_x0(" 1, 2.5 ,-3e-1", ("a", "b", "c")), [1.0, 2.5, -0.3])
    with pytest.raises(ConfigError, match="expected 2 comma-separated numbers"):
        parse_x0("1,2,3", ("x1", "x2"))


@functools.cache
def _wrapped_problem(wrap: bool):
    return build_problem(load_experiment(LITERAL, [f"controller.wrap_angles={str(wrap).lower()}"]).experiment)


@settings(max_examples=60, deadline=None)
@given(rows=hnp.arrays(np.float64, (5, 4), elements=st.floats(-40.0, 40.0)), wrap=st.booleans())
def test_recorded_h_and_distance_are_the_wrapped_deviation(rows, wrap):
    """The kernel's series of recorded states: d = x - target with angles (q1, q2) wrapped into
    [-pi, pi) when wrap_angles, h = normal . d, r2 = |d|^2, against numpy's own computation."""
    problem = _wrapped_problem(wrap)
    h, r2 = np.empty(5), np.empty(5)
    engine.switching_series(rows, problem.kernel_args(), h, r2)
    raw = rows - problem.target
    d = raw.copy()
    if wrap:
        d[:, :2] = raw[:, :2] - 2 * np.pi * np.floor((raw[:, :2] + np.pi) / (2 * np.pi))
        assert np.all((d[:, :2] >= -np.pi - 1e-12) & (d[:, :2] < np.pi + 1e-12))
        turns = (raw[:, :2] - d[:, :2]) / (2 * np.pi)
        np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
    scale = 1.0 + np.abs(d).sum(axis=1) * (1.0 + np.abs(problem.normal).max())
    np.testing.assert_allclose(h, d @ problem.normal, rtol=0, atol=1e-13 * scale.max())
    np.testing.assert_allclose(r2, (d * d).sum(axis=1), rtol=1e-14)


def test_wrap_angles_uses_wrapped_distance_and_h(tmp_path):
    loaded = load_experiment(LITERAL, ["integrator.t_max=0.3", "controller.wrap_angles=true"])
    x0 = np.array([2.5 + 2 * np.pi, 3.6, 0.0, 0.0])
    rec = record_trajectory(loaded, x0)
    d0 = np.array([2.5 - np.pi, 3.6 - np.pi, 0.0, 0.0])
    assert rec.distance[0] == pytest.approx(np.linalg.norm(d0), abs=1e-12)
    assert rec.h[0] == pytest.approx(d0 @ rec.normal, abs=1e-12)


def test_captured_trajectory_record_and_figure(tmp_path):
    """(3.13, 3.13, 0, 0) starts inside the linear patch and is captured: the last run is linear."""
    from hybridstab.plots.trajectory import trajectory_figure

    loaded = load_experiment(LITERAL, ["integrator.t_max=40"])
    rec = record_trajectory(loaded, [3.13, 3.13, 0.0, 0.0])
    assert rec.outcome_name == "captured" and math.isfinite(rec.t_capture)
    assert rec.t[-1] == pytest.approx(rec.t_capture)
    assert rec.runs.mode[-1] == rec.n_patches == 6 and rec.label(6) == "linear"
    assert rec.distance[-1] ** 2 < 1e-8
    path = write_trajectory(tmp_path / "c.h5", rec)
    back = read_trajectory(path)
    assert back.t_capture == rec.t_capture and back.runs.mode.tolist() == rec.runs.mode.tolist()
    fig = trajectory_figure(rec)
    title = fig.get_suptitle()
    assert "captured at t = " in title and "q1 = 3.13" in title and rec.name in title
    labels = [t.get_text() for t in fig.subfigs[0].legends[0].get_texts()]
    assert "linear" in labels and "patch 0 (alpha = 5)" in labels
    assert any("at p1 = 0, p2 = 0" in lab for lab in labels)
