"""The normal form of paper §II with one symmetric barrier pair: the simulations and numbers of a
Fig. 1-like portrait (records and closed forms in :mod:`hybridstab.design.phase_portrait`, drawn by
:mod:`hybridstab.plots.phase`).

The system, its barriers L+ / L- and the units are those of :mod:`hybridstab.design.phase_portrait`
(eq. (1) on the plant ``normal_form``, one barrier pair at ``x2 - x1 = +-e``, controls ``-+c``).

What is computed (:func:`phase_portrait_data`):

* the design library's cycle (``barrier_cycle(lam, c/e)``): fixed point u* (the cycle enters the
  -c patch at e (u*, u* + 1) on L+), period, multiplier; Table I bound and saddle-node threshold;
* the same by **direct simulation** with :func:`hybridstab.kernel.run_trajectory` (the survey's
  fixed-step RK4 kernel and automaton): the passage maps theta+ (L+ -> L-, patch -c) and theta-
  (L- -> L+, patch +c), each from a point exactly on its line, with the crossing of the other line
  located inside the RK4 step by cubic Hermite interpolation (error O(dt^4)). Starting every
  passage on the line avoids the automaton's switching delay (a switch happens at the first step
  *past* a line, an O(dt) shift that a long continuous run accumulates into its cycle; that
  shift is measured separately as ``automaton_cycle_offset``). The return map is
  P = theta- o theta+ on L+, parametrized by u = x1 / e;
* uniqueness evidence: P on a grid over the segment s+ of L+ (sign changes of P(u) - u, range of
  the slope of P) and iterates of the simulated P from several starting points, all of which
  must converge to the same limit;
* the trapping region R of Corollary 2.1 from the closed-form flows
  (:func:`hybridstab.design.phase_portrait.trapping_region`) and its forward invariance by
  simulation (:func:`check_region`), in the two readings that module's docstring describes.

Below the threshold c/e < b_sn there is no bounded orbit through the barriers (every orbit of the
half map decreases until it escapes): the portrait is drawn without a cycle and says so.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from ..config import ConfigError, Experiment
from ..design import barrier_cycle, barrier_pair_normal_form, normal_form, saddle_node_threshold, table1_bound
from ..design.phase_portrait import (NormalFormPair, PhasePortrait, RegionCheck, ReturnMapStudy, TrappingRegion,
                                     points_in_polygon, point_to_region_distance, trapping_region, tube_point)
from ..kernel import engine, run_trajectory
from ..problem import Problem, build_problem, linearization, resolve_normal

__all__ = ["automaton_cycle", "check_region", "default_sample_points", "normal_form_pair", "phase_portrait_data",
           "simulated_passage", "simulated_return_map", "study_return_map"]


def normal_form_pair(exp: Experiment) -> NormalFormPair:
    """The pair of ``exp``, or a ConfigError saying why ``exp`` is not a §II normal-form portrait."""
    where = f"{exp.name}: the phase portrait needs"
    if exp.plant.model != "normal_form":
        raise ConfigError(f"{where} plant normal_form (paper §II, eq. (1)), got plant {exp.plant.model!r}.")
    bar = exp.controller.barriers
    if bar is None or len(bar.levels) != 2:
        n = 0 if bar is None else len(bar.levels)
        raise ConfigError(f"{where} exactly one barrier pair (controller.barriers with 2 levels and 2 controls), "
                          f"got {n} level(s).")
    if exp.controller.linear is not None:
        raise ConfigError(f"{where} the barrier pair alone (the hybrid system of §II); remove controller.linear.")
    if exp.target is not None and any(abs(v) > 0 for v in exp.target):
        raise ConfigError(f"{where} the target at the origin (the equilibrium of c = 0), got target {exp.target}.")
    plant = exp.plant_model
    params = plant.param_array(exp.plant.params)
    A, v = linearization(exp)
    nf = normal_form(A, v)
    if not np.allclose(nf.matrix, np.eye(2), rtol=0, atol=1e-12):
        raise ConfigError(f"{where} normal-form coordinates equal to the state (internal check failed).")
    if bar.normal == "auto":
        normal = resolve_normal(exp)
    else:
        normal = np.asarray(bar.normal, dtype=float)
    try:
        k, resid = nf.switching_scale(normal)
        pair = barrier_pair_normal_form(nf, normal, bar.levels, bar.controls)
    except ValueError as exc:
        raise ConfigError(f"{where} a valid barrier pair: {exc}.") from None
    if resid > 1e-6:
        raise ConfigError(f"{where} controller.barriers.normal parallel to (-1, 1) (h proportional to x2 - x1, "
                          f"lines parallel to the control line), got {list(normal)} (relative residual {resid:.2g}).")
    if not pair.symmetric:
        raise ConfigError(f"{where} a symmetric pair (levels +-l, controls -+c), got levels {bar.levels} and "
                          f"controls {bar.controls}.")
    if not pair.oriented:
        raise ConfigError(f"{where} each barrier to push back into the strip (the control entered at "
                          f"x2 - x1 = +e negative, at -e positive), got levels {bar.levels} with controls "
                          f"{bar.controls} on h = {k:g} (x2 - x1).")
    pos = [lv / k for lv in bar.levels]
    upper = int(np.argmax(pos))
    return NormalFormPair(name=exp.name, lambda1=float(params[0]), lambda2=float(params[1]), e=float(pair.e),
                          c=float(pair.c), k=float(k), upper_patch=upper, lower_patch=1 - upper)


def _section_problem(problem: Problem, pair: NormalFormPair) -> Problem:
    """The config's problem for passages: nearest-patch rule (a point on a line gets the patch of that
    line), no state bounds, a far escape radius."""
    far = 1e4 * max(pair.c, pair.e)
    return dataclasses.replace(problem, rule=engine.RULE_NEAREST, lower=np.full(2, -np.inf),
                               upper=np.full(2, np.inf), escape_r2=far * far)



# --------------------------------------------------------------------------------------------
# simulated passages and return map
# --------------------------------------------------------------------------------------------

def _hermite(p0, p1, v0, v1, dt, s):
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * dt * v0 + (-2 * s3 + 3 * s2) * p1
            + (s3 - s2) * dt * v1)


def simulated_passage(problem: Problem, pair: NormalFormPair, x_start, *, n_steps: int | None = None,
                      max_time: float | None = None):
    """Flow from ``x_start`` (on L+ or L-, in the patch of that line) until the automaton switches.

    Returns ``(point, time)`` of the crossing of the other line (cubic Hermite interpolation inside
    the RK4 step), or ``None`` if the trajectory escapes / does not switch within ``max_time``.
    ``problem`` should come from :func:`_section_problem`.
    """
    plant = problem.plant
    x_start = np.ascontiguousarray(x_start, dtype=np.float64)
    max_time = 200.0 / pair.lambda2 if max_time is None else max_time
    n = int(n_steps) if n_steps else max(16, int(math.ceil(2.0 / (pair.lambda2 * problem.dt))))
    while True:
        tr = run_trajectory(problem, x_start, n_steps=n)
        changed = np.flatnonzero(tr.mode != tr.mode[0])
        if changed.size:
            break
        if tr.outcome != engine.BOUNDED or n * problem.dt >= max_time:
            return None
        n *= 2
    j = int(changed[0])
    mode0 = int(tr.mode[0])
    # the line being crossed: leaving the upper-line patch means reaching L- (h_x = -e), and vice versa
    target_h = -pair.e if mode0 == pair.upper_patch else pair.e
    u = np.array([tr.u[j - 1]])
    p0, p1 = tr.x[j - 1], tr.x[j]
    v0, v1 = np.empty(2), np.empty(2)
    plant.rhs(0.0, np.ascontiguousarray(p0), u, problem.params, v0)
    plant.rhs(0.0, np.ascontiguousarray(p1), u, problem.params, v1)
    dt = problem.dt

    def g(s):
        p = _hermite(p0, p1, v0, v1, dt, s)
        return (p[1] - p[0]) - target_h

    g0, g1 = g(0.0), g(1.0)
    if g0 == 0.0:
        s = 0.0
    elif g0 * g1 > 0:  # cannot happen for a genuine crossing; fall back to the step end
        s = 1.0
    else:
        s = brentq(g, 0.0, 1.0, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return _hermite(p0, p1, v0, v1, dt, s), (j - 1 + s) * dt


def simulated_return_map(problem: Problem, pair: NormalFormPair, u: float):
    """``(P(u), half, T)``: the simulated return map on L+ (u = x1/e), the half map ``-x1/e`` at L-
    (comparable with ``design.half_map``) and the return time; NaNs when the orbit escapes."""
    first = simulated_passage(problem, pair, pair.on_upper(u))
    if first is None:
        return math.nan, math.nan, math.nan
    w = first[0][0] / pair.e
    second = simulated_passage(problem, pair, pair.on_lower(w))
    if second is None:
        return math.nan, -w, math.nan
    return second[0][0] / pair.e, -w, first[1] + second[1]



def study_return_map(problem: Problem, pair: NormalFormPair, u_lo: float, u_hi: float, *, n_grid: int = 25,
                     n_starts: int = 7, tol: float = 1e-11, max_iter: int = 4000,
                     fd_step: float = 1e-4) -> ReturnMapStudy:
    """Sample and iterate the simulated return map on ``[u_lo, u_hi]`` of L+ (see ``ReturnMapStudy``)."""
    sp = _section_problem(problem, pair)
    u_grid = np.linspace(u_lo, u_hi, n_grid)
    rows = [simulated_return_map(sp, pair, u) for u in u_grid]
    P_sim = np.array([r[0] for r in rows])
    half_sim = np.array([r[1] for r in rows])
    half_lib = np.array([pair.half_map(u) for u in u_grid])
    P_lib = np.array([pair.half_map(hv) if math.isfinite(hv) else -math.inf for hv in half_lib])
    G = P_sim - u_grid
    ok = np.isfinite(G)
    sgn = np.sign(G[ok])
    sign_changes = int(np.count_nonzero(sgn[1:] * sgn[:-1] < 0))
    slopes = np.diff(P_sim) / np.diff(u_grid)
    slopes = slopes[np.isfinite(slopes)]
    slope_range = (float(slopes.min()), float(slopes.max())) if slopes.size else (math.nan, math.nan)

    fixed = mult = half_mult = period = None
    idx = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(G[:-1]) * np.sign(G[1:]) <= 0))
    if idx.size:
        # the root nearest the stable side (larger u); P - u changes sign from + to - there
        i = int(idx[-1])
        f = lambda u: simulated_return_map(sp, pair, u)[0] - u  # noqa: E731
        fixed = float(brentq(f, u_grid[i], u_grid[i + 1], xtol=1e-13, rtol=1e-14))
        hi = simulated_return_map(sp, pair, fixed + fd_step)
        lo = simulated_return_map(sp, pair, fixed - fd_step)
        mult = (hi[0] - lo[0]) / (2 * fd_step)
        half_mult = (hi[1] - lo[1]) / (2 * fd_step)
        period = simulated_return_map(sp, pair, fixed)[2]

    starts = np.linspace(u_lo, u_hi, n_starts)
    limits = np.full(n_starts, np.nan)
    iters = np.zeros(n_starts, dtype=np.int64)
    for s_i, u in enumerate(starts):
        for it in range(1, max_iter + 1):
            nxt = simulated_return_map(sp, pair, u)[0]
            if not math.isfinite(nxt):
                u = math.nan
                break
            done = abs(nxt - u) <= tol
            u = nxt
            if done:
                break
        limits[s_i], iters[s_i] = u, it
    return ReturnMapStudy(u_grid=u_grid, P_sim=P_sim, P_lib=P_lib, half_sim=half_sim, half_lib=half_lib,
                          sign_changes=sign_changes, slope_range=slope_range, starts=starts, limits=limits,
                          iterations=iters, fixed_point=fixed, multiplier=mult, half_multiplier=half_mult,
                          period=period)


def automaton_cycle(problem: Problem, pair: NormalFormPair, x0=(0.0, 0.0), t_max: float | None = None):
    """Where the plain fixed-step automaton enters the -c patch on L+ (u = x1/e), in the long run.

    One continuous ``run_trajectory`` (a switch happens at the first step past a line, so each
    switch is late by a fraction of a step that varies from return to return); returns the
    interpolated crossings of L+ into the upper patch over the second half of the run (an array,
    empty when there are fewer than 4 returns). Their spread around the exact cycle's u* is the
    O(dt) jitter of the survey kernel's cycle.
    """
    sp = _section_problem(problem, pair)
    n = problem.n_steps if t_max is None else int(math.ceil(t_max / problem.dt))
    tr = run_trajectory(sp, np.asarray(x0, dtype=np.float64), n_steps=n)
    into_upper = np.flatnonzero((tr.mode[1:] == pair.upper_patch) & (tr.mode[:-1] != pair.upper_patch)) + 1
    if into_upper.size < 4:
        return np.zeros(0)
    j = into_upper[into_upper.size // 2:]
    h0 = tr.x[j - 1, 1] - tr.x[j - 1, 0] - pair.e
    h1 = tr.x[j, 1] - tr.x[j, 0] - pair.e
    s = np.where(h1 != h0, h0 / np.where(h1 != h0, h0 - h1, 1.0), 1.0)
    return (tr.x[j - 1, 0] + s * (tr.x[j, 0] - tr.x[j - 1, 0])) / pair.e



# --------------------------------------------------------------------------------------------
# forward invariance of the trapping region
# --------------------------------------------------------------------------------------------

def _excursion(tr, polygon) -> tuple[float, float]:
    step = float(np.max(np.linalg.norm(np.diff(tr.x, axis=0), axis=1))) if tr.steps > 0 else 0.0
    d = float(point_to_region_distance(tr.x, polygon).max())
    return d, (d / step if step > 0 else (0.0 if d == 0 else math.inf))


def check_region(problem: Problem, pair: NormalFormPair, region: TrappingRegion, *, n_tube: int = 40,
                 n_any: int = 120, n_steps: int | None = None, seed: int = 0) -> RegionCheck | None:
    """Simulated invariance of R (see ``RegionCheck``); None when R does not exist."""
    if not region.exists:
        return None
    rng = np.random.default_rng(seed)
    n_steps = problem.n_steps if n_steps is None else min(int(n_steps), problem.n_steps)
    base = dataclasses.replace(problem, n_steps=n_steps)
    polygon = region.polygon
    worst_tube, inside = 0.0, True
    for side, patch in (("upper", pair.upper_patch), ("lower", pair.lower_patch)):
        # the patch with the larger index is what rule "upper" picks in an overlap
        rule = engine.RULE_UPPER if patch > 1 - patch else engine.RULE_LOWER
        pr = dataclasses.replace(base, rule=rule)
        for _ in range(n_tube // 2):
            x = tube_point(pair, side, rng.uniform(-region.a1 / pair.e, 0.0), rng.uniform(0.0, 1.0))
            inside &= bool(point_to_region_distance(x, polygon)[0] <= 1e-9 * max(pair.c, pair.e))
            tr = run_trajectory(pr, x)
            worst_tube = max(worst_tube, _excursion(tr, polygon)[1])
    lo, hi = polygon.min(axis=0), polygon.max(axis=0)
    starts = []
    while len(starts) < n_any:
        q = rng.uniform(lo, hi, size=(4 * n_any, 2))
        starts.extend(q[points_in_polygon(q, polygon)][: n_any - len(starts)])
    leaving, worst_steps, worst_d, bounded = 0, 0.0, 0.0, True
    for x in starts:
        tr = run_trajectory(base, np.asarray(x))
        d, ratio = _excursion(tr, polygon)
        leaving += ratio > 1.0
        worst_steps, worst_d = max(worst_steps, ratio), max(worst_d, d)
        bounded &= tr.outcome == engine.BOUNDED
    return RegionCheck(n_tube=2 * (n_tube // 2), tube_worst_steps=worst_tube, tube_starts_inside=inside,
                       n_any=n_any, any_leaving=int(leaving), any_worst_steps=worst_steps,
                       any_worst_distance=worst_d, any_all_bounded=bool(bounded), horizon=n_steps * problem.dt,
                       rule={engine.RULE_NEAREST: "nearest", engine.RULE_LOWER: "lower",
                             engine.RULE_UPPER: "upper"}[int(problem.rule)])



# --------------------------------------------------------------------------------------------
# everything the figure shows
# --------------------------------------------------------------------------------------------

def default_sample_points(pair: NormalFormPair) -> list[np.ndarray]:
    """A handful of starts: the origin, points inside and outside the strip, one that escapes."""
    e, c = pair.e, pair.c
    return [np.array(p, dtype=float) for p in (
        (0.0, 0.0),
        (0.35 * e, -0.45 * e),
        (-0.45 * c, -0.45 * c + 2.5 * e),
        (0.55 * c, 0.55 * c - 2.0 * e),
        (-0.85 * c, -0.85 * c + 0.4 * e),
    )]


def phase_portrait_data(exp: Experiment, *, simulate: bool = True, sample_points=None,
                        sample_time: float | None = None) -> PhasePortrait:
    """Compute everything for :func:`phase_figure` (``simulate=False`` skips the return-map study)."""
    pair = normal_form_pair(exp)
    problem = build_problem(exp)
    lam, b = pair.lam, pair.c_over_e
    bound, threshold = table1_bound(lam), saddle_node_threshold(lam)
    cyc = barrier_cycle(lam, b, attraction=False)
    region = trapping_region(pair)
    curve = modes = study = None
    automaton_u = np.zeros(0)
    period = None
    if cyc.exists:
        period = cyc.period / pair.lambda2
        # draw one period with a fine step (the automaton switches at the first step past a line)
        fine_dt = min(problem.dt, period / 20000.0)
        fine = dataclasses.replace(_section_problem(problem, pair), dt=fine_dt)
        tr = run_trajectory(fine, pair.on_upper(cyc.fixed_point), n_steps=int(math.ceil(period / fine_dt)))
        curve, modes = tr.x, tr.mode
    if simulate:
        if region.exists:
            u_lo, u_hi = -region.a1 / pair.e, 0.0
        elif cyc.exists:
            u_lo, u_hi = cyc.unstable_fixed_point + 0.1 * (cyc.fixed_point - cyc.unstable_fixed_point), 0.0
        else:
            u_lo, u_hi = -0.9 * b, 0.0
        study = study_return_map(problem, pair, u_lo, u_hi)
        if cyc.exists:
            automaton_u = automaton_cycle(problem, pair)
    region_check = None
    if simulate and region.trapping:
        check_steps = int(math.ceil(8.0 * period / problem.dt)) if period else None
        region_check = check_region(problem, pair, region, n_steps=check_steps)
    pts = default_sample_points(pair) if sample_points is None else [np.asarray(p, float) for p in sample_points]
    horizon = sample_time if sample_time is not None else (2.5 * period if period else 2.0 / pair.lambda2)
    n_steps = min(problem.n_steps, int(math.ceil(horizon / problem.dt)))
    samples = [run_trajectory(problem, p, n_steps=n_steps) for p in pts]
    return PhasePortrait(pair=pair, bound=bound, threshold=threshold, cycle_exists=bool(cyc.exists),
                         cycle_u=cyc.fixed_point if cyc.exists else None, cycle_period=period,
                         cycle_multiplier=cyc.multiplier if cyc.exists else None,
                         cycle_half_multiplier=cyc.half_multiplier if cyc.exists else None,
                         unstable_u=cyc.unstable_fixed_point if cyc.exists else None,
                         cycle_curve=curve, cycle_modes=modes, study=study, automaton_u=automaton_u,
                         region=region, region_check=region_check, samples=samples, dt=problem.dt)
