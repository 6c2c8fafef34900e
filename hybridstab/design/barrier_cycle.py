"""The actual threshold of one symmetric barrier pair of the normal form (beyond the paper's Table I).

System (paper §II, eq. (1)), with ``lambda1 = lam > 1``, ``lambda2 = 1`` (time rescaling) and
``e = 1`` (``(x, c, e) -> (s x, s c, s e)`` is a conjugacy, so only ``b = c/e`` matters):

    x_i' = lambda_i (x_i - c_mode),   h = x2 - x1,
    mode "low":  c_mode = +b, active for h < 1;  at h = +1 switch to "high",
    mode "high": c_mode = -b, active for h > -1; at h = -1 switch to "low".

(On the diagonal ``x1 = x2 = s``, ``h' = (lam - 1)(c_mode - s)``: a positive control raises h.)
The symmetry ``x -> -x`` exchanges the modes.

Half-return map. Parametrize the section {h = +1, mode high} by ``u = x1`` (the point (u, u + 1))
and let ``a = u + b``. The closed-form flow ``x_i(t) = -b + e^{lambda_i t}(x_i(0) + b)`` gives
``h(t) = tau (a + 1) - tau^lam a`` with ``tau = e^t``:

* ``a <= 0``: ``h >= tau > 0`` for ever, the trajectory never reaches h = -1 and escapes;
* ``a > 0``: h is concave in tau with h(1) = 1, so it reaches -1 exactly once, at ``tau = e^s`` with
  ``a tau^(lam-1) = a + 1 + 1/tau``, i.e. explicitly in the flight time ``s > 0``:

      a(s) = (1 + e^-s) / (e^{(lam-1) s} - 1)          (strictly decreasing from +inf to 0).

The landing point is (u', u' - 1) with ``u' = -b + 1 + e^s (a + 1)``; mirrored by ``x -> -x`` it is the
point ``(-u', -u' + 1)`` of the section, so the half map is ``H(u) = -u' = b - 1 - e^s (a + 1)``, the
return map is ``P = H o H`` and the symmetric cycles are the fixed points of H, with multiplier
``P'(u*) = H'(u*)^2`` (Theorem 2.2: ``|P'| < 1``) and period ``2 s*``.

Threshold. ``G = H(u) - u = 2 b - 1 - Phi(s)`` with ``Phi(s) = a(s) + e^s (a(s) + 1)``, which does not
depend on b. Hence fixed points exist iff ``2 b - 1 >= min Phi``: the threshold is

    b_sn(lam) = (1 + min_s Phi(s)) / 2 ,

a saddle-node of H (``H' = 1`` there). Phi is unimodal (checked numerically for lam in [1.01, 1e4]):
the root with ``s < argmin`` is the stable fixed point (larger u), the other one ``u_a`` is unstable.
Below ``b_sn``, ``H(u) < u`` for every u, so every orbit of H decreases until ``a <= 0`` and escapes:
no bounded orbit touches the barriers. Also ``G < 2 (b - 1 - a)`` (as ``e^s > 1``), so ``b_sn > 1``.

"Bounded attracting cycle exists" (``BarrierCycle.exists``) means here: H has a fixed point with
``|H'(u*)| < 1``. That cycle attracts a starting point when the orbit of H enters an interval
``[u* - r, u* + r]`` on which ``|H'| < 1`` (checked on 17 samples; such an interval is mapped into
itself and contracted to u*) before it falls left of ``u_a`` (from where ``H(u) < u`` and the orbit
escapes), within ``max_iter`` half-returns. Two starting points are reported, giving two more thresholds:
the origin (either mode: by symmetry the same orbit), the natural start for a stabilization
strategy, and ``(0, e)`` entering the high mode, the point of the paper's Table I construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .table1 import table1_bound

# scipy.optimize is imported inside the functions that use it: importing it takes ~0.3 s, which
# importing hybridstab.design (as every survey run does, for its gains) should not pay.
_XTOL = 1e-15
_RTOL = 4 * np.finfo(float).eps


def _check_lam(lam: float) -> float:
    lam = float(lam)
    if not (lam > 1.0 and math.isfinite(lam)):
        raise ValueError(f"need lambda = lambda1/lambda2 > 1 (finite), got {lam!r}")
    return lam


def a_of_s(s: float, lam: float) -> float:
    """``a(s) = (1 + e^-s) / (e^{(lam-1)s} - 1)``: the ``a = u + b`` whose high-mode flight lasts ``s``."""
    x = (lam - 1.0) * s
    return (1.0 + math.exp(-s)) * math.exp(-x) / (-math.expm1(-x))


def _da_ds(s: float, lam: float) -> float:
    """Derivative of ``a_of_s`` in ``s`` (negative)."""
    x = (lam - 1.0) * s
    em = -math.expm1(-x)  # 1 - e^-x
    num = 1.0 + math.exp(-s)
    # a = num e^-x / em ;  d/ds: [-e^-s e^-x em - num (lam-1) e^-x em - num e^-x (lam-1) e^-x] / em^2
    ex = math.exp(-x)
    return (-math.exp(-s) * ex * em - num * (lam - 1.0) * ex * (em + ex)) / (em * em)


def phi_of_s(s: float, lam: float) -> float:
    """``Phi(s) = a + e^s (a + 1)``; fixed points of H solve ``Phi(s) = 2 b - 1`` (module docstring)."""
    a = a_of_s(s, lam)
    return a + math.exp(s) * (a + 1.0)


def flight_time(a: float, lam: float) -> float:
    """The flight time ``s`` with ``a_of_s(s) = a`` (``a > 0``).

    Bracket: with ``x = (lam - 1) s``, ``a(s) > a`` at ``x = log1p(1/a)`` and ``a(s) < a`` at
    ``x = log1p(2/a)`` (because ``1 < 1 + e^-s < 2``).
    """
    from scipy.optimize import brentq

    lo = math.log1p(1.0 / a) / (lam - 1.0)
    hi = math.log1p(2.0 / a) / (lam - 1.0)
    return brentq(lambda s: a_of_s(s, lam) - a, lo, hi, xtol=_XTOL * max(1.0, hi), rtol=_RTOL, maxiter=200)


def half_map(u: float, c_over_e: float, lam: float) -> float:
    """``H(u)`` of the module docstring (e = 1); ``-inf`` when the trajectory escapes (``u <= -b``)."""
    lam = _check_lam(lam)
    b = float(c_over_e)
    a = u + b
    if not a > 0:
        return -math.inf
    s = flight_time(a, lam)
    return b - 1.0 - math.exp(s) * (a + 1.0)


def _half_map_slope(s: float, lam: float) -> float:
    """``H'(u)`` at the point whose flight time is ``s``: ``-e^s (a + 1 + a') / a'``."""
    a = a_of_s(s, lam)
    da = _da_ds(s, lam)
    return -math.exp(s) * (a + 1.0 + da) / da


