"""The lanes kernel (integrator.kernel: lanes, the default) against the reference kernel."""

import dataclasses

import numpy as np
from numba import njit

from hybridstab.config import load_experiment
from hybridstab.kernel import noise_lanes, run_batch, run_trajectory
from hybridstab.plants.double_pendulum import sincos
from hybridstab.problem import build_problem
from hybridstab.execution.backends import set_threads
from hybridstab.initial_conditions import make_grid
from hybridstab.surveys import run_survey

from .conftest import PAPER_CONFIGS, linear_tree, problem


@njit(cache=False)
def _sincos_many(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


def _ulps(a, ref):
    return np.abs(a - ref) / np.spacing(np.maximum(np.abs(ref), 1e-300))


def test_branch_free_sincos_is_within_two_ulp_of_numpy():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-1e5, 1e5, 100_000), rng.uniform(-7, 7, 100_000),
                        np.linspace(-1e-6, 1e-6, 1001), np.arange(-40, 41) * np.pi / 4])
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_many(x, s, c)
    ref_s, ref_c = np.sin(x), np.cos(x)
    big_s, big_c = np.abs(ref_s) > 1e-3, np.abs(ref_c) > 1e-3      # relative ulps where not near a zero
    assert _ulps(s, ref_s)[big_s].max() <= 2 and _ulps(c, ref_c)[big_c].max() <= 2
    assert np.abs(s - ref_s).max() < 4e-16 * 1e5 and np.abs(c - ref_c).max() < 4e-16 * 1e5


def _both(pb, x0):
    return (run_batch(dataclasses.replace(pb, kernel="reference"), x0),
            run_batch(dataclasses.replace(pb, kernel="lanes"), x0))


FIELDS = ("outcome", "time_to_capture", "final_state", "final_mode", "switches", "steps", "target")


def test_lanes_are_bitwise_the_reference_for_every_plant():
    """Every plant's rhs_lanes computes exactly what its rhs computes, so every output is equal,
    with barriers, hand-over, noise and the hold rule, on 150 points (not a multiple of 64)."""
    rng = np.random.default_rng(1)
    trees = [
        linear_tree(a=(0.2, 1.0, -1.0, 0.1), b=(0.0, 1.0), integrator={"dt": 0.01, "t_max": 30.0},
                    controller={"barriers": {"normal": [0.0, 1.0], "levels": [-0.3, -0.1, 0.1, 0.3],
                                             "controls": [2.0, 1.0, -1.0, -2.0]},
                                "linear": {"gains": [-1.0, -1.5], "enter_radius2": 0.01, "exit_radius2": 0.04}},
                    noise={"sigma": 0.05, "seed": 4}, classify={"hold_time": 2.0}),
        {"name": "nf", "plant": {"model": "normal_form"},
         "controller": {"barriers": {"normal": [-1, 1], "levels": [-1, 1], "controls": [7, -7]}},
         "integrator": {"dt": 0.01, "t_max": 20.0}, "grid": {"axes": {"x1": {"min": -1, "max": 1, "n": 3}}},
         "classify": {"escape_radius": 50.0}},
        # region targets (one held for a while) beside a point target, closed loop with noise
        linear_tree(a=(0.2, 1.0, -1.0, 0.1), b=(0.0, 1.0), integrator={"dt": 0.01, "t_max": 30.0},
                    controller={"linear": {"gains": [-1.0, -1.5]}}, noise={"sigma": 0.05, "seed": 4},
                    classify={"hold_time": 2.0, "escape_radius": 3.5, "targets": {
                        "box": {"region": {"x1": {"min": 0.4, "max": 2.0}, "x2": {"min": -0.5, "max": 0.5}},
                                "hold_time": 0.3},
                        "strip": {"region": {"x2": {"min": -3.0, "max": -2.5}}},
                        "spot": {"state": [-1.0, 0.5], "capture_radius2": 0.05}}}),
        {"name": "nf", "plant": {"model": "normal_form"},
         "controller": {"barriers": {"normal": [-1, 1], "levels": [-1, 1], "controls": [7, -7]}},
         "integrator": {"dt": 0.01, "t_max": 20.0}, "grid": {"axes": {"x1": {"min": -1, "max": 1, "n": 3}}},
         "classify": {"escape_radius": 50.0, "targets": {"band": {"region": {"x2": {"min": 2.0, "max": 2.5}},
                                                                  "hold_time": 0.05}}}},
    ]
    for tree in trees:
        pb = problem(tree)
        x0 = rng.uniform(-3, 3, (150, 2))
        ref, lanes = _both(pb, x0)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(ref, name), getattr(lanes, name), err_msg=name)
        assert len(set(ref.outcome.tolist())) > 1            # the test exercises several outcomes
        listed = tree.get("classify", {}).get("targets", {})
        if listed:                                            # and every target captures some
            assert set(ref.target[ref.outcome == 0].tolist()) >= set(range(1, len(listed) + 1))


