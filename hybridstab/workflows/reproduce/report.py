"""REPRODUCTION.md, written from the measured numbers of ``reproduction.json`` only.

:func:`render_report` takes the document :func:`hybridstab.workflows.reproduce.reproduce` writes as
``reproduction.json`` and returns the Markdown text. Every number in it is formatted from that
document or, labelled "paper", from :mod:`hybridstab.workflows.reproduce.paper` (the paper's printed values).
Every interpretive sentence is conditional on the measured number it interprets (each branch
says what the number shows), and the Criteria table sets each claim's criterion
(:mod:`hybridstab.workflows.reproduce.verdicts`) beside the numbers it was decided from.

Figures are linked through :class:`Links`: the committed small copy of a figure
(``docs/figures/``, written by a full run) when the document lists one, else the figure itself.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from . import paper, verdicts
from .steps import shell
from .verdicts import BAND_REL_TOL, C2_TUBE_STEPS, C4_ANGLE_TOL_DEG, C4_ORTHO_TOL, PERIOD_SPREAD

#: the module that decides the verdicts, as a path from the repository root
VERDICTS_MODULE = verdicts.__name__.replace(".", "/") + ".py"

_FIGURE_LABELS = {"side_by_side": "basin maps, linear vs hybrid (C5–C7)", "fig1_normal_form": "Fig. 1 analogue (C2)",
                  "fig4_hybrid": "Fig. 4 analogue, working design (C11)",
                  "fig4_literal": "Fig. 4 analogue, literal design (C11)",
                  "barriers_only_trajectory": "barriers alone, one trajectory (C8)"}
CLAIM_IDS = ("C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9", "C10", "C11")
_VERDICT_MARK = {"reproduced": "✅ reproduced", "partly": "◐ partly", "not reproduced": "❌ not reproduced"}


def _square() -> str:
    lo, hi = paper.PAPER_SQUARE
    return f"[{lo:g}, {hi:g}]²"


def _x0() -> str:
    return "(" + ", ".join(f"{v:g}" for v in paper.PAPER_X0[:2]) + ")"


def paper_statements() -> dict[str, tuple[str, str]]:
    """(where, what the paper says) per claim, with the paper's numbers from :mod:`.paper`."""
    lo, hi = paper.PAPER_SQUARE
    return {
        "C1": ("§II, Table I", "least c/e of Theorem 2.1 for λ = " + ", ".join(f"{lam:g}" for lam, _ in paper.PAPER_TABLE1)
               + ": " + ", ".join(f"{v:g}" for _, v in paper.PAPER_TABLE1)),
        "C2": ("§II, Thm 2.2", "one barrier pair with c/e above the Table I value has a stable limit cycle, "
                               "globally attracting in the trapping region R (Fig. 1)"),
        "C3": ("§IV", "poles " + ", ".join(f"{p:g}" for p in paper.PAPER_POLES) + " give (exactly) γ = ("
               + ", ".join(f"{g:g}" for g in paper.PAPER_GAINS) + ")"),
        "C4": ("§II rem. 2, §IV", "h = (q1−π)/4 − (q2−π)/4 + p1/12 − p2/6 is parallel to the hyperplane spanned "
                                  "by the control direction " + "(" + ", ".join(f"{v:g}" for v in
                                                                                paper.PAPER_CONTROL_DIRECTION)
               + ") and the stable eigenspace"),
        "C5": ("§IV", f"linear basin in p1 = p2 = 0: a thin band along the diagonal, length ≈ "
                      f"{paper.PAPER_LINEAR_LENGTH:g}, width ≈ {paper.PAPER_LINEAR_WIDTH:g}"),
        "C6": ("§IV", "with levels h = " + ", ".join(f"{v:g}" for v in paper.PAPER_LEVELS)
               + " and α = " + ", ".join(f"{v:g}" for v in paper.PAPER_ALPHA_OCR)
               + f" (as printed), the hybrid basin in p1 = p2 = 0 contains the square {_square()}"),
        "C7": ("§IV", "the square's width is an order of magnitude larger than the linear basin's width"),
        "C8": ("§IV", "without the linear controller the asymptotic state is the limit cycle of §II"),
        "C9": ("§IV", f"switching to / from the linear controller at |x − upright|² = {paper.PAPER_ENTER_RADIUS2:g} / "
                      f"{paper.PAPER_EXIT_RADIUS2:g} \"appears to robustly stabilize\"; \"{paper.PAPER_EXIT_RADIUS2:g} ≈ "
                      f"({paper.PAPER_LINEAR_WIDTH:g})² so that the disk for switching the linear controller off could "
                      "not be chosen smaller and still remain in the basin of attraction\" of the linear controller"),
        "C10": ("§IV", "stochastic perturbations do not appear to significantly diminish the domain of attraction"),
        "C11": ("Fig. 4", f"a typical hybrid trajectory from {_x0()} converges to upright"),
    }


# --------------------------------------------------------------------------------------------
# formatting
# --------------------------------------------------------------------------------------------

def pct(f: float | None) -> str:
    if f is None or (isinstance(f, float) and math.isnan(f)):
        return "—"
    p = 100.0 * f
    if p in (0.0, 100.0):
        return f"{p:.0f}%"
    if p < 0.1 or p > 99.9:
        return f"{p:.3f}%"
    if p < 1:
        return f"{p:.2f}%"
    return f"{p:.1f}%"


def num(x, digits: int = 4) -> str:
    if x is None:
        return "—"
    return f"{float(x):.{digits}g}"


def fixed(x, decimals: int = 4) -> str:
    return "—" if x is None else f"{float(x):.{decimals}f}"


def shape(entry: dict) -> str:
    return " × ".join(str(n) for n in entry["grid_shape"])


def grid_text(entry: dict) -> str:
    axes = ", ".join(f"{k} ∈ [{v[0]:g}, {v[1]:g}]" for k, v in entry["axes"].items())
    return f"{shape(entry)} grid over {axes}"


def counts_text(counts: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items())


def captured_text(entry: dict) -> str:
    c = entry["counts"]["captured"]
    return f"{c}/{entry['n_points']} captured ({pct(entry['captured_fraction'])})"


def integ(entry: dict) -> str:
    return f"dt = {entry['dt']:g}, horizon t_max = {entry['t_max']:g}"


def code_block(commands) -> str:
    return "```\n" + "\n".join(commands) + "\n```"


def relative(path: str | Path, report_dir: Path) -> str:
    """``path`` relative to the report's folder, with forward slashes (a Markdown link target)."""
    return Path(os.path.relpath(Path(path).resolve(), Path(report_dir).resolve())).as_posix()


@dataclass(frozen=True)
class Links:
    """Where the report lives and the committed copies of its figures (figure path -> copy path)."""

    report_dir: Path
    copies: dict = field(default_factory=dict)

    def target(self, path: str) -> str:
        return relative(self.copies.get(str(path), path), self.report_dir)

    def link(self, path: str | None, label: str | None = None) -> str:
        if path is None:
            return "—"
        rel = self.target(path)
        return f"[{label or rel}]({rel})"

    def image(self, path: str | None, alt: str) -> str:
        return "" if path is None else f"![{alt}]({self.target(path)})"


def report_figures(doc: dict) -> list[str]:
    """Every figure the report shows or links, each once, in order (the ones a full run copies into
    ``docs/figures/``)."""
    claims = doc["claims"]
    found = list(doc.get("figures", {}).values())
    for cid in ("C2", "C8", "C11"):
        found += claims[cid].get("figures", [])
    found.append(claims.get("design_neighbourhood", {}).get("figure"))
    out: list[str] = []
    for f in found:
        if f is not None and f not in out:
            out.append(f)
    return out


def cell(text: str) -> str:
    """Text for a Markdown table cell (a literal ``|`` would end the cell)."""
    return str(text).replace("|", "\\|")


def verdict(v: str) -> str:
    return _VERDICT_MARK.get(v, v)


