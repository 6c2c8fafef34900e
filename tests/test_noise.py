"""Additive noise: a correct Gaussian stream per point, Euler-Maruyama statistics, determinism."""

import math

import numpy as np
import pytest
from numba import njit
from scipy import stats

from hybridstab.config import ConfigError, load_experiment
from hybridstab.kernel import CAPTURED, engine, run_batch, run_trajectory
from hybridstab.surveys import run_survey

from .conftest import PAPER_CONFIGS, linear_tree, problem


def _normals(seed, index, n):
    return engine.normal_stream(seed, index, n)


@njit(cache=False, error_model="numpy")
def _log_many(u, out):
    for i in range(u.shape[0]):
        out[i] = engine.log_branch_free(u[i])


@njit(cache=False, error_model="numpy")
def _sincos_turn_many(u, s, c):
    for i in range(u.shape[0]):
        s[i], c[i] = engine.sincos_turn(u[i])


#: pi to 36 digits, parsed into numpy's x87 extended precision (64-bit mantissa)
PI_LD = np.longdouble("3.141592653589793238462643383279502884")
needs_extended = pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63,
                                    reason="the references need numpy's 80-bit long double")


def _uniforms_53(rng, size):
    """Uniforms of the generator's grid (k 2^-53) in (0, 1]."""
    return (rng.integers(0, 2**53, size) + 1).astype(np.float64) * 2.0**-53


@needs_extended
def test_branch_free_log_is_within_one_ulp():
    """log_branch_free against numpy's log in long double (error ~1e-19 relative: the exact value
    to well below an ulp of the double result) on 10^6 uniforms of (0, 1], 10^5 log-uniform down
    to 2^-53, the powers 2^-53 ... 1, and values around sqrt(2)/2 (where the reduction switches
    binades) and 1. Measured max error 0.79 ulp; fdlibm's method is < 1 ulp."""
    rng = np.random.default_rng(2)
    edges = np.array([math.sqrt(0.5), 1.0, 0.5, 0.25])
    around = np.concatenate([np.nextafter(edges, 0.0), edges, np.nextafter(edges[edges < 1], 2.0)])
    u = np.concatenate([_uniforms_53(rng, 10**6), 2.0 ** rng.uniform(-53, 0, 10**5),
                        2.0 ** -np.arange(54.0), around])
    got = np.empty_like(u)
    _log_many(u, got)
    exact = np.log(u.astype(np.longdouble))
    nonzero = u != 1.0
    ulps = np.abs(got - exact)[nonzero] / np.spacing(np.abs(exact[nonzero]).astype(np.float64))
    assert float(ulps.max()) < 1.0
    assert np.all(got[~nonzero] == 0.0)                    # log 1 = 0 exactly
    assert got[u == 2.0**-53][0] == np.float64(np.log(np.longdouble(2.0**-53)))


@needs_extended
def test_sincos_of_a_turn_is_within_2e_16():
    """(sin 2 pi u, cos 2 pi u) against numpy's sin / cos in long double of 2 pi u (pi to 64 bits;
    the reference's own error is < 4e-19): max absolute error < 2e-16 (measured 1.39e-16; the
    error is absolute, not relative, as r = f pi/2 is rounded at the scale of |r| <= pi/4, so a
    value below 0.25 can be ~2 of its own ulps off). numpy in double, np.sin(2 * np.pi * u), is
    itself off by up to half an ulp of 2 pi u, 4.4e-16 near u = 1, too coarse to check this.
    Exact at the quadrant points k / 4 (sin 2 pi * 1/2 = 0; numpy in double gives 1.2e-16)."""
    rng = np.random.default_rng(3)
    eighths = np.arange(8) / 8.0
    u = np.concatenate([_uniforms_53(rng, 10**6) - 2.0**-53, eighths, np.nextafter(eighths, 1.0),
                        np.nextafter(eighths[1:], 0.0), [1.0 - 2.0**-53]])
    s, c = np.empty_like(u), np.empty_like(u)
    _sincos_turn_many(u, s, c)
    angle = 2 * PI_LD * u.astype(np.longdouble)
    for got, exact in ((s, np.sin(angle)), (c, np.cos(angle))):
        assert float(np.abs(got - exact).max()) < 2e-16
    quarter = np.array([0.0, 0.25, 0.5, 0.75])
    s4, c4 = np.empty(4), np.empty(4)
    _sincos_turn_many(quarter, s4, c4)
    np.testing.assert_array_equal(s4, [0.0, 1.0, 0.0, -1.0])
    np.testing.assert_array_equal(c4, [1.0, 0.0, -1.0, 0.0])


