"""The verdict functions of ``hybridstab reproduce`` on synthetic numbers: every branch of every claim.

Each verdict is a pure function of measured numbers (hybridstab/workflows/reproduce/verdicts.py);
these tests give it numbers on both sides of each threshold and assert the verdict. The thresholds
are typed here independently (the paper's 0.07 / 0.5 / 10, our 25 % / 5 pp / 0.05 / 1e-6 ...), so a
changed tolerance in the code fails a test here.
"""

from __future__ import annotations

import pytest

from hybridstab.workflows.reproduce import CLAIM_IDS
from hybridstab.workflows.reproduce import verdicts as v

R, P, N = "reproduced", "partly", "not reproduced"


def test_every_claim_has_a_criterion_and_a_verdict_function():
    assert set(v.CRITERIA) == set(CLAIM_IDS) == set(v.VERDICT_FUNCTIONS)
    for cid, text in v.CRITERIA.items():
        assert "reproduced" in text and len(text) > 40, cid


def test_criteria_texts_quote_the_thresholds_the_functions_use():
    assert "25%" in v.CRITERIA["C5"] and "0.07" in v.CRITERIA["C5"] and "0.5" in v.CRITERIA["C5"]
    assert "≥ 10" in v.CRITERIA["C7"]
    assert "0.05" in v.CRITERIA["C8"]
    assert "5 percentage points" in v.CRITERIA["C10"]
    assert "0.002 / 0.005" in v.CRITERIA["C9"]
    assert "3 decimals" in v.CRITERIA["C1"] and "8 computed bounds" in v.CRITERIA["C1"]


@pytest.mark.parametrize("n_match, n_within, expected", [
    (8, 8, R),          # every row rounds to the printed value
    (7, 8, R),          # one row off by one unit in the last digit (the paper's λ = 2.5)
    (0, 8, R),          # all within one unit, none exact
    (7, 7, P),          # one row off by more than one unit
    (1, 1, P),
    (0, 7, N),          # none exact and not all within one unit
])
def test_c1(n_match, n_within, expected):
    assert v.verdict_c1(n_rows=8, n_match=n_match, n_within_last_digit=n_within) == expected


C2_GOOD = dict(cycle_exists=True, sign_changes=1, n_starts=7, n_converged=7, iterate_spread=3e-10,
               multiplier_library=0.943, multiplier_simulation=0.943, region_trapping=True, tube_worst_steps=0.36,
               uniform_starts_all_bounded=True)


@pytest.mark.parametrize("change, expected, failing", [
    ({}, R, None),
    ({"sign_changes": 3}, P, "unique"),
    ({"n_converged": 6}, P, "unique"),
    ({"iterate_spread": 2e-6}, P, "unique"),
    ({"iterate_spread": None}, P, "unique"),
    ({"multiplier_library": 1.02}, P, "stable"),
    ({"multiplier_simulation": -1.0}, P, "stable"),
    ({"multiplier_simulation": None}, P, "stable"),
    ({"region_trapping": False}, P, "trapping"),
    ({"tube_worst_steps": 1.5}, P, "trapping"),
    ({"tube_worst_steps": None}, P, "trapping"),
    ({"uniform_starts_all_bounded": False}, P, "trapping"),
    ({"cycle_exists": False}, N, "exists"),
])
def test_c2(change, expected, failing):
    inputs = C2_GOOD | change
    assert v.verdict_c2(**inputs) == expected
    checks = v.c2_checks(**inputs)
    assert [k for k, ok in checks.items() if not ok] == ([] if failing is None else [failing])


def test_c2_tube_excursion_of_exactly_one_step_still_traps():
    assert v.verdict_c2(**(C2_GOOD | {"tube_worst_steps": 1.0})) == R


@pytest.mark.parametrize("inputs, expected", [
    (dict(poles_as_paper=True, max_gain_difference=2e-13, pole_error=5e-13), R),
    (dict(poles_as_paper=True, max_gain_difference=4.9e-5, pole_error=5e-13), R),
    (dict(poles_as_paper=True, max_gain_difference=5e-5, pole_error=5e-13), N),     # not within 0.5e-4
    (dict(poles_as_paper=True, max_gain_difference=2e-13, pole_error=1e-8), N),
    (dict(poles_as_paper=False, max_gain_difference=0.0, pole_error=0.0), N),
])
def test_c3(inputs, expected):
    assert v.verdict_c3(**inputs) == expected


@pytest.mark.parametrize("inputs, expected", [
    (dict(angle_deg=3e-14, max_on_stable_eigenvectors=3e-16, on_control_curve_tangent=2e-16), R),
    (dict(angle_deg=2e-6, max_on_stable_eigenvectors=3e-16, on_control_curve_tangent=2e-16), N),
    (dict(angle_deg=3e-14, max_on_stable_eigenvectors=1e-8, on_control_curve_tangent=2e-16), N),
    (dict(angle_deg=3e-14, max_on_stable_eigenvectors=3e-16, on_control_curve_tangent=1e-8), N),
])
def test_c4(inputs, expected):
    assert v.verdict_c4(**inputs) == expected


