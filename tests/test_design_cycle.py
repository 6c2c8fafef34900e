"""The barrier cycle of one symmetric pair: closed-form half map vs scipy.integrate.solve_ivp.

Hybrid automaton (e = 1, lambda2 = 1, lambda1 = lam): h = x2 - x1; mode "low" has control +b and
switches to "high" at h = +1; "high" has control -b and switches to "low" at h = -1.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hybridstab.design import barrier_cycle, cycle_threshold, half_map, saddle_node_threshold, table1_bound

TABLE_LAMBDAS = [1.5, 2.0, 2.5, 3.0, 3.5, 5.0, 10.0, 100.0]


def _flight(x0, c, lam, h_end, e=1.0, t_max=60.0):
    """Integrate x_i' = lam_i (x_i - c) from x0 until h = h_end; (time, point) or None if it escapes."""
    def rhs(t, x):
        return [lam * (x[0] - c), x[1] - c]

    def hit(t, x):
        return x[1] - x[0] - h_end
    hit.terminal = True

    def far(t, x):
        return 1e6 * max(1.0, abs(c)) - np.abs(x).max()
    far.terminal = True

    sol = solve_ivp(rhs, (0.0, t_max), np.asarray(x0, float), method="DOP853", rtol=1e-12, atol=1e-12 * e,
                    events=(hit, far))
    if sol.t_events[0].size:
        return sol.t_events[0][0], sol.y_events[0][0]
    return None


def _ivp_half_map(u, b, lam):
    """H(u) by integration: from (u, u + 1) in mode high to h = -1, mirrored by x -> -x."""
    out = _flight([u, u + 1.0], -b, lam, -1.0)
    return None if out is None else -out[1][0]


@pytest.mark.parametrize("lam, b, u", [(2.0, 5.0, -1.0), (2.0, 5.0, 0.0), (3.0, 2.5, -1.8), (10.0, 2.0, 0.5),
                                       (1.5, 9.0, -3.0)])
def test_half_map_matches_integration(lam, b, u):
    assert half_map(u, b, lam) == pytest.approx(_ivp_half_map(u, b, lam), rel=1e-9, abs=1e-9)


def test_half_map_escape_when_left_of_the_source():
    assert half_map(-5.5, 5.0, 2.0) == -math.inf
    assert _ivp_half_map(-5.5, 5.0, 2.0) is None


@pytest.mark.parametrize("lam, b", [(2.0, 5.0), (3.0, 3.0), (10.0, 1.5)])
def test_fixed_point_period_and_multiplier_by_integration(lam, b):
    cyc = barrier_cycle(lam, b, attraction=False)
    assert cyc.exists
    u = cyc.fixed_point
    t1, x1 = _flight([u, u + 1.0], -b, lam, -1.0)          # high mode to h = -1
    np.testing.assert_allclose(x1, [-u, -u - 1.0], atol=1e-8)
    t2, x2 = _flight(x1, +b, lam, +1.0)                     # low mode back to h = +1
    np.testing.assert_allclose(x2, [u, u + 1.0], atol=1e-8)
    assert t1 + t2 == pytest.approx(cyc.period, rel=1e-9)
    eps = 1e-5
    y1 = _flight([u + eps, u + 1.0 + eps], -b, lam, -1.0)[1]
    y2 = _flight(y1, +b, lam, +1.0)[1]
    assert (y2[0] - u) / eps == pytest.approx(cyc.multiplier, rel=1e-3, abs=1e-4)
    assert 0 < cyc.multiplier < 1


def test_scale_invariance_by_integration():
    lam, b, e = 2.0, 5.0, 0.37
    cyc = barrier_cycle(lam, b, attraction=False)
    u = cyc.fixed_point
    t, x = _flight([e * u, e * (u + 1.0)], -b * e, lam, -e, e=e)
    np.testing.assert_allclose(x, [-e * u, -e * (u + 1.0)], atol=1e-9)
    assert 2 * t == pytest.approx(cyc.period, rel=1e-9)


