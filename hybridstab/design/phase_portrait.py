"""One symmetric barrier pair of the §II normal form in the units of its config, and the records of
its phase portrait (computed by :mod:`hybridstab.workflows.normal_form_study`, drawn by
:mod:`hybridstab.plots.phase`).

System (eq. (1)) ``x_i' = lambda_i (x_i - c_mode)`` on the plant ``normal_form`` (state (x1, x2),
target the origin), one barrier pair on ``h = normal . x = k (x2 - x1)`` with levels ``+-l`` and
controls ``-+c``: in the plane the barriers are the lines L+ : x2 - x1 = +e and L- : x2 - x1 = -e
(e = |l / k|). The patch entered at L+ holds -c (its equilibrium (-c, -c)), the one entered at L-
holds +c (equilibrium (c, c)); this is the convention of :mod:`hybridstab.design.barrier_cycle`
(modes "high" and "low"), which works in units e = 1, lambda2 = 1: lengths here are e times
its lengths, times are its times divided by lambda2, ``b = c/e`` and ``lam = lambda1/lambda2``.

Closed forms here: the flow x_i(t) = c + e^{lambda_i t}(x_i(0) - c) of one patch
(:meth:`NormalFormPair.flow`), the half map in these units, and the trapping region R of
Corollary 2.1 (:func:`trapping_region`), bounded by W+ (the -c trajectory from (0, e) to L-), the
segment s- of L- from its end to (0, -e), W- (the +c trajectory from (0, -e) to L+) and the
segment s+ of L+ back to (0, e). R is reported as trapping when the half map sends s+ into itself
(checked on samples). Invariance is a statement about hybrid states: a start in the flow tube of s+
in the -c patch (or of s- in the +c patch) stays in R, but R also contains points whose *other*
patch carries them across W+ or W- before their first switch (e.g. (2.65, 2.35) in the +c patch
for c/e = 7): :class:`RegionCheck` records both readings.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .barrier_cycle import half_map

__all__ = ["NormalFormPair", "PhasePortrait", "RegionCheck", "ReturnMapStudy", "TrappingRegion",
           "point_to_region_distance", "points_in_polygon", "trapping_region", "tube_point"]


# --------------------------------------------------------------------------------------------
# the pair in normal-form units
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class NormalFormPair:
    """One symmetric barrier pair of the ``normal_form`` plant (see module docstring).

    ``upper_patch`` / ``lower_patch``: patch index entered at L+ (control -c) / at L- (control +c).
    """

    name: str
    lambda1: float
    lambda2: float
    e: float
    c: float
    k: float
    upper_patch: int
    lower_patch: int

    @property
    def lam(self) -> float:
        return self.lambda1 / self.lambda2

    @property
    def c_over_e(self) -> float:
        return self.c / self.e

    def on_upper(self, u: float) -> np.ndarray:
        """The point of L+ with x1 = e u."""
        return np.array([self.e * u, self.e * (u + 1.0)])

    def on_lower(self, w: float) -> np.ndarray:
        """The point of L- with x1 = e w."""
        return np.array([self.e * w, self.e * (w - 1.0)])

    def flow(self, x0, c_mode: float, t) -> np.ndarray:
        """Closed-form flow of eq. (1): x_i(t) = c + e^{lambda_i t} (x_i(0) - c); t scalar or 1-D."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        lam = np.array([self.lambda1, self.lambda2])
        return c_mode + np.exp(lam * t) * (np.asarray(x0, dtype=np.float64) - c_mode)

    def half_map(self, u: float) -> float:
        """The closed-form half map (:func:`hybridstab.design.half_map`) of this pair at ``u`` (units of e)."""
        return half_map(float(u), self.c_over_e, self.lam)



# --------------------------------------------------------------------------------------------
# trapping region
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class TrappingRegion:
    """R of Corollary 2.1 (see module docstring); ``polygon`` (N, 2) closed counter-clockwise or not.

    ``a1``: W+ reaches L- at (a1, a1 - e); R exists when a1 > 0. ``trapping``: the half map sends
    s+ = {e (u, u + 1): -a1/e <= u <= 0} into itself (checked on samples with the library's map).
    """

    polygon: np.ndarray
    w_plus: np.ndarray
    w_minus: np.ndarray
    a1: float
    exists: bool
    trapping: bool


