"""``hybridstab continue``: matching attractors between values, and continuations of families
whose attractors and basins are known in closed form.

The bistable family x' = x - x^3 + c, y' = -y has the fixed points at the roots of x^3 - x - c:
three for |c| < c* = 2 / (3 sqrt 3), the outer two stable, the middle one x_m the boundary of
their basins (a point with x < x_m goes left); beyond c* only the right one. The saddle-node
family x' = c - x^2, y' = -y has a stable fixed point at sqrt(c) and no equilibrium for c < 0;
points with x < -sqrt(c) escape.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from hybridstab.attractors import Attractor, Tolerances
from hybridstab.config import ConfigError
from hybridstab.workflows.continuation import (attractor_distance, match_attractors, parse_range,
                                               prepare_continuation, run_continuation)
from hybridstab_cli.main import cli

C_STAR = 2.0 / (3.0 * math.sqrt(3.0))
TOL = Tolerances(match_tolerance=0.01, period_tolerance=0.01, set_tolerance=0.25)
NO_ANGLES = np.zeros(2, dtype=bool)

BISTABLE = """\
name: bistable
plant:
  model: equations
  states: [x, y]
  params: {c: 0.0}
  equations:
    x: x - x**3 + c
    y: -y
  equilibrium: {solve: [1, 0]}
integrator: {dt: 0.05, t_max: 40.0}
grid:
  axes:
    x: {min: -2.0, max: 2.0, n: 16}
    y: {min: -1.0, max: 1.0, n: 3}
classify:
  escape_radius: 100.0
  capture_radius2: 1.0e-16
  attractors: auto
"""

SADDLE_NODE = """\
name: saddle_node
plant:
  model: equations
  states: [x, y]
  params: {c: 1.0}
  equations:
    x: c - x**2
    y: -y
  equilibrium: {solve: [1, 0]}
integrator: {dt: 0.05, t_max: 20.0}
grid:
  axes:
    x: {min: -3.0, max: 3.0, n: 8}
    y: {min: -1.0, max: 1.0, n: 2}
classify:
  escape_radius: 100.0
  capture_radius2: 1.0e-16
  attractors: auto
