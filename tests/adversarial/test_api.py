"""Adversarial cases of the Python API, notebooks and the xarray view: bad arguments, reprs,
progress, the netCDF layout as xarray reads it, and the figures."""

from __future__ import annotations

import io
import re
import sys
import types

import numpy as np
import pytest

import hybridstab as hs

from ..conftest import PAPER_CONFIGS, REPO, run_doc_example

HYBRID = PAPER_CONFIGS / "double_pendulum_hybrid.yaml"
TINY = {"grid.axes.q1.n": 3, "grid.axes.q2.n": 3, "integrator.t_max": 2.0}
DUFFING_TINY = {"grid.axes.x.n": 5, "grid.axes.v.n": 5, "integrator.t_max": 20.0}


@pytest.fixture(scope="module")
def tiny_result():
    return hs.survey(HYBRID, set=TINY, threads=1)


def _one_paragraph(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and len(text) < 400, text
    return text


BAD_CALLS = {
    "set_object_value": (lambda: hs.load_config(HYBRID, set={"name": object()}), r"^set: key 'name': expected a number"),
    "set_int": (lambda: hs.load_config(HYBRID, set=5), r"^set: expected a mapping .* got int"),
    "set_list_of_ints": (lambda: hs.load_config(HYBRID, set=[1]), r"^set: .*an item of the list is int 1"),
    "set_int_key": (lambda: hs.load_config(HYBRID, set={1: 2}), r"^set: .*the key 1 is not a dotted key"),
    "threads_str": (lambda: hs.survey(HYBRID, set=TINY, threads="2"), r"^survey: threads: expected a positive integer"),
    "threads_float": (lambda: hs.survey(HYBRID, set=TINY, threads=1.5), r"^survey: threads: .* got float 1\.5"),
    "threads_bool": (lambda: hs.survey(HYBRID, set=TINY, threads=True), r"^survey: threads: .* got bool True"),
    "threads_zero": (lambda: hs.survey(HYBRID, set=TINY, threads=0), r"^survey: threads: .* got 0"),
    "open_result_int": (lambda: hs.open_result(123),
                        r"^open_result: expected a path to a result file \(str or os\.PathLike\), got int\.$"),
    "open_result_none": (lambda: hs.open_result(None),
                         r"^open_result: expected a path to a result file \(str or os\.PathLike\), got NoneType\.$"),
    "open_result_bytes": (lambda: hs.open_result(b"r.h5"), r"^open_result: .* got bytes\.$"),
    "base_dir_int": (lambda: hs.load_config({}, base_dir=5), r"^load_config: base_dir: expected a path to a folder"),
    "bound_str": (lambda: hs.bound("2"), r"^bound: eigenvalue_ratio: expected a finite number, got str"),
    "bound_none": (lambda: hs.bound(None), r"^bound: eigenvalue_ratio: expected a finite number"),
    "bound_below_one": (lambda: hs.bound(0.5), r"^bound: eigenvalue_ratio: expected .* > 1, got 0\.5"),
    "bound_nan": (lambda: hs.bound(float("nan")), r"^bound: eigenvalue_ratio: expected a finite number, got nan"),
}


@pytest.mark.parametrize("call", BAD_CALLS.values(), ids=list(BAD_CALLS))
def test_case_23_bad_api_arguments_raise_config_errors(call):
    """A wrong argument type or range raises hs.ConfigError naming the function and argument, in one paragraph."""
    fn, pattern = call
    with pytest.raises(hs.ConfigError) as info:
        fn()
    assert re.search(pattern, _one_paragraph(info.value)), str(info.value)


def test_case_23_bad_result_method_arguments_raise_config_errors(tiny_result, tmp_path):
    """SurveyResult.save and .plot refuse a non-path, a figure suffix they cannot write and a non-bool force."""
    for call, start in ((lambda: tiny_result.save(5), "SurveyResult.save: expected a path to a result file"),
                        (lambda: tiny_result.save(tmp_path / "r.h5", force="yes"), "SurveyResult.save: force:"),
                        (lambda: tiny_result.plot(3), "SurveyResult.plot: path: expected a path"),
                        (lambda: tiny_result.plot(tmp_path / "f.txt"), "SurveyResult.plot: path: ")):
        with pytest.raises(hs.ConfigError) as info:
            call()
        assert _one_paragraph(info.value).startswith(start), str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_case_23_numpy_values_and_threads_are_accepted():
    """numpy scalars in set= and threads= are the Python numbers they hold (what a notebook passes)."""
    import numpy as np

    loaded = hs.load_config(HYBRID, set={"grid.axes.q1.n": np.int64(4), "grid.axes.q1.min": np.float64(-0.25)})
    axis = loaded.experiment.grid.axes["q1"]
    assert (axis.n, axis.min) == (4, -0.25)
    assert hs.survey(HYBRID, set=TINY, threads=np.int64(1)).threads == 1


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


LONG = {**TINY, "description": "a long description " * 2000}


@pytest.fixture(scope="module")
def long_config():
    return hs.load_config(HYBRID, set=LONG)


def test_case_27_reprs_are_short_for_a_long_config(long_config):
    """repr() of a LoadedConfig and of its SurveyResult is one line under 400 characters naming name, plant, points, counts."""
    assert len(long_config.yaml_text) > 20_000
    result = hs.survey(long_config, threads=1, progress=False)
    for obj in (long_config, result):
        text = repr(obj)
        assert len(text) < 400 and "\n" not in text, text
        assert "double_pendulum_hybrid" in text and "double_pendulum_cart" in text and "9 (grid q1 x q2 = 3 x 3)" in text
    counts = result.counts
    assert all(f"{k}={v} (" in repr(result) for k, v in counts.items()), repr(result)


def test_case_27_html_reprs_are_short_tables(long_config):
    """_repr_html_ of a LoadedConfig and a SurveyResult is a small table of the same facts, without the config."""
    result = hs.survey(long_config, threads=1, progress=False)
    for obj in (long_config, result):
        table = obj._repr_html_()
        assert table.startswith("<table>") and table.endswith("</table>") and len(table) < 3000
        assert "a long description" not in table and "<td style='text-align:left'>double_pendulum_cart</td>" in table
    assert all(f"<th style='text-align:left'>{k}</th><td style='text-align:left'>{v} (" in result._repr_html_()
               for k, v in result.counts.items())


def test_case_27_survey_progress_false_is_silent_true_shows_a_bar(monkeypatch):
    """hs.survey(progress=False) prints nothing even on a terminal; the default shows a bar on a terminal; True always."""
    monkeypatch.setattr(sys, "stderr", _Terminal())
    hs.survey(HYBRID, set=TINY, threads=1, progress=False)
    assert sys.stderr.getvalue() == ""
    hs.survey(HYBRID, set=TINY, threads=1)
    assert "9/9" in sys.stderr.getvalue()
    monkeypatch.setattr(sys, "stderr", io.StringIO())          # not a terminal, not a notebook: quiet by default
    hs.survey(HYBRID, set=TINY, threads=1)
    assert sys.stderr.getvalue() == ""
    hs.survey(HYBRID, set=TINY, threads=1, progress=True)
    assert "9/9" in sys.stderr.getvalue()


def test_case_27_progress_defaults_on_in_a_jupyter_kernel(monkeypatch):
    """In a Jupyter kernel (ipykernel's shell loaded) the default progress is on, even when stderr is no terminal."""
    from hybridstab.api import show_progress

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert show_progress(None) is False
    monkeypatch.setitem(sys.modules, "ipykernel.zmqshell", types.ModuleType("ipykernel.zmqshell"))
    assert show_progress(None) is True and show_progress(False) is False


LINEAR = PAPER_CONFIGS / "double_pendulum_linear.yaml"


def _lqr_config(q, r):
    return hs.load_config(LINEAR, set={"controller.linear": {"lqr": {"Q": q, "R": r}, "features": "sine"},
                                       "grid.axes.q1.n": 2, "grid.axes.q2.n": 2})


def test_case_29h_lqr_q_accepts_a_diagonal():
    """lqr Q as a flat list of n numbers (R a number) gives the gains of scipy's LQR with the full diagonal matrix."""
    import numpy as np
    import scipy.linalg

    from hybridstab.problem import build_problem, linearization

    diagonal = [1.0, 2.0, 0.5, 3.0]
    flat = build_problem(_lqr_config(diagonal, 2.0).experiment)
    full = build_problem(_lqr_config(np.diag(diagonal).tolist(), [[2.0]]).experiment)
    np.testing.assert_array_equal(flat.gains, full.gains)
    A, v = linearization(_lqr_config(diagonal, 2.0).experiment)
    P = scipy.linalg.solve_continuous_are(A, v[:, None], np.diag(diagonal), np.array([[2.0]]))
    np.testing.assert_allclose(flat.gains, -(v @ P) / 2.0, rtol=1e-8, atol=1e-10)
    with pytest.raises(hs.ConfigError, match=r"lqr\.Q: expected a square matrix .* got 2 rows"):
        _lqr_config([[1.0, 0.0], [0.0]], 1.0)


DUFFING = PAPER_CONFIGS.parent / "examples" / "duffing_basins.yaml"
DISK = PAPER_CONFIGS.parent / "examples" / "unit_disk_sample.yaml"


def _open_group(path, group):
    import xarray as xr

    return xr.open_dataset(path, engine="h5netcdf", group=group)


def test_case_29b_no_variable_labels_its_dimensions(tmp_path, tiny_result):
    """xarray sees no DIMENSION_LABELS attribute on any variable; read_result finds the axes by their coordinates."""
    from hybridstab.io.results import read_result

    path = tiny_result.save(tmp_path / "g.h5")
    with _open_group(path, "basin") as ds:
        labelled = sorted(v for v in ds.variables if "DIMENSION_LABELS" in ds[v].attrs)
    assert labelled == []
    assert list(read_result(path).axes) == ["q1", "q2"]


def test_case_29c_x0_is_a_coordinate_of_samples(tmp_path):
    """x0 of /samples is a coordinate (CF coordinates attribute) as xarray reads the file, and in to_xarray()."""
    import numpy as np

    result = hs.survey(DISK, set={"sample.method": "sobol", "sample.n": 32}, threads=1, progress=False)
    path = result.save(tmp_path / "s.h5")
    with _open_group(path, "samples") as ds:
        assert "x0" in ds.coords and "x0" not in ds.data_vars
        np.testing.assert_array_equal(ds["x0"].values, result.design.points(0, 32))
    mine = result.to_xarray()
    assert "x0" in mine.coords and "x0" not in mine.data_vars


def test_case_29d_time_to_capture_has_the_plant_time_unit(tmp_path):
    """time_to_capture's units are the plant's units: {t: ...} (file and to_xarray), else 1 with a long_name saying so."""
    given = hs.survey(DUFFING, set={**DUFFING_TINY, "plant.units": {"t": "s", "x": "m"}}, threads=1, progress=False)
    plain = hs.survey(DUFFING, set=DUFFING_TINY, threads=1, progress=False)
    for result, unit in ((given, "s"), (plain, "1")):
        path = result.save(tmp_path / f"{unit}.h5")
        with _open_group(path, "basin") as ds:
            stored = ds["time_to_capture"].attrs
        for attrs in (stored, result.to_xarray()["time_to_capture"].attrs):
            assert attrs["units"] == unit
            assert ("plant's time unit" in attrs["long_name"]) == (unit == "1")
    assert given.state_units == ("m", "")


def test_case_29a_documented_xarray_plot_has_the_basin_figure_orientation(tmp_path, monkeypatch):
    """docs/python-api.md's xarray block runs as a doctest and its plot puts the first grid axis across, as result.plot() does."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot

    runner = run_doc_example(REPO / "docs" / "python-api.md", "xarray: dimensions, coordinates, units", tmp_path,
                             monkeypatch)
    pyplot.close("all")
    assert runner.failures == 0 and runner.tries >= 8
    figure = hs.open_result(tmp_path / "results" / "api_doc_example.h5").plot()
    assert figure.axes[0].get_xlabel().startswith("q1") and figure.axes[0].get_ylabel().startswith("q2")


@pytest.fixture(scope="module")
def wells():
    """The two Duffing wells on a 5 x 5 grid: (+-1, 0) are grid points, each captured at t = 0."""
    return hs.survey(DUFFING, set=DUFFING_TINY, threads=1, progress=False)


def _grey_cells(ax) -> int:
    """Cells the value map draws grey: the masked cells of its colour mesh."""
    from matplotlib.collections import QuadMesh

    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    return int(np.ma.count_masked(mesh.get_array()))


def test_case_29e_time_map_counts_its_grey_points_exactly(wells):
    """The time map's title counts exactly the grey cells drawn: not captured, captured at t = 0 (on a target), per plane."""
    from hybridstab.plots.values import outcome_and_time_figure, value_figure

    outcome, time = wells.outcome, wells.time_to_capture
    not_captured, at_zero = int((outcome != 0).sum()), int(((outcome == 0) & (time == 0)).sum())
    assert at_zero == 2
    expected = f"grey: {not_captured} not captured, {at_zero} captured at t = 0 (on a target)"
    ax = value_figure(wells).axes[0]
    assert ax.get_title() == expected and _grey_cells(ax) == not_captured + at_zero
    assert outcome_and_time_figure(wells).axes[1].get_title() == f"time to capture ({expected})"
    cube = hs.survey(HYBRID, set={**TINY, "grid.fixed": {"p2": 0.0}, "grid.axes.p1": {"min": -0.1, "max": 0.1, "n": 3}},
                     threads=1, progress=False)
    ax = value_figure(cube).axes[0]                 # the plane at the middle p1: 9 of the 27 points
    shown = cube.outcome[:, :, 1]
    assert _grey_cells(ax) == int((shown != 0).sum()) + int(((shown == 0) & ~(cube.time_to_capture[:, :, 1] > 0)).sum())
    assert re.search(rf"grey: {int((shown != 0).sum())} not captured", ax.get_title()), ax.get_title()


def test_case_29f_every_target_is_marked_on_the_basin_figure(wells):
    """Each target (the controller's and classify.targets) has its own marker where it lies, and a legend entry."""
    ax = wells.plot().axes[0]
    marks = {line.get_label(): (list(line.get_xdata()), list(line.get_ydata())) for line in ax.get_lines()}
    assert marks == {"target: right": ([1.0], [0.0]), "target: left": ([-1.0], [0.0])}
    assert len({line.get_marker() for line in ax.get_lines()}) == 2
    legend = [h.get_label() for h in wells.plot().legends[0].legend_handles]
    assert legend[-2:] == ["target: right", "target: left"]


def test_case_29g_refined_map_shows_the_inferred_points(tmp_path):
    """A refined grid's basin figure veils exactly the inferred cells and counts them in the legend."""
    refined = hs.survey(DUFFING, set={"grid.axes.x.n": 9, "grid.axes.v.n": 9, "integrator.t_max": 20.0,
                                      "grid.refine": {"levels": 2}}, threads=1, progress=False)
    inferred = ~refined.refine.computed
    assert 0 < inferred.sum() < inferred.size
    for fig in (refined.plot(), hs.open_result(refined.save(tmp_path / "r.h5")).plot()):
        veil = [c for c in fig.axes[0].collections if c.get_gid() == "inferred"]
        assert len(veil) == 1
        np.testing.assert_array_equal(~np.ma.getmaskarray(veil[0].get_array()).reshape(9, 9), inferred.T)
        assert f"inferred, drawn lighter ({int(inferred.sum())})" in [h.get_label() for h in fig.legends[0].legend_handles]
    assert not [c for c in hs.survey(DUFFING, set=DUFFING_TINY, threads=1, progress=False).plot().axes[0].collections
                if c.get_gid() == "inferred"]
