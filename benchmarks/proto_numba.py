"""Part 3 prototypes ("beyond scalar C"): numba variants of hybridstab's kernel, in benchmarks/ only.

All variants implement the noise-free automaton of hybridstab/kernel/engine.py (copied below: mode
from the state at the start of each step, control held over the step, initial patch by
select_patch, classify / capture (r2 rule or hold_steps rule) exactly as ``integrate``) for the double pendulum
(hybridstab/plants/double_pendulum.py, same expression order). They differ in how the RK4 step
is evaluated:

``direct``   engine.integrate's array code, but the plant's rhs is called directly (numba can
             inline it) instead of through a first-class function value: measures the cost of
             the indirection. Bitwise equal to the kernel.
``libm``     trajectories in blocks ("lanes") of B per inner loop, scalar locals, masks for
             exited lanes; libm sin/cos (4 per stage): bitwise equal to the kernel as it was when
             these prototypes were written (libm sin/cos in the plant's rhs); the kernel now uses
             ``poly``'s sin/cos, so this variant differs from it by rounding.
``rot``      (a) fewer transcendental calls: sin/cos of q1, q2 by libm once per step (stage 1);
             stages 2-4 rotate them by the stage increment d = q_stage - q (exact subtraction):
             sin(q + d) = s cos d + c sin d, with sin d, cos d by the polynomial of ``poly``
             (for a stage's small d only fdlibm's kernels). 2 sincos calls per step instead of 8.
``poly``     (c) branch-free polynomial sin/cos (Cody-Waite reduction by pi/2 in 3 parts, fdlibm's
             degree-13 / 14 kernels, quadrant by selects) so LLVM can vectorize the loop over the
             B lanes (AVX2 / AVX-512 on this machine). Error bound: see ``poly_error``.
``rotpoly``  ``poly`` at stage 1 and the rotation of ``rot`` at stages 2-4 (all vectorizable).

``poly`` became the plant's ``sincos`` (both kernels). Results of ``libm`` / ``rot`` / ``rotpoly``
(and of ``poly`` if its sin/cos is not bitwise the plant's) differ from the kernel's by rounding (a few ulp per
sin/cos), which the chaotic hybrid dynamics amplifies over 10,000 steps; run.py compares their
final modes with the kernel's and explains each difference by the sensitivity of that point.
The numba cache of this module lives in benchmarks/__pycache__ and is keyed on this file only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from hybridstab.plants.double_pendulum import double_pendulum_rhs as _lazy_rhs

double_pendulum_rhs = _lazy_rhs.get()      # the compiled dispatcher (the plant compiles its rhs lazily)

CAPTURED, BOUNDED, ESCAPED, DIVERGED = 0, 1, 2, 3
TWO_PI = 2.0 * math.pi
KINDS = {"libm": 0, "rot": 1, "poly": 2, "rotpoly": 3}

# ------------------------------------------------------------ automaton (copy of engine.py)


@njit(cache=True)
def wrap_angle(a):
    return a - TWO_PI * math.floor((a + math.pi) / TWO_PI)


@njit(cache=True)
def select_patch(h, levels, rule):
    k = levels.shape[0]
    j = 0
    while j < k and levels[j] < h:
        j += 1
    if j == 0:
        return 0
    if j == k:
        return k - 1
    if rule == 1:
        return j - 1
    if rule == 2:
        return j
    if h - levels[j - 1] <= levels[j] - h:
        return j - 1
    return j


@njit(cache=True)
def next_mode(mode, h, r2, levels, has_linear, enter_r2, exit_r2, rule):
    k = levels.shape[0]
    if k == 0:
        return mode, 0
    if mode == k:
        if r2 > exit_r2:
            return select_patch(h, levels, rule), 1
        return mode, 0
    if has_linear and r2 < enter_r2:
        return k, 1
    n = 0
    while mode < k - 1 and h > levels[mode + 1]:
        mode += 1
        n += 1
    while mode > 0 and h < levels[mode - 1]:
        mode -= 1
        n += 1
    return mode, n


@njit(cache=True)
def initial_mode(h, r2, levels, has_linear, enter_r2, rule):
    k = levels.shape[0]
    if has_linear and (k == 0 or r2 < enter_r2):
        return k
    if k == 0:
        return -1
    return select_patch(h, levels, rule)


# ----------------------------------------------------------------------- sin / cos variants

S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
PIO2_1 = 1.57079632673412561417e+00    # first 33 bits of pi/2 (fdlibm e_rem_pio2.c)
PIO2_2 = 6.07710050630396597660e-11    # next 33 bits
PIO2_2T = 2.02226624879595063154e-21   # pi/2 - (PIO2_1 + PIO2_2)
INV_PIO2 = 6.36619772367581382433e-01


@njit(cache=True, error_model="numpy")
def k_sin(x):
    """fdlibm __kernel_sin (y = 0): |x| <= pi/4, |error of the polynomial| <= 2^-58 relative."""
    z = x * x
    v = z * x
    r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))
    return x + v * (S1 + z * r)


@njit(cache=True, error_model="numpy")
def k_cos(x):
    """fdlibm __kernel_cos (y = 0): |x| <= pi/4, |error of the polynomial| <= 2^-58."""
    z = x * x
    r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + z * r)


@njit(cache=True, error_model="numpy")
def sincos_poly(x):
    """(sin x, cos x) without branches (vectorizable). Reduction x = k pi/2 + r in 3 parts (the
    products k * PIO2_1, k * PIO2_2 are exact for |k| < 2^20, i.e. |x| < 1.6e6); measured error
    against libm: see ``poly_error`` (run.py prints it)."""
    kf = math.floor(x * INV_PIO2 + 0.5)
    r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_2T
    s = k_sin(r)
    c = k_cos(r)
    n = np.int64(kf) & 3
    odd = (n & 1) == 1
    ss = c if odd else s
    cc = s if odd else c
    ss = -ss if (n & 2) != 0 else ss
    cc = -cc if ((n + 1) & 2) != 0 else cc
    return ss, cc


@njit(cache=True, error_model="numpy")
def rhs_sc(s1, c1, s2, c2, p1, p2, alpha, l1, l2, mu):
    """double_pendulum_rhs given sin / cos of q1, q2 (same expression order)."""
    sd = s1 * c2 - c1 * s2
    cd = c1 * c2 + s1 * s2
    den = mu - cd * cd
    pp1 = p1 * p1
    pp2 = p2 * p2
    num1 = s2 * cd - mu * s1 - (l2 * pp2 + l1 * pp1 * cd) * sd + alpha * (c2 * cd - mu * c1)
    num2 = mu * (s1 * cd - s2) + (mu * l1 * pp1 + l2 * pp2 * cd) * sd + alpha * mu * (c1 * cd - c2)
    return p1, p2, num1 / (l1 * den), num2 / (l2 * den)


# ---------------------------------------------------------------- RK4 over a block of lanes


@njit(cache=True, error_model="numpy")
def rk4_block_libm(X, U, act, l1, l2, mu, dt):
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for i in range(X.shape[1]):
        q1, q2, p1, p2, a = X[0, i], X[1, i], X[2, i], X[3, i], U[i]
        a1, b1, e1, f1 = rhs_sc(math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2), p1, p2, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a1, q2 + h2 * b1, p1 + h2 * e1, p2 + h2 * f1
        a2, b2, e2, f2 = rhs_sc(math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2), t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a2, q2 + h2 * b2, p1 + h2 * e2, p2 + h2 * f2
        a3, b3, e3, f3 = rhs_sc(math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2), t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + dt * a3, q2 + dt * b3, p1 + dt * e3, p2 + dt * f3
        a4, b4, e4, f4 = rhs_sc(math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2), t3, t4, a, l1, l2, mu)
        on = act[i] != 0
        X[0, i] = q1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4) if on else q1
        X[1, i] = q2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) if on else q2
        X[2, i] = p1 + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4) if on else p1
        X[3, i] = p2 + h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4) if on else p2


@njit(cache=True, error_model="numpy")
def rk4_block_poly(X, U, act, l1, l2, mu, dt):
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for i in range(X.shape[1]):
        q1, q2, p1, p2, a = X[0, i], X[1, i], X[2, i], X[3, i], U[i]
        s1, c1 = sincos_poly(q1)
        s2, c2 = sincos_poly(q2)
        a1, b1, e1, f1 = rhs_sc(s1, c1, s2, c2, p1, p2, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a1, q2 + h2 * b1, p1 + h2 * e1, p2 + h2 * f1
        s1, c1 = sincos_poly(t1)
        s2, c2 = sincos_poly(t2)
        a2, b2, e2, f2 = rhs_sc(s1, c1, s2, c2, t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a2, q2 + h2 * b2, p1 + h2 * e2, p2 + h2 * f2
        s1, c1 = sincos_poly(t1)
        s2, c2 = sincos_poly(t2)
        a3, b3, e3, f3 = rhs_sc(s1, c1, s2, c2, t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + dt * a3, q2 + dt * b3, p1 + dt * e3, p2 + dt * f3
        s1, c1 = sincos_poly(t1)
        s2, c2 = sincos_poly(t2)
        a4, b4, e4, f4 = rhs_sc(s1, c1, s2, c2, t3, t4, a, l1, l2, mu)
        on = act[i] != 0
        X[0, i] = q1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4) if on else q1
        X[1, i] = q2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) if on else q2
        X[2, i] = p1 + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4) if on else p1
        X[3, i] = p2 + h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4) if on else p2


@njit(cache=True, error_model="numpy")
def _rot(s, c, q, t):
    """sin, cos of t = q + d from s = sin q, c = cos q: d = t - q (exact when t and q are within a
    factor 2 of each other, Sterbenz), sin d and cos d by the branch-free polynomial (for the
    small d of a stage, |d| <= dt |p|, its reduction is the identity and only the fdlibm
    kernels run). No libm fallback for large d on purpose: LLVM speculates libm sin/cos out of
    such a branch (a first version did, and still called sincos 8 times per step)."""
    ds, dc = sincos_poly(t - q)
    return s * dc + c * ds, c * dc - s * ds


@njit(cache=True, error_model="numpy")
def rk4_block_rot(X, U, act, l1, l2, mu, dt):
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for i in range(X.shape[1]):
        q1, q2, p1, p2, a = X[0, i], X[1, i], X[2, i], X[3, i], U[i]
        s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
        a1, b1, e1, f1 = rhs_sc(s1, c1, s2, c2, p1, p2, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a1, q2 + h2 * b1, p1 + h2 * e1, p2 + h2 * f1
        u1, v1 = _rot(s1, c1, q1, t1)
        u2, v2 = _rot(s2, c2, q2, t2)
        a2, b2, e2, f2 = rhs_sc(u1, v1, u2, v2, t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a2, q2 + h2 * b2, p1 + h2 * e2, p2 + h2 * f2
        u1, v1 = _rot(s1, c1, q1, t1)
        u2, v2 = _rot(s2, c2, q2, t2)
        a3, b3, e3, f3 = rhs_sc(u1, v1, u2, v2, t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + dt * a3, q2 + dt * b3, p1 + dt * e3, p2 + dt * f3
        u1, v1 = _rot(s1, c1, q1, t1)
        u2, v2 = _rot(s2, c2, q2, t2)
        a4, b4, e4, f4 = rhs_sc(u1, v1, u2, v2, t3, t4, a, l1, l2, mu)
        on = act[i] != 0
        X[0, i] = q1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4) if on else q1
        X[1, i] = q2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) if on else q2
        X[2, i] = p1 + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4) if on else p1
        X[3, i] = p2 + h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4) if on else p2


@njit(cache=True, error_model="numpy")
def rk4_block_rotpoly(X, U, act, l1, l2, mu, dt):
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for i in range(X.shape[1]):
        q1, q2, p1, p2, a = X[0, i], X[1, i], X[2, i], X[3, i], U[i]
        s1, c1 = sincos_poly(q1)
        s2, c2 = sincos_poly(q2)
        a1, b1, e1, f1 = rhs_sc(s1, c1, s2, c2, p1, p2, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a1, q2 + h2 * b1, p1 + h2 * e1, p2 + h2 * f1
        u1, v1 = _rot(s1, c1, q1, t1)
        u2, v2 = _rot(s2, c2, q2, t2)
        a2, b2, e2, f2 = rhs_sc(u1, v1, u2, v2, t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + h2 * a2, q2 + h2 * b2, p1 + h2 * e2, p2 + h2 * f2
        u1, v1 = _rot(s1, c1, q1, t1)
        u2, v2 = _rot(s2, c2, q2, t2)
        a3, b3, e3, f3 = rhs_sc(u1, v1, u2, v2, t3, t4, a, l1, l2, mu)
        t1, t2, t3, t4 = q1 + dt * a3, q2 + dt * b3, p1 + dt * e3, p2 + dt * f3
        u1, v1 = _rot(s1, c1, q1, t1)
        u2, v2 = _rot(s2, c2, q2, t2)
        a4, b4, e4, f4 = rhs_sc(u1, v1, u2, v2, t3, t4, a, l1, l2, mu)
        on = act[i] != 0
        X[0, i] = q1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4) if on else q1
        X[1, i] = q2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) if on else q2
        X[2, i] = p1 + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4) if on else p1
        X[3, i] = p2 + h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4) if on else p2


# ----------------------------------------------------------------------------- the drivers


@njit(cache=True)
def _classify(X, i, target, escape_r2, lower, upper):
    r2 = 0.0
    for j in range(X.shape[0]):
        v = X[j, i]
        if not math.isfinite(v):
            return DIVERGED
        if v < lower[j] or v > upper[j]:
            return ESCAPED
        r2 += (v - target[j]) ** 2
    if r2 > escape_r2:
        return ESCAPED
    return -1


@njit(cache=True, parallel=True)
def sweep_lanes(x0, params, target, wrap_mask, angle_mask, wrap, normal, levels, controls, rule,
                gains, feature_kind, has_linear, enter_r2, exit_r2, dt, n_steps, capture_r2,
                escape_r2, lower, upper, hold_steps, kind, lanes, outcome, t_capture, final_state, final_mode,
                switches, steps):
    """engine.sweep's contract, trajectories in blocks of ``lanes`` (a block ends when all its
    lanes have exited or reached the horizon; exited lanes are masked, not refilled)."""
    n_points, n = x0.shape
    k = levels.shape[0]
    l1 = params[0]
    l2 = params[1]
    mu = 1.0 + params[2] / params[3]
    n_blocks = (n_points + lanes - 1) // lanes
    for b in prange(n_blocks):
        i0 = b * lanes
        m = min(lanes, n_points - i0)
        X = np.empty((n, lanes))
        U = np.zeros(lanes)
        act = np.zeros(lanes, dtype=np.uint8)
        mode = np.zeros(lanes, dtype=np.int64)
        sw = np.zeros(lanes, dtype=np.int64)
        since = np.full(lanes, -1, dtype=np.int64)       # step the current stay in the linear patch began
        d = np.empty(n)
        for i in range(lanes):
            src = i0 + min(i, m - 1)
            for j in range(n):
                X[j, i] = x0[src, j]
            act[i] = 1 if i < m else 0
        for i in range(m):
            h = 0.0
            r2 = 0.0
            for j in range(n):
                dj = X[j, i] - target[j]
                if wrap and wrap_mask[j]:
                    dj = wrap_angle(dj)
                h += normal[j] * dj
                r2 += dj * dj
            mode[i] = initial_mode(h, r2, levels, has_linear, enter_r2, rule)
            since[i] = 0 if mode[i] == k else -1
            outcome[i0 + i] = BOUNDED
            t_capture[i0 + i] = np.nan
        step = 0
        while True:
            live = 0
            for i in range(m):
                if act[i] == 0:
                    continue
                status = _classify(X, i, target, escape_r2, lower, upper)
                if status >= 0:
                    outcome[i0 + i] = status
                    steps[i0 + i] = step
                    act[i] = 0
                    continue
                h = 0.0
                r2 = 0.0
                for j in range(n):
                    dj = X[j, i] - target[j]
                    if wrap and wrap_mask[j]:
                        dj = wrap_angle(dj)
                    d[j] = dj
                    h += normal[j] * dj
                    r2 += dj * dj
                md, ns = next_mode(mode[i], h, r2, levels, has_linear, enter_r2, exit_r2, rule)
                mode[i] = md
                sw[i] += ns
                if md == k:
                    if since[i] < 0:
                        since[i] = step
                    if (r2 < capture_r2) if hold_steps < 0 else (step - since[i] >= hold_steps):
                        outcome[i0 + i] = CAPTURED
                        t_capture[i0 + i] = (step if hold_steps < 0 else since[i]) * dt
                        steps[i0 + i] = step
                        act[i] = 0
                        continue
                else:
                    since[i] = -1
                if step >= n_steps:
                    steps[i0 + i] = step
                    act[i] = 0
                    continue
                if md < 0:
                    u = 0.0
                elif md < k:
                    u = controls[md]
                else:
                    u = 0.0
                    for j in range(n):
                        if feature_kind == 1 and angle_mask[j]:
                            u += gains[j] * math.sin(X[j, i] - target[j])
                        else:
                            u += gains[j] * d[j]
                U[i] = u
                live += 1
            if live == 0:
                break
            if kind == 0:
                rk4_block_libm(X, U, act, l1, l2, mu, dt)
            elif kind == 1:
                rk4_block_rot(X, U, act, l1, l2, mu, dt)
            elif kind == 2:
                rk4_block_poly(X, U, act, l1, l2, mu, dt)
            else:
                rk4_block_rotpoly(X, U, act, l1, l2, mu, dt)
            step += 1
        for i in range(m):
            for j in range(n):
                final_state[i0 + i, j] = X[j, i]
            final_mode[i0 + i] = mode[i]
            switches[i0 + i] = sw[i]


@njit(cache=True)
def _rk4_direct(t, x, u, params, dt, k1, k2, k3, k4, tmp):
    n = x.shape[0]
    double_pendulum_rhs(t, x, u, params, k1)
    for j in range(n):
        tmp[j] = x[j] + 0.5 * dt * k1[j]
    double_pendulum_rhs(t + 0.5 * dt, tmp, u, params, k2)
    for j in range(n):
        tmp[j] = x[j] + 0.5 * dt * k2[j]
    double_pendulum_rhs(t + 0.5 * dt, tmp, u, params, k3)
    for j in range(n):
        tmp[j] = x[j] + dt * k3[j]
    double_pendulum_rhs(t + dt, tmp, u, params, k4)
    for j in range(n):
        x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit(cache=True, parallel=True)
def sweep_direct(x0, params, target, wrap_mask, angle_mask, wrap, normal, levels, controls, rule,
                 gains, feature_kind, has_linear, enter_r2, exit_r2, dt, n_steps, capture_r2,
                 escape_r2, lower, upper, hold_steps, outcome, t_capture, final_state, final_mode, switches,
                 steps):
    """engine.sweep / engine.integrate line by line, the plant's rhs called directly."""
    n_points, n = x0.shape
    k = levels.shape[0]
    for p in prange(n_points):
        x = x0[p].copy()
        d = np.empty(n)
        k1 = np.empty(n)
        k2 = np.empty(n)
        k3 = np.empty(n)
        k4 = np.empty(n)
        tmp = np.empty(n)
        u = np.zeros(1)
        h = 0.0
        r2 = 0.0
        for j in range(n):
            dj = x[j] - target[j]
            if wrap and wrap_mask[j]:
                dj = wrap_angle(dj)
            d[j] = dj
            h += normal[j] * dj
            r2 += dj * dj
        mode = initial_mode(h, r2, levels, has_linear, enter_r2, rule)
        since = 0 if mode == k else -1
        sw = 0
        out = BOUNDED
        tc = np.nan
        step = 0
        while True:
            status = -1
            rr = 0.0
            for j in range(n):
                if not math.isfinite(x[j]):
                    status = DIVERGED
                    break
                if x[j] < lower[j] or x[j] > upper[j]:
                    status = ESCAPED
                    break
                rr += (x[j] - target[j]) ** 2
            if status < 0 and rr > escape_r2:
                status = ESCAPED
            if status >= 0:
                out = status
                break
            h = 0.0
            r2 = 0.0
            for j in range(n):
                dj = x[j] - target[j]
                if wrap and wrap_mask[j]:
                    dj = wrap_angle(dj)
                d[j] = dj
                h += normal[j] * dj
                r2 += dj * dj
            mode, ns = next_mode(mode, h, r2, levels, has_linear, enter_r2, exit_r2, rule)
            sw += ns
            if mode == k:
                if since < 0:
                    since = step
                if hold_steps < 0:
                    if r2 < capture_r2:
                        out = CAPTURED
                        tc = step * dt
                        break
                elif step - since >= hold_steps:
                    out = CAPTURED
                    tc = since * dt
                    break
            else:
                since = -1
            if step >= n_steps:
                break
            if mode < 0:
                a = 0.0
            elif mode < k:
                a = controls[mode]
            else:
                a = 0.0
                for j in range(n):
                    if feature_kind == 1 and angle_mask[j]:
                        a += gains[j] * math.sin(x[j] - target[j])
                    else:
                        a += gains[j] * d[j]
            u[0] = a
            _rk4_direct(step * dt, x, u, params, dt, k1, k2, k3, k4, tmp)
            step += 1
        outcome[p] = out
        t_capture[p] = tc
        for j in range(n):
            final_state[p, j] = x[j]
        final_mode[p] = mode
        switches[p] = sw
        steps[p] = step