def _flight_to(pair: NormalFormPair, x0, c_mode: float, h_end: float, t_cap: float = 200.0):
    """Time for the closed-form flow from x0 to reach x2 - x1 = h_end (None if it never does)."""
    def g(t):
        p = pair.flow(x0, c_mode, t)
        return float(p[1] - p[0] - h_end)

    g0 = g(0.0)
    t = 1e-3 / pair.lambda2
    while t < t_cap / pair.lambda2:
        gt = g(t)
        if not math.isfinite(gt):
            return None
        if gt * g0 < 0:
            return brentq(g, 0.0, t, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        t *= 1.5
    return None


def trapping_region(pair: NormalFormPair, n: int = 300) -> TrappingRegion:
    """R of Corollary 2.1 from the closed-form flows (see ``TrappingRegion``)."""
    e, c = pair.e, pair.c
    t_plus = _flight_to(pair, [0.0, e], -c, -e)
    t_minus = _flight_to(pair, [0.0, -e], c, e)
    if t_plus is None or t_minus is None:
        empty = np.zeros((0, 2))
        return TrappingRegion(empty, empty, empty, math.nan, False, False)
    w_plus = pair.flow([0.0, e], -c, np.linspace(0.0, t_plus, n))
    w_minus = pair.flow([0.0, -e], c, np.linspace(0.0, t_minus, n))
    a1 = float(w_plus[-1, 0])
    exists = a1 > 0 and w_minus[-1, 0] < 0
    polygon = np.vstack([w_plus, [[0.0, -e]], w_minus, [[0.0, e]]])
    trapping = False
    if exists:
        us = np.linspace(-a1 / e, 0.0, 65)
        hs = np.array([pair.half_map(u) for u in us])
        trapping = bool(np.all(np.isfinite(hs)) and hs.min() >= -a1 / e - 1e-9 and hs.max() <= 1e-9)
    return TrappingRegion(polygon=polygon, w_plus=w_plus, w_minus=w_minus, a1=a1, exists=bool(exists),
                          trapping=trapping)


def points_in_polygon(points, polygon) -> np.ndarray:
    """Which of the (N, 2) ``points`` lie inside the polygon (its vertices (M, 2), closed implicitly).

    The even-odd crossing test (a horizontal ray from each point to +x, counted against every edge);
    a point exactly on an edge may count as either side.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    poly = np.asarray(polygon, dtype=np.float64)
    x, y = pts[:, 0], pts[:, 1]
    inside = np.zeros(len(pts), dtype=bool)
    for (xa, ya), (xb, yb) in zip(poly, np.roll(poly, -1, axis=0)):
        straddles = (ya > y) != (yb > y)
        if not straddles.any():
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = xa + (y - ya) * (xb - xa) / (yb - ya)
        inside ^= straddles & (x < x_cross)
    return inside


def point_to_region_distance(points, polygon) -> np.ndarray:
    """Euclidean distance of each point to the closed polygon (0 inside)."""
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    poly = np.asarray(polygon, dtype=np.float64)
    inside = points_in_polygon(pts, poly)
    a = poly
    b = np.roll(poly, -1, axis=0)
    out = np.zeros(len(pts))
    todo = np.flatnonzero(~inside)
    ab = b - a
    ab2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    for start in range(0, todo.size, 512):
        sel = todo[start:start + 512]
        p = pts[sel][:, None, :]
        s = np.clip(np.sum((p - a) * ab, axis=2) / ab2, 0.0, 1.0)
        q = a + s[..., None] * ab
        out[sel] = np.sqrt(np.min(np.sum((p - q) ** 2, axis=2), axis=1))
    return out


def tube_point(pair: NormalFormPair, side: str, u: float, frac: float) -> np.ndarray:
    """A point of a flow tube: from the point of s+ with x1 = e u (``side='upper'``, patch -c) or of
    s- with x1 = -e u (``side='lower'``, patch +c), flown for ``frac`` of its passage time."""
    if side == "upper":
        x0, cm, h_end = pair.on_upper(u), -pair.c, -pair.e
    else:
        x0, cm, h_end = -pair.on_upper(u), pair.c, pair.e
    t_pass = _flight_to(pair, x0, cm, h_end)
    if t_pass is None:
        raise ValueError(f"the point u = {u} of the {side} line never reaches the other line")
    return pair.flow(x0, cm, float(frac) * t_pass)



# --------------------------------------------------------------------------------------------
# records of the simulated study and of everything the figure shows
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ReturnMapStudy:
    """Simulated return map on L+ (u in units of e) against the design library.

    ``u_grid``, ``P_sim``: samples of P over the segment; ``P_lib``: H o H from ``design.half_map``;
    ``half_sim`` / ``half_lib``: the half maps; ``sign_changes`` of P - u on the grid; ``slope_range``
    (min, max) of the finite-difference slope of P_sim on the grid; ``starts`` / ``limits`` /
    ``iterations``: iterates of the simulated P; ``fixed_point`` (root of P_sim - u), ``multiplier``
    (central difference), ``period`` (return time at the fixed point), all from simulation.
    """

    u_grid: np.ndarray
    P_sim: np.ndarray
    P_lib: np.ndarray
    half_sim: np.ndarray
    half_lib: np.ndarray
    sign_changes: int
    slope_range: tuple[float, float]
    starts: np.ndarray
    limits: np.ndarray
    iterations: np.ndarray
    fixed_point: float | None
    multiplier: float | None
    half_multiplier: float | None
    period: float | None



@dataclass(frozen=True)
class RegionCheck:
    """Forward invariance of R (Corollary 2.1) by simulation, in two readings.

    *Tubes*: starts in the flow tube of s+ (patch -c) or s- (patch +c), each in its tube's patch:
    the hybrid states the corollary is about. ``tube_worst_steps`` is the largest distance outside
    R divided by the largest RK4 step length of that run (<= 1: "within one step", the overshoot of
    a switch). *Any point*: uniform starts in R with the patch the config's ``initial_patch`` rule
    gives; ``any_leaving`` of them leave R by more than one step, at most by ``any_worst_distance``;
    ``any_all_bounded``: all of them still end "bounded" (on the cycle) at the horizon.
    """

    n_tube: int
    tube_worst_steps: float
    tube_starts_inside: bool
    n_any: int
    any_leaving: int
    any_worst_steps: float
    any_worst_distance: float
    any_all_bounded: bool
    horizon: float
    rule: str



@dataclass(frozen=True, eq=False)
class PhasePortrait:
    """Numbers and curves of the portrait (units of the config; ``cycle_u`` etc. in units of e)."""

    pair: NormalFormPair
    bound: float
    threshold: float
    cycle_exists: bool
    cycle_u: float | None            # library fixed point on L+ (x1 / e)
    cycle_period: float | None       # library period, config time units
    cycle_multiplier: float | None
    cycle_half_multiplier: float | None
    unstable_u: float | None         # the saddle partner: orbits entering L+ left of it escape
    cycle_curve: np.ndarray | None   # one period from the fixed point (fine-step run_trajectory)
    cycle_modes: np.ndarray | None
    study: ReturnMapStudy | None
    automaton_u: np.ndarray          # long-run L+ crossings of one continuous fixed-step run (u)
    region: TrappingRegion
    region_check: RegionCheck | None
    samples: list                    # Trajectory objects of the sample runs
    dt: float

    def summary(self) -> dict:
        """JSON-ready numbers (non-finite values become None)."""
        return _json_clean(self._summary())

    def _summary(self) -> dict:
        p, s = self.pair, self.study
        sim = None
        if s is not None:
            sim = {
                "fixed_point_u": s.fixed_point, "fixed_point": None if s.fixed_point is None else
                [float(v) for v in p.on_upper(s.fixed_point)],
                "period": s.period, "multiplier": s.multiplier, "half_multiplier": s.half_multiplier,
                "sign_changes_of_P_minus_u": s.sign_changes, "slope_range": list(s.slope_range),
                "iterate_starts_u": s.starts.tolist(), "iterate_limits_u": [None if not math.isfinite(v) else float(v)
                                                                          for v in s.limits],
                "iterations": s.iterations.tolist(),
                "max_half_map_error_vs_library": float(np.nanmax(np.abs(s.half_sim - s.half_lib)))
                if np.isfinite(s.half_sim).any() else None,
                "segment_u": [float(s.u_grid[0]), float(s.u_grid[-1])],
            }
        return {
            "name": p.name, "lambda1": p.lambda1, "lambda2": p.lambda2, "lambda": p.lam, "e": p.e, "c": p.c,
            "c_over_e": p.c_over_e, "table1_bound": self.bound, "threshold": self.threshold,
            "cycle_exists": self.cycle_exists,
            "library": None if not self.cycle_exists else {
                "fixed_point_u": self.cycle_u, "fixed_point": [float(v) for v in p.on_upper(self.cycle_u)],
                "period": self.cycle_period, "multiplier": self.cycle_multiplier,
                "half_multiplier": self.cycle_half_multiplier, "unstable_fixed_point_u": self.unstable_u},
            "simulation": sim,
            "automaton_cycle": None if (self.cycle_u is None or self.automaton_u.size == 0) else {
                "returns": int(self.automaton_u.size),
                "offset_min": float(self.automaton_u.min() - self.cycle_u),
                "offset_max": float(self.automaton_u.max() - self.cycle_u)},
            "trapping_region": {"exists": self.region.exists, "trapping": self.region.trapping,
                                "a1": None if not math.isfinite(self.region.a1) else self.region.a1,
                                "check": None if self.region_check is None else
                                dataclasses.asdict(self.region_check)},
            "dt": self.dt,
        }


def _json_clean(obj):
    if isinstance(obj, dict):
        return {k: _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj

