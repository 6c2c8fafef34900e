"""The plant contract, checked on every plant there is: built in, registered by entry point,
written as equations (every file in configs/plants/) and written in Python (``plant.python``).

For each: ``rhs_lanes`` is bitwise ``rhs`` lane by lane (lanes at different times), the Jacobian
agrees with fourth-order finite differences of ``rhs``, and an autonomous plant's equilibrium
(``upright``) has a vanishing right-hand side.
"""

from __future__ import annotations

from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest
import yaml

import hybridstab.plants as plants
from hybridstab.config import ConfigError, PlantConfig, resolve_plant
from hybridstab.design.linearize import linearize
from hybridstab.plants import PLANTS, Plant, PlantLoadError, load_plant_file

from .conftest import REPO, experiment

PLANT_FILES = sorted((REPO / "configs" / "plants").glob("*.yaml"))
PYTHON_PLANT = Path(__file__).parent / "plant_files" / "pendulum_plant.py"


@pytest.fixture(autouse=True)
def _private_plant_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


def _yaml_plant(path: Path) -> Plant:
    tree = yaml.safe_load(path.read_text())
    if tree.get("model") == "equations":
        tree.setdefault("name", path.stem)
    return resolve_plant(PlantConfig.model_validate(tree))


def _all_plants():
    out = [pytest.param(lambda name=n: PLANTS[name], id=n) for n in sorted(PLANTS)]
    out += [pytest.param(lambda p=p: _yaml_plant(p), id=p.stem) for p in PLANT_FILES]
    out.append(pytest.param(lambda: load_plant_file(PYTHON_PLANT), id="python-file"))
    return out


@pytest.mark.parametrize("make", _all_plants())
def test_plant_contract(make):
    plant = make()
    n = plant.n_states
    params = plant.param_array()
    rng = np.random.default_rng(7)
    L = 37
    X = np.ascontiguousarray(rng.uniform(-2.0, 2.0, (n, L)))
    X += np.asarray(plant.upright(params))[:, None]
    U = rng.uniform(-1.0, 1.0, L)
    T = rng.uniform(0.0, 50.0, L)
    DX = np.empty((n, L))
    plant.rhs_lanes(T, X, U, params, DX)
    for i in range(L):
        dx = np.empty(n)
        plant.rhs(T[i], np.ascontiguousarray(X[:, i]), np.array([U[i]]), params, dx)
        np.testing.assert_array_equal(dx.view(np.int64), DX[:, i].view(np.int64), err_msg=f"lane {i}")
    if plant.jacobian is not None:
        for i in range(5):
            x, u = X[:, i].copy(), U[i:i + 1] if plant.n_controls else np.zeros(0)
            A, B = linearize(plant, x, u, params, method="analytic")
            A_fd, B_fd = linearize(plant, x, u, params, method="fd")
            scale = 1.0 + np.max(np.abs(A_fd))
            np.testing.assert_allclose(A, A_fd, atol=1e-8 * scale, rtol=0)
            np.testing.assert_allclose(B, B_fd, atol=1e-8 * scale, rtol=0)
            assert B.shape == (n, plant.n_controls)
    if plant.autonomous:
        eq = np.asarray(plant.upright(params), dtype=float)
        residual = plant.evaluate(eq, np.zeros(max(plant.n_controls, 1)), params)
        assert np.max(np.abs(residual)) <= 1e-12 * (1.0 + np.max(np.abs(eq))), residual


def test_plant_checks_itself():
    base = PLANTS["linear_2d"]
    import dataclasses

    for change, needle in (({"control_names": ("a", "b")}, "exactly one control or none"),
                           ({"angles": ("q",)}, "not states"),
                           ({"state_units": ("",)}, "state_units"),
                           ({"default_params": {"a11": 0.0}}, "default_params"),
                           ({"state_names": ("x1", "x1")}, "repeat")):
        with pytest.raises(ValueError, match=needle):
            dataclasses.replace(base, **change)


def test_a_python_plant_file_runs_a_survey_relative_to_the_config(tmp_path):
    from hybridstab.config import load_experiment
    from hybridstab.surveys import run_survey

    (tmp_path / "my_plant.py").write_text(PYTHON_PLANT.read_text())
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump({
        "name": "user", "plant": {"python": "my_plant.py", "params": {"c": 1.0}},
        "controller": {"linear": {"gains": [-2.0, -1.0], "features": "sine"}},
        "integrator": {"dt": 0.01, "t_max": 30.0},
        "grid": {"axes": {"theta": {"min": -1.0, "max": 1.0, "n": 5}}}}))
    loaded = load_experiment(tmp_path / "exp.yaml")
    assert loaded.experiment.plant.python == str((tmp_path / "my_plant.py").resolve())
    res = run_survey(loaded)
    assert res.counts["captured"] == 5
    assert loaded.experiment.plant_model.name == "user_pendulum"


def test_a_bad_python_plant_file_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("raise RuntimeError('boom')\n")
    with pytest.raises(ConfigError, match=r"key plant.python: .*bad.py: importing it failed: RuntimeError: boom"):
        experiment({"name": "x", "plant": {"python": str(bad)}, "integrator": {"dt": 0.1, "t_max": 1.0},
                    "grid": {"axes": {"theta": {"min": -1, "max": 1, "n": 2}}}})
    empty = tmp_path / "empty.py"
    empty.write_text("X = 1\n")
    with pytest.raises(PlantLoadError, match="found 0 Plant"):
        load_plant_file(empty)


def test_entry_point_plants_are_registered_by_name(monkeypatch):
    ep = EntryPoint(name="test_pendulum", value="tests.plant_files.pendulum_plant:PLANT", group=plants.ENTRY_POINT_GROUP)
    monkeypatch.setattr(plants, "_entry_points", lambda: {"test_pendulum": ep})
    plants.get_plant.cache_clear()
    try:
        assert "test_pendulum" in plants.plant_names()
        exp = experiment({"name": "x", "plant": {"model": "test_pendulum"}, "integrator": {"dt": 0.1, "t_max": 1.0},
                          "grid": {"axes": {"theta": {"min": -1, "max": 1, "n": 2}}}})
        assert exp.plant_model.name == "user_pendulum"
        with pytest.raises(ConfigError, match="unknown plant 'nope'.*test_pendulum"):
            experiment({"name": "x", "plant": {"model": "nope"}, "integrator": {"dt": 0.1, "t_max": 1.0},
                        "grid": {"axes": {"theta": {"min": -1, "max": 1, "n": 2}}}})
    finally:
        plants.get_plant.cache_clear()