@pytest.mark.parametrize("lam", TABLE_LAMBDAS)
def test_thresholds_are_below_the_table_bound(lam):
    r = cycle_threshold(lam)
    assert r.bound == pytest.approx(table1_bound(lam))
    assert 1.0 < r.threshold < r.threshold_origin <= r.threshold_edge_point < r.bound
    # at the bound (default c/e) the cycle exists, contracts (Theorem 2.2) and attracts both points
    assert r.c_over_e == r.bound
    assert r.cycle.exists and 0 < r.multiplier < 1 and r.period > 0
    assert r.cycle.attracts_origin and r.cycle.attracts_edge_point


@pytest.mark.parametrize("lam", TABLE_LAMBDAS)
def test_above_bound_cycle_exists_and_contracts(lam):
    b = 1.2 * table1_bound(lam)
    cyc = barrier_cycle(lam, b)
    assert cyc.exists and 0 < cyc.multiplier < 1 and -1 < cyc.half_multiplier < 0
    assert cyc.attracts_origin and cyc.attracts_edge_point
    assert _ivp_half_map(cyc.fixed_point, b, lam) == pytest.approx(cyc.fixed_point, abs=1e-8)


@pytest.mark.parametrize("lam", [1.5, 2.0, 5.0, 100.0])
def test_well_below_threshold_no_cycle(lam):
    b = 0.9 * saddle_node_threshold(lam)
    assert not barrier_cycle(lam, b).exists
    # independent: by integration, every sampled point of the section moves left (H(u) < u) or escapes,
    # so no orbit touching the barriers stays bounded
    for u in np.linspace(-b + 1e-3, b + 1.0, 12):
        hu = _ivp_half_map(u, b, lam)
        assert hu is None or hu < u


def test_saddle_node_is_sharp():
    lam = 2.0
    b_sn = saddle_node_threshold(lam)
    above = barrier_cycle(lam, b_sn * (1 + 1e-6), attraction=False)
    assert above.exists and above.half_multiplier > 0.99  # H' -> 1 at a saddle-node
    assert not barrier_cycle(lam, b_sn * (1 - 1e-6)).exists
    # independent: slightly above, the integrated half map has a fixed point near the predicted one
    b = b_sn * 1.01
    cyc = barrier_cycle(lam, b, attraction=False)
    assert _ivp_half_map(cyc.fixed_point, b, lam) == pytest.approx(cyc.fixed_point, abs=1e-8)
    assert _ivp_half_map(cyc.unstable_fixed_point, b, lam) == pytest.approx(cyc.unstable_fixed_point, abs=1e-6)


def test_origin_attracted_but_edge_point_not_by_simulation():
    lam, b = 2.0, 3.6   # between threshold_origin (3.336) and threshold_edge_point (4.342)
    cyc = barrier_cycle(lam, b)
    assert cyc.exists and cyc.attracts_origin and not cyc.attracts_edge_point
    # from the origin in mode low: the switch points converge to the cycle's (+-u*, +-u* +- 1)
    x, c, h_end = np.zeros(2), +b, +1.0
    for _ in range(40):
        out = _flight(x, c, lam, h_end)
        assert out is not None
        x, c, h_end = out[1], -c, -h_end
    np.testing.assert_allclose(np.abs(x[0]), abs(cyc.fixed_point), atol=1e-6)
    # from (0, e) entering mode high: escapes within a few switches
    x, c, h_end = np.array([0.0, 1.0]), -b, -1.0
    for _ in range(10):
        out = _flight(x, c, lam, h_end)
        if out is None:
            break
        x, c, h_end = out[1], -c, -h_end
    assert out is None


def test_given_c_over_e_and_errors():
    r = cycle_threshold(3.0, 10.0, attraction=False)
    assert r.c_over_e == 10.0 and r.cycle.exists and r.threshold_origin is None
    assert r.bound == pytest.approx(4.0)
    with pytest.raises(ValueError, match="lambda"):
        cycle_threshold(1.0)
    with pytest.raises(ValueError, match="c/e"):
        barrier_cycle(2.0, -1.0)