def test_lanes_are_bitwise_the_reference_on_the_pendulum():
    """The working hybrid design over a horizon where points are captured after hundreds of
    switches, and the literal design, where most escape: every output bitwise equal, although
    the pendulum's hand-over time changes under a one-ulp nudge of the initial state."""
    for name, t_max, expected in (("double_pendulum_hybrid.yaml", 60.0, {0, 1}),
                                  ("double_pendulum_literal.yaml", 20.0, {2})):
        loaded = load_experiment(PAPER_CONFIGS / name,
                                 ["grid.axes.q1.n=9", "grid.axes.q2.n=9", f"integrator.t_max={t_max}"])
        pb = build_problem(loaded.experiment)
        ref, lanes = _both(pb, make_grid(loaded.experiment).points())
        for field in FIELDS:
            np.testing.assert_array_equal(getattr(ref, field), getattr(lanes, field), err_msg=f"{name} {field}")
        assert set(ref.outcome.tolist()) == expected and ref.switches.max() > 8, name


def test_lanes_are_bitwise_the_reference_with_an_actuator_limit():
    """controller.u_max clips the linear law in the per-lane code as in the reference: a planar
    hybrid design whose strong linear law saturates inside its patch (with noise and the hold
    rule), and the pendulum's linear design acting everywhere under |alpha| <= 0.3."""
    rng = np.random.default_rng(2)
    tree = linear_tree(a=(0.2, 1.0, -1.0, 0.1), b=(0.0, 1.0), integrator={"dt": 0.01, "t_max": 30.0},
                       controller={"barriers": {"normal": [0.0, 1.0], "levels": [-0.3, -0.1, 0.1, 0.3],
                                                "controls": [2.0, 1.0, -1.0, -2.0]},
                                   "linear": {"gains": [-20.0, -30.0], "enter_radius2": 0.01, "exit_radius2": 0.04},
                                   "u_max": 2.5, "u_min": -2.0},
                       noise={"sigma": 0.05, "seed": 4}, classify={"hold_time": 2.0})
    pb = problem(tree)
    ref, lanes = _both(pb, rng.uniform(-3, 3, (150, 2)))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(ref, name), getattr(lanes, name), err_msg=name)
    assert len(set(ref.outcome.tolist())) > 1
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_linear.yaml",
                             ["grid.axes.q1.n=9", "grid.axes.q2.n=9", "integrator.t_max=20", "controller.u_max=0.3"])
    pb = build_problem(loaded.experiment)
    points = make_grid(loaded.experiment).points()
    ref, lanes = _both(pb, points)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(ref, field), getattr(lanes, field), err_msg=field)
    free = run_batch(dataclasses.replace(pb, u_min=-np.inf, u_max=np.inf), points)
    assert not np.array_equal(free.final_state, ref.final_state)      # the limit is reached


