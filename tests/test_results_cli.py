"""HDF5 layout and round trip; the run/show commands end to end; determinism across threads."""

import dataclasses
import json

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import experiment_from_yaml_text, load_experiment
from hybridstab.outcomes import OUTCOME_NAMES
from hybridstab.io.results import ResultExistsError, read_result, write_result
from hybridstab.initial_conditions import make_grid
from hybridstab.surveys import run_survey


@pytest.fixture(scope="module")
def tiny_result(tmp_path_factory):
    from .conftest import PAPER_CONFIGS
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml",
                             ["name=tiny", "integrator.t_max=5.0",
                              "grid.axes={q1: {min: 2.9, max: 3.3, n: 5}, q2: {min: 2.9, max: 3.3, n: 4}}"])
    return loaded, run_survey(loaded, threads=1)


def test_hdf5_layout_matches_the_contract(tmp_path, tiny_result):
    loaded, result = tiny_result
    path = write_result(tmp_path / "tiny.h5", result)
    with h5py.File(path, "r") as f:
        out = f["basin/outcome"]
        assert out.dtype == np.int8 and out.shape == (5, 4)
        assert list(out.attrs["names"]) == list(OUTCOME_NAMES)
        tc = f["basin/time_to_capture"]
        assert tc.dtype == np.float64 and tc.shape == (5, 4)
        assert np.all(np.isnan(tc[()][out[()] != 0])) and np.all(np.isfinite(tc[()][out[()] == 0]))
        np.testing.assert_array_equal(f["axes/q1"][()], np.linspace(2.9, 3.3, 5))
        np.testing.assert_array_equal(f["axes/q2"][()], np.linspace(2.9, 3.3, 4))
        assert out.dims[0][0] == f["axes/q1"] and out.dims[1][0] == f["axes/q2"]
        assert f["axes/q1"].is_scale
        assert f["basin/final_state"].shape == (5, 4, 4)
        for key in ("config", "config_sha256", "hybridstab_version", "created", "wall_seconds", "summary"):
            assert key in f.attrs
        assert f.attrs["config_sha256"] == loaded.sha256
        summary = json.loads(f.attrs["summary"])
        assert summary["counts"] == result.counts and summary["n_points"] == 20
        # the stored config is the resolved one: it validates again to the same experiment
        assert experiment_from_yaml_text(f.attrs["config"]) == loaded.experiment
        np.testing.assert_allclose(f["controller/gains"][()], [-3.395, 2.416, -1.1, 1.2595], atol=5e-4)
    assert [p.name for p in tmp_path.iterdir()] == ["tiny.h5"]      # no temporary left behind


def _flipped(result):
    """``result`` with every per-point field reversed along both grid axes: a different, still
    consistent result on the same grid."""
    fields = {f.name: array[::-1, ::-1].copy() for f, array in result.points.items()}
    return dataclasses.replace(result, points=dataclasses.replace(result.points, **fields))


def test_round_trip_and_no_overwrite(tmp_path, tiny_result):
    _, result = tiny_result
    path = write_result(tmp_path / "r.h5", result)
    stored = read_result(path)
    np.testing.assert_array_equal(stored.outcome, result.outcome)
    np.testing.assert_array_equal(stored.time_to_capture, result.time_to_capture)
    assert list(stored.axes) == ["q1", "q2"]
    before = path.read_bytes()
    with pytest.raises(ResultExistsError):
        write_result(path, result)
    assert path.read_bytes() == before
    # --force replaces the file with the new result: h5py reads the new arrays, not the old ones
    other = _flipped(result)
    assert not np.array_equal(other.final_state, result.final_state)
    write_result(path, other, force=True)
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f["basin/outcome"][()], other.outcome)
        np.testing.assert_array_equal(f["basin/final_state"][()], other.final_state)
        np.testing.assert_array_equal(f["basin/steps"][()], other.steps)
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]


def test_failed_write_leaves_existing_file_intact(tmp_path, tiny_result, monkeypatch):
    _, result = tiny_result
    path = write_result(tmp_path / "r.h5", result)
    before = path.read_bytes()
    import hybridstab.io.results as results

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(results.json, "dumps", boom)
    with pytest.raises(RuntimeError):
        write_result(path, result, force=True)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]


def test_threads_one_and_two_give_identical_results(tiny_result):
    loaded, r1 = tiny_result
    r2 = run_survey(loaded, threads=2, tile_size=7)
    for name in ("outcome", "time_to_capture", "final_state", "final_mode", "switches", "steps"):
        np.testing.assert_array_equal(getattr(r1, name), getattr(r2, name), err_msg=name)


def test_grid_order_follows_the_config():
    from .conftest import PAPER_CONFIGS
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml",
                             ["grid.axes={q2: {min: 3.0, max: 3.2, n: 3}, p1: {min: -1, max: 1, n: 2}}",
                              "grid.fixed={p2: 0.5}"])
    grid = make_grid(loaded.experiment)
    assert grid.names == ("q2", "p1") and grid.shape == (3, 2)
    pts = grid.points()
    np.testing.assert_allclose(pts[1], [np.pi, 3.0, 1.0, 0.5])     # C order: last axis fastest
    np.testing.assert_allclose(pts[2], [np.pi, 3.1, -1.0, 0.5])


