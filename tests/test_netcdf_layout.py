"""Result files as the ecosystem reads them: netCDF-4 (xarray's h5netcdf and netCDF4 engines) with
CF attributes, and h5py readers of the format-1 keys still working."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from hybridstab.config import ConfigError, load_experiment
from hybridstab.io.results import RESULT_FORMAT, read_result, write_result
from hybridstab.surveys import run_survey

from .conftest import PAPER_CONFIGS, REPO, experiment

xr = pytest.importorskip("xarray")     # a test extra: installed by .ci/run


@pytest.fixture(scope="module")
def hybrid_file(tmp_path_factory):
    """A small survey of the paper's hybrid design (barriers, linear patch, gains and normal)."""
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml",
                             ["grid.axes.q1.n=5", "grid.axes.q2.n=4", "integrator.t_max=40"])
    result = run_survey(loaded)
    return write_result(tmp_path_factory.mktemp("nc") / "h.h5", result), result


@pytest.fixture(scope="module")
def duffing_file(tmp_path_factory):
    """Two targets, no controller, a plant written as equations."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))
        loaded = load_experiment(REPO / "configs" / "examples" / "duffing_basins.yaml",
                                 ["grid.axes.x.n=9", "grid.axes.v.n=9", "integrator.t_max=60"])
        result = run_survey(loaded)
    return write_result(tmp_path_factory.mktemp("nc") / "d.h5", result), result


def _decode(var) -> np.ndarray:
    """Codes -> names through the CF flag attributes (what cf-xarray / ncdump users do)."""
    table = dict(zip(np.atleast_1d(var.attrs["flag_values"]).tolist(), var.attrs["flag_meanings"].split()))
    return np.vectorize(table.__getitem__)(var.values)


def test_xarray_opens_the_basin_group_with_coordinates_and_flags(hybrid_file):
    path, result = hybrid_file
    ds = xr.open_dataset(path, engine="h5netcdf", group="basin")
    try:
        assert set(ds.coords) == {"q1", "q2", "state", "target_name"}
        assert ds.target_state.sel(target_name="target").values.tolist() == result.target.tolist()
        assert ds.outcome.dims == ("q1", "q2") and ds.final_state.dims == ("q1", "q2", "state")
        np.testing.assert_array_equal(ds.q1.values, result.grid.values[0])
        assert ds.state.values.tolist() == ["q1", "q2", "p1", "p2"] and ds.q1.attrs["units"] == "rad"
        names = _decode(ds.outcome)
        counts = {n: int((names == n).sum()) for n in ("captured", "bounded", "escaped", "diverged")}
        assert counts == result.counts
        modes = _decode(ds.final_mode)
        assert set(np.unique(modes)) <= {"open_loop", *(f"patch_{i}" for i in range(8)), "linear"}
        assert (modes[result.outcome == 0] == "linear").all()
        np.testing.assert_array_equal(ds.time_to_capture.values, result.time_to_capture)
        np.testing.assert_array_equal(ds.final_state.sel(state="p1").values, result.final_state[..., 2])
    finally:
        ds.close()


def test_targets_decode_by_name(duffing_file):
    path, result = duffing_file
    with xr.open_dataset(path, engine="h5netcdf", group="basin") as ds:
        names = _decode(ds.target)
        assert {n: int((names == n).sum()) for n in ("right", "left")} == result.captured_by_target
        assert set(ds.coords) == {"x", "v", "state", "target_name"}
        assert ds.target_state.sel(target_name="left").values.tolist() == [-1.0, 0.0]


@pytest.mark.parametrize("engine", ["h5netcdf", "netcdf4"])
def test_every_group_opens_in_both_netcdf_engines(hybrid_file, engine):
    path, _ = hybrid_file
    for group in ("basin", "axes", "controller"):
        with xr.open_dataset(path, engine=engine, group=group) as ds:
            assert ds.sizes
    with xr.open_dataset(path, engine=engine, group="controller") as ctrl:
        assert ctrl.gains.dims == ("state",) and ctrl.normal.dims == ("state",)
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        assert set(nc.groups) == {"basin", "axes", "controller"}
        assert nc.getncattr("Conventions") == "CF-1.8" and nc.getncattr("format") == RESULT_FORMAT


def test_format_1_keys_still_read_with_h5py(hybrid_file):
    path, result = hybrid_file
    with h5py.File(path, "r") as f:
        assert [str(n) for n in f["basin/outcome"].attrs["names"]] == ["captured", "bounded", "escaped", "diverged"]
        np.testing.assert_array_equal(f["axes/q1"][()], result.grid.values[0])
        assert [d[0].name for d in f["basin/outcome"].dims] == ["/axes/q1", "/axes/q2"]     # format 1: /axes first
        assert json.loads(f.attrs["summary"])["counts"] == result.counts
    stored = read_result(path)
    assert list(stored.axes) == ["q1", "q2"] and stored.summary["n_points"] == 20


def test_an_axis_named_like_a_result_dataset_is_refused(tmp_path):
    tree = {"name": "x", "plant": {"model": "equations", "states": ["steps", "y"],
                                   "equations": {"steps": "-steps", "y": "-y"}},
            "integrator": {"dt": 0.1, "t_max": 1.0},
            "grid": {"axes": {"steps": {"min": -1, "max": 1, "n": 3}}}}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path / "plant-cache"))
        with pytest.raises(ConfigError, match="names a dataset of the result file"):
            experiment(tree)


@pytest.mark.parametrize("engine", ["h5netcdf", "netcdf4"])
def test_trajectory_files_open_as_netcdf_with_a_time_dimension(tmp_path, engine):
    from hybridstab.io.trajectories import read_trajectory, write_trajectory
    from hybridstab.trajectory import record_trajectory

    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml", ["integrator.t_max=30"])
    rec = record_trajectory(loaded, [2.9, 3.3, 0.0, 0.0])
    path = write_trajectory(tmp_path / "tr.h5", rec)
    with xr.open_dataset(path, engine=engine, group="trajectory") as ds:
        assert ds.x.dims == ("time", "state") and ds.mode.dims == ("time",)
        np.testing.assert_array_equal(ds.time.values, rec.t)
        np.testing.assert_array_equal(ds.x.sel(state="q2").values, rec.x[:, 1])
        assert set(_decode(ds.mode)) <= {f"patch_{i}" for i in range(8)} | {"linear"}
    for group in ("modes", "controller"):
        with xr.open_dataset(path, engine=engine, group=group) as ds:
            assert ds.sizes
    back = read_trajectory(path)                    # the h5py reader of the same keys
    np.testing.assert_array_equal(back.x, rec.x) and np.testing.assert_array_equal(back.mode, rec.mode)
