"""Adversarial cases on equation plants and numbers: misspelt parameters and coordinates, constants
beyond double precision, grids and directions whose derived values are not finite, targets that are
not equilibria, and equations singular at the target.

Each case is refused at load (ConfigError, exit 2 through the CLI) with one paragraph that names
the key; the references are the case's own arithmetic (what a double can hold, what F is at the
point), not the code under test.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from hybridstab.config import ConfigError, experiment_from_mapping

from ..conftest import REPO


@pytest.fixture(autouse=True)
def _private_plant_cache(tmp_path_factory, monkeypatch):
    """Generated plant modules go to one private folder per test session (compiled once)."""
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


def _pendulum(**plant) -> dict:
    """The damped pendulum with torque as an equation plant, on a 3 x 3 grid, open loop."""
    return {
        "name": "pend",
        "plant": {"model": "equations", "states": ["theta", "omega"], "angles": ["theta"], "control": "u",
                  "params": {"alpha": 0.1, "T": 0.5, "K": 1.0},
                  "equations": {"theta": "omega", "omega": "-alpha*omega + T - K*sin(theta) + u"},
                  "equilibrium": ["asin(T/K)", 0], **plant},
        "integrator": {"dt": 0.05, "t_max": 1.0},
        "grid": {"axes": {"theta": {"min": -1.0, "max": 1.0, "n": 3}, "omega": {"min": -1.0, "max": 1.0, "n": 3}}},
    }


def _refused(tree: dict, overrides=()) -> str:
    with pytest.raises(ConfigError) as info:
        experiment_from_mapping(tree, overrides=list(overrides), origin="cfg.yaml")
    message = str(info.value)
    assert "\n" not in message.strip() or message.count("\n") <= 3   # one paragraph (a caret line at most)
    assert "Traceback" not in message
    return message


def _cli(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hybridstab", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


# ---------------------------------------------------------------------------------------------- 12


def test_case_12_misspelt_equation_parameter_refused_with_did_you_mean():
    """--set plant.params.k=2 on a plant whose parameter is K is refused, suggesting 'K'."""
    message = _refused(_pendulum(), ["plant.params.k=2"])
    assert "key plant.params.k" in message and "did you mean 'K'?" in message
    assert "--set plant.params.k" in message


def test_case_12_parameter_used_only_by_a_target_is_accepted():
    """A parameter that only a classify.targets expression uses is not refused as unused."""
    tree = _pendulum(params={"alpha": 0.1, "T": 0.5, "K": 1.0, "shift": 0.0})
    tree["classify"] = {"targets": {"other": ["pi - asin(T/K) + shift", 0]}}
    exp = experiment_from_mapping(tree).experiment
    assert exp.plant.params["shift"] == 0.0


def test_case_12_builtin_plant_unknown_parameter_has_did_you_mean():
    """A built-in plant's unknown parameter (M1 for m1) is refused with a did-you-mean."""
    tree = {"name": "dp", "plant": {"model": "double_pendulum_cart", "params": {"M1": 2.0}},
            "integrator": {"dt": 0.01, "t_max": 0.1},
            "grid": {"axes": {"q1": {"min": 3.0, "max": 3.2, "n": 2}}}}
    message = _refused(tree)
    assert "key plant.params.M1" in message and "did you mean 'm1'?" in message


# ---------------------------------------------------------------------------------------------- 28


def test_case_28_misspelt_axis_reported_before_its_missing_keys():
    """--set grid.axes.thet.n=3 says thet is not a state coordinate (did you mean theta?), not min is missing."""
    message = _refused(_pendulum(), ["grid.axes.thet.n=3"])
    assert "key grid.axes.thet:" in message and "did you mean 'theta'?" in message
    assert "missing" not in message


@pytest.mark.parametrize("override, key, suggestion", [
    ("sample.region.omgea.min=0", "sample.region.omgea", "omega"),
    ("grid.fixed.Omega=0", "grid.fixed.Omega", "omega"),
    ("classify.bounds.thet=[0]", "classify.bounds.thet", "theta"),
    ("noise.sigma.omeg=oops", "noise.sigma.omeg", "omega"),
])
def test_case_28_misspelt_coordinates_elsewhere_get_did_you_mean(override, key, suggestion):
    """Unknown coordinate names in sample.region, grid.fixed, classify.bounds, noise.sigma get a did-you-mean first."""
    tree = _pendulum()
    if override.startswith("sample."):
        tree.pop("grid")
        tree["sample"] = {"n": 4, "region": {"theta": {"min": -1.0, "max": 1.0}}}
    message = _refused(tree, [override])
    assert message.startswith("--set ") and f": key {key}: " in message.split(". ")[0]
    assert f"did you mean {suggestion!r}?" in message
    assert "missing" not in message and "Input should be" not in message.split(". ")[0]