def _splitmix64(state):
    """numpy's uint64 arithmetic (wrapping) version of SplitMix64, for the reference below."""
    state = state + np.uint64(0x9E3779B97F4A7C15)
    z = state
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return state, z ^ (z >> np.uint64(31))


@needs_extended
def test_normal_stream_is_box_muller_of_splitmix64():
    """The first 3 pairs of 2000 streams against Box-Muller written independently in numpy: the
    same SplitMix64 streams and uniforms, then sqrt(-2 log u1) (cos, sin)(2 pi u2) in long double.
    Agreement to 4e-16 max(1, |z|) (the kernel's log, sqrt, sin / cos are each within ~1 ulp)."""
    seed, indices = 7, np.arange(2000, dtype=np.uint64)
    with np.errstate(over="ignore"):
        _, a = _splitmix64(np.full(indices.size, seed, dtype=np.uint64))
        _, state = _splitmix64(a ^ indices)
        expected = []
        for _ in range(3):
            state, a = _splitmix64(state)
            state, b = _splitmix64(state)
            u1 = ((a >> np.uint64(11)) + np.uint64(1)).astype(np.longdouble) * np.longdouble(2.0**-53)
            u2 = (b >> np.uint64(11)).astype(np.longdouble) * np.longdouble(2.0**-53)
            rho = np.sqrt(-2 * np.log(u1))
            expected += [rho * np.cos(2 * PI_LD * u2), rho * np.sin(2 * PI_LD * u2)]
    expected = np.stack(expected, axis=1)
    got = np.stack([engine.normal_stream(seed, int(i), 3) for i in indices])
    assert np.all(np.abs(got - expected) < 4e-16 * np.maximum(1.0, np.abs(expected)))


N_DRAWS = 2_000_000


