"""``classify.targets`` entries with their own ``capture_radius2``: the config forms, the rule
(captured by the nearest target among those within their own radius) and refused specs."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from hybridstab.config import ConfigError, TargetWarning
from hybridstab.kernel import run_batch

from .adversarial.test_hangs import assert_refused, cli
from .conftest import experiment, problem, write_yaml

#: x' = x - x^3, y' = -y: wells at x = +-1 (y = 0), a saddle at the origin
BISTABLE = {"model": "equations", "states": ["x", "y"], "equations": {"x": "x - x**3", "y": "-y"},
            "equilibrium": [0, 0]}


def _tree(targets, **classify):
    return {"name": "radii", "plant": BISTABLE, "integrator": {"dt": 0.001, "t_max": 12.0},
            "grid": {"axes": {"x": {"min": -1.0, "max": 1.0, "n": 3}}},
            "classify": {"capture_radius2": 1e-6, "targets": targets, **classify}}


@pytest.fixture(autouse=True)
def _private_plant_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


@pytest.mark.filterwarnings("ignore::hybridstab.config.TargetWarning")   # far is not an equilibrium
def test_the_list_form_takes_classify_capture_radius2_and_the_mapping_form_its_own():
    pb = problem(_tree({"right": {"state": [1, 0], "capture_radius2": 0.04}, "left": [-1, 0],
                        "far": {"state": ["1 + 1", 0]}}))
    assert pb.target_names == ("target", "right", "left", "far")
    np.testing.assert_array_equal(pb.targets, [[1, 0], [-1, 0], [2, 0]])
    np.testing.assert_array_equal(pb.target_r2, [0.04, 1e-6, 1e-6])
    np.testing.assert_array_equal(pb.kernel_args().target_r2, [0.04, 1e-6, 1e-6])


def _capture_time(x0: float, x_capture: float) -> float:
    """When x' = x - x^3 from x0 (0 < |x0| < |x_capture| < 1) reaches x_capture: x(t)^2 =
    1 / (1 + (1/x0^2 - 1) e^(-2t))."""
    return -0.5 * math.log((1 / x_capture**2 - 1) / (1 / x0**2 - 1))


def test_each_well_captures_at_its_own_radius_the_closed_form_time():
    """Mirror-image starts reach mirror-image wells at the same times; with radius 0.2 around the
    left well and 0.01 around the right one, each is captured when x(t) crosses 1 - radius."""
    r_left, r_right = 0.2, 0.01
    tree = _tree({"right": {"state": [1, 0], "capture_radius2": r_right**2},
                  "left": {"state": [-1, 0], "capture_radius2": r_left**2}})
    x0 = np.array([[0.3, 0.0], [-0.3, 0.0], [0.05, 0.0], [-0.05, 0.0]])
    res = run_batch(problem(tree), x0)
    np.testing.assert_array_equal(res.outcome, 0)
    np.testing.assert_array_equal(res.target, [1, 2, 1, 2])
    for i, (x, _) in enumerate(x0):
        expected = _capture_time(abs(x), 1 - (r_right if x > 0 else r_left))
        assert expected - 1e-3 <= res.time_to_capture[i] <= expected + 1e-3, (x, res.time_to_capture[i], expected)


def test_the_nearest_target_within_its_own_radius_captures():
    """A wide target near the right well (radius 0.5 at x = 0.9) and a narrow one on it (0.01 at
    x = 1), and a huge one far away (radius 3 at x = 3): a state inside several radii goes to the
    nearest of them, a state inside none of the near ones to the one whose radius holds it,
    even when a target without it in its radius is nearer."""
    tree = _tree({"wide": {"state": [0.9, 0], "capture_radius2": 0.25},
                  "well": {"state": [1, 0], "capture_radius2": 1e-4},
                  "huge": {"state": [3, 0], "capture_radius2": 9.0}})
    x0 = np.array([[1.0, 0.0], [1.005, 0.0], [0.95, 0.0], [2.5, 0.0], [1.8, 0.0], [1.45, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TargetWarning)      # wide and huge are not equilibria
        res = run_batch(problem(tree), x0)
    np.testing.assert_array_equal(res.outcome, 0)
    np.testing.assert_array_equal(res.steps, 0)             # every start is inside some radius
    # 1.0, 1.005: on the well (inside wide and huge too); 0.95: wide (the well's radius is 0.01);
    # 2.5, 1.8: only huge holds them; 1.45: wide, huge, nearer wide (0.55 > 0.5: outside wide) -> huge
    np.testing.assert_array_equal(res.target, [2, 2, 1, 3, 3, 3])


def test_a_point_inside_no_radius_is_not_captured_by_the_nearest_target():
    tree = _tree({"right": {"state": [1, 0], "capture_radius2": 1e-4}}, capture_radius2=0.5)
    """Both starts are within classify.capture_radius2 of the right well but not within its own
    radius (nor within 0.5 of the origin, the controller's target): bounded at the horizon."""
    res = run_batch(problem(tree, integrator={"dt": 0.01, "t_max": 0.05}), np.array([[0.9, 0.0], [1.3, 0.0]]))
    np.testing.assert_array_equal(res.outcome, 1)
    np.testing.assert_array_equal(res.target, -1)


@pytest.mark.parametrize("entry, key, needle", [
    ({"state": [1, 0], "capture_radius2": 0}, "classify.targets.right.capture_radius2", "greater than 0"),
    ({"state": [1, 0], "capture_radius2": -1.0}, "classify.targets.right.capture_radius2", "greater than 0"),
    ({"state": [1, 0], "radius2": 0.1}, "classify.targets.right.radius2", "unknown key"),
    ({"capture_radius2": 0.1}, "classify.targets.right.state", "missing"),
    ({"state": [1, 0, 0], "capture_radius2": 0.1}, "classify.targets.right.state", "expected 2 values"),
    ({"state": [1, "1 +"], "capture_radius2": 0.1}, "classify.targets.right.state.1", "syntax error"),
    ("one", "classify.targets.right", "a mapping {state: [...], capture_radius2: r2}"),
])
def test_bad_target_specs_are_refused_naming_the_key(entry, key, needle):
    with pytest.raises(ConfigError) as info:
        experiment(_tree({"right": entry}))
    assert f"key {key}" in str(info.value) and needle in str(info.value), str(info.value)


def test_a_radius_on_the_controllers_own_target_must_be_classify_capture_radius2():
    """A listed target equal to the controller's target lends it its name; that target captures
    within classify.capture_radius2, so a different radius there is refused."""
    with pytest.raises(ConfigError, match=r"key classify\.targets\.saddle\.capture_radius2: saddle is the "
                                          r"controller's target"):
        problem(_tree({"saddle": {"state": [0, 0], "capture_radius2": 0.1}}))
    pb = problem(_tree({"saddle": {"state": [0, 0], "capture_radius2": 1e-6}}))
    assert pb.target_names == ("saddle",) and pb.target_r2.shape == (0,)


def test_the_cli_refuses_a_bad_radius_with_exit_2(tmp_path):
    path = write_yaml(tmp_path / "radii.yaml", _tree({"right": {"state": [1, 0], "capture_radius2": -0.5}}))
    res = cli("run", path, "--out", tmp_path / "out", "--no-plot", "-q")
    assert_refused(res, "classify.targets.right.capture_radius2", "greater than 0")