# ---------------------------------------------------------------------------------------------- 13


def test_case_13_constants_folding_beyond_double_refused():
    """1e300*theta*1e300 folds to 1e600, which no double holds: refused naming plant.equations.theta and 1e+600."""
    assert math.isinf(1e300 * 1e300)                       # the reference: the folded factor overflows
    message = _refused(_pendulum(), ["plant.equations.theta=1e300*theta*1e300"])
    assert "key plant.equations.theta" in message and "1e+600" in message
    assert "inf" not in message


def test_case_13_derivative_constant_beyond_double_refused():
    """1e306*theta**400 has the derivative 4e308*theta**399 (inf as a double): refused at load."""
    assert math.isinf(400 * 1e306)
    message = _refused(_pendulum(), ["plant.equations.theta=1e306*theta**400"])
    assert "key plant.equations.theta" in message and "4e+308" in message


def test_case_13_largest_double_factor_still_accepted():
    """A folded factor that a double holds (1e154 * 1e154 = 1e308) is accepted and compiled."""
    exp = experiment_from_mapping(_pendulum(), overrides=["plant.equations.theta=1e154*omega*1e154"]).experiment
    value = exp.plant_model.evaluate([0.0, 1.0], [0.0])[0]
    assert value == pytest.approx(1e308, rel=1e-12)


def test_case_13_cli_exit_2_without_traceback(tmp_path):
    """hybridstab run with the overflowing constant exits 2 with one paragraph on stderr."""
    import yaml

    config = tmp_path / "pend.yaml"
    config.write_text(yaml.safe_dump(_pendulum()))
    out = _cli("run", str(config), "--no-plot", "-q", "-o", str(tmp_path / "out"),
               "--set", "plant.equations.theta=1e300*theta*1e300")
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and "1e+600" in out.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


# ---------------------------------------------------------------------------------------------- 16


@pytest.mark.parametrize("text", ["(10**200)*theta*(10**200)", "(10*theta)**400",
                                  "10**200*(theta*10**200)", "(10**200*theta + 1)*10**200"])
def test_case_16_big_integer_constants_refused_without_digits(text):
    """Integer constants beyond double precision are refused with a short paragraph, never their digits."""
    message = _refused(_pendulum(), [f"plant.equations.theta={text}"])
    assert "key plant.equations.theta" in message
    assert "0" * 20 not in message and len(message) < 600


def test_case_16_power_limit_checked_before_sympy_builds_the_number():
    """(10*theta)**400 is refused by the exponent bound at the constant 10 (column 2), before sympy expands it."""
    from hybridstab.plants.equations.expressions import ExpressionError, parse_expression, to_sympy
    import sympy

    theta = sympy.Symbol("theta", real=True)
    with pytest.raises(ExpressionError) as info:
        to_sympy(parse_expression("(10*theta)**400", ["theta"]), {"theta": theta})
    assert info.value.column == 2 and "power 400" in info.value.reason


def test_case_16_python_integer_through_the_api_refused():
    """A Python int 10**5000 given through the API (equation, parameter or grid size) is refused in one short line."""
    for path, value in ((("plant", "equations", "theta"), 10**5000), (("plant", "params", "K"), 10**5000),
                        (("grid", "axes", "theta", "n"), 10**5000)):
        tree = _pendulum()
        node = tree
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        message = _refused(tree)
        assert f"key {'.'.join(path)}: number is too large" in message and len(message) < 300


# ---------------------------------------------------------------------------------------------- 14


def test_case_14_axis_bounds_whose_width_overflows_refused():
    """Axis bounds -1e308 .. 1e308 (width 2e308, inf as a double) are refused naming grid.axes.theta."""
    assert math.isinf(1e308 - (-1e308))
    message = _refused(_pendulum(), ["grid.axes.theta.min=-1e308", "grid.axes.theta.max=1e308"])
    assert "key grid.axes.theta:" in message and "overflows" in message