def test_run_and_show_cli(tmp_path, tiny_pendulum_config):
    runner = CliRunner()
    out = tmp_path / "out"
    args = ["run", str(tiny_pendulum_config), "--out", str(out), "--threads", "1"]
    res = runner.invoke(cli, args + ["--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    for key in ("name", "n_points", "counts", "captured_fraction", "output", "wall_seconds"):
        assert key in summary
    assert summary["n_points"] == 20 and sum(summary["counts"].values()) == 20
    tm = summary["timings"]                   # the phases of this run, in wall seconds
    phases = ("imports", "load_config", "build_problem", "load_kernel", "write", "integration", "plot")
    assert all(tm[k] >= 0 for k in phases) and sum(tm[k] for k in phases) <= tm["total"]
    assert tm["integration"] >= summary["wall_seconds"]          # integration includes the tile writes
    assert (out / "tiny.h5").exists() and (out / "tiny.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # never overwrite without --force
    again = runner.invoke(cli, args)
    assert again.exit_code == 2 and "--force" in again.stderr
    forced = runner.invoke(cli, args + ["--force"])
    assert forced.exit_code == 0 and "captured fraction" in forced.stdout
    shown = runner.invoke(cli, ["show", str(out / "tiny.h5"), "--json"])
    assert shown.exit_code == 0
    assert json.loads(shown.stdout)["counts"] == summary["counts"]
    text = runner.invoke(cli, ["show", str(out / "tiny.h5")])
    assert text.exit_code == 0 and "tiny: 20 points" in text.stdout
    bad = runner.invoke(cli, ["show", str(tiny_pendulum_config)])
    assert bad.exit_code == 2 and "not a hybridstab result" in bad.stderr


def test_line_axis_along_a_direction(tmp_path):
    from .conftest import PAPER_CONFIGS
    loaded = load_experiment(PAPER_CONFIGS / "linear_band_width.yaml",
                             ["grid.axes.across.n=5", "grid.axes.across.min=-0.2", "grid.axes.across.max=0.2"])
    grid = make_grid(loaded.experiment)
    assert grid.axis_index == (-1,) and grid.units == ("rad",)
    pts = grid.points()
    s = np.linspace(-0.2, 0.2, 5)
    np.testing.assert_allclose(pts[:, 0] - np.pi, s / np.sqrt(2), atol=1e-15)
    np.testing.assert_allclose(pts[:, 1] - np.pi, -s / np.sqrt(2), atol=1e-15)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - np.pi, pts[:, 1] - np.pi), np.abs(s), atol=1e-15)
    assert grid.target_on_axes(np.array([np.pi, np.pi, 0, 0])) == {"across": 0.0}
    result = run_survey(loaded, threads=1)
    path = write_result(tmp_path / "line.h5", result)
    with h5py.File(path, "r") as f:
        np.testing.assert_allclose(f["axes/across"].attrs["along"], [2 ** -0.5, -(2 ** -0.5), 0, 0])
        assert f["axes/across"].attrs["units"] == "rad"


def test_line_axis_validation():
    from hybridstab.config import ConfigError
    from .conftest import PAPER_CONFIGS
    for override, words in [("grid.axes.across.along={q9: 1}", "grid.axes.across.along.q9"),
                            ("grid.axes.across.along={q1: 0}", "nonzero direction"),
                            ("grid.axes={q1: {min: 0, max: 1, n: 3, along: {q2: 1}}}", "not a state coordinate")]:
        with pytest.raises(ConfigError, match=words.replace(".", r"\.")):
            load_experiment(PAPER_CONFIGS / "linear_band_width.yaml", [override])


def test_three_axis_survey_shape_and_layout(tmp_path):
    from .conftest import PAPER_CONFIGS
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml", [
        "integrator.t_max=1.0", "grid.fixed={p2: 0.0}",
        "grid.axes={q1: {min: 3.0, max: 3.2, n: 3}, q2: {min: 3.0, max: 3.2, n: 2}, p1: {min: -0.1, max: 0.1, n: 4}}"])
    result = run_survey(loaded, threads=2)
    assert result.outcome.shape == (3, 2, 4) and result.final_state.shape == (3, 2, 4, 4)
    # point (i, j, k) started at (q1_i, q2_j, p1_k, 0): its first state is recoverable from the grid
    pts = make_grid(loaded.experiment).points().reshape(3, 2, 4, 4)
    np.testing.assert_allclose(pts[2, 1, 3], [3.2, 3.2, 0.1, 0.0])
    path = write_result(tmp_path / "three.h5", result)
    with h5py.File(path, "r") as f:
        assert [d[1].name for d in f["basin/outcome"].dims] == ["/basin/q1", "/basin/q2", "/basin/p1"]
    from hybridstab.plots.basin import plot_result
    assert plot_result(tmp_path / "three.png", result).read_bytes()[:4] == b"\x89PNG"


def test_the_cli_lists_the_figure_formats_the_plots_write():
    from hybridstab.plots.output import FORMATS
    from hybridstab_cli.results import FIGURE_FORMATS

    assert FIGURE_FORMATS == FORMATS
