"""Switching logic: the patch chain, the initial-patch rule, hysteresis of the linear patch."""

import math

import numpy as np
import pytest

from hybridstab.kernel import engine, run_trajectory

from .conftest import linear_tree, problem

LEVELS = np.array([-0.5, -0.3, -0.1, 0.1, 0.3, 0.5])
INF = math.inf


@pytest.mark.parametrize("h, rule, expected", [
    (-0.9, 0, 0), (0.9, 0, 5),                        # the two end half-planes lie in one patch each
    (-0.45, 0, 0), (-0.35, 0, 1),                      # nearest own level
    (0.0, 0, 2),                                       # a tie goes to the lower patch
    (0.05, 0, 3), (0.05, 1, 2), (0.05, 2, 3),          # strip (-0.1, 0.1) lies in patches 2 and 3
    (0.2, 1, 3), (0.2, 2, 4),
])
def test_select_patch(h, rule, expected):
    assert engine.select_patch(h, LEVELS, rule) == expected


def test_patch_chain_moves_one_patch_per_level_crossed():
    # patch 2 is active on (-0.3, 0.1): inside it nothing changes
    assert engine.next_mode(2, 0.05, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (2, 0)
    assert engine.next_mode(2, -0.29, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (2, 0)
    # upper edge of patch 2 is level 3 (0.1) -> patch 3; lower edge is level 1 (-0.3) -> patch 1
    assert engine.next_mode(2, 0.11, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (3, 1)
    assert engine.next_mode(2, -0.31, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (1, 1)
    # a jump over several levels passes through each patch in turn
    assert engine.next_mode(0, 0.45, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (4, 4)
    assert engine.next_mode(5, -0.9, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (0, 5)
    # the end patches have no edge outward
    assert engine.next_mode(5, 9.0, 1.0, LEVELS, 0, 0.0, 0.0, 0) == (5, 0)


def test_linear_patch_hysteresis():
    K = len(LEVELS)
    enter, leave = 0.002, 0.005
    # outside the linear patch, r2 between the radii does not enter it
    assert engine.next_mode(3, 0.0, 0.003, LEVELS, 1, enter, leave, 0) == (3, 0)
    assert engine.next_mode(3, 0.0, 0.0019, LEVELS, 1, enter, leave, 0) == (K, 1)
    # inside it, r2 between the radii does not leave it
    assert engine.next_mode(K, 0.0, 0.003, LEVELS, 1, enter, leave, 0) == (K, 0)
    assert engine.next_mode(K, 0.05, 0.0051, LEVELS, 1, enter, leave, 0) == (3, 1)
    # without a linear law the linear patch is never entered
    assert engine.next_mode(3, 0.0, 0.0, LEVELS, 0, enter, leave, 0) == (3, 0)


def test_initial_mode():
    K = len(LEVELS)
    assert engine.initial_mode(0.0, 0.001, LEVELS, 1, 0.002, 0) == K
    assert engine.initial_mode(0.0, 0.003, LEVELS, 1, 0.002, 0) == 2
    assert engine.initial_mode(0.0, 5.0, np.zeros(0), 1, INF, 0) == 0     # linear everywhere
    assert engine.initial_mode(0.0, 5.0, np.zeros(0), 0, -1.0, 0) == -1   # open loop


def _integrator_with_barriers(levels, controls, t_max=2.0, dt=0.01):
    """x1' = u, x2' = 0 with barriers on h = x1: the switching is visible in x1 alone."""
    tree = linear_tree(a=(0, 0, 0, 0), b=(1, 0), integrator={"dt": dt, "t_max": t_max},
                       controller={"barriers": {"normal": [1.0, 0.0], "levels": levels, "controls": controls}})
    return problem(tree)


def test_no_chattering_across_overlapping_patches():
    """Two patches overlapping on (-0.105, 0.105), controls +-1: x1 bounces between the levels.

    Exact discrete motion (dt = 0.01, x1 += u dt): from 0 the lower patch is chosen (a tie goes
    lower, u = +1); a switch is seen at the first step start past a level, x1 = 0.11 at step 11,
    then x1 falls to -0.11 in 22 steps, and so on: switches at steps 11, 33, ..., 187 (9 of them
    within 200 steps), never one per step.
    """
    pb = _integrator_with_barriers([-0.105, 0.105], [1.0, -1.0], t_max=2.0)
    tr = run_trajectory(pb, [0.0, 0.0])
    changes = np.flatnonzero(np.diff(tr.mode[:-1]) != 0) + 1
    gaps = np.diff(tr.t[changes])
    assert tr.outcome_name == "bounded"
    assert tr.switches == len(changes) == 9
    np.testing.assert_array_equal(changes, np.arange(11, 200, 22))
    np.testing.assert_allclose(gaps, 0.22, atol=1e-9)
    assert np.max(np.abs(tr.x[:, 0])) <= 0.11 + 1e-9


def test_mode_sequence_follows_the_chain():
    """Pushed upward with u = +1 in every patch, x1 = t crosses the levels in order."""
    levels = [-0.5, -0.3, -0.1, 0.1, 0.3, 0.5]
    pb = _integrator_with_barriers(levels, [1.0] * 6, t_max=1.5)
    tr = run_trajectory(pb, [-0.7, 0.0])
    visited = [int(m) for i, m in enumerate(tr.mode[:-1]) if i == 0 or m != tr.mode[i - 1]]
    assert visited == [0, 1, 2, 3, 4, 5]
    # patch i is left through its upper edge, level i + 1: at x1 = levels[i + 1]
    t_switch = tr.t[np.flatnonzero(np.diff(tr.mode[:-1]) != 0) + 1]
    np.testing.assert_allclose(t_switch, np.array(levels[1:]) + 0.7, atol=pb.dt * 1.01)


def test_linear_patch_handover_with_hysteresis():
    """x' = u with barriers pushing toward 0 and a linear law u = -x inside r2 < 0.002."""
    tree = linear_tree(a=(0, 0, 0, 0), b=(1, 0), integrator={"dt": 0.001, "t_max": 20.0},
                       controller={"barriers": {"normal": [1.0, 0.0], "levels": [-0.1, 0.1],
                                                "controls": [1.0, -1.0]},
                                   "linear": {"gains": [-1.0, 0.0], "enter_radius2": 0.002,
                                              "exit_radius2": 0.005}},
                       classify={"capture_radius2": 1e-8})
    pb = problem(tree)
    tr = run_trajectory(pb, [-0.5, 0.0])
    # x1 = -0.5 + t until r2 < 0.002, i.e. |x1| < sqrt(0.002); then x1 decays as exp(-t)
    t_enter = 0.5 - math.sqrt(0.002)
    i_enter = int(np.argmax(tr.mode == 2))
    assert tr.t[i_enter] == pytest.approx(t_enter, abs=2e-3)
    assert tr.outcome_name == "captured" and tr.switches == 1
    # the control is held over each step (sampled-data feedback), so inside the linear patch
    # x1 shrinks by the factor (1 - dt) per step: exactly, since x1' = u is integrated exactly
    x_enter = abs(tr.x[i_enter, 0])
    n_decay = math.ceil(math.log(1e-4 / x_enter) / math.log(1.0 - pb.dt))
    assert tr.t_capture == pytest.approx(tr.t[i_enter] + n_decay * pb.dt, abs=1.01 * pb.dt)