def value_text(v) -> str:
    """One measured input of a verdict as text."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value_text(x) for x in v) + "]"
    return str(v)


def inputs_text(inputs: dict) -> str:
    return "; ".join(f"{k.replace('_', ' ')} = {value_text(v)}" for k, v in inputs.items())


def joined(values, fmt: str = "g") -> str:
    return ", ".join(f"{v:{fmt}}" for v in values)


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------

def _section(cid: str, title: str, claim: dict, body: list[str]) -> list[str]:
    where, said = paper_statements()[cid]
    return [f"## {cid} — {title}", "",
            f"**Paper** ({where}): {said}.", "",
            *body, "",
            f"**Verdict: {verdict(claim['verdict'])}** (criterion: see [Criteria](#criteria)).", "",
            "Regenerate:", "", code_block(claim["commands"]), ""]


def sec_c1(c: dict, ln: Links) -> list[str]:
    d = c["decimals"]
    lsd = 10.0 ** -d
    rows = ["| λ | paper (Table I) | computed bound | rounded | computed − paper | actual threshold (beyond the paper) | "
            "return-map multiplier at the bound |", "|---|---|---|---|---|---|---|"]
    for r in c["rows"]:
        mark = "" if r["matches"] else " ≠"
        rows.append(f"| {r['lambda']:g} | {r['paper']:.{d}f} | {r['computed']:.6f} | {r['rounded']:.{d}f}{mark} | "
                    f"{r['difference']:+.1e} | {r['threshold']:.4f} | {fixed(r['multiplier_at_bound'])} |")
    mism = [r for r in c["rows"] if not r["matches"]]
    body = [f"Measured: `design.table1_bound` (the root of Table I's equation with the exponents as in docs/paper.md, fact 1) "
            f"and `design.cycle_threshold` for each λ. {c['n_match']} of {len(c['rows'])} rows round to the printed "
            f"value at {d} decimals.", "", *rows, ""]
    for r in mism:
        units = abs(r["rounded"] - r["paper"]) / lsd
        text = (f"λ = {r['lambda']:g} computes to {r['computed']:.6f}, i.e. {r['rounded']:.{d}f}, where the paper "
                f"prints {r['paper']:.{d}f}: the computed value differs by {abs(r['difference']):.1e}, ")
        if units <= 1 + 1e-9:
            text += "one unit in the last printed digit after rounding (a rounding or typesetting slip"
            text += ("; every other row rounds to the printed value)." if len(mism) == 1 else ").")
        else:
            text += f"{units:.0f} units in the last printed digit after rounding (more than a rounding slip)."
        body.append(text)
    body.append("")
    text = ("The *actual threshold* is the least c/e at which the return map of one symmetric barrier pair has a "
            "fixed point at all (a saddle-node). ")
    below = [r for r in c["rows"] if r["threshold"] < r["computed"]]
    ratios = [r["threshold"] / r["computed"] for r in below]
    if below and len(below) == len(c["rows"]):
        text += (f"In every row it is below the Table I bound ({100 * min(ratios):.0f}–{100 * max(ratios):.0f}% of "
                 "it): Table I is sufficient, not necessary — cycles exist below it.")
    elif below:
        text += ("It is below the Table I bound for λ = " + joined(r["lambda"] for r in below)
                 + " (there cycles exist below the bound), not for λ = "
                 + joined(r["lambda"] for r in c["rows"] if r not in below) + ".")
    else:
        text += "In no row is it below the Table I bound."
    body.append(text)
    return _section("C1", "Table I", c, body)


def sec_c2(c: dict, ln: Links) -> list[str]:
    p = c["phase"]
    lib, sim, reg = p["library"] or {}, p["simulation"] or {}, p["trapping_region"]
    chk = reg.get("check") or {}
    s = c["survey"]
    body = [f"Measured on `{p['config']}`: λ1 = {p['lambda1']:g}, λ2 = {p['lambda2']:g} (λ = {p['lambda']:g}), "
            f"one barrier pair e = {p['e']:g}, c = {p['c']:g}, so c/e = {p['c_over_e']:g} against the Table I bound "
            f"{p['table1_bound']:.4f} (actual threshold {p['threshold']:.4f}); RK4 dt = {p['dt']:g}.", ""]
    if c["exists"]:
        m_lib, m_sim = lib["multiplier"], sim.get("multiplier")
        both = m_sim is not None and abs(m_lib) < 1 and abs(m_sim) < 1
        lo, hi = sim["slope_range"]
        steepest = max(abs(lo), abs(hi))
        spread = c["iterate_spread"]
        one_point = c["n_converged"] == c["n_starts"] > 0 and spread is not None and spread < verdicts.C2_SPREAD_TOL
        body += [
            f"- **Cycle exists**: the design library's half map has the fixed point u* = {lib['fixed_point_u']:.8f} "
            f"(the cycle enters L+ at ({lib['fixed_point'][0]:.6f}, {lib['fixed_point'][1]:.6f})), period "
            f"{lib['period']:.6f}; direct simulation with the survey kernel finds u* = {sim['fixed_point_u']:.8f}, "
            f"period {sim['period']:.6f} (largest half-map difference library vs simulation "
            f"{num(sim['max_half_map_error_vs_library'], 2)}).",
            f"- **{'Stable' if c['stable'] else 'Stability NOT shown'}**: return-map multiplier {m_lib:.6f} (library), "
            f"{fixed(m_sim, 6)} (simulation), " + ("both of modulus < 1" if both else "not both of modulus < 1")
            + f"; the simulated return map's slope on the segment s+ lies in [{lo:.4f}, {hi:.4f}] "
            + ("(modulus < 1 throughout: a contraction, as the proof says)." if steepest < 1 else
               f"(modulus up to {steepest:.4f}: not a contraction on all of s+)."),
            f"- **{'Unique (evidence)' if c['unique'] else 'Uniqueness NOT shown'}**: P(u) − u changes sign "
            f"{sim['sign_changes_of_P_minus_u']} time(s) on s+ = [{sim['segment_u'][0]:.4f}, {sim['segment_u'][1]:.4f}] "
            f"(in units of e); {c['n_converged']} of {c['n_starts']} iterated starts across s+ converge"
            + (" to the same fixed point" if one_point else "") + f" (spread of the limits {num(spread, 2)}).",
        ]
    else:
        body.append(f"- **No cycle**: the half map has no fixed point at c/e = {p['c_over_e']:g}"
                    + (f", which is below the actual threshold {p['threshold']:.4f}." if p["c_over_e"] < p["threshold"]
                       else "."))
    trap = (f"- **Trapping region R** (Corollary 2.1): {'trapping' if reg['trapping'] else 'not trapping'} (the half map "
            f"{'sends' if reg['trapping'] else 'does not send'} s+ into itself).")
    if chk:
        worst = chk["tube_worst_steps"]
        trap += (f" By simulation up to t = {num(chk['horizon'])}: of {chk['n_tube']} starts in the flow tubes of s±, "
                 + (f"none leaves R by more than {C2_TUBE_STEPS:g} RK4 step, the overshoot of a switch (worst excursion "
                    f"{num(worst, 2)} steps)" if worst <= C2_TUBE_STEPS else
                    f"some leave R by more than the {C2_TUBE_STEPS:g}-step overshoot of a switch (worst excursion "
                    f"{num(worst, 2)} RK4 steps)")
                 + f"; of {chk['n_any']} uniform starts anywhere in R (patch by rule `{chk['rule']}`), "
                 + (f"{chk['any_leaving']} leave R by more than one RK4 step (the largest excursion of any start: "
                    f"{num(chk['any_worst_distance'], 3)})" if chk["any_leaving"] else
                    "none leaves R by more than one RK4 step")
                 + f", and {'all' if chk['any_all_bounded'] else 'NOT all'} of them end bounded at the horizon.")
    else:
        trap += " No simulation check (R does not exist)."
    body += [
        trap,
        f"- Survey of the window ({grid_text(s)}, {integ(s)}): {counts_text(s['counts'])} (outcomes as under "
        "[Conventions](#conventions)).",
        "", ln.image(c["figures"][0], "Fig. 1 analogue: normal-form phase portrait"), "",
        f"Figure: {ln.link(c['figures'][0])} (Fig. 1 analogue)"
        + (f"; basin map {ln.link(c['figures'][1])}." if c["figures"][1] else "."),
    ]
    return _section("C2", "normal-form limit cycle (Theorem 2.2)", c, body)


def sec_c3(c: dict, ln: Links) -> list[str]:
    body = ["| | γ1 | γ2 | γ3 | γ4 |", "|---|---|---|---|---|",
            "| paper | " + " | ".join(f"{g:g}" for g in c["paper_gains"]) + " |",
            "| computed (§IV formula, `place_poles_paper`) | " + " | ".join(f"{g:.6f}" for g in c["gains"]) + " |",
            "| `scipy.signal.place_poles` (γ = −K) | " + " | ".join(f"{g:.6f}" for g in c["scipy_place_poles_gains"])
            + " |", "",
            "Measured: the linearization at upright (q1 = q2 = π, p = 0) has eigenvalues "
            + ", ".join(f"{e:+g}" for e in c["eigenvalues"]) + ", v = ∂F/∂α = ("
            + ", ".join(f"{x:g}" for x in c["v"]) + "); the §IV pole-placement formula for poles "
            + ", ".join(f"{p:g}" for p in c["poles"]) + f" gives γ above: max |γ − paper| = {c['max_difference']:.1e} "
            f"({'agrees' if c['agree_4_decimals'] else 'does NOT agree'} to 4 decimals); scipy's gains differ from "
            f"these by at most {c['scipy_max_difference']:.1e}; closed-loop eigenvalues "
            + ", ".join(f"{e:.6f}" for e in c["closed_loop_eigenvalues"]) + f" (max error {c['pole_error']:.1e}). "
            "The gains act on (−sin q1, −sin q2, p1, p2) ≈ (q1 − π, q2 − π, p1, p2)."]
    return _section("C3", "linear gains", c, body)


def sec_c4(c: dict, ln: Links) -> list[str]:
    on_stable, on_t, on_v = c["max_on_stable_eigenvectors"], c["on_control_curve_tangent"], c["on_control_direction"]
    if on_v >= C4_ORTHO_TOL and on_t < C4_ORTHO_TOL:
        v_text = ("not zero: the barriers contain the *tangent to the control curve* (as §II remark 2 says), not v "
                  "itself" + ("; the paper's §IV wording is loose, its h is right." if c["angle_deg"] < C4_ANGLE_TOL_DEG
                              else "."))
    elif on_v < C4_ORTHO_TOL:
        v_text = "zero: h contains v as well."
    else:
        v_text = "not zero, and neither is the tangent's: h contains neither."
    body = ["Measured: the computed switching normal (annihilating the stable eigenspace and the tangent of the "
            "curve of equilibria under constant α, `design.switching_normal`), scaled onto the paper's, is ("
            + ", ".join(f"{x:.6f}" for x in c["computed_normal"]) + ") vs the paper's ("
            + ", ".join(f"{x:.6f}" for x in c["paper_normal"]) + f"): angle {c['angle_deg']:.1e}°.", "",
            f"- |n̂ · ŵ| over the stable eigenvectors ŵ: {on_stable:.1e} (h "
            + ("vanishes" if on_stable < C4_ORTHO_TOL else "does NOT vanish") + " on the stable eigenspace);",
            "- |n̂ · t̂| for the control-curve tangent t̂ = −A⁻¹v/|A⁻¹v| = ("
            + ", ".join(f"{x:.4f}" for x in c["control_curve_tangent"]) + f"): {on_t:.1e};",
            "- |n̂ · v̂| for the paper's \"control direction\" v = ("
            + ", ".join(f"{x:g}" for x in c["paper_control_direction"]) + f"): {on_v:.4f} — {v_text}"]
    k = c.get("normal_form_k")
    if k:
        factor = (f"{1 / abs(k):.4g} × smaller" if abs(k) < 1 else f"{abs(k):.4g} × larger")
        body.append(f"- In the normal-form coordinates of the unstable pair (λ = {num(c['normal_form_lambda'])}), the "
                    f"paper's h = {k:.6f} (X2 − X1), i.e. level numbers of the paper's h are {factor} than in "
                    "normal-form units (where |α| / |level| is Table I's c/e).")
    return _section("C4", "switching normal", c, body)


def _interval(iv: dict, decimals: int) -> str:
    if not iv["contains_center"]:
        return f"upright itself is not captured on this line ({iv['captured_total']} captured points in all)"
    return f"captured interval [{fixed(iv['lo'], decimals)}, {fixed(iv['hi'], decimals)}] around upright"


def sec_c5(c: dict, ln: Links) -> list[str]:
    w, L = c["width"], c["length"]
    wr, lr = c["width_run"], c["length_run"]
    def agrees(ok: bool) -> str:
        return f"agrees (within {100 * BAND_REL_TOL:g}%)" if ok else f"disagrees (not within {100 * BAND_REL_TOL:g}%)"

    width = (f"- **Width across the diagonal** (`{wr['config']}`: {wr['n_points']} points on the line through upright "
             f"along (1, −1)/√2, `across` ∈ [{w['line'][0]:g}, {w['line'][1]:g}], {integ(wr)}): {_interval(w, 4)}, "
             f"**width {w['length']:.4f}** (resolution: grid spacing {w['spacing']:.1e}; the true edges lie within one "
             "spacing outside the extreme captured points). "
             f"{'Contiguous' if w['runs'] == 1 else 'NOT contiguous'} ({w['runs']} run(s) of captured points on the line, "
             f"{w['outside']} outside the central one). Paper: ≈ {paper.PAPER_LINEAR_WIDTH:g} — "
             f"{agrees(c['width_ok'])}.")
    length = (f"- **Length along the diagonal** (`{lr['config']}`: {lr['n_points']} points along (1, 1)/√2, "
              f"`along_diagonal` ∈ [{L['line'][0]:g}, {L['line'][1]:g}], {integ(lr)}): {_interval(L, 3)}, "
              f"**length {L['length']:.3f} in arc length** (spacing {L['spacing']:.1e}; "
              f"{'contiguous' if L['runs'] == 1 else 'NOT contiguous'}), i.e. an extent of "
              f"{c['length_q1_extent']:.3f} in q1 (and in q2). Paper: ≈ {paper.PAPER_LINEAR_LENGTH:g} — "
              f"{agrees(c['length_ok'])}: the measured band is about "
              f"{L['length'] / paper.PAPER_LINEAR_LENGTH:.1f} × the paper's length.")
    if L["contains_center"]:
        lo, hi = f"{abs(L['lo']):.3f}", f"{abs(L['hi']):.3f}"
        length += (f" It reaches {lo} from upright on each side" if lo == hi else
                   f" It reaches {lo} and {hi} from upright on the two sides")
        length += (f", so the paper's {paper.PAPER_LINEAR_LENGTH:g} matches the half-length (the distance from upright "
                   "to the band's end), not the length." if c["half_length_matches_paper_length"] and not c["length_ok"]
                   else ".")
    body = [width, length,
            f"- **Basin maps** of `{c['map_small']['config']}` ({integ(c['map_small'])}): "
            f"{shape(c['map_small'])}: {captured_text(c['map_small'])}; {shape(c['map_big'])}: "
            f"{captured_text(c['map_big'])} (figure under C7)."]
    return _section("C5", "linear controller's basin", c, body)


def _ce_list(pairs) -> str:
    return ", ".join(f"{p['c_over_e']:.3g}" for p in pairs)


def sec_c6(c: dict, ln: Links) -> list[str]:
    ls, lb, hs, hb = c["literal_small"], c["literal_big"], c["hybrid_small"], c["hybrid_big"]
    bound = c["table1_bound"]
    body = [
        f"(a) **The literal design** (`{ls['config']}`: the paper's h, levels "
        + ", ".join(f"{v:g}" for v in c["literal_levels"]) + ", α = " + ", ".join(f"{v:g}" for v in c["literal_controls"])
        + f" (docs/paper.md, fact 6), hand-over {c['literal_enter']:g} / {c['literal_exit']:g}, initial_patch "
        f"{c['literal_initial_patch']}; {integ(ls)}) on the square {_square()} of p1 = p2 = 0: {shape(ls)}: "
        f"{captured_text(ls)}; {shape(lb)}: {captured_text(lb)} ({counts_text(lb['counts'])}).",
        "",
        f"(b) **Readings** of the literal numbers tried, each on the {shape(ls)} grid. The c/e column is "
        f"each barrier pair's c/e in normal-form units from `hybridstab design` (Table I bound for λ = 2: "
        f"{num(bound)}); \"ok\" = oriented to push back and above the bound.",
        "",
        "| reading | --set overrides | captured | bounded | escaped | pairs' c/e (ok?) |",
        "|---|---|---|---|---|---|",
    ]
    for v in c["variants"]:
        pairs = "; ".join(f"{p['c_over_e']:.3g} ({'ok' if p['ok'] else 'below bound' if p['oriented'] else 'wrong sign'}"
                          f"{'' if p['symmetric'] else ', asymmetric'})" for p in v["pairs"])
        sets = " ".join(f"`{o}`" for o in v["overrides"]) or "—"
        cnt = v["counts"]
        body.append(f"| {v['reading']} | {sets} | {cnt['captured']} ({pct(v['captured_fraction'])}) | {cnt['bounded']} | "
                    f"{cnt['escaped'] + cnt['diverged']} | {pairs} |")
    body.append("")
    lit_pairs = c["variants"][0]["pairs"]
    lit_below_bound = bool(lit_pairs) and bound is not None and all(p["c_over_e"] < bound for p in lit_pairs)
    lit_below_threshold = bool(lit_pairs) and all(p["threshold"] is not None and p["c_over_e"] < p["threshold"]
                                                  for p in lit_pairs)
    if c["variants_reproducing"]:
        body.append("Readings that capture the whole square: " + "; ".join(c["variants_reproducing"]) + ".")
    else:
        best = max(c["variants"], key=lambda v: v["captured_fraction"])
        below = [v for v in c["variants"] if v["pairs"] and not any(p["ok"] for p in v["pairs"])]
        text = f"No reading captures every point of the {shape(ls)} grid. "
        if below:
            text += (f"{len(below)} of {len(c['variants'])} readings have no pair that is oriented to push back and above "
                     f"the Table I bound, and those capture at most "
                     f"{pct(max(v['captured_fraction'] for v in below))} of the square. ")
        if lit_pairs:
            text += (f"With the printed numbers each pair's c/e is {_ce_list(lit_pairs)} in normal-form units "
                     "(docs/paper.md, fact 7)")
            if lit_below_bound:
                text += f", below the bound {num(bound)}"
                if lit_below_threshold:
                    text += (f" and even below the actual threshold {num(lit_pairs[0]['threshold'])} (see C1), so no "
                             "pair can hold a cycle")
            text += ". "
        text += (f"The best reading is \"{best['reading']}\" ({pct(best['captured_fraction'])} captured, "
                 f"{best['counts']['bounded']} bounded, {best['counts']['escaped'] + best['counts']['diverged']} escaped), "
                 f"with pairs' c/e {_ce_list(best['pairs'])}.")
        k = c.get("paper_h_k")
        if best["suffix"] == "normal_form_units" and k and abs(k) < 1:
            text += (" " + ("Its c/e are above the bound, but" if best["pairs"] and all(p["ok"] for p in best["pairs"])
                            else "In this reading")
                     + f" its levels are {1 / abs(k):.3g} × closer to h = 0 than the paper's (in the paper's h), and "
                       f"{pct(1 - best['captured_fraction'])} of the square's points are not captured.")
        body.append(text)
    hyb_pairs = c["hybrid_pairs"]
    hyb_above = bool(hyb_pairs) and bound is not None and all(p["c_over_e"] > bound for p in hyb_pairs)
    pairs_text = (f"every pair's c/e above the bound, {min(p['c_over_e'] for p in hyb_pairs) / bound:.1f}× to "
                  f"{max(p['c_over_e'] for p in hyb_pairs) / bound:.1f}× it: {_ce_list(hyb_pairs)} vs {num(bound)}"
                  if hyb_above else f"pairs' c/e {_ce_list(hyb_pairs)} vs the bound {num(bound)} (not all above it)")
    body += [
        "",
        f"(c) **A working design by the paper's method** (`{hs['config']}`: the paper's linear controller and "
        f"hand-over, barriers on the computed switching normal with {pairs_text}; {integ(hs)}): "
        f"{shape(hs)}: {captured_text(hs)}; {shape(hb)}: {captured_text(hb)} ({counts_text(hb['counts'])}).",
    ]
    working = hs["captured_fraction"] == 1.0 and hb["captured_fraction"] == 1.0
    if working and lb["captured_fraction"] < 1.0:
        body += ["", "So the claim holds for the paper's *method* but not for its printed numbers"
                 + (": with the printed levels and controls every barrier pair is below the paper's own Table I bound."
                    if lit_below_bound else ".")]
    return _section("C6", f"the hybrid basin contains the square {_square()}", c, body)


def sec_c7(c: dict, ln: Links, figure: str | None) -> list[str]:
    h, l = c["hybrid_width"], c["linear_width"]
    r = c["hybrid_width_run"]
    if h["contains_center"]:
        fringe = (f"{h['outside']} further captured points outside it, in {h['runs'] - 1} fringe run(s)"
                  if h["outside"] else "no captured points outside it")
        hyb = f"captures the interval [{fixed(h['lo'], 3)}, {fixed(h['hi'], 3)}] around upright, " \
              f"**width {h['length']:.3f}** ({fringe})"
    else:
        hyb = f"does not capture upright itself on this line ({h['captured_total']} captured points), **width 0**"
    body = [
        f"- **Widths across the diagonal**: hybrid (`{r['config']}`, the working design of C6(c): {r['n_points']} "
        f"points, `across` ∈ [{h['line'][0]:g}, {h['line'][1]:g}], spacing {h['spacing']:.1e}, {integ(r)}) {hyb}. "
        f"The square {_square()} reaches {c['square_extent_across']:.3f} from upright along this line, so the captured "
        f"interval {'covers' if c['covers_square'] else 'does NOT cover'} the square's extent. Linear (C5): width "
        f"{l['length']:.4f}. **Ratio {num(c['width_ratio'], 3)}**; the square's side over the linear width is "
        f"{num(c['square_side_ratio'], 3)} "
        f"(paper: \"an order of magnitude\", ≥ {c['paper_ratio']:g}).",
    ]
    for size in ("small", "big"):
        a = c["areas"][size]
        body.append(f"- **Areas** on the {' × '.join(str(n) for n in a['grid_shape'])} grid of the square "
                    f"({'the same grid for both' if a['same_grid'] else 'DIFFERENT grids'}): hybrid "
                    f"{pct(a['hybrid_fraction'])} vs linear {pct(a['linear_fraction'])} captured, ratio "
                    f"**{num(a['ratio'], 3)}**.")
    if figure:
        body += ["", ln.image(figure, "basin maps: linear, literal hybrid, working hybrid"), "",
                 f"Figure: {ln.link(figure)} — linear controller, literal hybrid design, working hybrid design, on "
                 f"the {' × '.join(str(n) for n in c['areas']['big']['grid_shape'])} grid."]
    return _section("C7", "hybrid vs linear: widths and areas", c, body)


def _count_text(n: int, what: str) -> str:
    return f"none {what}" if n == 0 else f"{n} {what}"


def sec_c8(c: dict, ln: Links) -> list[str]:
    s, t, late = c["survey"], c["trajectory"], c["late"]
    cnt = s["counts"]
    inner = late["inner_levels"]
    fell = cnt["escaped"] + cnt["diverged"]
    survey = (f"- **Survey** (`{s['config']}`: the working barriers without the linear controller, {grid_text(s)}, "
              f"{integ(s)}): {counts_text(cnt)} — {pct(c['bounded_fraction'])} bounded, "
              + (_count_text(cnt["captured"], "captured") + (" (this config has no linear controller to capture with)"
                                                              if cnt["captured"] == 0 else ""))
              + " and " + _count_text(fell, "escaped or diverged") + ".")
    found = [a for a in s.get("attractors", []) if a["kind"] is not None]
    listed = "; ".join(f"{a['name']}, a {a['kind']}" + (f" of period {a['period']:.5f}" if a["period"] else "")
                       + f", reached by {a['count']} of {s['n_points']} points" for a in found)
    attractors = (f"- **Attractors** (the survey's `classify.attractors`, found with no point given): "
                  f"{len(found)} found" + (f": {listed}" if found else "") + ".")
    cycles = [a for a in found if a["kind"] == "periodic orbit"]
    if len(cycles) == 1 and late["period"]:
        cycle = cycles[0]
        attractors += (f" The periodic orbit's period is {cycle['period'] / late['period']:.5f} times the trajectory's "
                       "late period of h below.")
        for other in (a for a in found if a["kind"] == "set"):
            gap = max(abs(math.remainder(u - v, 2 * math.pi)) for u, v in zip(other["point"], cycle["point"]))
            attractors += (f" {other['name']}'s mean lies {gap:.2g} (max-norm, angles on the circle) from the orbit's "
                           "mean: trajectories on which no period was established by the horizon.")
    modes = ", ".join(late["late_mode_labels"])
    if inner and late["only_inner_pair"]:
        over = max(late["h_max"] - inner[1], inner[0] - late["h_min"])
        nxt = late["next_levels"]
        mode_text = (f"only the modes {modes} occur — the innermost pair, levels {inner[0]:+g} / {inner[1]:+g}"
                     + (f" (h overshoots them by up to {over:.4f} after a switch" if over > 0 else " (h stays within them")
                     + (f"; the next levels {nxt[0]:+g} / {nxt[1]:+g} are not reached)" if nxt and late["h_max"] < nxt[1]
                        and late["h_min"] > nxt[0] else ")"))
    else:
        mode_text = (f"the modes {modes} occur — not only the innermost pair"
                     + (f" (levels {inner[0]:+g} / {inner[1]:+g})" if inner else ""))
    spread = late["period_spread"]
    if spread is None:
        period_text = "too few up-crossings for a period"
    elif verdicts.c8_periodic(spread):
        period_text = (f"relative spread {num(spread, 2)} < {PERIOD_SPREAD:g}, dt = {late['dt']:g}): a periodic-looking "
                       "cycle, as the paper says")
    else:
        period_text = (f"relative spread {num(spread, 2)} ≥ {PERIOD_SPREAD:g}, dt = {late['dt']:g}): not "
                       "periodic-looking")
    trajectory = (
        f"- **One trajectory** from {_x0()}, p = 0 ({t['outcome']} at t = {t['t_end']:g}, {t['switches']} switches): "
        f"over the last {late['h_window']:g} time units h stays in [{late['h_min']:+.4f}, {late['h_max']:+.4f}] and "
        f"{mode_text}. Over the last {late['window']:g} time units the distance to upright stays in "
        f"[{late['distance_min']:.4f}, {late['distance_max']:.4f}] (the {late['window']:g} before: "
        f"[{num(late['distance_min_prev'])}, {num(late['distance_max_prev'])}]), and h crosses 0 upward "
        f"{late['upcrossings']} times with period {num(late['period'], 5)} ("
        + (period_text if spread is not None else period_text + ")") + ".")
    cmax = late["cycle_max_distance"]
    varies = (f"- **Cycle to cycle** the per-cycle maximum distance ranges over {_rng(cmax)} (see the distance panel of "
              "the figure)." if cmax else "- **Cycle to cycle**: no complete h cycle in the late window.")
    body = [
        survey, attractors, trajectory,
        varies + " The same trajectory with finer steps shows how much of that is the automaton's switching delay (a "
        "switch happens at the first RK4 step past a level, an O(dt) jitter); per h cycle over the same late window:",
        "",
        "| dt | period of h | per-cycle min distance | per-cycle max distance | per-cycle max h |",
        "|---|---|---|---|---|",
        *[f"| {f['dt']:g} | {num(f['period'], 5)} | {_rng(f['cycle_min_distance'])} | {_rng(f['cycle_max_distance'])} | "
          f"{_rng(f['cycle_max_h'])} |" for f in c["dt_refinement"]],
        "",
        _refinement_text(c["dt_refinement"]),
        "", "Figures: " + ", ".join(ln.link(f) for f in c["figures"] if f) + ".",
    ]
    return _section("C8", "barriers alone: the limit cycle", c, body)


def _rng(pair) -> str:
    return "—" if not pair else f"{pair[0]:.4f} – {pair[1]:.4f}"


def _refinement_text(rows: list[dict]) -> str:
    """What the step refinement of C8 shows, from the spread of the per-cycle maximum distance."""
    def width(r):
        return None if not r["cycle_max_distance"] else r["cycle_max_distance"][1] - r["cycle_max_distance"][0]

    widths = [width(r) for r in rows]
    if len(rows) < 2 or any(w is None for w in widths):
        return ""
    first, last = rows[0], rows[-1]
    w0, w1 = widths[0], widths[-1]
    step = first["dt"] / last["dt"]
    text = (f"From dt = {first['dt']:g} to {last['dt']:g} (a {step:g} × smaller step) the spread of the per-cycle "
            f"maximum distance goes from {w0:.4f} to {w1:.4f} and the period from {num(first['period'], 5)} to "
            f"{num(last['period'], 5)}: ")
    every = all(b < a for a, b in zip(widths, widths[1:]))
    if w1 >= w0:
        return text + "the modulation does not shrink with the step."
    shrink = w0 / w1 if w1 > 0 else math.inf
    if every and shrink >= step / 2:
        return text + (f"the modulation shrinks at every refinement, about in proportion to the step ({shrink:.3g} × "
                       "smaller), so it is the O(dt) switching jitter of the fixed-step automaton, and as dt → 0 the "
                       "motion tends to one periodic cycle, the limit cycle of §II.")
    return text + (f"the modulation shrinks {shrink:.3g} ×, " + ("at every refinement" if every else
                                                              "but not at every refinement")
                   + f", less than in proportion to the step ({step:g} ×).")


def sec_c9(c: dict, ln: Links) -> list[str]:
    exits = sorted({r["exit"] for r in c["rows"]})
    enters = sorted({r["enter"] for r in c["rows"]})
    table = ["| enter r² \\ exit r² | " + " | ".join(f"{e:g}" for e in exits) + " |",
             "|---|" + "---|" * len(exits)]
    by = {(r["enter"], r["exit"]): r for r in c["rows"]}
    for en in enters:
        cells = []
        for ex in exits:
            r = by.get((en, ex))
            if r is None:
                cells.append("(exit < enter: invalid)")
            else:
                mark = "**" if (en, ex) == (paper.PAPER_ENTER_RADIUS2, paper.PAPER_EXIT_RADIUS2) else ""
                cells.append(f"{mark}{pct(r['captured_fraction'])}{mark}")
        table.append(f"| {en:g} | " + " | ".join(cells) + " |")
    n = c["paper_row"]["n_points"]
    nh = c["no_hysteresis_rows"]
    body = [
        f"Measured: captured fraction of the working design (`configs/paper/double_pendulum_hybrid.yaml`) on a "
        f"{c['resolution']} × {c['resolution']} grid of the square ({n} points) for each pair of hand-over radii "
        f"(squared distances); the paper's pair in bold. `hybridstab sweep` validates every combination before "
        f"running and refuses exit < enter, so the combination(s) with exit < enter ("
        + ", ".join(f"{r['enter']:g} / {r['exit']:g}" for r in c["skipped"]) + ") are left out and an enter radius "
        "with fewer valid exits runs as its own sweep.", "", *table, "",
        f"- The paper's {paper.PAPER_ENTER_RADIUS2:g} / {paper.PAPER_EXIT_RADIUS2:g}: "
        f"{c['paper_row']['counts']['captured']}/{n} captured ({counts_text(c['paper_row']['counts'])}).",
        f"- {c['n_full']} of {c['n_rows']} combinations capture every point.",
    ]
    if nh:
        fails = [r for r in nh if r["captured_fraction"] < 1.0]
        verb = ("the hand-over fails to capture every point" if len(fails) == len(nh) else
                "the hand-over captures every point" if not fails else "")
        body.append("- Without hysteresis (exit = enter)" + (f" {verb}" if verb else "") + ": "
                    + "; ".join(f"{r['enter']:g} / {r['exit']:g}: {pct(r['captured_fraction'])}" for r in nh)
                    + " (" + "; ".join(counts_text(r["counts"]) for r in nh) + ").")
    larger = c["larger_exits_work"]
    question = (f"- Is {paper.PAPER_EXIT_RADIUS2:g} ≈ {paper.PAPER_LINEAR_WIDTH:g}² the largest exit radius² that works "
                "(the off-disk must stay inside the linear controller's basin)? ")
    if larger:
        big = max(larger)
        radius, half = math.sqrt(big), paper.PAPER_LINEAR_WIDTH / 2
        question += (f"No: at enter {paper.PAPER_ENTER_RADIUS2:g} the exit radii² " + joined(larger)
                     + f" capture every point too. An exit disk of radius {radius:.3g} — "
                     f"{radius / half:.3g} × the half-width of the paper's {paper.PAPER_LINEAR_WIDTH:g}-wide linear band"
                     + (" — works, so (without noise) the exit disk need not lie inside the linear basin's band."
                        if radius > half else " — works."))
    else:
        question += f"Yes: no tested exit radius² above {paper.PAPER_EXIT_RADIUS2:g} captures every point."
    body.append(question)
    smaller = [r for r in c["rows"] if r["exit"] < paper.PAPER_EXIT_RADIUS2]
    if smaller:
        text = ("- Smaller exit radii² (the paper's literal word is \"smaller\"): "
                + "; ".join(f"{r['enter']:g} / {r['exit']:g}: {pct(r['captured_fraction'])}" for r in smaller) + ".")
        groups = {}
        for r in smaller:
            groups.setdefault(r["exit"], []).append(r)
        grows = [g for g in groups.values() if len(g) >= 2]
        monotone = grows and all(
            all(b["captured_fraction"] <= a["captured_fraction"] for a, b in zip(sorted(g, key=lambda r: r["enter"]),
                                                                              sorted(g, key=lambda r: r["enter"])[1:]))
            and min(g, key=lambda r: r["enter"])["captured_fraction"] > max(g, key=lambda r: r["enter"])["captured_fraction"]
            for g in grows)
        if monotone:
            text += (" At the same exit radius² the captured fraction grows with the gap exit − enter, so what limits "
                     "the exit radius from below is the hysteresis gap above the enter radius.")
        body.append(text)
    return _section("C9", "hand-over radii", c, body)


def _sigma_set(fine: list[float], bad: list[float]) -> str:
    if fine and bad and max(fine) < min(bad):
        return f"It holds for σ ≤ {max(fine):g} and fails for σ ≥ {min(bad):g}."
    if fine and bad:
        return f"It holds for σ = {joined(fine)} and fails for σ = {joined(bad)}."
    if fine:
        return f"It holds at every tested σ > 0 ({joined(fine)})."
    return f"It fails at every tested σ > 0 ({joined(bad)})." if bad else ""


def sec_c10(c: dict, ln: Links) -> list[str]:
    rows = ["| σ (on " + ", ".join(c["noisy_states"]) + ") | captured | bounded | escaped | drop vs σ = 0 |",
            "|---|---|---|---|---|"]
    for r in c["rows"]:
        rows.append(f"| {r['sigma']:g} | {r['counts']['captured']} ({pct(r['captured_fraction'])}) | "
                    f"{r['counts']['bounded']} ({pct(r['bounded_fraction'])}) | "
                    f"{r['counts']['escaped'] + r['counts']['diverged']} ({pct(r['escaped_fraction'])}) | "
                    f"{100 * r['drop']:+.1f} pp |")
    bad_rows = [r for r in c["rows"] if r["sigma"] in c["sigmas_bad"]]
    if c["never_escaped"]:
        fall = "No trajectory escaped at any σ"
        if bad_rows and all(r["counts"]["bounded"] > 0 for r in bad_rows):
            fall += (f": at σ = {joined(r['sigma'] for r in bad_rows)} the points not captured are bounded — the "
                     "barriers keep them inside the bounds, but the linear controller does not hold them inside the "
                     "exit disk for the hold time.")
        else:
            fall += "."
    else:
        fell = [r for r in c["rows"] if r["escaped_fraction"] > 0]
        fall = ("Some trajectories escape: " + "; ".join(
            f"σ = {r['sigma']:g}: {r['counts']['escaped'] + r['counts']['diverged']}" for r in fell) + ".")
    body = [
        f"Measured: `configs/paper/double_pendulum_hybrid_noise.yaml` (the working design; white noise of intensity σ "
        f"on the angular accelerations, Euler–Maruyama, seed {c['seed']}) on a {c['resolution']} × {c['resolution']} "
        f"grid of the square, dt = {c['dt']:g}, t_max = {c['t_max']:g}. Under noise exact convergence is impossible, so "
        f"*captured* = stayed in the linear patch (never crossing |x − upright|² = {c['exit_radius2']:g}) for "
        f"hold_time = {c['hold_time']:g}; *bounded* = still in the barriers' net at the horizon; *escaped* = fell. "
        "The paper gives no noise level; these are ours.", "", *rows, "",
        f"Criterion (ours): \"not significantly diminished\" = the captured fraction drops by at most "
        f"{100 * c['noise_drop_criterion']:g} percentage points. "
        + _sigma_set(c["sigmas_fine"], c["sigmas_bad"]) + " " + fall,
    ]
    return _section("C10", "noise", c, body)


def sec_c11(c: dict, ln: Links) -> list[str]:
    h, l = c["hybrid"], c["literal"]
    body = [
        f"- **Working design** (`configs/paper/double_pendulum_hybrid.yaml`) from {_x0()}, p = 0, dt = {h['dt']:g}: "
        f"**{h['outcome']}**" + (f" at t = {h['t_capture']:g}" if h["t_capture"] is not None else
                                 f" at t = {h['t_end']:g}")
        + f" after {h['switches']} switches ({h['mode_runs']} mode runs); first entry into the linear patch at "
        f"t = {num(h['first_linear_entry'])}, {h['linear_entries']} entr{'y' if h['linear_entries'] == 1 else 'ies'} "
        f"in all; final distance {num(h['final_distance'], 3)}.",
        f"- **Literal design** (`configs/paper/double_pendulum_literal.yaml`), same start: **{l['outcome']}** at "
        f"t = {l['t_end']:g} after {l['switches']} switches (closest approach to upright {l['min_distance']:.3f}).",
        "", ln.image(h["figure"], "Fig. 4 analogue, working design"), "",
        f"Figures (Fig. 4 analogues: the (q1, q2) projection, two magnifications near upright, h, α, distance and "
        f"mode against time): {ln.link(h['figure'])}, {ln.link(l['figure'])}.",
    ]
    return _section("C11", "the Fig. 4 trajectory", c, body)


def sec_robustness(r: dict, ln: Links) -> list[str]:
    nom = r["nominal"]
    rows = ["| change | captured | bounded | escaped |", "|---|---|---|---|",
            f"| none (nominal) | {nom['counts']['captured']} ({pct(nom['captured_fraction'])}) | "
            f"{nom['counts']['bounded']} | "
            f"{nom['counts']['escaped'] + nom['counts']['diverged']} |"]
    for row in r["rows"]:
        cnt = row["counts"]
        rows.append(f"| {row['what']} | {cnt['captured']} ({pct(row['captured_fraction'])}) | {cnt['bounded']} | "
                    f"{cnt['escaped'] + cnt['diverged']} |")
    params = ", ".join(f"{k} = {v:g}" for k, v in r["nominal_params"].items())
    body = [
        "## Robustness of the working design", "",
        f"The working design of C6(c) on the {' × '.join(str(n) for n in nom['grid_shape'])} grid of the square with "
        f"the step halved and with each plant parameter (nominal {params}) changed by ±{100 * r['perturbation']:g}%, "
        "one at a time. The perturbed plants run the **nominal** controller: the gains and the switching normal are "
        "pinned to the nominal design's computed values (`" + "`, `".join(r["pinned_overrides"]) + "`), since the "
        "config's `poles` and `normal: auto` would otherwise be re-derived from the perturbed plant.", "", *rows, "",
        f"Worst case: {r['worst']} ({pct(r['worst_fraction'])} captured). Noise: see C10 ("
        + ", ".join(f"σ = {n['sigma']:g}: {pct(n['captured_fraction'])}" for n in r["noise"]) + ").", "",
        "Regenerate:", "", code_block([nom["command"], *r["commands"]]), ""]
    return body


def sec_design_neighbourhood(c: dict, ln: Links) -> list[str]:
    scales = c["scales"]
    by = {(r["level_scale"], r["control_scale"]): r for r in c["rows"]}
    table = ["| levels × \\ controls × | " + " | ".join(f"{f:g}" for f in scales) + " |",
             "|---|" + "---|" * len(scales)]
    for fl in scales:
        cells = []
        for fc in scales:
            r = by[(fl, fc)]
            mark = "**" if fl == fc == 1.0 else ""
            cells.append(f"{mark}{pct(r['captured_fraction'])}{mark} (c/e {r['inner_c_over_e']:.1f})")
        table.append(f"| {fl:g} | " + " | ".join(cells) + " |")
    body = [
        "## Design neighbourhood of the working design", "",
        f"The working design's levels and controls, each scaled (all pairs together), on a {c['resolution']} × "
        f"{c['resolution']} grid of the square: captured fraction, and the inner pair's c/e (Table I bound "
        f"{c['bound']:.3f}, actual threshold {c['threshold']:.3f}). The design itself in bold. "
        f"{c['n_full']} of {len(c['rows'])} combinations capture every point.", "", *table, "",
        ln.image(c.get("figure"), "heat map of the design neighbourhood"), "",
        "Regenerate:", "", code_block([c["command"]]), ""]
    return body


def sec_designs_found(c: dict, c6: dict, ln: Links) -> list[str]:
    """The shipped synthesized design (measured by this run) and the limit curve (read from its
    committed JSON, with the command that writes it)."""
    f, sample, run = c["captured"], c["sample"], c["run"]
    lit, hyb = c6["literal_big"], c6["hybrid_big"]
    grid = " × ".join(str(n) for n in hyb["grid_shape"])
    body = [
        "## Designs the tool finds", "",
        f"The paper's square [2.5, 3.7]² at p1 = p2 = 0 under the paper's own actuator limit |α| ≤ {c['u_max']:g}: "
        f"`{run['config']}` ({_law_text(c['linear_law'])} saturated at {c['u_max']:g}, and {c['pairs']} barrier pairs "
        f"and hand-over radii, found by `hybridstab synthesize`, docs/synthesis.md; largest |α| "
        f"{c['largest_control']:.3f}) "
        f"captures **{pct(f['fraction'])}** of {run['n_points']} {sample['method']} points of the square (seed "
        f"{sample['seed']}; 95% interval [{pct(f['low'])}, {pct(f['high'])}]). On the {grid} grid of C6 the paper's "
        f"printed design captures {pct(lit['captured_fraction'])} and the working design "
        f"{pct(hyb['captured_fraction'])}, the latter with |α| up to {c['working_largest_control']:g}.", ""]
    curve = c.get("curve")
    if curve is None:
        return body + [f"(No limit curve: `{c['curve_file']}` is absent.)", "", "Regenerate:", "",
                       code_block([c["command"]]), ""]
    rows = curve["curve"]
    limits = ",".join(f"{r['u_max']:g}" for r in rows)
    synth = shell(["hybridstab", "synthesize", curve["config"], "--u-max", limits, "--pairs", str(curve["pairs"]),
                   "--budget", str(curve["budget"]), "--seed", str(curve["seed"]), "--points", str(curve["points"]),
                   *(["--robust"] if curve.get("robust") else []),
                   *(["--search-linear"] if curve.get("search_linear") else []), "--out", str(Path(c["curve_file"]).parent)])
    table = ["| limit U | verified captured (fresh points, 95% interval) | on the search's points | step check (dt/2, "
             "search's points) | verify (dt/2, fresh points) | candidates |", "|---|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| {r['u_max']:g} | {pct(r['fraction'])} [{pct(r['low'])}, {pct(r['high'])}] of {r['n']} | "
                     f"{pct(r['search_fraction'])} | {r['step_changed']} of {curve['points']} changed (rank "
                     f"{r['step_rank'] + 1}) | {r['verify_flips']} of {r['verify_n']} changed | {r['evaluations']} |")
    passed = [r for r in rows if r["verify_passed"]]
    best = max(passed, key=lambda r: r["fraction"]) if passed else None
    body += [
        f"The limit curve, the best verified fraction against the actuator limit U, is read from `{c['curve_file']}` "
        f"(committed; `hybridstab reproduce` does not recompute it, since one synthesis per limit takes minutes). "
        f"It was written by `{synth}`: a budget of {curve['budget']} candidates per limit on {curve['points']} "
        f"points, {curve['pairs']} pairs. Each limit's design is the first of the best distinct candidates (by "
        f"captured fraction at the config's step) whose outcomes on the search's points change on at most "
        f"{curve['step_check']['max_share']:.0%} of them with the step halved (`synthesize`'s step check; its rank among the candidates in the table). The verified "
        f"fraction goes from {pct(rows[0]['fraction'])} at U = "
        f"{rows[0]['u_max']:g} to {pct(rows[-1]['fraction'])} at U = {rows[-1]['u_max']:g}"
        + (f"; the highest of a design that passes `verify` is {pct(best['fraction'])}, first at U = "
           f"{best['u_max']:g}." if best is not None else ".") + _failed_verifications(rows), "", *table, "",
        "Regenerate:", "", code_block([c["command"], synth]), ""]
    return body


def _law_text(law: dict) -> str:
    """The linear law of ``claims.linear_law`` in words: the paper's (its §IV poles), poles, an LQR
    law with its diagonal Q, or gains."""
    if "poles" in law:
        if tuple(law["poles"]) == paper.PAPER_POLES:
            return "the paper's linear law"
        return "the linear law with poles " + ", ".join(f"{p:g}" for p in law["poles"])
    if "lqr_q" in law:
        return f"the LQR law with Q = diag({', '.join(f'{q:.3g}' for q in law['lqr_q'])}) and R = {law['lqr_r']:g}"
    return "its linear law"


def _failed_verifications(rows: list[dict]) -> str:
    """A sentence naming the limits whose design failed ``verify`` at dt/2 (its fraction depends
    on the step), or nothing when every design passed."""
    failed = [r for r in rows if not r["verify_passed"]]
    if not failed:
        return " Every design passed `verify` with the step halved."
    named = [f"U = {r['u_max']:g} ({r['verify_flips']} of {r['verify_n']} outcomes changed)" for r in failed]
    listed = named[0] if len(named) == 1 else ", ".join(named[:-1]) + " and " + named[-1]
    return (f" With the step halved, `verify` failed the design{'s' if len(failed) > 1 else ''} at {listed}: more "
            "outcomes than `verify` accepts depend on the step there, so such a fraction is the step's as much as "
            "the design's.")


def sec_criteria(claims: dict) -> list[str]:
    rows = ["## Criteria", "",
            f"Each verdict is decided in code by a pure function of the measured numbers (`{VERDICTS_MODULE}`): the "
            "criterion, the numbers it was given (from this run) and the verdict. The tolerances are ours; the paper "
            "gives none.", "",
            "| claim | criterion | measured inputs | verdict |", "|---|---|---|---|"]
    for cid in CLAIM_IDS:
        c = claims[cid]
        rows.append(f"| [{cid}](#{cid.lower()}) | {cell(c.get('criterion', '—'))} | "
                    f"{cell(inputs_text(c.get('verdict_inputs', {})))} | {verdict(c['verdict'])} |")
    return rows + [""]


# --------------------------------------------------------------------------------------------
# the whole report
# --------------------------------------------------------------------------------------------

def _story(claims: dict) -> str:
    """One paragraph under the summary table, from the verdicts and the numbers behind them."""
    groups = {v: [cid for cid in CLAIM_IDS if claims[cid]["verdict"] == v] for v in _VERDICT_MARK}
    parts = [f"{verdict(v).split(' ', 1)[1]}: {', '.join(ids)}" for v, ids in groups.items() if ids]
    text = (f"Verdicts are decided in code from the measured numbers (`{VERDICTS_MODULE}`, see "
            "[Criteria](#criteria)) — " + "; ".join(parts) + ".")
    c6, c11 = claims["C6"], claims["C11"]
    literal_pairs = c6["variants"][0]["pairs"]
    bound = c6["table1_bound"]
    literal_fails = c6["literal_big"]["captured_fraction"] < 1.0
    working = c6["hybrid_small"]["captured_fraction"] == 1.0 and c6["hybrid_big"]["captured_fraction"] == 1.0
    if literal_fails:
        where = "C6, C11" if c11["literal"]["outcome"] != "captured" else "C6"
        text += f" The paper's printed barrier numbers do not give its basin ({where})"
        if literal_pairs and bound is not None and all(p["c_over_e"] < bound for p in literal_pairs):
            text += ": every printed barrier pair is below the paper's own Table I bound"
        text += "."
        hyb = c6["hybrid_pairs"]
        if working:
            above = bool(hyb) and bound is not None and all(p["c_over_e"] > bound for p in hyb)
            text += (f" Barriers designed by the paper's method (`{c6['hybrid_small']['config']}`"
                     + (f", every pair's c/e at least {min(p['c_over_e'] for p in hyb) / bound:.1f} × the bound"
                        if above else "")
                     + ") capture every point of the square, and the claims about the hybrid controller (C7–C11 and "
                       "the robustness section) are measured with that working design.")
    return text


def render_report(doc: dict, report_path: str | Path) -> str:
    """The Markdown text of REPRODUCTION.md for ``doc`` (links relative to ``report_path``'s folder; figures
    through their committed copies when ``doc["figure_copies"]`` lists them)."""
    rd = Path(report_path).resolve().parent
    ln = Links(rd, dict(doc.get("figure_copies") or {}))
    meta, claims = doc["meta"], doc["claims"]
    statements = paper_statements()
    lines = ["# Reproduction of Guckenheimer (1995), claims C1–C11", "",
             "J. Guckenheimer, *A Robust Hybrid Stabilization Strategy for Equilibria*, IEEE Trans. Automatic Control "
             "40(2), 1995 (claims as listed in `docs/paper.md`).", ""]
    if meta["quick"]:
        lines += ["> **Quick mode** (`hybridstab reproduce --quick`): tiny grids for the test suite. These are NOT the "
                  "reproduction's numbers; run `hybridstab reproduce` for them.", ""]
    copies = sorted({relative(Path(p).parent, rd) for p in ln.copies.values()})
    lines += [
        f"Generated by `{meta['command']}` — hybridstab {meta['hybridstab_version']}"
        + (f", commit {meta['git_commit'][:12]}{' + local changes' if meta.get('git_dirty') else ''}"
           if meta.get("git_commit") else "")
        + f", {meta['created']}, {meta['threads']} thread(s), {meta['total_seconds']:.0f} s. "
        f"**Every number on this page was computed by that run** (all of them are in "
        f"`{relative(meta['json'], rd)}`); values labelled *paper* are the paper's own, quoted for comparison. "
        f"`{meta['out_display']}/` is not committed: `hybridstab reproduce` regenerates it and this file"
        + (", and the small copies of the figures shown here in " + ", ".join(f"`{c}/`" for c in copies)
           + " (committed)" if copies else "")
        + ". Each command listed below, run from the repository root, regenerates the numbers beside it through the "
        "same configs, `--set` overrides and library calls.", "",
        "## Summary", "",
        "| claim | the paper says | verdict | key number (measured) |", "|---|---|---|---|",
    ]
    for cid in CLAIM_IDS:
        c = claims[cid]
        lines.append(f"| [{cid}](#{cid.lower()}) | {cell(statements[cid][1])} | {verdict(c['verdict'])} | "
                     f"{cell(c['key'])} |")
    rob = claims["robustness"]
    lines += [f"| [robustness](#robustness-of-the-working-design) | (§I, §IV: the strategy is robust) | — | "
              f"worst of {len(rob['rows'])} perturbations: {rob['worst']}, {pct(rob['worst_fraction'])} captured |", ""]
    lines += [_story(claims), ""]
    lines += sec_criteria(claims)
    fig = doc.get("figures", {}).get("side_by_side")
    conv = meta["conventions"]
    lines += ["## Conventions", "",
              f"Outcomes of one trajectory (fixed-step RK4 with the switching logic inline): **captured** = entered "
              f"the linear patch and came within |x − upright|² < {conv['capture_radius2']:g} of upright; **bounded** "
              f"= inside the bounds at the horizon, not captured; **escaped** = |x − upright| > "
              f"{conv['escape_radius']:g}; **diverged** = NaN/Inf. Distances are Euclidean in "
              "(q1 − π, q2 − π, p1, p2) "
              "(docs/paper.md, fact 9). Grids include their end points.", "",
              "Figures: " + ", ".join(ln.link(p, _FIGURE_LABELS.get(name, name))
                                      for name, p in doc.get("figures", {}).items()) + ".", ""]
    renderers = {"C1": sec_c1, "C2": sec_c2, "C3": sec_c3, "C4": sec_c4, "C5": sec_c5, "C6": sec_c6,
                 "C8": sec_c8, "C9": sec_c9, "C10": sec_c10, "C11": sec_c11}
    for cid in CLAIM_IDS:
        if cid == "C7":
            lines += sec_c7(claims[cid], ln, fig)
        else:
            lines += renderers[cid](claims[cid], ln)
    lines += sec_robustness(rob, ln)
    if "design_neighbourhood" in claims:
        lines += sec_design_neighbourhood(claims["design_neighbourhood"], ln)
    if "designs_found" in claims:
        lines += sec_designs_found(claims["designs_found"], claims["C6"], ln)
    lines += ["## Runtime", "",
              f"Total {meta['total_seconds']:.1f} s on {meta['threads']} thread(s); the slowest steps: "
              + ", ".join(f"{t['step']} {t['seconds']:.1f} s" for t in
                          sorted(meta["timings"], key=lambda t: -t["seconds"])[:5]) + ".", ""]
    text = "\n".join(lines)
    while "\n\n\n" in text:
        text = text.replace("\n\n\n", "\n\n")
    return text.rstrip() + "\n"