def test_lanes_are_bitwise_the_reference_without_barriers():
    """The cases the vectorized decision (engine.decide_lanes) decides itself or hands to the
    per-lane code outside the barrier patches: open loop (mode -1: the damped pendulum, with
    wrapped angles and bounds), a second target (Duffing: every lane goes the per-lane way) and a
    linear law acting everywhere (K = 0: the linear cart-pole design)."""
    examples = PAPER_CONFIGS.parent / "examples"
    cases = (("damped_pendulum_basins.yaml", ("theta", "omega"), 60.0, {0, 2}, {-1, 0}),
             ("duffing_basins.yaml", ("x", "v"), 200.0, {0}, {0, 1}),
             ("cart_pole_linear.yaml", ("theta", "omega"), 20.0, {0, 2}, {-1, 0}))
    for name, axes, t_max, outcomes, targets in cases:
        loaded = load_experiment(examples / name, [f"grid.axes.{a}.n=13" for a in axes] + [f"integrator.t_max={t_max}"])
        pb = build_problem(loaded.experiment)
        ref, lanes = _both(pb, make_grid(loaded.experiment).points())
        for field in FIELDS:
            np.testing.assert_array_equal(getattr(ref, field), getattr(lanes, field), err_msg=f"{name} {field}")
        assert outcomes <= set(ref.outcome.tolist()) and targets <= set(ref.target.tolist()), name
        assert pb.levels.shape[0] == 0, name


def test_lanes_are_bitwise_the_reference_with_a_capture_radius_per_target():
    """Duffing's wells with radii of their own (the right one the controller's target, within
    classify.capture_radius2; the left one wider) and the saddle with a small one: every output
    bitwise equal, and the wider radius captures the left well's points earlier."""
    examples = PAPER_CONFIGS.parent / "examples"
    flags = ["grid.axes.x.n=13", "grid.axes.v.n=13", "integrator.t_max=200.0"]
    own = ["classify.targets={right: [1, 0], left: {state: [-1, 0], capture_radius2: 0.05}, "
           "saddle: {state: [0, 0], capture_radius2: 1.0e-3}}"]
    loaded = load_experiment(examples / "duffing_basins.yaml", flags + own)
    pb = build_problem(loaded.experiment)
    np.testing.assert_array_equal(pb.target_r2, [0.05, 1e-3])
    x0 = make_grid(loaded.experiment).points()
    ref, lanes = _both(pb, x0)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(ref, field), getattr(lanes, field), err_msg=field)
    assert {0, 1, 2} <= set(ref.target.tolist())
    shared = run_batch(build_problem(load_experiment(examples / "duffing_basins.yaml", flags).experiment), x0)
    left = (ref.target == 1) & (shared.target == 1)
    later = left & (shared.time_to_capture > 0)               # not already inside the narrow radius at t = 0
    assert later.sum() > 10 and np.all(ref.time_to_capture[later] < shared.time_to_capture[later])


def test_lanes_kernel_from_the_config_is_deterministic_across_threads():
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml",
                             ["integrator.kernel=lanes", "grid.axes.q1.n=10", "grid.axes.q2.n=7",
                              "integrator.t_max=20.0"])
    a = run_survey(loaded, threads=1)
    b = run_survey(loaded, threads=2, tile_size=33)
    for name in ("outcome", "time_to_capture", "final_state", "final_mode", "switches", "steps"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    set_threads(None)


def test_a_recorded_trajectory_reproduces_the_survey_at_its_grid_point():
    """`hybridstab trajectory` (one trajectory through rhs) and the default lanes survey agree
    exactly: outcome, time to capture, switches, steps and final state at every point."""
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml",
                             ["grid.axes.q1.n=4", "grid.axes.q2.n=3", "integrator.t_max=80.0"])
    pb = build_problem(loaded.experiment)
    assert pb.kernel == "lanes"
    x0 = make_grid(loaded.experiment).points()
    survey = run_batch(pb, x0)
    assert (survey.outcome == 0).sum() >= 3
    for i, x in enumerate(x0):
        tr = run_trajectory(pb, x)
        assert (tr.outcome, tr.switches, tr.steps, tr.final_mode) == (
            survey.outcome[i], survey.switches[i], survey.steps[i], survey.final_mode[i]), i
        np.testing.assert_array_equal(tr.x[-1], survey.final_state[i])
        np.testing.assert_array_equal(tr.t_capture, survey.time_to_capture[i])