def _phi_minimum(lam: float) -> tuple[float, float]:
    """``(s_min, Phi(s_min))``: grid in ``x = (lam - 1) s`` over [1e-4, 100], then bounded Brent refine."""
    from scipy.optimize import minimize_scalar

    xs = np.logspace(-4.0, 2.0, 241)
    xs = xs[xs / (lam - 1.0) < 300.0]  # keep e^s finite
    vals = [phi_of_s(x / (lam - 1.0), lam) for x in xs]
    i = int(np.argmin(vals))
    if i in (0, len(xs) - 1):  # Phi -> +inf at both ends, so this would mean the grid is too narrow
        raise RuntimeError(f"min of Phi not bracketed by the grid for lambda = {lam!r}")
    lo = math.log(xs[max(i - 1, 0)])
    hi = math.log(xs[min(i + 1, len(xs) - 1)])
    res = minimize_scalar(lambda t: phi_of_s(math.exp(t) / (lam - 1.0), lam), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-12})
    s = math.exp(res.x) / (lam - 1.0)
    return s, phi_of_s(s, lam)


def saddle_node_threshold(lam: float) -> float:
    """``b_sn(lam) = (1 + min Phi) / 2``: the least c/e with a fixed point of H (module docstring)."""
    lam = _check_lam(lam)
    return 0.5 * (1.0 + _phi_minimum(lam)[1])


