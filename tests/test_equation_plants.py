"""Plants written as equations in a config, uncontrolled surveys and several targets, end to end.

The references are independent of the code under test: closed-form basins, exact symmetries,
scipy's pole placement, and the built-in plants' hand-written right-hand sides.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
import yaml

from hybridstab.config import ConfigError, load_experiment
from hybridstab.problem import build_problem
from hybridstab.initial_conditions import make_grid
from hybridstab.surveys import run_survey

from .conftest import REPO, experiment, write_yaml

PLANTS = REPO / "configs" / "plants"
EXAMPLES = REPO / "configs" / "examples"


@pytest.fixture(autouse=True)
def _private_plant_cache(tmp_path_factory, monkeypatch):
    """Generated plant modules go to one private folder per test session (compiled once)."""
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


def _equations(states, equations, **plant):
    return {"model": "equations", "states": states, "equations": equations, **plant}


def _tree(plant, axes, **extra):
    tree = {"name": "eq", "plant": plant, "integrator": {"dt": 0.01, "t_max": 20.0}, "grid": {"axes": axes}}
    tree.update(extra)
    return tree


def test_the_damped_pendulum_file_loads_with_its_equilibrium_and_units():
    loaded = load_experiment(EXAMPLES / "damped_pendulum_basins.yaml",
                             ["plant.params.T=0.3", "grid.axes.theta.n=3", "grid.axes.omega.n=3"])
    plant = loaded.experiment.plant_model
    assert plant.state_names == ("theta", "omega") and plant.angles == ("theta",)
    assert plant.control_names == ("u",) and plant.state_units == ("rad", "rad/s")
    assert plant.name == "damped_pendulum"
    pb = build_problem(loaded.experiment)
    np.testing.assert_array_equal(pb.target, [math.asin(0.3), 0.0])
    np.testing.assert_array_equal(pb.params, [0.1, 0.3, 1.0])
    # F at the equilibrium vanishes (up to sincos's 2 ulp)
    assert np.max(np.abs(plant.evaluate(pb.target, [0.0], pb.params))) < 1e-15


def test_a_new_parameter_value_recompiles_nothing():
    """Parameters travel as an array: two values of T share one compiled rhs and kernel."""
    a = load_experiment(EXAMPLES / "damped_pendulum_basins.yaml", ["plant.params.T=0.1"]).experiment
    b = load_experiment(EXAMPLES / "damped_pendulum_basins.yaml", ["plant.params.T=0.7"]).experiment
    pa, pb = a.plant_model, b.plant_model
    assert pa.rhs.get() is pb.rhs.get() and pa.rhs_lanes.get() is pb.rhs_lanes.get()
    assert len(pa.rhs.get().signatures) == 1
    assert pa.default_params["T"] == 0.1 and pb.default_params["T"] == 0.7


def test_uncontrolled_capture_has_the_closed_form_basin():
    """x' = -x + x^3, y' = -y: the origin attracts exactly |x0| < 1; x0 = +-1 lie on the stable
    manifolds of the saddles (+-1, 0) and stay (bounded); |x0| > 1 blows up (escaped)."""
    tree = _tree(_equations(["x", "y"], {"x": "-x + x**3", "y": "-y"}),
                 {"x": {"min": -1.5, "max": 1.5, "n": 13}, "y": {"min": -1.0, "max": 1.0, "n": 3}},
                 integrator={"dt": 0.005, "t_max": 40.0}, classify={"capture_radius2": 1e-10})
    exp = experiment(tree)
    grid = make_grid(exp)
    x0 = grid.points()
    from hybridstab.kernel import run_batch

    res = run_batch(build_problem(exp), x0)
    expected = np.where(np.abs(x0[:, 0]) < 1, 0, np.where(np.abs(x0[:, 0]) == 1, 1, 2))
    np.testing.assert_array_equal(res.outcome, expected)
    assert set(res.target[res.outcome == 0].tolist()) == {0}
    assert (res.target[res.outcome != 0] == -1).all()
    # time to capture: |x(t)|^2 + |y(t)|^2 < 1e-10 first at about t = ln(|x0|) ... check one in closed form
    i = int(np.flatnonzero((x0[:, 0] == 0.5) & (x0[:, 1] == 0.0))[0])
    # x(t)^2 = x0^2 e^{-2t} / (1 - x0^2 (1 - e^{-2t})): solve x(t)^2 = 1e-10 for t
    c = 1e-10
    t_exact = 0.5 * math.log((0.25 * (1 - c)) / (c * (1 - 0.25)))
    assert abs(res.time_to_capture[i] - t_exact) <= 0.0051


def test_two_symmetric_targets_on_a_symmetric_grid_capture_exactly_equal_counts(tmp_path):
    """The Duffing field is odd, F(-x) = -F(x), exactly in floating point, and a grid with a
    power-of-two spacing is exactly symmetric: the two wells' basins are mirror images."""
    loaded = load_experiment(EXAMPLES / "duffing_basins.yaml",
                             ["grid.axes.x.n=33", "grid.axes.v.n=33", "integrator.t_max=100"])
    res = run_survey(loaded)
    assert res.target_names == ("right", "left")
    by = res.captured_by_target
    assert by["right"] == by["left"] > 100
    assert by["right"] + by["left"] == res.counts["captured"]
    np.testing.assert_array_equal(res.points.target, np.flip(np.where(res.points.target == 1, 0,
                                                                      np.where(res.points.target == 0, 1, -1))))
    from hybridstab.io.results import write_result

    path = write_result(tmp_path / "d.h5", res)
    with h5py.File(path) as f:
        assert [str(n) for n in f["basin/target"].attrs["names"]] == ["right", "left"]
        np.testing.assert_array_equal(f["basin/target"][()], res.points.target)
        import json
        assert json.loads(f.attrs["summary"])["captured_by_target"] == by