def test_lane_refill_is_invisible_in_the_results():
    """Lanes are refilled as trajectories end, over interleaved chunks: trajectories of very
    different lengths, some ending before their first step (at the target, outside the bounds),
    give bitwise the reference's results for any number of chunks and threads."""
    from hybridstab.kernel import engine

    pb = problem(linear_tree(a=(0.2, 1.0, -1.0, 0.1), b=(0.0, 1.0), integrator={"dt": 0.01, "t_max": 30.0},
                             controller={"barriers": {"normal": [0.0, 1.0], "levels": [-0.3, -0.1, 0.1, 0.3],
                                                      "controls": [2.0, 1.0, -1.0, -2.0]},
                                         "linear": {"gains": [-1.0, -1.5], "enter_radius2": 0.01,
                                                    "exit_radius2": 0.04}},
                             classify={"escape_radius": 8.0}))
    rng = np.random.default_rng(5)
    x0 = rng.uniform(-4, 4, (203, 2))
    x0[::17] = 0.0                        # at the target: captured at step 0
    x0[5::19] = 50.0                      # outside the escape radius: escaped at step 0
    ref = run_batch(dataclasses.replace(pb, kernel="reference"), x0)
    assert (ref.steps == 0).sum() >= 20 and ref.steps.max() > 100 and len(set(ref.outcome.tolist())) >= 3
    plant = pb.plant.rhs_lanes.get()
    for threads in (1, 2):
        set_threads(threads)
        for chunks in (1, 3, 7, 300):
            out = (np.empty(203, np.int8), np.empty(203), np.empty((203, 2)), np.empty(203, np.int32),
                   np.empty(203, np.int32), np.empty(203, np.int64), np.empty(203, np.int8))
            engine.sweep_lanes(plant, noise_lanes(pb.kernel_args()), x0, pb.kernel_args(), 0, engine.LANES, chunks,
                               np.zeros(1, np.uint8), *out)
            for name, got in zip(FIELDS, out):
                np.testing.assert_array_equal(got, getattr(ref, name), err_msg=f"{name}, {chunks} chunks")
    set_threads(None)


def _libm_disagrees(n: int = 200_000) -> np.ndarray:
    """Angles where libm's sin and the package's branch-free sincos differ in the last bits."""
    x = np.random.default_rng(3).uniform(-4.0, 4.0, n)
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_many(x, s, c)
    return x[s != np.sin(x)]


def test_the_kernels_sincos_is_bitwise_the_plants():
    """engine.sincos_angle (the linear law's sine features) repeats the plants' sincos line by line."""
    from hybridstab.kernel import engine

    @njit(cache=False)
    def kernel_many(x, s, c):
        for i in range(x.shape[0]):
            s[i], c[i] = engine.sincos_angle(x[i])

    rng = np.random.default_rng(4)
    x = np.concatenate([rng.uniform(-1e5, 1e5, 50_000), rng.uniform(-7, 7, 50_000), np.arange(-40, 41) * np.pi / 4])
    s, c, s0, c0 = (np.empty_like(x) for _ in range(4))
    kernel_many(x, s, c)
    _sincos_many(x, s0, c0)
    assert np.array_equal(s.view(np.uint64), s0.view(np.uint64)) and np.array_equal(c.view(np.uint64), c0.view(np.uint64))


def _linear_law_cases():
    """(kernel problem, states (n, L)): the pendulum's sine features at angles where libm's sin
    differs from sincos, and a planar linear law on identity features under u_max / u_min."""
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml", ["grid.axes.q1.n=3", "grid.axes.q2.n=3"])
    pendulum = build_problem(loaded.experiment)
    angles = _libm_disagrees()[:2 * 37].reshape(2, 37) + np.pi
    rng = np.random.default_rng(5)
    X_pendulum = np.vstack([angles, rng.uniform(-0.1, 0.1, (2, 37))])
    planar = problem(linear_tree(controller={"linear": {"gains": [-20.0, -30.0]}, "u_max": 2.5, "u_min": -2.0}))
    return [(pendulum.kernel_args(), X_pendulum), (planar.kernel_args(), rng.uniform(-0.3, 0.3, (2, 37)))]


def test_the_linear_law_takes_its_sine_features_from_the_branch_free_sincos():
    """control_value (the reference kernel, trajectories, a lane entering the patch): gains . sin(x -
    target) with the package's sincos, bitwise, at angles where libm's sin gives other bits."""
    from hybridstab.kernel import engine

    p, X = _linear_law_cases()[0]
    assert p.feature_kind == engine.FEATURES_SINE
    for x in X.T:
        d = x - p.target
        want = 0.0
        for j in range(4):
            want += p.gains[j] * (_sin_of(x[j] - p.target[j]) if p.angle_mask[j] else d[j])
        got = engine.control_value(len(p.levels), x, d, p.target, p.angle_mask, p.gains, p.feature_kind, p.controls)
        assert np.float64(got).view(np.uint64) == np.float64(want).view(np.uint64), (x, got, want)