@dataclass(frozen=True)
class BarrierCycle:
    """The symmetric barrier cycle of one pair at ``c_over_e`` (units: lengths in e, time in 1/lambda2).

    ``exists``: H has a fixed point with ``|H'| < 1`` (see module docstring). When it does:
    ``fixed_point`` is u*, i.e. the cycle switches to the high mode at ``(u*, u* + 1)`` and to the low
    mode at ``(-u*, -u* - 1)``; ``half_multiplier = H'(u*)``; ``multiplier = P'(u*) = H'(u*)^2``;
    ``period`` = 2 x flight time; ``unstable_fixed_point`` = u_a, the saddle partner (orbits left of
    it escape); ``attracts_origin`` / ``attracts_edge_point``: whether the trajectory from the origin /
    from (0, e) entering the high mode converges to the cycle. Otherwise those fields are None/False.
    """

    lam: float
    c_over_e: float
    exists: bool
    fixed_point: float | None = None
    half_multiplier: float | None = None
    multiplier: float | None = None
    period: float | None = None
    unstable_fixed_point: float | None = None
    attracts_origin: bool = False
    attracts_edge_point: bool = False


def origin_first_switch(c_over_e: float, lam: float) -> float:
    """``u0``: from the origin in the low mode, the trajectory reaches h = +1 at ``(u0, u0 + 1)``.

    ``x_i = b (1 - e^{lambda_i t})``, so ``h = b e^t (e^{(lam-1)t} - 1) = 1`` (increasing in t) and
    ``u0 = b - 1 - b e^t``. Bracket: ``h >= b expm1((lam-1) t)``.
    """
    from scipy.optimize import brentq

    b = float(c_over_e)
    hi = math.log1p(1.0 / b) / (lam - 1.0)
    t = brentq(lambda t: b * math.exp(t) * math.expm1((lam - 1.0) * t) - 1.0, 0.0, hi, xtol=_XTOL, rtol=_RTOL)
    return b - 1.0 - b * math.exp(t)


def _attracting_radius(u_star: float, u_a: float, b: float, lam: float) -> float:
    """A radius ``r`` with ``|H'| < 1`` on 17 samples of ``[u* - r, u* + r]`` (so that interval is trapped)."""
    r = 0.5 * (u_star - u_a)
    for _ in range(60):
        ok = True
        for u in np.linspace(u_star - r, u_star + r, 17):
            if not abs(_half_map_slope(flight_time(u + b, lam), lam)) < 1.0:
                ok = False
                break
        if ok:
            return r
        r *= 0.5
    return 0.0


def _attracted(u: float, u_star: float, u_a: float, radius: float, b: float, lam: float, max_iter: int) -> bool:
    """Whether the H-orbit of ``u`` enters ``|u - u*| <= radius`` before falling left of ``u_a``."""
    for _ in range(max_iter):
        if abs(u - u_star) <= radius:
            return True
        if not u > u_a:
            return False
        u = half_map(u, b, lam)
    return False


def barrier_cycle(lam: float, c_over_e: float, *, attraction: bool = True, max_iter: int = 20000) -> BarrierCycle:
    """Fixed point, multiplier and period of the symmetric barrier cycle at ``c_over_e`` (``BarrierCycle``).

    With ``attraction=False`` the (slower) attraction tests of the origin and of (0, e) are skipped.
    """
    from scipy.optimize import brentq

    lam = _check_lam(lam)
    b = float(c_over_e)
    if not (b > 0 and math.isfinite(b)):
        raise ValueError(f"c/e must be positive and finite, got {c_over_e!r}")
    s_min, phi_min = _phi_minimum(lam)
    target = 2.0 * b - 1.0
    if not target > phi_min:
        return BarrierCycle(lam=lam, c_over_e=b, exists=False)
    # stable root: s < s_min, bracket lower end where a(s) >= 2b (so Phi > 2b - 1)
    s_small = min(math.log1p(1.0 / (2.0 * b)) / (lam - 1.0), s_min)
    s_star = brentq(lambda s: phi_of_s(s, lam) - target, s_small, s_min, xtol=_XTOL, rtol=_RTOL)
    # unstable root: s > s_min, Phi(s) > e^s >= 2b at s = log(2b)
    s_big = max(math.log(2.0 * b), s_min)
    s_a = brentq(lambda s: phi_of_s(s, lam) - target, s_min, s_big, xtol=_XTOL, rtol=_RTOL)
    u_star = a_of_s(s_star, lam) - b
    u_a = a_of_s(s_a, lam) - b
    slope = _half_map_slope(s_star, lam)
    exists = abs(slope) < 1.0
    origin = edge = False
    if exists and attraction:
        radius = _attracting_radius(u_star, u_a, b, lam)
        origin = _attracted(origin_first_switch(b, lam), u_star, u_a, radius, b, lam, max_iter)
        edge = _attracted(0.0, u_star, u_a, radius, b, lam, max_iter)
    return BarrierCycle(lam=lam, c_over_e=b, exists=bool(exists), fixed_point=u_star, half_multiplier=slope,
                        multiplier=slope * slope, period=2.0 * s_star, unstable_fixed_point=u_a,
                        attracts_origin=bool(origin), attracts_edge_point=bool(edge))


