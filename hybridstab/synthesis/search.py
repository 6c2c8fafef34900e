"""The search: scipy's ``differential_evolution`` over a design's controls, c/e ratios and linear
patch radii, maximizing the captured fraction measured by the kernel on one fixed set of points
(common random numbers: every candidate is judged on the same initial conditions, so two
candidates differ only by their design, and one candidate's fraction is always the same number).

The parametrization holds the constraints by construction: each control magnitude lies in
[U / CONTROL_SPAN, U] (|control| <= U), each ratio c/e in [margin x bound, RATIO_SPAN x bound]
(the theory's condition on every pair), the enter radius from the config's / RADIUS_SPAN up to the
larger of the config's x RADIUS_SPAN and the farthest search point's squared distance from the
target (so the saturated linear law may take over anywhere in the region, barriers acting only
beyond), and the exit radius a factor [EXIT_LOW, EXIT_HIGH] above it (hysteresis). When the search
also chooses the linear law, each diagonal weight of its LQR Q (R = 1) lies in [LQR_Q_LOW,
LQR_Q_HIGH] (log scale). A vector whose pairs share a level has no barrier chain and scores -1
(never the best).

The search is deterministic for a seed: differential evolution with ``seed``, ``workers=1`` (the
kernel already runs each candidate's points on every thread; worker processes would compete
with it and each would compile the kernel) and ``polish=False`` (the fraction is piecewise
constant in the design: a gradient polish only spends evaluations).

The winner must not depend on the step: :func:`choose_step_robust` takes the best distinct
candidates in order of fraction and keeps the first whose outcomes on the search's points change
on at most a share ``max_share`` of them when the step is halved (a basin made by chattering on a
barrier that one step resolves one way and the half step another is rejected).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..attractors.group import wrap_angles
from ..kernel import CAPTURED, run_batch
from .construction import Design

CONTROL_SPAN = 50.0
RATIO_SPAN = 30.0
RADIUS_SPAN = 10.0
EXIT_LOW, EXIT_HIGH = 1.5, 4.0
LQR_Q_LOW, LQR_Q_HIGH = 1e-2, 1e4


@dataclass
class Evaluator:
    """The captured fraction of a design on ``points`` (shape (N, n)) under ``problem`` (a
    :class:`hybridstab.problem.Problem` carrying the linear law, the normal and the actuator
    range); ``lqr_gains(q)`` gives the gains of the LQR law with Q = diag(q), R = 1, for designs
    that choose their linear law; ``history`` keeps every evaluation as (design, fraction)."""

    problem: object
    points: np.ndarray
    lqr_gains: Callable[[tuple[float, ...]], np.ndarray] | None = None
    history: list[tuple[Design, float]] = field(default_factory=list)

    def outcomes(self, design: Design | None) -> np.ndarray | None:
        """Every point's outcome under ``design`` (None: the linear law alone, everywhere), or
        None when the design has no barrier chain."""
        pb = self.problem
        if design is None:
            pb = dataclasses.replace(pb, levels=np.zeros(0), controls=np.zeros(0), enter_r2=math.inf,
                                     exit_r2=math.inf)
        else:
            chain = design.chain()
            if chain is None:
                return None
            levels, controls = chain
            pb = dataclasses.replace(pb, levels=np.asarray(levels), controls=np.asarray(controls),
                                     enter_r2=float(design.enter_r2), exit_r2=float(design.exit_r2))
            if design.lqr_q is not None:
                pb = dataclasses.replace(pb, gains=np.ascontiguousarray(self.lqr_gains(design.lqr_q), dtype=np.float64))
        return np.asarray(run_batch(pb, self.points).outcome)

    def __call__(self, design: Design) -> float:
        outcome = self.outcomes(design)
        fraction = -1.0 if outcome is None else float(np.mean(outcome == CAPTURED))
        self.history.append((design, fraction))
        return fraction


def farthest_r2(problem, points: np.ndarray) -> float:
    """The largest |x - target|^2 over ``points`` (shape (N, n)) as the kernel measures it for
    ``problem`` (angle coordinates wrapped into [-pi, pi) when ``problem.wrap``): an enter radius
    beyond it puts every point in the linear patch from the start."""
    d = np.asarray(points, dtype=np.float64) - np.asarray(problem.target, dtype=np.float64)
    if problem.wrap:
        d = wrap_angles(d, np.asarray(problem.angle_mask, dtype=bool))
    return float(np.max(np.sum(d * d, axis=1)))


@dataclass(frozen=True)
class Space:
    """The box the search moves in (module docstring), for K pairs; ``region_r2`` is the
    search points' :func:`farthest_r2`; ``lqr_states`` is the number of LQR weights searched
    (the plant's states), 0 to keep the config's linear law."""

    pairs: int
    u_max: float
    ratio_low: float
    ratio_high: float
    enter_r2: float
    region_r2: float
    lqr_states: int = 0

    def bounds(self) -> list[tuple[float, float]]:
        k = self.pairs
        logc = (math.log(self.u_max / CONTROL_SPAN), math.log(self.u_max))
        loge = (math.log(self.enter_r2 / RADIUS_SPAN), math.log(max(self.enter_r2 * RADIUS_SPAN, self.region_r2)))
        logq = (math.log(LQR_Q_LOW), math.log(LQR_Q_HIGH))
        return ([logc] * k + [(self.ratio_low, self.ratio_high)] * k + [loge, (EXIT_LOW, EXIT_HIGH)]
                + [logq] * self.lqr_states)

    def design(self, v: np.ndarray) -> Design:
        k = self.pairs
        enter = math.exp(v[2 * k])
        controls = tuple(min(self.u_max, math.exp(x)) for x in v[:k])
        lqr_q = tuple(math.exp(x) for x in v[2 * k + 2:]) if self.lqr_states else None
        return Design(controls=controls, ratios=tuple(float(r) for r in v[k:2 * k]), enter_r2=enter,
                      exit_r2=enter * float(v[2 * k + 1]), lqr_q=lqr_q)

    def vector(self, d: Design) -> np.ndarray:
        lo, hi = np.array(self.bounds()).T
        logq = [math.log(q) for q in d.lqr_q] if self.lqr_states else []
        v = np.array([*(math.log(c) for c in d.controls), *d.ratios, math.log(d.enter_r2), d.exit_r2 / d.enter_r2,
                      *logq])
        return np.clip(v, lo, hi)


def search_designs(evaluate: Evaluator, space: Space, first: Design, budget: int, seed: int,
                   progress: Callable[[int, float], None] | None = None) -> None:
    """Differential evolution for about ``budget`` evaluations (the first design among the initial
    population); every candidate and its fraction go to ``evaluate.history``."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    bounds = space.bounds()
    dim = len(bounds)
    size = max(5, min(10 * dim, budget // 4))
    lo, hi = np.array(bounds).T
    init = qmc.scale(qmc.LatinHypercube(d=dim, seed=seed).random(size), lo, hi)
    init[0] = space.vector(first)
    maxiter = max(0, budget // size - 1)

    def objective(v):
        fraction = evaluate(space.design(v))
        if progress is not None:
            progress(len(evaluate.history), max(f for _, f in evaluate.history))
        return -fraction

    differential_evolution(objective, bounds, init=init, maxiter=maxiter, seed=seed, workers=1, polish=False,
                           tol=0.0, updating="immediate")


@dataclass(frozen=True)
class StepCheck:
    """One candidate checked at half the step: its ``rank`` among the distinct candidates (0: the
    best at dt), its fraction at dt, and ``changed`` of the ``n`` points whose outcome differs at
    dt/2."""

    rank: int
    design: Design
    fraction: float
    changed: int
    n: int

    def passes(self, max_share: float) -> bool:
        return self.changed <= max_share * self.n

    def as_dict(self, max_share: float, kept: bool) -> dict:
        share = self.changed / self.n
        if kept:
            verdict = "kept" if self.passes(max_share) else "kept: no checked candidate passes; fewest changed"
        else:
            verdict = ("rejected: a better candidate passes" if self.passes(max_share)
                       else f"rejected: {self.changed} of {self.n} outcomes change at dt/2 (over {max_share:.0%})")
        return {"rank": self.rank, "fraction": self.fraction, "changed": self.changed, "n": self.n, "share": share,
                "passed": self.passes(max_share), "verdict": verdict}


def ranked_distinct(history: Sequence[tuple[Design, float]], top: int) -> list[tuple[Design, float]]:
    """The ``top`` best distinct feasible designs of ``history`` by fraction (the first evaluated
    first among equal fractions)."""
    seen, ranked = set(), []
    for design, fraction in sorted(history, key=lambda item: -item[1]):
        if fraction < 0 or design in seen:
            continue
        seen.add(design)
        ranked.append((design, fraction))
        if len(ranked) == top:
            break
    return ranked


def choose_step_robust(ranked: Sequence[tuple[Design, float]], changed: Callable[[Design], tuple[int, int]],
                       max_share: float) -> tuple[StepCheck, list[StepCheck]]:
    """The winner among ``ranked`` (best first) and every check made: candidates are checked in
    order with ``changed(design)`` = (points whose outcome differs at dt/2, points), and the first
    whose changed share is at most ``max_share`` wins; when none does, the one with the fewest
    changed (the better ranked among equals)."""
    checks = []
    for rank, (design, fraction) in enumerate(ranked):
        k, n = changed(design)
        checks.append(StepCheck(rank=rank, design=design, fraction=fraction, changed=int(k), n=int(n)))
        if checks[-1].passes(max_share):
            return checks[-1], checks
    return min(checks, key=lambda c: (c.changed, c.rank)), checks
