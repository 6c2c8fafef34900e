"""Table I (§II, Theorem 2.1) with the corrected exponents of docs/paper.md, fact 1."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridstab.design import table1_bound

# Table I as printed in the paper (three digits)
TABLE_I = {1.5: 9.444, 2.0: 5.828, 3.0: 4.0, 3.5: 3.629, 5.0: 3.063, 10.0: 2.518, 100.0: 2.065}


def test_closed_forms():
    # lambda = 3: b/(b-1)^3 = 4/27 has the root b = 4;  lambda = 2: b/(b-1)^2 = 1/4 gives b^2 - 6b + 1 = 0
    assert table1_bound(3.0) == pytest.approx(4.0, abs=1e-12)
    assert table1_bound(2.0) == pytest.approx(3 + 2 * math.sqrt(2), abs=1e-12)


@pytest.mark.parametrize("lam, printed", sorted(TABLE_I.items()))
def test_table_rows_to_three_digits(lam, printed):
    assert round(table1_bound(lam), 3) == printed


def test_row_2_5_differs_from_print_in_the_last_digit():
    # computed 4.61313 (docs/paper.md, fact 1): rounds to 4.613, the paper prints 4.614
    b = table1_bound(2.5)
    assert round(b, 3) == 4.613
    assert abs(b - 4.614) < 1.5e-3


def _log_equation(b, lam):
    """log of b^l2/(b-1)^l1 minus log of (l1-l2)^(l1-l2) l2^l2 / l1^l1, with l2 = 1 (typed in afresh)."""
    lhs = math.log(b) - lam * math.log(b - 1)
    rhs = (lam - 1) * math.log(lam - 1) - lam * math.log(lam)
    return lhs - rhs


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1.01, max_value=1e4, allow_nan=False, allow_infinity=False))
def test_root_satisfies_equation(lam):
    b = table1_bound(lam)
    assert b > 2.0  # b > 1, and in fact b > 2 (see the module docstring)
    assert abs(_log_equation(b, lam)) <= 1e-12 * (1 + lam * (1 + math.log(lam)))


def test_equation_in_power_form_for_moderate_lambda():
    for lam in (1.5, 2.5, 7.0):
        b = table1_bound(lam)
        lhs = b / (b - 1) ** lam
        rhs = (lam - 1) ** (lam - 1) / lam ** lam
        assert lhs == pytest.approx(rhs, rel=1e-12)


@pytest.mark.parametrize("bad", [1.0, 0.5, -2.0, float("nan"), float("inf")])
def test_rejects_lambda_not_above_one(bad):
    with pytest.raises(ValueError, match="lambda"):
        table1_bound(bad)