def _attraction_threshold(lam: float, b_lo: float, b_hi: float, which: str, rtol: float) -> float | None:
    """Bisection on c/e for the least value whose cycle attracts ``which`` ('origin' or 'edge')."""
    key = "attracts_origin" if which == "origin" else "attracts_edge_point"
    for _ in range(8):  # find an upper end that attracts (doubling)
        if getattr(barrier_cycle(lam, b_hi), key):
            break
        b_lo, b_hi = b_hi, 2.0 * b_hi
    else:
        return None
    while b_hi - b_lo > rtol * b_hi:
        mid = 0.5 * (b_lo + b_hi)
        if getattr(barrier_cycle(lam, mid), key):
            b_hi = mid
        else:
            b_lo = mid
    return b_hi


@dataclass(frozen=True)
class CycleThreshold:
    """Table I bound vs the actual thresholds for one ratio ``lam`` (see ``cycle_threshold``).

    ``bound``: Table I (Theorem 2.1); ``threshold``: least c/e with a bounded attracting cycle
    (saddle-node ``b_sn``); ``threshold_origin`` / ``threshold_edge_point``: least c/e whose cycle
    attracts the origin / the point (0, e) (bisection, relative tolerance ``rtol``; None if not
    computed or not found below 256 x bound); ``cycle``: the ``BarrierCycle`` at the requested c/e
    (default: at the bound).
    """

    lam: float
    bound: float
    threshold: float
    threshold_origin: float | None
    threshold_edge_point: float | None
    cycle: BarrierCycle

    @property
    def c_over_e(self) -> float:
        return self.cycle.c_over_e

    @property
    def multiplier(self) -> float | None:
        return self.cycle.multiplier

    @property
    def period(self) -> float | None:
        return self.cycle.period


def cycle_threshold(lam: float, c_over_e: float | None = None, *, attraction: bool = True,
                    rtol: float = 1e-6) -> CycleThreshold:
    """Bound, thresholds and the cycle at ``c_over_e`` (default the Table I bound) for ratio ``lam``.

    ``threshold`` is exact up to the 1-D minimization (``b_sn = (1 + min Phi)/2``); the attraction
    thresholds are bisections between ``b_sn`` and the bound (doubling above if needed), skipped
    with ``attraction=False``. Monotonicity of attraction in c/e is assumed by the bisection.
    """
    lam = _check_lam(lam)
    bound = table1_bound(lam)
    b_sn = saddle_node_threshold(lam)
    at = bound if c_over_e is None else float(c_over_e)
    cyc = barrier_cycle(lam, at, attraction=attraction)
    t_origin = t_edge = None
    if attraction:
        t_origin = _attraction_threshold(lam, b_sn, max(bound, b_sn * (1 + 1e-9)), "origin", rtol)
        t_edge = _attraction_threshold(lam, b_sn, max(bound, b_sn * (1 + 1e-9)), "edge", rtol)
    return CycleThreshold(lam=lam, bound=bound, threshold=b_sn, threshold_origin=t_origin,
                          threshold_edge_point=t_edge, cycle=cyc)
