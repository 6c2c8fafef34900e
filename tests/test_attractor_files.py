"""The /attractors group and the per-point attractor labels of result files: written, read back
exactly, opened by xarray as netCDF-4 with CF flags, and malformed groups refused clearly."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from hybridstab.attractors import Tolerances, find_attractors
from hybridstab.io.attractors import read_attractor_labels, read_attractors, write_attractor_labels, write_attractors
from hybridstab.io.netcdf import coordinate
from hybridstab.io.stored import StoredResultError
from hybridstab.orbits import OrbitSummary
from hybridstab.outcomes import Outcome

xr = pytest.importorskip("xarray")     # a test extra: installed by .ci/run

STATES = ("theta", "omega")


def _attractors_of_a_grid():
    """A 3 x 4 grid's points: a fixed point, a target, a rotating periodic orbit, divergence and
    an unresolved point."""
    n = 12
    kind = np.array([0, 0, 0, 1, 1, 1, -1, -1, -1, -1, 0, 0], dtype=np.int8)
    point = np.array([[0.5, 0.0]] * 3 + [[0.0, 2.0]] * 3 + [[np.nan, np.nan]] * 4 + [[math.pi - 1e-4, 0.0]] * 2)
    half = np.where((kind == 1)[:, None], [math.pi, 0.1], 0.0)
    summary = OrbitSummary(kind=kind, period=np.where(kind == 1, 3.1, np.nan), point=point,
                           spread=np.where((kind == 1)[:, None], [0.05, 0.01], 0.0), lower=point - half,
                           upper=point + half)
    outcome = np.full(n, int(Outcome.BOUNDED), dtype=np.int8)
    target = np.full(n, -1, dtype=np.int8)
    outcome[6:8], target[6:8] = int(Outcome.CAPTURED), 0
    outcome[8] = int(Outcome.DIVERGED)
    attractors, labels = find_attractors(summary, outcome, target, ("upright",), np.array([[math.pi, 0.0]]),
                                         np.array([True, False]), Tolerances(1e-3, 1e-2, 0.1))
    return attractors, labels.reshape(3, 4)


@pytest.fixture
def stored(tmp_path):
    attractors, labels = _attractors_of_a_grid()
    path = tmp_path / "a.h5"
    with h5py.File(path, "w") as f:
        basin = f.create_group("basin")
        x = coordinate(basin, "x", np.linspace(0, 1, 3), units="1")
        y = coordinate(basin, "y", np.linspace(0, 1, 4), units="1")
        write_attractor_labels(basin, labels, attractors, [(x,), (y,)])
        write_attractors(f, attractors, STATES, time_unit="s")
    return path, attractors, labels


def test_the_attractors_are_named_as_the_grid_was_built():
    attractors, labels = _attractors_of_a_grid()
    assert [(a.name, a.kind) for a in attractors] == [("fp1", "fixed point"), ("upright", "fixed point"),
                                                      ("po1", "periodic orbit"), ("divergence", "divergence")]
    assert labels.ravel().tolist() == [0, 0, 0, 2, 2, 2, 1, 1, 3, -1, 1, 1]


def test_attractors_and_labels_read_back_exactly(stored):
    path, attractors, labels = stored
    with h5py.File(path, "r") as f:
        back = read_attractors(f, path, len(STATES))
        back_labels = read_attractor_labels(f["basin"], path, (3, 4), len(back))
    assert [a.name for a in back] == [a.name for a in attractors]
    for a, b in zip(attractors, back):        # NaN == NaN for the divergence's numbers
        assert a.kind == b.kind and a.count == b.count
        np.testing.assert_array_equal([a.period, *a.point, *a.lower, *a.upper, *a.spread],
                                      [b.period, *b.point, *b.lower, *b.upper, *b.spread])
    assert back_labels.dtype == np.int16 and back_labels.tobytes() == labels.tobytes()


def _decode(var) -> np.ndarray:
    table = dict(zip(np.atleast_1d(var.attrs["flag_values"]).tolist(), var.attrs["flag_meanings"].split()))
    return np.vectorize(table.__getitem__)(var.values)


@pytest.mark.parametrize("engine", ["h5netcdf", "netcdf4"])
def test_xarray_reads_the_attractors_and_decodes_the_labels(stored, engine):
    path, attractors, labels = stored
    with xr.open_dataset(path, group="attractors", engine=engine) as ds:
        assert set(ds.coords) == {"attractor", "state"}
        assert ds.point.dims == ("attractor", "state") and ds.state.values.tolist() == list(STATES)
        assert ds["name"].values.tolist() == [a.name for a in attractors]
        assert _decode(ds.kind).tolist() == ["fixed_point", "fixed_point", "periodic_orbit", "divergence"]
        assert ds["count"].values.tolist() == [a.count for a in attractors]
        assert ds.period.attrs["units"] == "s"
        assert ds.point.sel(state="theta").values[1] == attractors[1].point[0]
    with xr.open_dataset(path, group="basin", engine=engine) as ds:
        assert ds.attractor.dims == ("x", "y")
        names = _decode(ds.attractor)
        assert names[0, 0] == "fp1" and names[2, 1] == "unresolved" and names[1, 2] == "upright"


def _corrupt(path, change):
    with h5py.File(path, "r+") as f:
        change(f)


@pytest.mark.parametrize("change, message", [
    (lambda f: f.__delitem__("attractors/kind"), "/attractors/kind is missing"),
    (lambda f: f["attractors/kind"].__setitem__(0, 7), "/attractors/kind holds codes outside 0..3"),
    (lambda f: f["attractors"].__delitem__("count") or f["attractors"].create_dataset("count", data=np.zeros(2)),
     "/attractors/count must be an integer array of shape"),
    (lambda f: f["attractors"].__delitem__("point") or f["attractors"].create_dataset("point", data=np.zeros((4, 3))),
     r"/attractors/point must be a numeric array of shape \(4, 2\)"),
    (lambda f: f["attractors/name"].__setitem__(1, "fp1"), "distinct names"),
    (lambda f: f["basin/attractor"].__setitem__((0, 0), 4), r"/basin/attractor holds labels outside -1..3"),
    (lambda f: f.__delitem__("attractors"), "it has no /attractors group"),
])
def test_a_malformed_group_is_a_clear_error(stored, change, message):
    path, _, _ = stored
    _corrupt(path, change)
    with h5py.File(path, "r") as f, pytest.raises(StoredResultError, match=message) as err:
        n = len(read_attractors(f, path, len(STATES)))
        read_attractor_labels(f["basin"], path, (3, 4), n)
    text = str(err.value)
    assert text.startswith(f"{path}: not a valid hybridstab result file") and "\n" not in text and len(text) < 300


def test_no_attractor_at_all_is_an_empty_group(tmp_path):
    path = tmp_path / "e.h5"
    with h5py.File(path, "w") as f:
        write_attractors(f, (), STATES)
    with h5py.File(path, "r") as f:
        assert read_attractors(f, path, len(STATES)) == ()
    with xr.open_dataset(path, group="attractors", engine="h5netcdf") as ds:
        assert ds.sizes["attractor"] == 0