@pytest.mark.parametrize("width, w_in, length, l_in, expected", [
    (0.0744, True, 0.5, True, R),
    (0.0744, True, 0.998, True, P),          # the full run: the width agrees, the length is twice the paper's
    (0.2, True, 0.45, True, P),              # only the length agrees
    (0.2, True, 0.998, True, N),
    (0.07, False, 0.5, True, P),             # a width that does not contain upright does not count
    (0.07, False, 0.5, False, N),
    (0.0875, True, 0.625, True, R),          # 25 % above: still "approximately"
    (0.0876, True, 0.626, True, N),          # just beyond 25 %
    (0.0526, True, 0.376, True, R),          # just inside 25 % below
])
def test_c5(width, w_in, length, l_in, expected):
    assert v.verdict_c5(width=width, width_contains_upright=w_in, length=length,
                        length_contains_upright=l_in) == expected


@pytest.mark.parametrize("literal, best, coarse, fine, expected", [
    (1.0, 1.0, 1.0, 1.0, R),
    (1.0, 0.0, 0.0, 0.0, R),                 # the literal fine map alone decides "reproduced"
    (0.0006, 0.64, 1.0, 1.0, P),             # the full run: only the working design captures the square
    (0.0006, 1.0, 0.5, 0.5, P),              # a reading of the literal numbers captures the coarse map
    (0.0006, 0.64, 1.0, 0.999, N),           # the working design misses one fine point
    (0.0, 0.0, 0.0, 0.0, N),
])
def test_c6(literal, best, coarse, fine, expected):
    assert v.verdict_c6(literal_fine_fraction=literal, best_reading_fraction=best, working_coarse_fraction=coarse,
                        working_fine_fraction=fine) == expected


@pytest.mark.parametrize("ratio, expected", [(23.3, R), (10.0, R), (9.99, P), (1.01, P), (1.0, N), (0.5, N),
                                             (None, N)])
def test_c7(ratio, expected):
    assert v.verdict_c7(width_ratio=ratio) == expected


@pytest.mark.parametrize("bounded, captured, inner, spread, cycle, expected", [
    (1.0, 0, True, 0.03, True, R),
    (1.0, 0, True, 0.05, True, P),           # spread not below 0.05
    (1.0, 0, True, None, True, P),
    (1.0, 0, False, 0.03, True, P),
    (1.0, 1, True, 0.03, True, P),
    (1.0, 0, True, 0.03, False, P),          # the survey found no single periodic attractor
    (0.9, 0, True, 0.03, True, P),
    (0.0, 0, True, 0.03, True, N),
])
def test_c8(bounded, captured, inner, spread, cycle, expected):
    assert v.verdict_c8(bounded_fraction=bounded, n_captured=captured, only_inner_pair=inner,
                        period_spread=spread, one_periodic_attractor=cycle) == expected


@pytest.mark.parametrize("fraction, larger, expected", [
    (1.0, [], R),
    (1.0, [0.01, 0.05, 0.5], P),             # the full run
    (0.998, [], N),
    (0.998, [0.5], N),
])
def test_c9(fraction, larger, expected):
    assert v.verdict_c9(paper_pair_fraction=fraction, larger_exits_working=larger) == expected


@pytest.mark.parametrize("drops, expected", [
    ([0.0, 0.01, 0.02, 0.05], R),            # 5 percentage points exactly is still "not significant"
    ([0.0, 0.285, 0.996, 1.0], P),           # the full run
    ([0.051, 0.3, 0.9, 1.0], N),
])
def test_c10(drops, expected):
    assert v.verdict_c10(sigmas=[0.001, 0.003, 0.01, 0.03], drops=drops) == expected


def test_c10_needs_one_drop_per_sigma():
    with pytest.raises(ValueError):
        v.verdict_c10(sigmas=[0.001, 0.003], drops=[0.0])


@pytest.mark.parametrize("literal, working, expected", [
    ("captured", "captured", R), ("captured", "escaped", R), ("escaped", "captured", P), ("escaped", "bounded", N),
])
def test_c11(literal, working, expected):
    assert v.verdict_c11(literal_outcome=literal, working_outcome=working) == expected


def test_decide_dispatches_by_claim():
    assert v.decide("C7", {"width_ratio": 23.3}) == R
    assert v.decide("C11", {"literal_outcome": "escaped", "working_outcome": "escaped"}) == N
    with pytest.raises(TypeError):
        v.decide("C7", {"ratio": 23.3})