def _sin_of(a: float) -> float:
    s, c = np.empty(1), np.empty(1)
    _sincos_many(np.array([a]), s, c)
    return float(s[0])


def test_decide_lanes_returns_how_many_lanes_it_left_to_the_per_lane_code():
    """engine.decide_lanes's count is the number of lanes it left undecided (done == 0): the
    sweep skips decide_linear_lanes and the per-lane loop when it is 0. Lanes in barrier patches
    inside and outside their bounds, in the linear patch, escaped, at the horizon and idle."""
    from hybridstab.kernel import engine

    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml", ["grid.axes.q1.n=3", "grid.axes.q2.n=3"])
    p = build_problem(loaded.experiment).kernel_args()
    k = len(p.levels)
    rng = np.random.default_rng(3)
    L = 40
    mode = rng.integers(0, k + 1, L)
    H = rng.uniform(p.levels[0] - 0.2, p.levels[-1] + 0.2, L)
    R2 = np.where(rng.random(L) < 0.2, p.enter_r2 / 2, rng.uniform(0.1, 1.0, L))
    status = np.where(rng.random(L) < 0.1, engine.ESCAPED, -1).astype(np.int64)
    active = (rng.random(L) < 0.8).astype(np.uint8)
    step = np.where(rng.random(L) < 0.1, p.n_steps, rng.integers(0, p.n_steps // 2, L)).astype(np.int64)
    bounds = [engine.patch_bounds(m, p.levels) for m in mode]
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    since, sw, U, done = np.full(L, -1), np.zeros(L, dtype=np.int64), np.zeros(L), np.empty(L, dtype=np.uint8)
    for steady in (True, False):
        if steady:                                 # every active lane in a barrier patch, inside its bounds
            m, h, r2, st = np.zeros(L, dtype=np.int64), np.full(L, p.levels[0] - 1.0), np.ones(L), np.full(L, -1)
            b = engine.patch_bounds(0, p.levels)
            args = (h, r2, st, active, step.clip(0, p.n_steps - 2).copy(), m, since.copy(), sw.copy(), U.copy(),
                    np.full(L, b[0]), np.full(L, b[1]))
        else:
            args = (H, R2, status, active, step.copy(), mode.copy(), since.copy(), sw.copy(), U.copy(), lo.copy(),
                    hi.copy())
        left = engine.decide_lanes(*args, p, True, done)
        assert left == np.count_nonzero(done == 0)
        assert (left == 0) == steady
        assert np.all(done[active == 0] == 1)


def test_linear_law_lanes_is_bitwise_control_value_saturated():
    """engine.linear_law_lanes writes, for the lanes marked LINEAR_LAW and only those, what the
    per-lane code writes: saturated(control_value(K, x, deviation(x)))."""
    from hybridstab.kernel import engine

    for p, X in _linear_law_cases():
        n, L = X.shape
        X = np.ascontiguousarray(X)
        done = np.where(np.arange(L) % 3 == 0, 1, engine.LINEAR_LAW).astype(np.uint8)
        U = np.full(L, 7.0)
        engine.linear_law_lanes(X, p, np.empty(L), U, done)
        saturated = 0
        for i in range(L):
            x = X[:, i].copy()
            d = x - p.target
            if p.wrap:
                d = np.where(p.angle_mask != 0, [engine.wrap_angle(v) for v in d], d)
            u = engine.control_value(len(p.levels), x, d, p.target, p.angle_mask, p.gains, p.feature_kind, p.controls)
            want = engine.saturated(u, p.u_min, p.u_max) if done[i] == engine.LINEAR_LAW else 7.0
            saturated += want != u and done[i] == engine.LINEAR_LAW
            assert np.float64(U[i]).view(np.uint64) == np.float64(want).view(np.uint64), (i, U[i], want)
        assert saturated > 0 or np.isinf(p.u_max)