def test_the_first_named_target_equal_to_the_equilibrium_lends_its_name():
    tree = _tree(_equations(["x", "v"], {"x": "v", "v": "-0.5*v + x - x**3"}),
                 {"x": {"min": -1, "max": 1, "n": 3}},
                 classify={"targets": {"left": [-1, 0]}})
    pb = build_problem(experiment(tree))
    assert pb.target_names == ("target", "left")
    np.testing.assert_array_equal(pb.all_targets, [[0.0, 0.0], [-1.0, 0.0]])


def test_design_on_the_cart_pole_matches_scipy_place_poles():
    from scipy.signal import place_poles

    from hybridstab.workflows.design import design_from_experiment
    from hybridstab.design.linearize import linearize

    tree = _tree(yaml.safe_load((PLANTS / "cart_pole.yaml").read_text()), {"x": {"min": -1, "max": 1, "n": 3}},
                 controller={"linear": {"poles": [-1.0, -2.0, -3.0, -4.0]}})
    exp = experiment(tree)
    plant = exp.plant_model
    A, B = linearize(plant, np.zeros(4), [0.0], plant.param_array(), method="analytic")
    A_fd, B_fd = linearize(plant, np.zeros(4), [0.0], plant.param_array(), method="fd")
    np.testing.assert_allclose(A, A_fd, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(B, B_fd, rtol=1e-8, atol=1e-8)
    # closed form of the linearization at the upright: x'' = (u - b v - m g theta) / M, ...
    M, m, l, g, b = 1.0, 0.1, 0.5, 9.81, 0.1
    np.testing.assert_allclose(A[2], [0, -m * g / M, -b / M, 0], atol=1e-14)
    np.testing.assert_allclose(A[3], [0, (M + m) * g / (M * l), b / (M * l), 0], atol=1e-14)
    K = place_poles(A, B, [-1.0, -2.0, -3.0, -4.0]).gain_matrix
    report = design_from_experiment(exp)
    np.testing.assert_allclose(report["gains"], -K[0], rtol=1e-8)
    pb = build_problem(exp)
    np.testing.assert_allclose(pb.gains, -K[0], rtol=1e-8)


@pytest.mark.parametrize("plant, key, needle", [
    (_equations(["theta", "omega"], {"theta": "omega", "omega": "-alpah*omega"}, params={"alpha": 1.0}),
     "plant.equations.omega, column 2", "did you mean 'alpha'"),
    (_equations(["theta", "omega"], {"theta": "omega"}), "plant.equations", "'omega' has no equation"),
    (_equations(["x"], {"x": "-x", "y": "x"}), "plant.equations.y", "unknown state"),
    (_equations(["x"], {"x": "__import__('os').system('true')"}), "plant.equations.x", "column"),
    (_equations(["x"], {"x": "x.real"}), "plant.equations.x", "column"),
    (_equations(["x"], {"x": True}), "plant.equations.x", ""),
    (_equations(["x", "x"], {"x": "-x"}), "plant.states", "twice"),
    (_equations(["pi"], {"pi": "-pi"}), "plant.states", "reserved"),
    (_equations(["x"], {"x": "-x"}, angles=["y"]), "plant.angles", "not a state"),
    (_equations(["x"], {"x": "-x"}, equilibrium=[1, 2]), "plant.equilibrium", "expected 1 values"),
    (_equations(["x"], {"x": "-k*x"}, params={"k": 1.0}, equilibrium=["asin(k + 1)"]), "plant.equilibrium.0", ""),
    (_equations(["x"], {"x": "1 + x*x"}, equilibrium={"solve": [0.0]}), "plant.equilibrium.solve", "no equilibrium"),
    ({"model": "linear_2d", "states": ["x"]}, "plant", "belong to model: equations"),
    ({"model": "equations", "states": ["x"]}, "plant", "needs equations"),
])
def test_bad_equation_plants_are_refused_naming_the_key(plant, key, needle):
    tree = _tree(plant, {"x": {"min": -1, "max": 1, "n": 3}})
    with pytest.raises(ConfigError) as err:
        experiment(tree)
    text = str(err.value)
    assert key in text and needle in text, text
    assert "Traceback" not in text and len(text) < 2000


def test_a_controller_on_an_uncontrolled_plant_is_refused():
    tree = _tree(_equations(["x"], {"x": "-x"}), {"x": {"min": -1, "max": 1, "n": 3}},
                 controller={"linear": {"gains": [1.0]}})
    with pytest.raises(ConfigError, match="has no control input"):
        experiment(tree)


def test_bad_targets_are_refused():
    base = _equations(["x", "v"], {"x": "v", "v": "-v"})
    for targets, needle in (({"a": [1]}, "expected 2 values"), ({"a": ["log(0)", 0]}, "classify.targets.a.0"),
                            ({"target": [1, 0]}, "called 'target'"), ({"a b": [1, 0]}, "identifier")):
        with pytest.raises(ConfigError, match=needle):
            experiment(_tree(base, {"x": {"min": -1, "max": 1, "n": 3}}, classify={"targets": targets}))


def test_cli_error_shows_the_file_key_column_and_a_caret(tmp_path):
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    plant = yaml.safe_load((PLANTS / "damped_pendulum.yaml").read_text())
    plant["equations"]["omega"] = "-alpha*omega + T - K*sinn(theta) + u"
    write_yaml(tmp_path / "p.yaml", plant)
    cfg = yaml.safe_load((EXAMPLES / "damped_pendulum_basins.yaml").read_text())
    cfg["plant"] = "p.yaml"
    write_yaml(tmp_path / "e.yaml", cfg)
    out = CliRunner().invoke(cli, ["run", str(tmp_path / "e.yaml"), "--out", str(tmp_path)])
    assert out.exit_code == 2, out.output
    text = out.output
    assert str(tmp_path / "p.yaml") in text and "plant.equations.omega" in text and "column 22" in text
    assert "did you mean 'sin'" in text
    lines = text.splitlines()
    caret = next(line for line in lines if set(line.strip()) == {"^"})
    shown = lines[lines.index(caret) - 1]
    assert shown[caret.index("^"): caret.index("^") + 4] == "sinn"
    assert not list(tmp_path.glob("*.h5*"))


def test_a_trajectory_of_an_uncontrolled_plant_names_its_target():
    """From (0.5, 1) the Duffing trajectory swings over the saddle's stable manifold into the left
    well (the survey's basin map agrees at that point), and the record says so."""
    from hybridstab.trajectory import record_trajectory

    loaded = load_experiment(EXAMPLES / "duffing_basins.yaml", ["integrator.t_max=100"])
    rec = record_trajectory(loaded, [0.5, 1.0])
    assert rec.outcome_name == "captured" and rec.captured_by == "left" and rec.summary()["captured_by"] == "left"
    assert np.sum((rec.x[-1] - [-1.0, 0.0]) ** 2) < 1e-4
    pb = build_problem(loaded.experiment)
    from hybridstab.kernel import run_batch

    survey = run_batch(pb, np.array([[0.5, 1.0]]))
    assert survey.target[0] == 1 and survey.time_to_capture[0] == rec.t_capture


def test_the_paper_pendulum_as_equations_gives_the_built_in_basin_map(tmp_path):
    """configs/plants/double_pendulum_equations.yaml against the built-in double_pendulum_cart on
    the paper's square (hybrid and literal designs, 11 x 11): the same outcome at every point. The
    arithmetic order differs (the equations evaluate sin/cos of q1 - q2 directly, the built-in
    through angle-difference identities), so trajectories differ by roundoff, which the hybrid
    design's hand-over amplifies into different capture times, not different outcomes."""
    paper = REPO / "configs" / "paper"
    for name in ("double_pendulum_hybrid", "double_pendulum_literal"):
        tree = yaml.safe_load((paper / f"{name}.yaml").read_text())
        for k in ("linear", "barriers"):
            tree["controller"][k] = str((paper / tree["controller"][k]).resolve())
        tree["plant"] = str(PLANTS / "double_pendulum_equations.yaml")
        eq_cfg = write_yaml(tmp_path / f"{name}_eq.yaml", tree)
        sets = ["grid.axes.q1.n=11", "grid.axes.q2.n=11"]
        built_in = run_survey(load_experiment(paper / f"{name}.yaml", sets))
        equations = run_survey(load_experiment(eq_cfg, sets))
        assert equations.state_names == built_in.state_names
        np.testing.assert_array_equal(equations.outcome, built_in.outcome, err_msg=name)
        # the two designs exercise different outcomes: the working one captures, the literal one fails
        key = "captured" if name == "double_pendulum_hybrid" else "escaped"
        assert built_in.counts[key] > 100, built_in.counts


def test_lanes_and_reference_kernels_agree_bitwise_with_several_targets():
    """Extra targets are checked per lane in the lanes kernel and per step in the reference
    kernel, in the same arithmetic: every per-point field is bitwise equal (angles wrapped too)."""
    import dataclasses

    from hybridstab.kernel import run_batch

    trees = [
        yaml.safe_load((EXAMPLES / "duffing_basins.yaml").read_text()) | {
            "plant": yaml.safe_load((PLANTS / "duffing.yaml").read_text()) | {"name": "duffing"}},
        _tree(yaml.safe_load((PLANTS / "damped_pendulum.yaml").read_text()) | {"name": "damped_pendulum"},
              {"theta": {"min": -3, "max": 3, "n": 3}}, controller={"wrap_angles": True},
              integrator={"dt": 0.01, "t_max": 80.0},
              classify={"capture_radius2": 1e-4, "bounds": {"theta": [-30, 30]}, "escape_radius": 1e6,
                        "targets": {"shifted": ["asin(T/K) + 0.5", 0]}}),
    ]
    rng = np.random.default_rng(3)
    for tree in trees:
        pb = build_problem(experiment(tree))
        x0 = rng.uniform(-2.5, 2.5, (300, 2))
        ref = run_batch(dataclasses.replace(pb, kernel="reference"), x0)
        lanes = run_batch(dataclasses.replace(pb, kernel="lanes"), x0)
        for name in ("outcome", "time_to_capture", "final_state", "final_mode", "switches", "steps", "target"):
            np.testing.assert_array_equal(getattr(ref, name), getattr(lanes, name), err_msg=name)
        assert len(set(ref.target.tolist())) >= 2
