"""The hybrid automaton in continuous time with scipy.integrate.solve_ivp and switching events.

``integrate_events``: between switches the flow of the active mode is integrated by an adaptive
solver; terminal events sit at the edges of the active patch (h = level[i+1] going up,
h = level[i-1] going down), at r2 = enter_r2 (going in) in a barrier patch and at r2 = exit_r2
(going out) in the linear patch; at an event the integration restarts from the event state in
the new mode (the patch above / below, the linear patch, or select_patch(h) on leaving it).
This is the paper's continuous-time automaton: a switch happens at the crossing, not at the next
step boundary as in the fixed-step kernel, so the two differ by O(dt) per switch (the switching
time is quantized to the step), not by RK4's O(dt^4).

``integrate_sampled``: the kernel's sampled-data semantics (mode from the state at the start of
each step, control held over [t_k, t_k + dt]) with each step's flow integrated by solve_ivp to a
tight tolerance: the exact solution the fixed-step RK4 approximates, used for the accuracy check.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp


def make_rhs(params):
    l1, l2, m1, m2 = (float(v) for v in params)
    mu = 1.0 + m1 / m2

    def f(t, x, alpha):
        q1, q2, p1, p2 = x
        s1 = math.sin(q1)
        c1 = math.cos(q1)
        s2 = math.sin(q2)
        c2 = math.cos(q2)
        sd = s1 * c2 - c1 * s2
        cd = c1 * c2 + s1 * s2
        den = mu - cd * cd
        pp1 = p1 * p1
        pp2 = p2 * p2
        num1 = s2 * cd - mu * s1 - (l2 * pp2 + l1 * pp1 * cd) * sd + alpha * (c2 * cd - mu * c1)
        num2 = mu * (s1 * cd - s2) + (mu * l1 * pp1 + l2 * pp2 * cd) * sd + alpha * mu * (c1 * cd - c2)
        return [p1, p2, num1 / (l1 * den), num2 / (l2 * den)]

    return f


class Automaton:
    """The mode logic of engine.py for the (unwrapped) double-pendulum problem."""

    def __init__(self, problem):
        p = problem
        assert not p.wrap
        self.p = p
        self.k = len(p.levels)
        self.levels = [float(v) for v in p.levels]
        self.target = np.array(p.target)
        self.normal = np.array(p.normal)
        self.f = make_rhs(p.params)

    def hr(self, x):
        d = np.asarray(x) - self.target
        return float(self.normal @ d), float(d @ d)

    def select_patch(self, h):
        lv, k = self.levels, self.k
        j = 0
        while j < k and lv[j] < h:
            j += 1
        if j == 0:
            return 0
        if j == k:
            return k - 1
        if self.p.rule == 1:
            return j - 1
        if self.p.rule == 2:
            return j
        return j - 1 if h - lv[j - 1] <= lv[j] - h else j

    def initial_mode(self, x):
        h, r2 = self.hr(x)
        if self.p.has_linear and (self.k == 0 or r2 < self.p.enter_r2):
            return self.k
        return self.select_patch(h)

    def next_mode(self, mode, x):
        """engine.next_mode: (mode, switches)."""
        h, r2 = self.hr(x)
        k, lv = self.k, self.levels
        if mode == k:
            return (self.select_patch(h), 1) if r2 > self.p.exit_r2 else (mode, 0)
        if self.p.has_linear and r2 < self.p.enter_r2:
            return k, 1
        n = 0
        while mode < k - 1 and h > lv[mode + 1]:
            mode, n = mode + 1, n + 1
        while mode > 0 and h < lv[mode - 1]:
            mode, n = mode - 1, n + 1
        return mode, n

    def control(self, mode, x):
        if mode < self.k:
            return float(self.p.controls[mode])
        p = self.p
        a = 0.0
        for j in range(len(x)):
            if p.feature_kind == 1 and p.angle_mask[j]:
                a += p.gains[j] * math.sin(x[j] - p.target[j])
            else:
                a += p.gains[j] * (x[j] - p.target[j])
        return a

    def flow(self, mode):
        """x' in ``mode`` (the linear law is evaluated continuously, not held)."""
        f = self.f
        if mode < self.k:
            u = float(self.p.controls[mode])
            return lambda t, x: f(t, x, u)
        return lambda t, x: f(t, x, self.control(mode, x))

    def events(self, mode):
        """Terminal events of ``mode`` and the mode each one leads to (None: select_patch)."""
        p, k, lv, nrm, tgt = self.p, self.k, self.levels, self.normal, self.target
        evs, dest = [], []

        def ev(fun, direction):
            fun.terminal = True
            fun.direction = direction
            return fun

        if mode == k:
            evs.append(ev(lambda t, x: float((x - tgt) @ (x - tgt)) - p.exit_r2, 1.0))
            dest.append(None)
            return evs, dest
        if p.has_linear:
            evs.append(ev(lambda t, x: float((x - tgt) @ (x - tgt)) - p.enter_r2, -1.0))
            dest.append(k)
        if mode < k - 1:
            evs.append(ev(lambda t, x, level=lv[mode + 1]: float(nrm @ (x - tgt)) - level, 1.0))
            dest.append(mode + 1)
        if mode > 0:
            evs.append(ev(lambda t, x, level=lv[mode - 1]: float(nrm @ (x - tgt)) - level, -1.0))
            dest.append(mode - 1)
        return evs, dest


def integrate_events(problem, x0, t_end, method="DOP853", rtol=1e-10, atol=1e-12):
    """One trajectory of the continuous-time automaton to t_end.

    Returns (final state, final mode, switches, accepted steps, rhs evaluations)."""
    A = Automaton(problem)
    x = np.array(x0, dtype=float)
    mode = A.initial_mode(x)
    t, switches, nsteps, nfev = 0.0, 0, 0, 0
    while t < t_end:
        evs, dest = A.events(mode)
        sol = solve_ivp(A.flow(mode), (t, t_end), x, method=method, rtol=rtol, atol=atol, events=evs)
        nfev += sol.nfev
        nsteps += len(sol.t) - 1
        x = sol.y[:, -1].copy()
        t = float(sol.t[-1])
        if sol.status != 1:
            if sol.status < 0:
                raise RuntimeError(sol.message)
            break
        hit = [i for i, te in enumerate(sol.t_events) if len(te)]
        i = hit[0]
        x = sol.y_events[i][0].copy()
        t = float(sol.t_events[i][0])
        mode = A.select_patch(A.hr(x)[0]) if dest[i] is None else dest[i]
        switches += 1
    return x, mode, switches, nsteps, nfev


def integrate_sampled(problem, x0, n_steps, rtol=1e-12, atol=1e-13):
    """The kernel's sampled automaton with each step's flow by DOP853 (the exact step map)."""
    A = Automaton(problem)
    x = np.array(x0, dtype=float)
    mode = A.initial_mode(x)
    switches = 0
    dt = problem.dt
    for step in range(n_steps + 1):
        mode, ns = A.next_mode(mode, x)
        switches += ns
        if step == n_steps:
            break
        u = A.control(mode, x)
        sol = solve_ivp(lambda t, y: A.f(t, y, u), (0.0, dt), x, method="DOP853", rtol=rtol, atol=atol)
        x = sol.y[:, -1].copy()
    return x, mode, switches


def time_events(problem, x0s, t_end, **kw):
    """Wall time and results of integrate_events on each row of x0s."""
    out = []
    t0 = time.perf_counter()
    for x0 in x0s:
        out.append(integrate_events(problem, x0, t_end, **kw))
    return time.perf_counter() - t0, out
