"""Additive noise: a correct Gaussian stream per point, Euler-Maruyama statistics, determinism."""

import math

import numpy as np
import pytest
from scipy import stats

from hybridstab.config import ConfigError, load_experiment
from hybridstab.kernel import CAPTURED, engine, run_batch, run_trajectory
from hybridstab.surveying import run_survey

from .conftest import PAPER_CONFIGS, linear_tree, problem


def _normals(seed, index, n):
    return engine.normal_stream(seed, index, n)


def test_stream_is_standard_normal_and_streams_are_independent():
    z = _normals(7, 0, 20000)
    assert stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(z.mean()) < 4 / math.sqrt(z.size) and abs(z.var() - 1) < 0.05
    w = _normals(7, 1, 20000)
    assert abs(np.corrcoef(z, w)[0, 1]) < 4 / math.sqrt(z.size)
    np.testing.assert_array_equal(_normals(7, 0, 10), z[:20])          # reproducible
    assert not np.array_equal(_normals(8, 0, 10), z[:20])              # the seed matters


def test_brownian_motion_and_ornstein_uhlenbeck_statistics():
    """x1' = a x1 + sigma dW: for a = 0, Var x1(T) = sigma^2 T; for a = -1, Var -> sigma^2 (1 - e^{-2T}) / 2
    (Euler-Maruyama on top of RK4 is exact in distribution up to O(dt) for the OU process).
    The target is put away from the origin: open loop, a trajectory within capture_radius2 of the
    target is captured (here it would be at step 0) and the statistics need the whole horizon."""
    n = 4000
    for a, expected in ((0.0, 0.09 * 2.0), (-1.0, 0.09 * (1 - math.exp(-4.0)) / 2)):
        pb = problem(linear_tree(a=(a, 0, 0, 0), b=(0, 0), integrator={"dt": 0.01, "t_max": 2.0},
                                 noise={"sigma": {"x1": 0.3}, "seed": 3}, target=[5.0, 0.0]))
        res = run_batch(pb, np.zeros((n, 2)))
        x1 = res.final_state[:, 0]
        assert np.all(res.final_state[:, 1] == 0.0)                    # sigma only on x1
        # chi-square bound on the sample variance, 4 sigma wide; the O(dt) bias is far smaller
        assert abs(x1.var() / expected - 1) < 4 * math.sqrt(2 / n) + 0.01
        assert abs(x1.mean()) < 4 * math.sqrt(expected / n)


def test_noise_results_do_not_depend_on_threads_or_tiles():
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml", [
        "noise={sigma: {p1: 0.02, p2: 0.02}, seed: 11}", "classify.hold_time=1.0", "integrator.t_max=4.0",
        "grid.axes={q1: {min: 3.0, max: 3.3, n: 6}, q2: {min: 3.0, max: 3.3, n: 5}}"])
    a = run_survey(loaded, threads=1, tile_size=4096)
    b = run_survey(loaded, threads=2, tile_size=7)
    for name in ("outcome", "time_to_capture", "final_state", "switches", "steps"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # and the trajectory of point i with index i is the same as in the sweep
    pb_point = 13
    from hybridstab.problem import build_problem
    from hybridstab.surveying import make_grid
    tr = run_trajectory(build_problem(loaded.experiment), make_grid(loaded.experiment).points()[pb_point],
                        index=pb_point)
    np.testing.assert_array_equal(tr.x[-1], a.final_state.reshape(-1, 4)[pb_point])


def test_hold_time_capture_rule():
    """x' = u, linear law u = -x everywhere: in the linear patch from the start, so with
    hold_time = 1.5 the capture is declared after 150 steps with time to capture 0."""
    tree = linear_tree(a=(0, 0, 0, 0), b=(1, 0), integrator={"dt": 0.01, "t_max": 10.0},
                       controller={"linear": {"gains": [-1.0, 0.0]}},
                       noise={"sigma": 0.05, "seed": 1}, classify={"hold_time": 1.5})
    tr = run_trajectory(problem(tree), [0.3, 0.0])
    assert tr.outcome == CAPTURED and tr.t_capture == 0.0 and tr.steps == 150


def test_noise_needs_a_hold_time(tmp_path):
    with pytest.raises(ConfigError, match="classify.hold_time"):
        load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml", ["noise.sigma=0.01"])
    with pytest.raises(ConfigError, match="noise.sigma.z9"):
        load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml",
                        ["noise.sigma={z9: 0.01}", "classify.hold_time=1"])
    with pytest.raises(ConfigError, match="sigma >= 0"):
        load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml", ["noise.sigma=-1"])