# --------------------------------------------------------------------------- Python faces


def classic_args(p) -> tuple:
    """The problem arrays in the order of the prototypes' signatures (by field name, so that new
    fields of hybridstab's Problem do not shift them). Noise is not implemented here."""
    if getattr(p, "has_noise", False):
        raise ValueError("the prototypes implement the noise-free kernel only")
    return (p.params, p.target, p.wrap_mask, p.angle_mask, int(p.wrap), p.normal, p.levels,
            p.controls, int(p.rule), p.gains, int(p.feature_kind), int(p.has_linear), float(p.enter_r2),
            float(p.exit_r2), float(p.dt), int(p.n_steps), float(p.capture_r2), float(p.escape_r2),
            p.lower, p.upper, int(getattr(p, "hold_steps", -1)))


def _outputs(n_points, n):
    return (np.empty(n_points, dtype=np.int8), np.empty(n_points), np.empty((n_points, n)),
            np.empty(n_points, dtype=np.int64), np.empty(n_points, dtype=np.int64),
            np.empty(n_points, dtype=np.int64))


def run(problem, x0, variant: str, lanes: int = 8):
    """(outcome, t_capture, final_state, final_mode, switches, steps) of a prototype variant."""
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    out = _outputs(*x0.shape)
    args = classic_args(problem)
    if variant == "direct":
        sweep_direct(x0, *args, *out)
    else:
        sweep_lanes(x0, *args, KINDS[variant], int(lanes), *out)
    return out


