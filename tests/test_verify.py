"""``hybridstab verify``: recomputing points at a smaller dt finds the maps that depend on it."""

from __future__ import annotations

import copy
import json

import numpy as np
import yaml
from click.testing import CliRunner

from hybridstab.io.verification import read_verification
from hybridstab.workflows.verify import boundary_mask
from hybridstab_cli.main import cli

from .conftest import REPO, write_yaml

EXAMPLES = REPO / "configs" / "examples"


def test_boundary_mask_marks_points_with_a_different_neighbour():
    outcome = np.array([[0, 0, 2],
                        [0, 0, 2],
                        [2, 2, 2]])
    expected = np.array([[0, 1, 1],
                         [1, 1, 1],
                         [1, 1, 0]], dtype=bool)
    np.testing.assert_array_equal(boundary_mask(outcome), expected)
    assert not boundary_mask(np.zeros((4, 5), dtype=int)).any()
    np.testing.assert_array_equal(boundary_mask(np.array([0, 0, 1, 1])), [False, True, True, False])


def _run(tmp_path, cfg, *sets):
    args = ["run", str(cfg), "-o", str(tmp_path), "--no-plot", "-q", "--force"]
    for s in sets:
        args += ["--set", s]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output


def test_a_map_that_does_not_depend_on_dt_passes(tmp_path):
    """The unit disk's classification is exact for RK4 at any small step (the circle of equilibria
    and every ray are invariant), so halving dt changes no outcome, at the boundary either."""
    tree = yaml.safe_load((EXAMPLES / "unit_disk_sample.yaml").read_text())
    del tree["sample"]
    tree["name"] = "disk_grid"
    tree["grid"] = {"axes": {"x": {"min": -1.25, "max": 1.25, "n": 41}, "y": {"min": -1.25, "max": 1.25, "n": 41}}}
    _run(tmp_path, write_yaml(tmp_path / "g.yaml", tree))
    res = CliRunner().invoke(cli, ["verify", str(tmp_path / "disk_grid.h5"), "--boundary", "--sample", "200", "-j"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["groups"]["boundary"]["n"] > 100 and doc["groups"]["boundary"]["flips"] == 0
    assert doc["groups"]["sample"]["flips"] == 0 and doc["passed"] and doc["verified_dt"] == 0.025


def test_a_map_that_depends_on_dt_fails_and_is_stored(tmp_path):
    """The damped pendulum at dt = 1.5 (a sixth of its period): halving the step moves its basin."""
    _run(tmp_path, EXAMPLES / "damped_pendulum_basins.yaml", "integrator.dt=1.5", "grid.axes.theta.n=41",
         "grid.axes.omega.n=41")
    h5 = tmp_path / "damped_pendulum_basins.h5"
    res = CliRunner().invoke(cli, ["verify", str(h5), "--sample", "300", "-j"])
    assert res.exit_code == 1, res.output
    doc = json.loads(res.stdout)
    g = doc["groups"]["sample"]
    assert g["flips"] > 3 and g["low"] > 0.01 and not doc["passed"] and doc["worst"]
    w = doc["worst"][0]
    assert w["outcome"] != w["new_outcome"]
    stored = read_verification(h5)
    assert stored["groups"] == doc["groups"]
    shown = CliRunner().invoke(cli, ["show", str(h5)])
    assert "FAIL:" in shown.output and "outcomes changed" in shown.output
    fine = CliRunner().invoke(cli, ["verify", str(h5), "--sample", "300", "--max-flip", "0.5"])
    assert fine.exit_code == 0 and "PASS" in fine.output


def test_verify_of_a_sample_and_bad_flags(tmp_path):
    tree = copy.deepcopy(yaml.safe_load((EXAMPLES / "unit_disk_sample.yaml").read_text()))
    _run(tmp_path, write_yaml(tmp_path / "s.yaml", tree))
    h5 = tmp_path / "unit_disk_sample.h5"
    res = CliRunner().invoke(cli, ["verify", str(h5), "--sample", "100", "--no-store", "-j"])
    assert res.exit_code == 0 and json.loads(res.stdout)["groups"]["sample"]["flips"] == 0
    assert read_verification(h5) is None
    for args, message in ((["--boundary"], "no grid neighbours"), (["--dt-factor", "2"], "smaller"),
                          (["--max-flip", "-1"], "--max-flip")):
        bad = CliRunner().invoke(cli, ["verify", str(h5), *args])
        assert bad.exit_code == 2 and message in bad.output


def test_run_verify_checks_right_after_the_run(tmp_path):
    args = ["run", str(EXAMPLES / "damped_pendulum_basins.yaml"), "-o", str(tmp_path), "--no-plot", "-j", "--verify",
            "--set", "grid.axes.theta.n=21", "--set", "grid.axes.omega.n=21"]
    ok = CliRunner().invoke(cli, args)
    assert ok.exit_code == 0, ok.output
    assert json.loads(ok.stdout)["verify"]["passed"] and read_verification(tmp_path / "damped_pendulum_basins.h5")
    bad = CliRunner().invoke(cli, [*args, "--force", "--set", "integrator.dt=1.5"])
    assert bad.exit_code == 1 and not json.loads(bad.stdout)["verify"]["passed"]


def test_recomputing_a_noisy_map_at_its_own_step_gives_its_points_back(tmp_path):
    """With noise each point keeps its own random stream (chosen by its index), so the points
    recomputed one by one at the stored dt are the stored trajectories: the same outcome, time to
    capture and target, bitwise."""
    from hybridstab.api import open_result
    from hybridstab.workflows.verify import _recompute

    tree = yaml.safe_load((EXAMPLES / "unit_disk_sample.yaml").read_text())
    tree.update(name="noisy_disk", noise={"sigma": 0.05, "seed": 7})
    tree["sample"]["n"] = 64
    _run(tmp_path, write_yaml(tmp_path / "n.yaml", tree))
    result = open_result(tmp_path / "noisy_disk.h5")
    indices = np.array([3, 10, 11, 40, 63])
    _, _, outcome, ttc, target, moved = _recompute(result, indices, 1.0)
    np.testing.assert_array_equal(outcome, result.outcome[indices])
    np.testing.assert_array_equal(ttc, result.time_to_capture[indices])
    np.testing.assert_array_equal(target, result.target_index[indices])
    assert not moved.any()
