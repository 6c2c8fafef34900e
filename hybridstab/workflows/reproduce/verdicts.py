"""The criterion of each claim C1-C11: as text (:data:`CRITERIA`, rendered into REPRODUCTION.md) and as
a small pure function of measured numbers (:data:`VERDICT_FUNCTIONS`) that decides the verdict.

:mod:`hybridstab.workflows.reproduce.claims` measures each claim, collects the numbers its verdict
function takes (the claim's ``verdict_inputs``, kept in ``reproduction.json``) and calls
:func:`decide`; the report shows the criterion, those inputs and the verdict side by side. The
tolerances are ours, not the paper's (the paper gives none); each is a named constant below, and the
criterion texts are formatted from the same constants, so text and code cannot disagree.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from . import paper

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED)

#: C5: a measured band width or length "is" the paper's "approximately x" when it lies within this
#: relative distance of x.
BAND_REL_TOL = 0.25
#: C10: noise "does not significantly diminish" the domain when the captured fraction drops by at
#: most this much (absolute) from the noise-free run.
NOISE_DROP = 0.05
#: C8: the late motion is periodic-looking when the intervals between up-crossings of h through 0
#: have a relative spread (std / mean) below this.
PERIOD_SPREAD = 0.05
#: C2: the iterated starts converge to one fixed point when their limits (in units of e) spread
#: less than this.
C2_SPREAD_TOL = 1e-6
#: C2: starts in the flow tubes of s± "stay in R" when they leave it by at most this many RK4 steps
#: (the overshoot of a switch at the first step past a level).
C2_TUBE_STEPS = 1.0
#: C3: the computed gains agree with the paper's printed 4 decimals when each is within this.
C3_GAIN_TOL = 0.5e-4
#: C3: the closed-loop eigenvalues are the requested poles to this.
C3_POLE_TOL = 1e-9
#: C4: the computed switching normal is the paper's h when the angle between them is below this
#: (degrees) ...
C4_ANGLE_TOL_DEG = 1e-6
#: ... and it annihilates the stable eigenvectors and the control-curve tangent to this.
C4_ORTHO_TOL = 1e-9


def _table1_rows() -> int:
    return len(paper.PAPER_TABLE1)


def near(x: float | None, ref: float, rel: float = BAND_REL_TOL) -> bool:
    """``x`` is "approximately ``ref``": within ``rel`` × ``ref`` of it."""
    return x is not None and abs(x - ref) <= rel * ref


# --------------------------------------------------------------------------------------------
# the verdict functions (pure: numbers in, one of VERDICTS out)
# --------------------------------------------------------------------------------------------

def verdict_c1(n_rows: int, n_match: int, n_within_last_digit: int) -> str:
    """``n_match`` rows round to the printed value, ``n_within_last_digit`` round to within one unit of
    its last digit (of ``n_rows``)."""
    if n_rows > 0 and n_within_last_digit == n_rows:
        return REPRODUCED
    return PARTLY if n_match > 0 else NOT_REPRODUCED


def c2_checks(cycle_exists: bool, sign_changes: int | None, n_starts: int, n_converged: int,
              iterate_spread: float | None, multiplier_library: float | None,
              multiplier_simulation: float | None, region_trapping: bool, tube_worst_steps: float | None,
              uniform_starts_all_bounded: bool) -> dict[str, bool]:
    """The four properties of Theorem 2.2 from the measured numbers: exists, unique, stable, trapping."""
    unique = (sign_changes == 1 and n_starts > 0 and n_converged == n_starts and iterate_spread is not None
              and iterate_spread < C2_SPREAD_TOL)
    stable = (multiplier_library is not None and abs(multiplier_library) < 1
              and multiplier_simulation is not None and abs(multiplier_simulation) < 1)
    tube = math.inf if tube_worst_steps is None else tube_worst_steps
    trapping = bool(region_trapping) and tube <= C2_TUBE_STEPS and bool(uniform_starts_all_bounded)
    return {"exists": bool(cycle_exists), "unique": bool(unique), "stable": bool(stable), "trapping": trapping}


def verdict_c2(**inputs) -> str:
    """Keyword arguments of :func:`c2_checks`."""
    ch = c2_checks(**inputs)
    if all(ch.values()):
        return REPRODUCED
    return PARTLY if ch["exists"] else NOT_REPRODUCED


def verdict_c3(poles_as_paper: bool, max_gain_difference: float, pole_error: float) -> str:
    ok = poles_as_paper and max_gain_difference < C3_GAIN_TOL and pole_error < C3_POLE_TOL
    return REPRODUCED if ok else NOT_REPRODUCED


def verdict_c4(angle_deg: float, max_on_stable_eigenvectors: float, on_control_curve_tangent: float) -> str:
    ok = (angle_deg < C4_ANGLE_TOL_DEG and max_on_stable_eigenvectors < C4_ORTHO_TOL
          and on_control_curve_tangent < C4_ORTHO_TOL)
    return REPRODUCED if ok else NOT_REPRODUCED


def c5_agrees(length: float | None, contains_upright: bool, ref: float) -> bool:
    return bool(contains_upright) and near(length, ref)


def verdict_c5(width: float | None, width_contains_upright: bool, length: float | None,
               length_contains_upright: bool) -> str:
    w_ok = c5_agrees(width, width_contains_upright, paper.PAPER_LINEAR_WIDTH)
    l_ok = c5_agrees(length, length_contains_upright, paper.PAPER_LINEAR_LENGTH)
    if w_ok and l_ok:
        return REPRODUCED
    return PARTLY if (w_ok or l_ok) else NOT_REPRODUCED


def verdict_c6(literal_fine_fraction: float, best_reading_fraction: float, working_coarse_fraction: float,
               working_fine_fraction: float) -> str:
    if literal_fine_fraction == 1.0:
        return REPRODUCED
    working = working_coarse_fraction == 1.0 and working_fine_fraction == 1.0
    return PARTLY if (best_reading_fraction == 1.0 or working) else NOT_REPRODUCED


def verdict_c7(width_ratio: float | None) -> str:
    if width_ratio is not None and width_ratio >= paper.PAPER_WIDTH_RATIO:
        return REPRODUCED
    return PARTLY if (width_ratio is not None and width_ratio > 1) else NOT_REPRODUCED


def c8_periodic(period_spread: float | None) -> bool:
    return period_spread is not None and period_spread < PERIOD_SPREAD


def verdict_c8(bounded_fraction: float, n_captured: int, only_inner_pair: bool, period_spread: float | None,
               one_periodic_attractor: bool) -> str:
    """``one_periodic_attractor``: the survey's ``classify.attractors`` found exactly one
    attractor, a periodic orbit, and every point reaches it."""
    if (bounded_fraction == 1.0 and n_captured == 0 and only_inner_pair and c8_periodic(period_spread)
            and one_periodic_attractor):
        return REPRODUCED
    return PARTLY if bounded_fraction > 0 else NOT_REPRODUCED


def verdict_c9(paper_pair_fraction: float, larger_exits_working: Sequence[float]) -> str:
    if paper_pair_fraction != 1.0:
        return NOT_REPRODUCED
    return PARTLY if larger_exits_working else REPRODUCED


def verdict_c10(sigmas: Sequence[float], drops: Sequence[float]) -> str:
    """``drops[i]``: captured fraction at σ = 0 minus that at ``sigmas[i]`` (> 0)."""
    if len(sigmas) != len(drops):
        raise ValueError("one drop per sigma")
    bad = [d for d in drops if d > NOISE_DROP]
    if not bad:
        return REPRODUCED
    return PARTLY if len(bad) < len(drops) else NOT_REPRODUCED


def verdict_c11(literal_outcome: str, working_outcome: str) -> str:
    if literal_outcome == "captured":
        return REPRODUCED
    return PARTLY if working_outcome == "captured" else NOT_REPRODUCED


VERDICT_FUNCTIONS: dict[str, Callable[..., str]] = {
    "C1": verdict_c1, "C2": verdict_c2, "C3": verdict_c3, "C4": verdict_c4, "C5": verdict_c5, "C6": verdict_c6,
    "C7": verdict_c7, "C8": verdict_c8, "C9": verdict_c9, "C10": verdict_c10, "C11": verdict_c11,
}


def _criteria() -> dict[str, str]:
    d = paper.PAPER_TABLE1_DECIMALS
    x0 = "(" + ", ".join(f"{v:g}" for v in paper.PAPER_X0[:2]) + ")"
    return {
        "C1": (f"reproduced when each of the {_table1_rows()} computed bounds, rounded to the printed {d} decimals, "
               f"is within one unit of the last printed digit of the paper's value; partly when at least one rounds "
               f"to the printed value; otherwise not reproduced"),
        "C2": ("reproduced when the cycle exists (the half map has a fixed point) and is unique (P(u) − u changes "
               f"sign once on s+, every iterated start converges and the limits spread less than {C2_SPREAD_TOL:g}), "
               "stable (|multiplier| < 1 in the library and in simulation) and R is trapping (the half map sends s+ "
               f"into itself, starts in the flow tubes leave R by at most {C2_TUBE_STEPS:g} RK4 step, every uniform "
               "start in R ends bounded); partly when the cycle exists but one of these fails; otherwise not "
               "reproduced"),
        "C3": ("reproduced when the poles are the paper's, every computed gain is within "
               f"{C3_GAIN_TOL:g} of the paper's (its 4 printed decimals) and the closed-loop eigenvalues are the "
               f"poles to {C3_POLE_TOL:g}; otherwise not reproduced"),
        "C4": (f"reproduced when the angle between the paper's h and the computed normal is below "
               f"{C4_ANGLE_TOL_DEG:g}° and the normal annihilates the stable eigenvectors and the control-curve "
               f"tangent to {C4_ORTHO_TOL:g}; otherwise not reproduced"),
        "C5": (f"the width (length) agrees when the captured interval contains upright and its length is within "
               f"{100 * BAND_REL_TOL:g}% of the paper's {paper.PAPER_LINEAR_WIDTH:g} ({paper.PAPER_LINEAR_LENGTH:g}); "
               "reproduced when both agree, partly when one does, otherwise not reproduced"),
        "C6": ("reproduced when the literal design captures every point of the fine map of the square; partly when "
               "a reading of the literal numbers captures every point of the coarse map, or the working design every "
               "point of both maps; otherwise not reproduced"),
        "C7": (f"reproduced when hybrid width / linear width ≥ {paper.PAPER_WIDTH_RATIO:g}; partly when the ratio "
               "is above 1; otherwise not reproduced"),
        "C8": ("reproduced when every point of the survey ends bounded and none captured, the survey's attractor "
               "detection finds one attractor, a periodic orbit, that every point reaches, the late trajectory uses "
               "only the innermost barrier pair and the intervals between up-crossings of h through 0 have relative "
               f"spread below {PERIOD_SPREAD:g}; partly when some point ends bounded; otherwise not reproduced"),
        "C9": (f"reproduced when the paper's {paper.PAPER_ENTER_RADIUS2:g} / {paper.PAPER_EXIT_RADIUS2:g} captures "
               f"every point and no tested exit radius² above {paper.PAPER_EXIT_RADIUS2:g} does (at enter "
               f"{paper.PAPER_ENTER_RADIUS2:g}); partly when a larger one does too; not reproduced when the paper's "
               "pair does not capture every point"),
        "C10": (f"σ does not significantly diminish the domain when the captured fraction drops by at most "
                f"{NOISE_DROP:g} ({100 * NOISE_DROP:g} percentage points) from σ = 0; reproduced when that holds at every "
                "tested σ > 0, partly when at some, otherwise not reproduced"),
        "C11": (f"reproduced when the literal design's trajectory from {x0} is captured; partly when only the "
                "working design's is; otherwise not reproduced"),
    }


#: the criterion of each claim as one sentence (rendered into the report's Criteria table)
CRITERIA: dict[str, str] = _criteria()


def decide(cid: str, inputs: dict) -> str:
    """The verdict of claim ``cid`` from its measured ``inputs`` (the keyword arguments of its function)."""
    return VERDICT_FUNCTIONS[cid](**inputs)


__all__ = ["BAND_REL_TOL", "CRITERIA", "NOISE_DROP", "NOT_REPRODUCED", "PARTLY", "PERIOD_SPREAD", "REPRODUCED",
           "VERDICTS", "VERDICT_FUNCTIONS", "c2_checks", "decide", "near"]