def test_case_14_axis_values_closer_than_double_precision_refused():
    """Three values from 1 to 1 + 2^-52 (one ulp) cannot be told apart: refused, not run with repeated values."""
    assert len(set(np.linspace(1.0, 1.0 + 2.0**-52, 3).tolist())) < 3
    message = _refused(_pendulum(), ["grid.axes.theta.min=1.0", f"grid.axes.theta.max={1.0 + 2.0**-52!r}"])
    assert "key grid.axes.theta:" in message and "double precision" in message


@pytest.mark.parametrize("along, expected", [
    ({"theta": 1e-200}, [1.0, 0.0]),
    ({"theta": 1e200, "omega": 1e200}, [2**-0.5, 2**-0.5]),
    ({"theta": -3e-320, "omega": 4e-320}, [-0.6, 0.8]),
])
def test_case_14_along_directions_of_extreme_norm_are_normalized(along, expected):
    """along: directions whose squared norm underflows or overflows still give the unit direction (finite states)."""
    from hybridstab.initial_conditions import make_grid

    tree = _pendulum()
    tree["grid"]["axes"] = {"d": {"min": -1.0, "max": 1.0, "n": 3, "along": along}}
    grid = make_grid(experiment_from_mapping(tree).experiment)
    np.testing.assert_allclose(grid.directions[0], expected, rtol=1e-12)
    points = grid.points()
    assert np.all(np.isfinite(points))
    np.testing.assert_allclose(points[2] - points[1], expected, rtol=1e-12)


def test_case_14_sample_region_width_overflow_refused():
    """A sample region [-1e308, 1e308) (width inf) or a normal law reaching beyond 1.8e308 is refused, naming the key."""
    tree = _pendulum()
    tree.pop("grid")
    tree["sample"] = {"n": 4, "region": {"theta": {"min": -1e308, "max": 1e308}}}
    assert "key sample.region.theta:" in _refused(tree)
    tree["sample"]["region"]["theta"] = {"normal": {"mean": 0.0, "std": 1e308}}
    assert "key sample.region.theta:" in _refused(tree)


# ---------------------------------------------------------------------------------------------- 15


def _oscillator(**plant) -> dict:
    """x' = v, v' = -x (circles around the origin, its only equilibrium), open loop, 5 x 5 grid."""
    return {"name": "osc",
            "plant": {"model": "equations", "states": ["x", "v"], "equations": {"x": "v", "v": "-x"}, **plant},
            "integrator": {"dt": 0.05, "t_max": 10.0}, "classify": {"capture_radius2": 0.01},
            "grid": {"axes": {"x": {"min": -2.0, "max": 2.0, "n": 5}, "v": {"min": -2.0, "max": 2.0, "n": 5}}}}


def test_case_15_equilibrium_that_is_not_one_refused_with_residual():
    """equilibrium: [1, 0] of x' = v, v' = -x (F = (0, -1) there) is refused naming plant.equilibrium and the residual."""
    message = _refused(_oscillator(equilibrium=[1, 0]))
    assert "key plant.equilibrium:" in message and "v' = -1" in message


def test_case_15_open_loop_target_that_is_not_an_equilibrium_refused():
    """An uncontrolled survey's target: that is not an equilibrium (F = (1, 0) at (0, 1)) is refused, naming it."""
    tree = _oscillator()
    tree["target"] = [0.0, 1.0]
    message = _refused(tree)
    assert "key target:" in message and "x' = 1" in message


