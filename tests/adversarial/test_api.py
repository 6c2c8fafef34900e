"""Adversarial cases of the Python API, notebooks and the xarray view: bad arguments, reprs,
progress, the netCDF layout as xarray reads it, and the figures."""

from __future__ import annotations

import re

import pytest

import hybridstab as hs

from ..conftest import PAPER_CONFIGS

HYBRID = PAPER_CONFIGS / "double_pendulum_hybrid.yaml"
TINY = {"grid.axes.q1.n": 3, "grid.axes.q2.n": 3, "integrator.t_max": 2.0}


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