@njit(cache=True, error_model="numpy")
def _poly_many(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos_poly(x[i])


def poly_error(n: int = 400_000, seed: int = 0) -> dict:
    """Max error of sincos_poly against numpy's (libm) sin / cos, in ulp of the libm value and
    absolute, on random x in [-10, 10] and [-1e5, 1e5] and near multiples of pi/4."""
    rng = np.random.default_rng(seed)
    parts = [rng.uniform(-10, 10, n), rng.uniform(-1e5, 1e5, n),
             (np.repeat(np.arange(-2000, 2000), 25) * (np.pi / 4)) + rng.uniform(-1e-6, 1e-6, 100_000)]
    xs = np.concatenate(parts)
    s = np.empty_like(xs)
    c = np.empty_like(xs)
    _poly_many(xs, s, c)
    rs, rc = np.sin(xs), np.cos(xs)

    def ulp_err(a, ref):
        return np.abs(a - ref) / np.spacing(np.abs(ref))

    small = np.abs(xs) <= 10
    return {
        "n": int(xs.size),
        "max_ulp_sin": float(ulp_err(s, rs).max()), "max_ulp_cos": float(ulp_err(c, rc).max()),
        "max_abs": float(max(np.abs(s - rs).max(), np.abs(c - rc).max())),
        "max_abs_small": float(max(np.abs(s - rs)[small].max(), np.abs(c - rc)[small].max())),
        "frac_bitwise": float(np.mean((s == rs) & (c == rc))),
    }