def test_case_15_open_loop_listed_target_that_is_not_an_equilibrium_warned(tmp_path):
    """A classify.targets entry of an uncontrolled survey that is not an equilibrium gives one warning line."""
    import yaml

    from hybridstab.config import TargetWarning

    tree = _oscillator(equilibrium=[0, 0])
    tree["classify"]["targets"] = {"a": [1, 0]}
    with pytest.warns(TargetWarning, match=r"key classify\.targets\.a: \(1, 0\) is not an equilibrium"):
        experiment_from_mapping(tree)
    config = tmp_path / "osc.yaml"
    config.write_text(yaml.safe_dump(tree))
    out = _cli("run", str(config), "--no-plot", "-q", "-o", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("warning: ") and "classify.targets.a" in lines[0]


def test_case_15_closed_loop_target_that_is_not_an_equilibrium_refused():
    """With a linear law, a target where F(x, 0) != 0 is refused: u vanishes there and cannot hold the state."""
    tree = _pendulum()
    tree["controller"] = {"linear": {"gains": [-5.0, -2.0]}}
    tree["target"] = [0.0, 0.0]                      # F = (0, T) = (0, 0.5)
    message = _refused(tree)
    assert "key target:" in message and "omega' = 0.5" in message


def test_case_15_equilibria_printed_to_seven_digits_accepted():
    """A target that rounds the exact equilibrium asin(1/2) to 7 digits is accepted (residual ~1e-8 of the terms)."""
    tree = _pendulum(equilibrium=[0.5235988, 0])
    assert abs(0.5 - math.sin(0.5235988)) < 1e-7           # the reference: nearly an equilibrium
    assert experiment_from_mapping(tree).experiment.plant.equilibrium == [0.5235988, 0]


def test_case_15_singular_equation_at_the_equilibrium_refused():
    """An equation that divides by zero at the equilibrium (1/theta at theta = 0) is refused at load, naming the equation."""
    message = _refused(_pendulum(equilibrium=[0, 0]),
                       ["plant.equations.omega=-alpha*omega + T - K*sin(theta) + u + 1/theta"])
    assert "key plant.equilibrium:" in message and "division by zero" in message and "omega'" in message


def test_case_15_every_shipped_config_loads():
    """Every shipped experiment config passes the equilibrium checks (their targets are exact equilibria)."""
    from hybridstab.config import load_experiment

    configs = sorted((REPO / "configs").glob("*/*.yaml"))
    experiments = [c for c in configs if "integrator:" in c.read_text()]
    assert len(experiments) >= 10
    for config in experiments:
        load_experiment(config)


# ---------------------------------------------------------------------------------------------- 17


def _singular(**tree) -> dict:
    """x' = v, v' = -a x + sqrt(x) + u at its equilibrium (0, 0): F is finite there, d(v')/dx = -a + 1/(2 sqrt x) is not."""
    return {"name": "sing",
            "plant": {"model": "equations", "states": ["x", "v"], "control": "u", "params": {"a": 1.0},
                      "equations": {"x": "v", "v": "-a*x + sqrt(x) + u"}, "equilibrium": [0, 0]},
            "controller": {"linear": {"poles": [-1.0, -2.0]}},
            "integrator": {"dt": 0.05, "t_max": 1.0},
            "grid": {"axes": {"x": {"min": 0.1, "max": 1.0, "n": 3}, "v": {"min": -1.0, "max": 1.0, "n": 3}}},
            **tree}


def test_case_17_singular_jacobian_at_the_target_refused_by_run():
    """Pole placement at a target where the Jacobian divides by zero: ConfigError naming plant.equations."""
    from hybridstab.problem import build_problem

    exp = experiment_from_mapping(_singular()).experiment        # F(0, 0) = 0: an equilibrium
    with pytest.raises(ConfigError) as info:
        build_problem(exp)
    message = str(info.value)
    assert "key plant.equations:" in message and "singular at the target (x = 0, v = 0)" in message
    assert "division by zero" in message


def test_case_17_design_and_run_exit_2_without_traceback(tmp_path):
    """hybridstab design and run on the singular target exit 2 with one paragraph on stderr."""
    import yaml

    config = tmp_path / "sing.yaml"
    config.write_text(yaml.safe_dump(_singular()))
    for args in (("design", str(config)), ("run", str(config), "--no-plot", "-q", "-o", str(tmp_path / "out"))):
        out = _cli(*args)
        assert out.returncode == 2, (args, out.stderr)
        assert "Traceback" not in out.stderr and "singular at the target" in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


def test_case_17_non_finite_jacobian_entries_named():
    """A finite-difference Jacobian with non-finite entries is refused naming them: v' = 1/x**2 at x = 0 is inf
    on the whole v column of the stencil (inf - inf), while every x' entry is finite."""
    from hybridstab.design.linearize import SingularLinearization, linearize
    from hybridstab.plants.equations.plant import EquationSpec, build_equation_plant

    plant = build_equation_plant(EquationSpec(states=("x", "v"), equations={"x": "v", "v": "1/x**2"},
                                              name="inverse_square"))
    with np.errstate(all="ignore"), pytest.raises(SingularLinearization) as info:
        linearize(plant, [0.0, 0.0], [], method="fd")
    assert math.isinf(plant.evaluate([0.0, 1e-3], [])[1])
    message = str(info.value)
    assert "d v'/d v = nan" in message and "d x'" not in message
