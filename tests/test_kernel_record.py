"""The problem reaches the kernels as one named record, and outcomes come from one enumeration."""

import math

import numpy as np
import pytest

from hybridstab.kernel import engine, run_trajectory
from hybridstab.outcomes import OUTCOME_NAMES, Outcome
from hybridstab.plots.style import OUTCOME_COLORS
from hybridstab.points import POINT_FIELDS

from .conftest import linear_tree, problem

#: the outcome codes and names result files have always stored (docs/ and the HDF5 attrs)
FILE_CONTRACT = {0: "captured", 1: "bounded", 2: "escaped", 3: "diverged"}


def _hybrid_problem():
    """A problem whose five float64 fields all differ, so a record with two of them swapped shows."""
    return problem(linear_tree(a=(0.2, 1.0, -1.0, 0.1), b=(0.0, 1.0), integrator={"dt": 0.005, "t_max": 2.0},
                               controller={"barriers": {"normal": [0.0, 1.0], "levels": [-0.3, 0.3],
                                                        "controls": [2.0, -2.0]},
                                           "linear": {"gains": [-1.0, -1.5], "enter_radius2": 0.01,
                                                      "exit_radius2": 0.04}},
                               classify={"escape_radius": 8.0, "capture_radius2": 1e-4}))


def test_the_kernel_record_holds_every_field_under_its_problem_name():
    pb = _hybrid_problem()
    kp = pb.kernel_args()
    assert kp._fields == tuple(name for name, _ in engine.PROBLEM_FIELDS)
    floats = {"enter_r2": 0.01, "exit_r2": 0.04, "dt": 0.005, "capture_r2": 1e-4, "escape_r2": 64.0}
    for name, value in floats.items():
        assert getattr(kp, name) == getattr(pb, name) == value, name
    for name in ("params", "target", "angle_mask", "normal", "levels", "controls", "gains", "lower", "upper",
                 "sigma"):
        np.testing.assert_array_equal(getattr(kp, name), getattr(pb, name), err_msg=name)
    assert (kp.n_steps, kp.rule, kp.feature_kind, kp.has_linear, kp.wrap) == (400, pb.rule, pb.feature_kind, 1,
                                                                          int(pb.wrap))
    assert kp.targets.shape == (0, 2)


def test_the_numbers_record_holds_the_problem_numbers_under_their_names():
    """``numbers_of`` (what the per-step helpers read) copies every number field to its own name."""
    from numba import njit

    kp = _hybrid_problem().kernel_args()
    num = njit(lambda p: engine.numbers_of(p))(kp)
    arrays = {name for name, kind in engine.PROBLEM_FIELDS if "array" in str(kind)}
    assert set(num._fields) == set(kp._fields) - arrays
    assert {"enter_r2", "exit_r2", "dt", "capture_r2", "escape_r2"} <= set(num._fields)
    for name in num._fields:
        assert getattr(num, name) == getattr(kp, name), name


@pytest.mark.parametrize("kernel", ["sweep", "sweep_lanes"])
def test_the_kernels_refuse_the_fields_as_a_bare_tuple(kernel):
    """Only the named record fits the kernels' signature: an unnamed tuple of the same values, which
    could hold two floats in the wrong places, is refused."""
    pb = _hybrid_problem()
    x0 = np.zeros((2, 2))
    outputs = (np.empty(2, np.int8), np.empty(2), np.empty((2, 2)), np.empty(2, np.int32),
               np.empty(2, np.int32), np.empty(2, np.int64), np.empty(2, np.int8))
    stop = np.zeros(1, np.uint8)
    bare = tuple(pb.kernel_args())
    with pytest.raises(TypeError):
        if kernel == "sweep":
            engine.sweep(pb.plant.rhs.get(), x0, bare, np.zeros((0, pb.params.shape[0])), 0, 1, stop, *outputs)
        else:
            engine.sweep_lanes(pb.plant.rhs_lanes.get(), engine.no_noise_lanes.get(), x0, bare, 0, engine.LANES, 1,
                               stop, *outputs)


def test_outcome_codes_and_names_are_the_file_contract():
    assert {int(o): o.label for o in Outcome} == FILE_CONTRACT
    assert OUTCOME_NAMES == tuple(FILE_CONTRACT[k] for k in sorted(FILE_CONTRACT))
    assert (engine.CAPTURED, engine.BOUNDED, engine.ESCAPED, engine.DIVERGED) == (0, 1, 2, 3)
    assert list(OUTCOME_COLORS) == list(OUTCOME_NAMES)
    assert len(set(OUTCOME_COLORS.values())) == len(Outcome)
    outcome_field = next(f for f in POINT_FIELDS if f.name == "outcome")
    assert outcome_field.long_name == "outcome code (captured, bounded, escaped, diverged)"


@pytest.mark.parametrize("expected, a, x0, classify", [
    (Outcome.ESCAPED, (1.0, 0.0, 0.0, 0.0), [1.0, 0.0], {"escape_radius": 10.0}),      # x1 = e^t
    (Outcome.BOUNDED, (0.0, 1.0, -1.0, 0.0), [1.0, 0.0], {}),                          # a rotation
    (Outcome.DIVERGED, (1e308, 0.0, 0.0, 0.0), [1.0, 0.0], {"escape_radius": 1e300}),  # overflow
])
def test_the_kernel_codes_name_the_outcome_they_stand_for(expected, a, x0, classify):
    pb = problem(linear_tree(a=a, integrator={"dt": 0.01, "t_max": 5.0}, classify=classify))
    tr = run_trajectory(pb, x0)
    assert tr.outcome == expected and tr.outcome_name == expected.label


def test_a_captured_trajectory_is_named_captured():
    """x' = -x under the linear law everywhere (no barriers): inside capture_radius2 at t = ln 10."""
    pb = problem(linear_tree(a=(-1.0, 0.0, 0.0, -1.0), b=(0.0, 1.0), integrator={"dt": 0.001, "t_max": 5.0},
                             controller={"linear": {"gains": [0.0, 0.0]}}, classify={"capture_radius2": 0.01}))
    tr = run_trajectory(pb, [1.0, 0.0])
    assert tr.outcome == Outcome.CAPTURED and tr.outcome_name == "captured"
    assert tr.t_capture == pytest.approx(math.log(10.0), abs=1.01e-3)