def test_normals_are_standard_normal():
    """2 10^6 draws (one stream): Kolmogorov-Smirnov against N(0, 1); mean, variance, skewness and
    kurtosis within 4 standard errors of 0, 1, 0, 3 (standard errors 1, sqrt 2, sqrt 6, sqrt 24
    over sqrt n); the share beyond 4 sigma (where log u1 for u1 near 2^-53 matters) inside the
    two-sided 1e-4 binomial interval around 2 Phi(-4) = 6.3e-5."""
    z = _normals(21, 5, N_DRAWS // 2)
    n = z.size
    assert stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(z.mean()) < 4 / math.sqrt(n)
    assert abs(z.var() - 1) < 4 * math.sqrt(2 / n)
    assert abs(stats.skew(z)) < 4 * math.sqrt(6 / n)
    assert abs(stats.kurtosis(z, fisher=False) - 3) < 4 * math.sqrt(24 / n)
    p4 = 2 * stats.norm.sf(4.0)
    lo, hi = stats.binom.ppf([1e-4, 1 - 1e-4], n, p4)
    assert lo <= np.count_nonzero(np.abs(z) > 4.0) <= hi
    assert np.abs(z).max() < math.sqrt(2 * 53 * math.log(2)) + 1e-12     # rho's bound, u1 >= 2^-53


def test_normals_are_independent():
    """Correlations (of the draws and of their squares, which Box-Muller's rho ties within a pair
    if it is wrong) within 4 / sqrt(m) for m pairs: z0 vs z1 of a pair, a pair vs the next, and
    stream i vs stream i + 1 (adjacent grid points); a chi-square test of successive draws on
    the 10 x 10 grid of normal deciles, within pairs and across (z1 of a pair, z0 of the next)."""
    z = _normals(21, 6, N_DRAWS // 2)
    z0, z1 = z[0::2], z[1::2]
    pairs = [(z0, z1), (z0[:-1], z0[1:]), (z1[:-1], z1[1:]), (z1[:-1], z0[1:])]
    for index in (0, 999):
        pairs.append((_normals(21, index, N_DRAWS // 4), _normals(21, index + 1, N_DRAWS // 4)))
    for x, y in pairs:
        assert abs(np.corrcoef(x, y)[0, 1]) < 4 / math.sqrt(x.size)
        assert abs(np.corrcoef(x * x, y * y)[0, 1]) < 4 / math.sqrt(x.size)
    deciles = stats.norm.ppf(np.arange(1, 10) / 10)
    for x, y in ((z0, z1), (z1[:-1], z0[1:])):
        counts = np.zeros((10, 10))
        np.add.at(counts, (np.searchsorted(deciles, x), np.searchsorted(deciles, y)), 1)
        assert stats.chisquare(counts.ravel()).pvalue > 1e-3


def test_lanes_noise_is_add_noise_lane_by_lane():
    """add_noise_lanes (the lanes kernel's noise pass) against add_noise on each active lane:
    bitwise equal states and stream states, inactive lanes untouched, for an even and an odd
    number of coordinates (the lone last one takes z0)."""
    rng = np.random.default_rng(8)
    for n, quiet in ((3, ()), (4, ()), (4, (0, 1))):
        X = rng.normal(size=(n, 64))
        sigma = rng.uniform(0.0, 0.1, n)
        sigma[list(quiet)] = 0.0
        states = rng.integers(0, 2**63, 64, dtype=np.uint64) * np.uint64(2) + np.uint64(1)
        active = (rng.random(64) < 0.7).astype(np.uint8)
        X0, want_x, want_s = X.copy(), X.copy(), states.copy()
        for i in np.flatnonzero(active):
            x = want_x[:, i].copy()
            want_s[i] = engine.add_noise(x, sigma, 0.1, want_s[i])
            want_x[:, i] = x
        engine.add_noise_lanes(X, sigma, 0.1, states, active)
        np.testing.assert_array_equal(X, want_x)
        np.testing.assert_array_equal(states, want_s)
        on = active == 1
        noisy = sigma != 0.0
        assert np.all(X[noisy][:, on] != X0[noisy][:, on]) and np.array_equal(X[:, ~on], X0[:, ~on])
        assert np.array_equal(X[~noisy], X0[~noisy])


def test_a_pair_of_coordinates_without_noise_draws_nothing():
    """sigma = (0, 0, s, s): the stream serves the noisy pair only, so after one step x3 moved by
    exactly s sqrt(dt) times the stream's first normal and the state is the one after one pair
    (two SplitMix64 outputs), independently computed from ``splitmix64``."""
    seed, index, s, dt = 5, 17, 0.2, 0.01
    state = np.uint64(engine.stream_seed(seed, index))          # the kernel's stream state is a uint64
    x = np.array([1.0, 2.0, 3.0, 4.0])
    after = engine.add_noise(x, np.array([0.0, 0.0, s, s]), math.sqrt(dt), state)
    z = engine.normal_stream(seed, index, 1)
    assert x[0] == 1.0 and x[1] == 2.0
    assert x[2] == 3.0 + s * math.sqrt(dt) * z[0] and x[3] == 4.0 + s * math.sqrt(dt) * z[1]
    two = engine.splitmix64(engine.splitmix64(state)[0])[0]
    assert after == two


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
    The target is put away from the origin, at the equilibrium (0, 5) of both flows: open loop, a
    trajectory within capture_radius2 of the target is captured (at the origin it would be at step
    0) and the statistics need the whole horizon."""
    n = 4000
    for a, expected in ((0.0, 0.09 * 2.0), (-1.0, 0.09 * (1 - math.exp(-4.0)) / 2)):
        pb = problem(linear_tree(a=(a, 0, 0, 0), b=(0, 0), integrator={"dt": 0.01, "t_max": 2.0},
                                 noise={"sigma": {"x1": 0.3}, "seed": 3}, target=[0.0, 5.0]))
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
    from hybridstab.initial_conditions import make_grid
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
