"""The Fig. 1-like phase portrait of the §II normal form with one barrier pair (``hybridstab phase``):
drawing only; the numbers come from :mod:`hybridstab.workflows.normal_form_study`."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from ..design.phase_portrait import PhasePortrait
from .output import save_figure
from .trajectory import colored_line

__all__ = ["phase_figure", "plot_phase"]

_DPI = 150
LOW_COLOR = "#1f5fa8"    # the +c patch (entered at L-), as patch 0 in plots_trajectory
HIGH_COLOR = "#c8202d"   # the -c patch (entered at L+)
CYCLE_COLOR = "#000000"
REGION_COLOR = "#E69F00"


# --------------------------------------------------------------------------------------------
# the figure
# --------------------------------------------------------------------------------------------

def _fmt(v, digits=4) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{float(v):.{digits}g}"


def _switch_arrows(ax, x, mode, colors, every=1):
    """Arrowheads where the recorded trajectory changes mode (pointing along the motion)."""
    idx = np.flatnonzero(np.diff(mode) != 0) + 1
    for j in idx[::every]:
        if j < 1 or not np.isfinite(x[j]).all():
            continue
        p0, p1 = x[j - 1], x[j]
        if np.allclose(p0, p1):
            continue
        ax.annotate("", xy=p1, xytext=p0 - 1e-6 * (p1 - p0),
                    arrowprops=dict(arrowstyle="-|>", color=colors.get(int(mode[j - 1]), "0.3"), lw=0,
                                    mutation_scale=13, shrinkA=0, shrinkB=0), zorder=5)


def _identity(xy):
    return np.asarray(xy, dtype=np.float64)


def _strip_coords(xy):
    """(x1, x2) -> ((x1 + x2) / 2, x2 - x1): along the control line, across the strip."""
    xy = np.asarray(xy, dtype=np.float64)
    return np.stack([0.5 * (xy[..., 0] + xy[..., 1]), xy[..., 1] - xy[..., 0]], axis=-1)


def _draw_portrait(ax, pp: PhasePortrait, tf, xlim, ylim, *, labels: bool):
    """Barriers, R, sample trajectories, cycle and equilibria on ``ax`` in coordinates ``tf(x)``."""
    p = pp.pair
    e, c = p.e, p.c
    colors = {p.lower_patch: LOW_COLOR, p.upper_patch: HIGH_COLOR}
    big = 10.0 * max(abs(xlim[0]), abs(xlim[1]), abs(ylim[0]), abs(ylim[1]), c)
    line = np.linspace(-big, big, 3)
    diag = tf(np.column_stack([line, line]))
    ax.plot(diag[:, 0], diag[:, 1], color="0.7", lw=0.8, ls=":", zorder=0)
    for off, col in ((e, HIGH_COLOR), (-e, LOW_COLOR)):
        pts = tf(np.column_stack([line, line + off]))
        ax.plot(pts[:, 0], pts[:, 1], color=col, lw=1.4, ls="--", zorder=1)
    reg = pp.region
    if reg.exists:
        ax.add_patch(Polygon(tf(reg.polygon), closed=True, fc=REGION_COLOR, ec="none",
                             alpha=0.25 if reg.trapping else 0.10, zorder=1, hatch=None if reg.trapping else "//"))
        for w in (reg.w_plus, reg.w_minus):
            q = tf(w)
            ax.plot(q[:, 0], q[:, 1], color="#9a6700", lw=1.0, zorder=2)
        for pt, name, off in (((0.0, e), "(0, e)", (-30, 5)), ((0.0, -e), "(0, −e)", (5, -12))):
            q = tf(pt)
            ax.plot(*q, marker="o", ms=4, color="#9a6700", zorder=3)
            if labels:
                ax.annotate(name, q, xytext=off, textcoords="offset points", fontsize="x-small", color="#9a6700")
    for tr in pp.samples:
        q = tf(tr.x)
        colored_line(ax, q[:, 0], q[:, 1], tr.mode, colors, lw=1.0, zorder=3)
        _switch_arrows(ax, q, tr.mode, colors)
        ax.plot(*q[0], marker="o", ms=5, mfc="white", mec="0.2", zorder=4)
    if pp.cycle_curve is not None:
        q = tf(pp.cycle_curve)
        ax.plot(q[:, 0], q[:, 1], color=CYCLE_COLOR, lw=2.4, zorder=4)
        _switch_arrows(ax, q, pp.cycle_modes, {p.lower_patch: "k", p.upper_patch: "k"})
        xs = p.on_upper(pp.cycle_u)
        for pt in (xs, -xs):
            ax.plot(*tf(pt), marker="D", ms=6, color="k", mec="white", zorder=6)
    for sign, col, name in ((1.0, LOW_COLOR, "(c, c)"), (-1.0, HIGH_COLOR, "(−c, −c)")):
        q = tf([sign * c, sign * c])
        ax.plot(*q, marker="P", ms=11, color=col, mec="white", ls="none", zorder=6)
        ax.annotate(name, q, xytext=(7, 5), textcoords="offset points", fontsize="small", color=col)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)


def phase_figure(pp: PhasePortrait) -> Figure:
    """The Fig. 1-like portrait: (a) the plane, (b) the strip magnified across, (c) the return map."""
    p = pp.pair
    e, c = p.e, p.c
    fig = Figure(figsize=(15.0, 10.6), layout="constrained", dpi=_DPI)
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(3, 2, width_ratios=[1.0, 1.05], height_ratios=[1.0, 1.25, 0.08])
    ax = fig.add_subplot(gs[0:2, 0])
    axs = fig.add_subplot(gs[0, 1])
    axr = fig.add_subplot(gs[1, 1])
    axt = fig.add_subplot(gs[2, :])
    axt.set_axis_off()

    half = 1.3 * c
    _draw_portrait(ax, pp, _identity, (-half, half), (-half, half), labels=True)
    ax.set_aspect("equal")
    ax.set_xlabel("x1")
    ax.set_ylabel("x2")
    ax.set_title("(a) the plane (x1, x2): arrows where trajectories switch", fontsize="medium")
    for off, col, name in ((e, HIGH_COLOR, "L+ : x2 − x1 = +e"), (-e, LOW_COLOR, "L− : x2 − x1 = −e")):
        at = 0.62 * half
        ax.annotate(name, (at - off / 2, at + off / 2), xytext=(0, 10 if off > 0 else -16),
                    textcoords="offset points", fontsize="small", color=col, rotation=45,
                    rotation_mode="anchor", ha="center", transform_rotates_text=True)

    _draw_portrait(axs, pp, _strip_coords, (-half, half), (-1.6 * e, 1.6 * e), labels=False)
    axs.set_xlabel("(x1 + x2) / 2   (along the control line)")
    axs.set_ylabel("x2 − x1   (across the strip)")
    axs.set_title("(b) the same, stretched across the strip: L± are the lines x2 − x1 = ±e", fontsize="medium")
    axs.set_yticks([-e, 0.0, e], ["−e", "0", "+e"])

    reg = pp.region
    handles = [
        Line2D([], [], color=LOW_COLOR, lw=1.5, label=f"patch {p.lower_patch}: control +c (entered at L−)"),
        Line2D([], [], color=HIGH_COLOR, lw=1.5, label=f"patch {p.upper_patch}: control −c (entered at L+)"),
        Line2D([], [], color="0.3", lw=1.4, ls="--", label="barrier lines L± (colour: patch entered)"),
    ]
    if pp.cycle_curve is not None:
        handles.append(Line2D([], [], color=CYCLE_COLOR, lw=2.4, marker="D", ms=5, mec="white",
                              label="limit cycle (◆ its switch points)"))
    if reg.exists:
        handles.append(Patch(fc=REGION_COLOR, alpha=0.35 if reg.trapping else 0.12, ec="#9a6700",
                             label="trapping region R (Cor. 2.1), bounded by W± and s±" if reg.trapping
                             else "region R of Cor. 2.1 (NOT trapping at this c/e)"))
    handles += [Line2D([], [], marker="P", ms=9, color="0.3", ls="none", label="equilibria (±c, ±c) of the patches"),
                Line2D([], [], marker="o", ms=5, mfc="white", mec="0.2", ls="none", label="starts of sample runs")]
    ax.legend(handles=handles, loc="upper left", fontsize="x-small", framealpha=0.92)

    # (c) the return map on L+
    s = pp.study
    lo_u = -(reg.a1 / e) if reg.exists else (pp.unstable_u if pp.unstable_u is not None else -0.9 * p.c_over_e)
    uu = np.linspace(max(lo_u - 0.35 * abs(lo_u), -p.c_over_e + 1e-3), 0.3, 400)
    half_lib = np.array([p.half_map(u) for u in uu])
    lib = np.array([p.half_map(hv) if math.isfinite(hv) else np.nan for hv in half_lib])
    lib[~np.isfinite(lib)] = np.nan
    half_lib[~np.isfinite(half_lib)] = np.nan
    axr.plot(uu, uu, color="0.6", lw=0.9, ls=":", label="u (fixed points on this line)")
    axr.plot(uu, half_lib, color="0.45", lw=1.0, ls="--",
             label="half map H (L+ → L−, mirrored), design library")
    axr.plot(uu, lib, color="k", lw=1.4, label="return map P = H∘H, design library (closed form)")
    if s is not None:
        axr.plot(s.u_grid, s.half_sim, "s", ms=3.0, mfc="none", mec="#0072B2",
                 label="H by simulation (run_trajectory: L+ → L−)")
        axr.plot(s.u_grid, s.P_sim, "o", ms=4.5, mfc="none", mec="#d55e00",
                 label="P by simulation (run_trajectory: L+ → L− → L+)")
    if reg.exists:
        axr.axvspan(-reg.a1 / e, 0.0, color=REGION_COLOR, alpha=0.15, label="segment s+ (R on L+)")
    if pp.cycle_exists:
        axr.plot([pp.cycle_u], [pp.cycle_u], "D", color="k", ms=7, mec="white", zorder=5,
                 label="stable fixed point u* (the cycle)")
        if pp.unstable_u is not None and uu[0] <= pp.unstable_u:
            axr.plot([pp.unstable_u], [pp.unstable_u], "o", color="k", mfc="white", ms=7, zorder=5,
                     label="unstable fixed point (orbits left of it escape)")
    axr.set_ylim(uu[0] - 0.35 * np.ptp(uu), 0.5)
    axr.set_xlim(uu[0], uu[-1])
    axr.set_xlabel("u = x1 / e where a trajectory enters the −c patch on L+")
    axr.set_ylabel("P(u): its next entry on L+;  H(u)")
    axr.set_title("(c) return map P and half map H on L+", fontsize="medium")
    axr.grid(True, lw=0.4, color="0.9")
    axr.legend(loc="lower right", fontsize="x-small", framealpha=0.92)

    # one line of verdict in the image; the numbers behind it are the caption (phase_caption), which
    # `hybridstab phase` prints and puts in its JSON
    axt.text(0.0, 1.0, phase_caption(pp)[0], transform=axt.transAxes, va="top", ha="left", fontsize="small",
             wrap=True)
    fig.suptitle(f"{p.name}: normal form (§II) x_i' = λ_i (x_i − c) with one barrier pair "
                 f"h = {_fmt(p.k)}·(x2 − x1) = ±{_fmt(abs(p.k) * e)}\n"
                 f"λ = λ1/λ2 = {_fmt(p.lam)} (λ1 = {_fmt(p.lambda1)}, λ2 = {_fmt(p.lambda2)}), e = {_fmt(e)}, "
                 f"c = {_fmt(c)}:  c/e = {p.c_over_e:.3f}  vs  Table I bound {pp.bound:.3f} (sufficient)  and "
                 f"threshold {pp.threshold:.3f} (least c/e with a cycle)", fontsize="medium")
    return fig


def phase_caption(pp: PhasePortrait) -> list[str]:
    """The figure's caption, a sentence per line: the cycle (library and simulation), the jitter of
    one continuous run, the check of the trapping region R; the first line is the verdict."""
    p = pp.pair
    s = pp.study
    reg = pp.region
    lines = []
    if pp.cycle_exists:
        xs = p.on_upper(pp.cycle_u)
        lines.append(f"Cycle (design library, barrier_cycle): enters L+ at ({xs[0]:.5f}, {xs[1]:.5f}), period "
                     f"T = {pp.cycle_period:.6f}, multiplier P'(u*) = {pp.cycle_multiplier:.6f}; "
                     f"unstable partner at u = {pp.unstable_u:.4f}.")
        if s is not None and s.fixed_point is not None:
            lim = s.limits[np.isfinite(s.limits)]
            spread = f"{np.ptp(lim):.1e}" if lim.size else "—"
            lines.append(f"Simulation (run_trajectory, RK4 dt = {_fmt(pp.dt)}): u* = {s.fixed_point:.8f} "
                         f"(library {pp.cycle_u:.8f}), T = {s.period:.6f}, multiplier {s.multiplier:.6f}; "
                         f"P(u) − u changes sign {s.sign_changes}× on s+, slope of P in "
                         f"[{s.slope_range[0]:.3f}, {s.slope_range[1]:.3f}]; iterates from {lim.size} starts "
                         f"on s+ agree to {spread}.")
        if pp.automaton_u.size:
            d = pp.automaton_u - pp.cycle_u
            lines.append(f"One continuous fixed-step run (switch at the first step past a line) jitters about "
                         f"the cycle: its L+ entries lie within u* {d.min():+.3f} … {d.max():+.3f} (O(dt)).")
    else:
        lines.append(f"NO attracting barrier cycle: c/e = {p.c_over_e:.3f} is below the threshold "
                     f"{pp.threshold:.3f} (saddle-node of the return map): the half map H lies below u everywhere, "
                     "so every orbit through the barriers escapes (only the source equilibria stay).")
    rc = pp.region_check
    if rc is not None:
        lines.append(f"R check (t ≤ {rc.horizon:g}): {rc.n_tube} starts in the flow tubes of s± in their tube's patch "
                     f"stay in R (worst {rc.tube_worst_steps:.2f} RK4 steps outside: switch overshoot); "
                     f"{rc.any_leaving} of {rc.n_any} uniform starts in R in the patch of initial_patch: {rc.rule} leave R "
                     f"before their first switch (by ≤ {rc.any_worst_distance:.2f})"
                     + (", yet all end on the cycle." if rc.any_all_bounded else "; NOT all end on the cycle."))
    if not reg.exists:
        lines.append("The region R of Corollary 2.1 does not exist at this c/e.")
    elif not reg.trapping:
        lines.append("The region R of Corollary 2.1 is not trapping at this c/e (the half map leaves s+); "
                     "shaded lightly, hatched.")
    return lines


def plot_phase(path, pp: PhasePortrait):
    """Write :func:`phase_figure` of ``pp`` as a PNG at ``path``, atomically."""
    return save_figure(phase_figure(pp), path)
