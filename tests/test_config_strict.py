"""Strict reading of config values: booleans where a number is needed, NaN/inf where a finite
number is needed and repeated YAML keys are refused naming the key (and both lines of a repeated
key), a huge bad value is never echoed whole, and 1e-8 is read as a number (YAML 1.2)."""

from __future__ import annotations

import math

import pytest
import yaml

from hybridstab.config import ConfigError, load_experiment

from .conftest import linear_tree, write_yaml

BASE = linear_tree(controller={"barriers": {"normal": [0.0, 1.0], "levels": [-0.1, 0.1], "controls": [1.0, -1.0]},
                               "linear": {"gains": [-1.0, -1.5], "enter_radius2": 0.01, "exit_radius2": 0.04}},
                   grid={"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}}, "fixed": {"x2": 0.0}})


def _with(path, value):
    import copy

    tree = copy.deepcopy(BASE)
    node = tree
    for k in path[:-1]:
        node = node.setdefault(k, {})
    node[path[-1]] = value
    return tree


@pytest.mark.parametrize("path, value, key", [
    (("integrator", "dt"), True, "integrator.dt"),
    (("integrator", "t_max"), True, "integrator.t_max"),
    (("grid", "axes", "x1", "n"), True, "grid.axes.x1.n"),
    (("noise", "seed"), True, "noise.seed"),
    (("controller", "barriers", "controls"), [1.0, math.nan], "controller.barriers.controls.1"),
    (("controller", "barriers", "normal"), [math.inf, 1.0], "controller.barriers.normal"),
    (("controller", "linear", "gains"), [math.nan, 1.0], "controller.linear.gains.0"),
    (("grid", "fixed"), {"x2": math.nan}, "grid.fixed.x2"),
    (("grid", "axes", "x1", "along"), {"x1": math.inf}, "grid.axes.x1.along.x1"),
    (("plant", "params", "a11"), True, "plant.params.a11"),
    (("target",), [0.0, math.inf], "target.1"),
])
def test_booleans_and_non_finite_numbers_are_refused_naming_the_key(tmp_path, path, value, key):
    cfg = write_yaml(tmp_path / "c.yaml", _with(path, value))
    with pytest.raises(ConfigError) as err:
        load_experiment(cfg)
    text = str(err.value)
    assert str(cfg) in text and f"key {key}" in text, text


def test_the_base_config_is_valid(tmp_path):
    assert load_experiment(write_yaml(tmp_path / "c.yaml", BASE)).experiment.integrator.dt == 0.01


def test_repeated_yaml_keys_are_refused_with_both_lines(tmp_path):
    text = yaml.safe_dump(BASE, sort_keys=False).replace("  t_max: 1.0\n", "  t_max: 1.0\n  dt: 0.5\n")
    assert text.count("dt:") == 2
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    lines = [i + 1 for i, line in enumerate(text.splitlines()) if line.strip().startswith("dt:")]
    with pytest.raises(ConfigError, match=rf"'dt' appears twice, at line {lines[0]} and line {lines[1]}"):
        load_experiment(cfg)


def test_a_huge_bad_value_is_not_echoed(tmp_path):
    cfg = write_yaml(tmp_path / "c.yaml", _with(("integrator", "dt"), "x" * 100_000))
    with pytest.raises(ConfigError) as err:
        load_experiment(cfg)
    assert "key integrator.dt" in str(err.value) and len(str(err.value)) < 600


def test_numbers_read_as_yaml_1_2_floats(tmp_path):
    """PyYAML alone reads 1e-8 and 1.0e6 as strings (YAML 1.1); configs and --set read them as numbers."""
    tree = _with(("classify",), {"capture_radius2": 0.0, "escape_radius": 0.0})
    text = yaml.safe_dump(tree, sort_keys=False).replace("capture_radius2: 0.0", "capture_radius2: 1e-8") \
        .replace("escape_radius: 0.0", "escape_radius: 1.0e6")
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    assert yaml.safe_load(text)["classify"]["capture_radius2"] == "1e-8"      # the YAML 1.1 reading
    exp = load_experiment(cfg, ["integrator.dt=5e-3"]).experiment
    assert exp.classify.capture_radius2 == 1e-8 and exp.classify.escape_radius == 1e6
    assert exp.integrator.dt == 5e-3
