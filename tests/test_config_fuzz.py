"""Fuzzing the config loader: random values at random keys of valid configs and
random ``--set`` flags either load or raise :class:`ConfigError` (a one-paragraph message), never
another exception, and loading writes nothing."""

from __future__ import annotations

import copy
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridstab.config import ConfigError, experiment_from_mapping

from .conftest import linear_tree

GRID = linear_tree(controller={"barriers": {"normal": [0.0, 1.0], "levels": [-0.1, 0.1], "controls": [1.0, -1.0]},
                               "linear": {"gains": [-1.0, -1.5], "enter_radius2": 0.01, "exit_radius2": 0.04}},
                   grid={"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}}, "fixed": {"x2": 0.0}},
                   classify={"capture_radius2": 1e-6, "targets": {"other": [1.0, 0.0]}},
                   noise={"sigma": 0.0, "seed": 1})
SAMPLE = {k: v for k, v in GRID.items() if k != "grid"} | {
    "sample": {"n": 64, "seed": 2, "method": "sobol", "region": {"x1": {"min": -1.0, "max": 1.0},
                                                                 "x2": {"normal": {"mean": 0.0, "std": 0.1}}},
               "precision": 0.01, "n_max": 1024}}

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                    st.sampled_from(["auto", "sine", "uniform", "sobol", "x1", "nan", "1e400", "-0", "[1,2]"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=8)


def _paths(tree, prefix=()):
    """Every key path of ``tree`` (mappings only)."""
    for k, v in tree.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


def _replace(tree, path, value):
    node = tree
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def _must_load_or_refuse(tree, overrides=()):
    try:
        loaded = experiment_from_mapping(tree, overrides=list(overrides))
    except ConfigError as exc:
        text = str(exc)
        assert text and "\n" not in text.strip() and "Traceback" not in text
        assert len(text) < 4000
        return None
    assert loaded.sha256 and loaded.yaml_text
    return loaded


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), base=st.sampled_from([GRID, SAMPLE]))
def test_random_values_at_random_keys_load_or_are_refused(tmp_path, monkeypatch, data, base):
    monkeypatch.chdir(tmp_path)
    tree = copy.deepcopy(base)
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(sorted(_paths(tree))))
        _replace(tree, path, data.draw(values))
    loaded = _must_load_or_refuse(tree)
    if loaded is not None:           # what validated is finite where the kernel needs it
        ig = loaded.experiment.integrator
        assert math.isfinite(ig.dt) and ig.dt > 0 and ig.t_max >= ig.dt
    assert list(tmp_path.iterdir()) == []


keys = st.sampled_from(["integrator.dt", "integrator.t_max", "grid.axes.x1.n", "grid.axes.x1.min", "name",
                        "sample.n", "sample.method", "controller.linear.gains", "controller.barriers.levels",
                        "classify.bounds.x1", "noise.sigma", "plant.params.a11", "target", "foo.bar", "grid",
                        "controller", "a..b", ".x", "x.", ""])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(base=st.sampled_from([GRID, SAMPLE]), key=keys, raw=st.text(max_size=20))
def test_random_set_flags_load_or_are_refused(tmp_path, monkeypatch, base, key, raw):
    monkeypatch.chdir(tmp_path)
    _must_load_or_refuse(copy.deepcopy(base), [f"{key}={raw}"])
    _must_load_or_refuse(copy.deepcopy(base), [raw])
    assert list(tmp_path.iterdir()) == []