"""


def cubic_roots(c: float) -> list[float]:
    """The real roots of x^3 - x - c, ascending, in closed form (trigonometric for three roots,
    Cardano's formula for one)."""
    if abs(c) < C_STAR:
        phi = math.acos(c / C_STAR)
        return sorted(2.0 / math.sqrt(3.0) * math.cos((phi - 2.0 * math.pi * k) / 3.0) for k in range(3))
    s = math.sqrt(c * c / 4.0 - 1.0 / 27.0)
    return [math.copysign(abs(c / 2 + s) ** (1 / 3), c / 2 + s) + math.copysign(abs(c / 2 - s) ** (1 / 3), c / 2 - s)]


def attractor(name, kind="fixed point", point=(0.0, 0.0), period=math.nan, size=0.0):
    lower = tuple(p - size / 2 for p in point)
    upper = tuple(p + size / 2 for p in point)
    return Attractor(name, kind, period, tuple(point), lower, upper, (0.0,) * len(point), 1)


# ---------------------------------------------------------------------------------------------
# parsing and matching


def test_a_range_gives_n_evenly_spaced_values():
    key, values = parse_range("plant.params.c=0:0.6:7")
    assert key == "plant.params.c"
    np.testing.assert_allclose(values, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert parse_range(" a.b = 1 : -1 : 3 ")[1].tolist() == [1.0, 0.0, -1.0]


@pytest.mark.parametrize("bad", ["plant.params.c", "plant.params.c=0:1", "plant.params.c=0:1:2:3", "bad key=0:1:3",
                                 "a=x:1:3", "a=0:1:2.5", "a=0:inf:3", "a=0:1:1", "a=0:1:100000"])
def test_a_bad_range_is_a_config_error_naming_vary(bad):
    with pytest.raises(ConfigError, match="--vary"):
        parse_range(bad)


def test_distance_is_the_point_distance_in_tolerances_and_infinite_across_kinds():
    a, b = attractor("fp1", point=(1.0, 0.0)), attractor("fp2", point=(1.05, 0.02))
    assert attractor_distance(a, b, TOL, NO_ANGLES) == pytest.approx(5.0)
    assert attractor_distance(a, attractor("po1", "periodic orbit", (1.0, 0.0), 2.0), TOL, NO_ANGLES) == math.inf
    nan = (math.nan, math.nan)
    divergence = Attractor("divergence", "divergence", math.nan, nan, nan, nan, nan, 3)
    assert attractor_distance(divergence, divergence, TOL, NO_ANGLES) == math.inf


def test_angle_coordinates_are_compared_on_the_circle():
    a, b = attractor("fp1", point=(math.pi - 0.01, 0.0)), attractor("fp1", point=(-math.pi + 0.01, 0.0))
    assert attractor_distance(a, b, TOL, np.array([True, False])) == pytest.approx(2.0)
    assert attractor_distance(a, b, TOL, NO_ANGLES) == pytest.approx((2 * math.pi - 0.02) / 0.01)


def test_periods_compare_relatively_and_size_widens_the_point_scale():
    a = attractor("po1", "periodic orbit", (0.0, 0.0), period=2.0, size=1.0)
    b = attractor("po1", "periodic orbit", (0.1, 0.0), period=2.0 * 1.03, size=1.0)
    expected = max(0.1 / (0.01 * 2.0), math.log(1.03) / math.log(1.01))
    assert attractor_distance(a, b, TOL, NO_ANGLES) == pytest.approx(expected)


def test_matching_is_greedy_by_distance_each_attractor_once():
    previous = [attractor("left", point=(-1.0, 0.0)), attractor("right", point=(1.0, 0.0))]
    # the current list in another order, moved a little; a third attractor far from both
    current = [attractor("a", point=(1.1, 0.0)), attractor("b", point=(-0.95, 0.0)),
               attractor("c", point=(5.0, 0.0))]
    matched = match_attractors(previous, current, TOL, NO_ANGLES, max_distance=20.0)
    assert matched == {0: (1, pytest.approx(10.0)), 1: (0, pytest.approx(5.0))}


def test_two_attractors_near_one_match_the_nearer_and_the_other_is_new():
    previous = [attractor("fp1", point=(0.0, 0.0))]
    current = [attractor("fp1", point=(0.3, 0.0)), attractor("fp2", point=(0.1, 0.0))]
    assert match_attractors(previous, current, TOL, NO_ANGLES) == {1: (0, pytest.approx(10.0))}


def test_beyond_the_threshold_nothing_matches_and_kinds_never_cross():
    previous = [attractor("fp1", point=(0.0, 0.0))]
    assert match_attractors(previous, [attractor("fp1", point=(0.5, 0.0))], TOL, NO_ANGLES, max_distance=49.0) == {}
    assert match_attractors(previous, [attractor("po1", "periodic orbit", (0.0, 0.0), 1.0)], TOL, NO_ANGLES) == {}
    assert match_attractors([], [attractor("fp1")], TOL, NO_ANGLES) == {}


# ---------------------------------------------------------------------------------------------
# continuations of known families


@pytest.fixture(scope="module")
def bistable_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("bistable") / "bistable.yaml"
    path.write_text(BISTABLE)
    return path


@pytest.fixture(scope="module")
def bistable(bistable_config):
    return run_continuation(prepare_continuation(bistable_config, "plant.params.c=0:0.6:7"), threads=1)


def test_the_left_basin_is_the_points_left_of_the_middle_root_and_vanishes_at_the_saddle_node(bistable):
    xs = np.linspace(-2.0, 2.0, 16)
    assert bistable.names == ["fp1", "target"]
    for step in bistable.steps:
        assert step.ok
        left = step.fraction("fp1").fraction
        if step.value < C_STAR:
            expected = np.count_nonzero(xs < cubic_roots(step.value)[1]) / xs.size
            assert left == pytest.approx(expected) and left > 0
            assert set(step.attractors) == {"fp1", "target"}
        else:
            assert left == 0.0 and set(step.attractors) == {"target"}
        assert left + step.fraction("target").fraction == pytest.approx(1.0)
        assert step.fraction("divergence").fraction == 0.0 and step.fraction("unresolved").fraction == 0.0


def test_the_continued_fixed_points_move_as_the_closed_form_roots(bistable):
    for step in bistable.steps:
        roots = cubic_roots(step.value)
        right = step.attractors["target"]
        assert right.point == pytest.approx((roots[-1], 0.0), abs=1e-3)
        if "fp1" in step.attractors:
            assert step.attractors["fp1"].point == pytest.approx((roots[0], 0.0), abs=1e-3)
        if step.index > 0:                 # matched to the value before, at the distance the points moved
            moved = abs(roots[-1] - cubic_roots(bistable.steps[step.index - 1].value)[-1])
            assert right.distance == pytest.approx(moved / 0.01, abs=0.2)
    assert bistable.steps[0].attractors["target"].distance is None


def test_a_value_whose_equilibrium_cannot_be_solved_is_recorded_and_the_run_goes_on(tmp_path):
    config = tmp_path / "saddle_node.yaml"
    config.write_text(SADDLE_NODE)
    cont = run_continuation(prepare_continuation(config, "plant.params.c=-0.5:1.5:3"), threads=1,
                            max_distance=1000.0)
    failed, *surveyed = cont.steps
    assert not failed.ok and failed.fraction("target") is None
    assert "equilibrium.solve" in failed.reason and "\n" not in failed.reason
    xs = np.linspace(-3.0, 3.0, 8)
    assert cont.names == ["target"]              # the first surveyed value names it; it moves 0.52 and is matched
    for step in surveyed:
        escaped = np.count_nonzero(xs < -math.sqrt(step.value)) / xs.size
        assert step.fraction("divergence").fraction == pytest.approx(escaped)
        assert step.fraction("target").fraction == pytest.approx(1.0 - escaped)
        assert step.attractors["target"].point == pytest.approx((math.sqrt(step.value), 0.0), abs=1e-3)
    doc = cont.to_json()
    assert doc["steps"][0] == {"index": 0, "value": -0.5, "status": "failed", "reason": failed.reason}


def test_an_attractor_moved_beyond_the_threshold_is_a_new_one_with_the_next_free_name(tmp_path):
    config = tmp_path / "saddle_node.yaml"
    config.write_text(SADDLE_NODE)
    cont = run_continuation(prepare_continuation(config, "plant.params.c=0.5:1.5:2"), threads=1, max_distance=10.0)
    assert cont.names == ["target", "fp1"]
    assert [set(s.attractors) for s in cont.steps] == [{"target"}, {"fp1"}]
    assert cont.steps[1].fraction("target").fraction == 0.0
    assert cont.steps[1].attractors["fp1"].survey_name == "target"


def test_a_sampled_continuation_gives_intervals_and_an_interval_for_a_vanished_attractor(bistable_config):
    sample = ["grid=null", "sample={n: 64, seed: 3, method: uniform, region: {x: {min: -2, max: 2}, "
                           "y: {min: -1, max: 1}}}"]
    cont = run_continuation(prepare_continuation(bistable_config, "plant.params.c=0.3:0.5:2", sample), threads=1)
    below, above = cont.steps
    assert cont.sampled and cont.names == ["fp1", "target"]
    for step in cont.steps:
        for c in cont.categories:
            f = step.fraction(c)
            assert f.low <= f.fraction <= f.high and f.method == "wilson"
    gone = above.fraction("fp1")
    assert gone.fraction == 0.0 and gone.low == 0.0 and 0.0 < gone.high < 0.1
    assert below.fraction("fp1").fraction > 0


# ---------------------------------------------------------------------------------------------
# the command


def test_the_command_writes_json_csv_and_figure(tmp_path, bistable_config):
    out = tmp_path / "out"
    args = ["continue", str(bistable_config), "--vary", "plant.params.c=0:0.6:4", "--out", str(out), "--threads", "1"]
    res = CliRunner().invoke(cli, [*args, "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc.pop("json") == str(out / "continuation.json")
    assert doc == json.loads((out / "continuation.json").read_text())
    assert doc["categories"] == ["fp1", "target", "divergence", "unresolved"]
    assert [s["status"] for s in doc["steps"]] == ["ok"] * 4
    rows = list(csv.DictReader((out / "continuation.csv").open()))
    assert [float(r["plant.params.c"]) for r in rows] == pytest.approx([0.0, 0.2, 0.4, 0.6])
    for row, step in zip(rows, doc["steps"]):
        assert float(row["fp1"]) == step["fractions"]["fp1"]["fraction"]
    assert [float(r["fp1"]) > 0 for r in rows] == [True, True, False, False]
    assert (out / "continuation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = CliRunner().invoke(cli, args)
    assert again.exit_code == 2 and "already exists; pass --force" in again.output
    forced = CliRunner().invoke(cli, [*args, "--force"])
    assert forced.exit_code == 0, forced.output
    assert "fp1" in forced.output and "target" in forced.output


@pytest.mark.parametrize("vary, message", [
    ("plant.params.cc=0:1:3", "loads at none of the 3 values"),
    ("plant.params.c=0:1", "expected KEY=a:b:n"),
    ("plant.params.c=0:1:x", "not all of a, b, n are numbers"),
])
def test_a_bad_key_or_range_exits_2_before_any_run(tmp_path, bistable_config, vary, message):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "hybridstab", "continue", str(bistable_config), "--vary", vary,
                           "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_a_config_without_attractors_exits_2(tmp_path):
    config = tmp_path / "plain.yaml"
    config.write_text(BISTABLE.replace("  attractors: auto\n", ""))
    res = CliRunner().invoke(cli, ["continue", str(config), "--vary", "plant.params.c=0:0.2:2", "--out",
                                   str(tmp_path / "out")])
    assert res.exit_code == 2 and "classify.attractors" in res.output
    assert not (tmp_path / "out").exists()


def test_with_json_bad_input_is_one_json_error_object(tmp_path, bistable_config):
    res = CliRunner().invoke(cli, ["continue", str(bistable_config), "--vary", "plant.params.c=1:2", "--out",
                                   str(tmp_path / "out"), "--json"])
    assert res.exit_code == 2
    error = json.loads(res.stdout)["error"]
    assert error["type"] == "config" and error["exit_code"] == 2 and "KEY=a:b:n" in error["message"]
