"""REPRODUCTION.md, written from the measured numbers of ``reproduction.json`` only.

:func:`render_report` takes the document :func:`hybridstab.workflows.reproduce.reproduce` writes as
``reproduction.json`` and returns the Markdown text. Every number in it is formatted from that
document or, labelled "paper", from :mod:`hybridstab.workflows.reproduce.paper` (the paper's printed values).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from . import paper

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


def link(path: str | None, report_dir: Path, label: str | None = None) -> str:
    if path is None:
        return "—"
    rel = os.path.relpath(Path(path).resolve(), report_dir.resolve())
    rel = Path(rel).as_posix()
    return f"[{label or rel}]({rel})"


def image(path: str | None, report_dir: Path, alt: str) -> str:
    if path is None:
        return ""
    rel = Path(os.path.relpath(Path(path).resolve(), report_dir.resolve())).as_posix()
    return f"![{alt}]({rel})"


def cell(text: str) -> str:
    """Text for a Markdown table cell (a literal ``|`` would end the cell)."""
    return str(text).replace("|", "\\|")


def verdict(v: str) -> str:
    return _VERDICT_MARK.get(v, v)


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------

def _section(cid: str, title: str, claim: dict, body: list[str]) -> list[str]:
    where, said = paper_statements()[cid]
    return [f"## {cid} — {title}", "",
            f"**Paper** ({where}): {said}.", "",
            *body, "",
            f"**Verdict: {verdict(claim['verdict'])}.**", "",
            "Regenerate:", "", code_block(claim["commands"]), ""]


def sec_c1(c: dict, rd: Path) -> list[str]:
    d = c["decimals"]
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
        body.append(f"λ = {r['lambda']:g} computes to {r['computed']:.6f}, i.e. {r['rounded']:.{d}f}, where the paper "
                    f"prints {r['paper']:.{d}f}: a difference of {abs(r['difference']):.1e} in the last printed digit "
                    "(a rounding or typesetting slip" + ("; every other row agrees)." if len(mism) == 1 else ")."))
    body.append("")
    body.append("The *actual threshold* is the least c/e at which the return map of one symmetric barrier pair has a "
                "fixed point at all (a saddle-node): Table I is sufficient, not necessary — cycles exist well below it.")
    return _section("C1", "Table I", c, body)


def sec_c2(c: dict, rd: Path) -> list[str]:
    p = c["phase"]
    lib, sim, reg = p["library"] or {}, p["simulation"] or {}, p["trapping_region"]
    chk = reg.get("check") or {}
    s = c["survey"]
    body = [f"Measured on `{p['config']}`: λ1 = {p['lambda1']:g}, λ2 = {p['lambda2']:g} (λ = {p['lambda']:g}), "
            f"one barrier pair e = {p['e']:g}, c = {p['c']:g}, so c/e = {p['c_over_e']:g} against the Table I bound "
            f"{p['table1_bound']:.4f} (actual threshold {p['threshold']:.4f}); RK4 dt = {p['dt']:g}.", ""]
    if c["exists"]:
        body += [
            f"- **Cycle exists**: the design library's half map has the fixed point u* = {lib['fixed_point_u']:.8f} "
            f"(the cycle enters L+ at ({lib['fixed_point'][0]:.6f}, {lib['fixed_point'][1]:.6f})), period "
            f"{lib['period']:.6f}; direct simulation with the survey kernel finds u* = {sim['fixed_point_u']:.8f}, "
            f"period {sim['period']:.6f} (largest half-map difference library vs simulation "
            f"{num(sim['max_half_map_error_vs_library'], 2)}).",
            f"- **Stable**: return-map multiplier {lib['multiplier']:.6f} (library), {sim['multiplier']:.6f} "
            f"(simulation), both < 1; the simulated return map's slope on the segment s+ lies in "
            f"[{sim['slope_range'][0]:.4f}, {sim['slope_range'][1]:.4f}] (a contraction, as the proof says).",
            f"- **Unique (evidence)**: P(u) − u changes sign {sim['sign_changes_of_P_minus_u']} time(s) on s+ = "
            f"[{sim['segment_u'][0]:.4f}, {sim['segment_u'][1]:.4f}] (in units of e); {c['n_converged']} of "
            f"{c['n_starts']} iterated starts across s+ converge to the same fixed point (spread "
            f"{num(c['iterate_spread'], 2)}).",
        ]
    else:
        body.append("- **No cycle**: c/e is below the threshold.")
    body += [
        f"- **Trapping region R** (Corollary 2.1): {'trapping' if reg['trapping'] else 'not trapping'} (the half map "
        f"sends s+ into itself). By simulation up to t = {num(chk.get('horizon'))}: {chk.get('n_tube')} starts in the "
        f"flow tubes of s± stay in R (worst excursion {num(chk.get('tube_worst_steps'), 2)} RK4 steps — the "
        f"overshoot of a switch); of {chk.get('n_any')} uniform starts anywhere in R (patch by rule "
        f"`{chk.get('rule')}`), {chk.get('any_leaving')} leave R by up to {num(chk.get('any_worst_distance'), 3)} "
        f"before their first switch, and {'all' if chk.get('any_all_bounded') else 'NOT all'} end on the cycle.",
        f"- Survey of the window ({grid_text(s)}, {integ(s)}): {counts_text(s['counts'])} (bounded = still between "
        "the barriers at the horizon; escaped = started outside the barriers' reach).",
        "", image(c["figures"][0], rd, "Fig. 1 analogue: normal-form phase portrait"), "",
        f"Figure: {link(c['figures'][0], rd)} (Fig. 1 analogue)"
        + (f"; basin map {link(c['figures'][1], rd)}." if c["figures"][1] else "."),
    ]
    return _section("C2", "normal-form limit cycle (Theorem 2.2)", c, body)


def sec_c3(c: dict, rd: Path) -> list[str]:
    body = ["| | γ1 | γ2 | γ3 | γ4 |", "|---|---|---|---|---|",
            "| paper | " + " | ".join(f"{g:g}" for g in c["paper_gains"]) + " |",
            "| computed (§IV formula, `place_poles_paper`) | " + " | ".join(f"{g:.6f}" for g in c["gains"]) + " |",
            "| `scipy.signal.place_poles` (γ = −K) | " + " | ".join(f"{g:.6f}" for g in c["scipy_place_poles_gains"])
            + " |", "",
            "Measured: the linearization at upright (q1 = q2 = π, p = 0) has eigenvalues "
            + ", ".join(f"{e:+g}" for e in c["eigenvalues"]) + ", v = ∂F/∂α = ("
            + ", ".join(f"{x:g}" for x in c["v"]) + "); the §IV pole-placement formula for poles "
            + ", ".join(f"{p:g}" for p in c["poles"]) + f" gives γ above: max |γ − paper| = {c['max_difference']:.1e} "
            f"({'agrees' if c['agree_4_decimals'] else 'does NOT agree'} to 4 decimals), scipy agrees to "
            f"{c['scipy_max_difference']:.1e}; closed-loop eigenvalues "
            + ", ".join(f"{e:.6f}" for e in c["closed_loop_eigenvalues"]) + f" (max error {c['pole_error']:.1e}). "
            "The gains act on (−sin q1, −sin q2, p1, p2) ≈ (q1 − π, q2 − π, p1, p2)."]
    return _section("C3", "linear gains", c, body)


def sec_c4(c: dict, rd: Path) -> list[str]:
    body = ["Measured: the computed switching normal (annihilating the stable eigenspace and the tangent of the "
            "curve of equilibria under constant α, `design.switching_normal`), scaled onto the paper's, is ("
            + ", ".join(f"{x:.6f}" for x in c["computed_normal"]) + ") vs the paper's ("
            + ", ".join(f"{x:.6f}" for x in c["paper_normal"]) + f"): angle {c['angle_deg']:.1e}°.", "",
            f"- |n̂ · ŵ| over the stable eigenvectors ŵ: {c['max_on_stable_eigenvectors']:.1e} (h vanishes on the "
            "stable eigenspace);",
            "- |n̂ · t̂| for the control-curve tangent t̂ = −A⁻¹v/|A⁻¹v| = ("
            + ", ".join(f"{x:.4f}" for x in c["control_curve_tangent"]) + f"): {c['on_control_curve_tangent']:.1e};",
            "- |n̂ · v̂| for the paper's \"control direction\" v = ("
            + ", ".join(f"{x:g}" for x in c["paper_control_direction"]) + f"): {c['on_control_direction']:.4f} — "
            "not zero: the barriers contain the *tangent to the control curve* (as §II remark 2 says), not v itself; "
            "the paper's §IV wording is loose, its h is right.",
            f"- In the normal-form coordinates of the unstable pair (λ = {num(c['normal_form_lambda'])}), the paper's "
            f"h = {c['normal_form_k']:.6f} (X2 − X1), i.e. level numbers of the paper's h are "
            f"{1 / c['normal_form_k']:.4g} × smaller than in normal-form units (where |α| / |level| is Table I's c/e)."]
    return _section("C4", "switching normal", c, body)


def sec_c5(c: dict, rd: Path) -> list[str]:
    w, L = c["width"], c["length"]
    wr, lr = c["width_run"], c["length_run"]
    body = [
        f"- **Width across the diagonal** (`{wr['config']}`: {wr['n_points']} points on the line through upright "
        f"along (1, −1)/√2, `across` ∈ [{w['line'][0]:g}, {w['line'][1]:g}], {integ(wr)}): captured interval "
        f"[{fixed(w['lo'])}, {fixed(w['hi'])}], **width {w['length']:.4f}** (resolution: grid spacing "
        f"{w['spacing']:.1e}; the true edges lie within one spacing outside the extreme captured points). "
        f"{'Contiguous' if w['runs'] == 1 else 'NOT contiguous'} ({w['runs']} run(s) of captured points on the line, "
        f"{w['outside']} outside the central one). Paper: ≈ {paper.PAPER_LINEAR_WIDTH:g} — "
        f"{'agrees' if c['width_ok'] else 'disagrees'}.",
        f"- **Length along the diagonal** (`{lr['config']}`: {lr['n_points']} points along (1, 1)/√2, "
        f"`along_diagonal` ∈ [{L['line'][0]:g}, {L['line'][1]:g}], {integ(lr)}): captured interval "
        f"[{fixed(L['lo'], 3)}, {fixed(L['hi'], 3)}], **length {L['length']:.3f} in arc length** (spacing "
        f"{L['spacing']:.1e}; {'contiguous' if L['runs'] == 1 else 'NOT contiguous'}), i.e. an extent of "
        f"{c['length_q1_extent']:.3f} in q1 (and in q2). Paper: ≈ {paper.PAPER_LINEAR_LENGTH:g} — "
        f"{'agrees' if c['length_ok'] else 'disagrees'}: the measured band is about "
        f"{L['length'] / paper.PAPER_LINEAR_LENGTH:.1f} × the paper's length. "
        + (f"It reaches {c['half_length']:.3f} from upright on each side, so the paper's {paper.PAPER_LINEAR_LENGTH:g} "
           "matches the half-length (distance from upright to the band's end), not the length."
           if c["half_length_matches_paper_length"] else ""),
        f"- **Basin maps** of `{c['map_small']['config']}` ({integ(c['map_small'])}): "
        f"{shape(c['map_small'])}: {captured_text(c['map_small'])}; {shape(c['map_big'])}: "
        f"{captured_text(c['map_big'])} — a thin diagonal band (figure under C7).",
    ]
    return _section("C5", "linear controller's basin", c, body)


def sec_c6(c: dict, rd: Path) -> list[str]:
    ls, lb, hs, hb = c["literal_small"], c["literal_big"], c["hybrid_small"], c["hybrid_big"]
    bound = c["table1_bound"]
    body = [
        f"(a) **The literal design** (`{ls['config']}`: the paper's h, levels "
        + ", ".join(f"{v:g}" for v in c["literal_levels"]) + ", α = " + ", ".join(f"{v:g}" for v in c["literal_controls"])
        + f" (docs/paper.md, fact 6), hand-over {c['literal_enter']:g} / {c['literal_exit']:g}, initial_patch "
        f"{c['literal_initial_patch']}; {integ(ls)}) on the square {_square()} of p1 = p2 = 0: {shape(ls)}: "
        f"{captured_text(ls)}; {shape(lb)}: {captured_text(lb)} ({counts_text(lb['counts'])}).",
        "",
        f"(b) **Every reasonable reading** of the literal numbers, each on the {shape(ls)} grid. The c/e column is "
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
    if c["variants_reproducing"]:
        body.append("Readings that capture the whole square: " + "; ".join(c["variants_reproducing"]) + ".")
    else:
        best = max(c["variants"], key=lambda v: v["captured_fraction"])
        below = [v for v in c["variants"] if v["pairs"] and not any(p["ok"] for p in v["pairs"])]
        lit_pairs = c["variants"][0]["pairs"]
        text = (f"No reading captures the square. {len(below)} of {len(c['variants'])} readings have no pair above the "
                f"Table I bound (docs/paper.md, fact 7: with the printed numbers each pair's c/e is "
                + ", ".join(f"{p['c_over_e']:.3g}" for p in lit_pairs) + f" in normal-form units, below the bound "
                f"{num(bound)} and even below the actual threshold {num(lit_pairs[0]['threshold'])} of C1, so no pair "
                f"can hold a cycle), and those capture at most {pct(max(v['captured_fraction'] for v in below))} "
                f"of the square. " if below else "No reading captures the square. ")
        text += (f"The best reading is \"{best['reading']}\" ({pct(best['captured_fraction'])} captured, "
                 f"{best['counts']['bounded']} bounded, {best['counts']['escaped'] + best['counts']['diverged']} escaped), "
                 "with pairs' c/e " + ", ".join(f"{p['c_over_e']:.3g}" for p in best["pairs"]) + ".")
        if best["suffix"] == "normal_form_units" and c.get("paper_h_k"):
            text += (f" Its c/e are above the bound, but its levels are then {1 / c['paper_h_k']:.3g} × closer to "
                     "h = 0 than the paper's (in the paper's h), and part of the square is never guided into the "
                     "linear patch.")
        body.append(text)
    body += [
        "",
        f"(c) **A working design by the paper's method** (`{hs['config']}`: the paper's linear controller and "
        f"hand-over, barriers on the computed switching normal with every pair's c/e far above the bound: "
        + ", ".join(f"{p['c_over_e']:.3g}" for p in c["hybrid_pairs"]) + f" vs {num(bound)}; {integ(hs)}): "
        f"{shape(hs)}: {captured_text(hs)}; {shape(hb)}: {captured_text(hb)} ({counts_text(hb['counts'])}).",
        "",
        ("So the claim holds for the paper's *method* but not for its printed numbers: with the printed levels and "
         "controls every barrier pair is below the paper's own Table I bound.")
        if c["verdict"] == "partly" and not any(p["ok"] for p in c["variants"][0]["pairs"]) else "",
    ]
    return _section("C6", f"the hybrid basin contains the square {_square()}", c, body)


def sec_c7(c: dict, rd: Path, figure: str | None) -> list[str]:
    h, l = c["hybrid_width"], c["linear_width"]
    r = c["hybrid_width_run"]
    body = [
        f"- **Widths across the diagonal**: hybrid (`{r['config']}`, the working design of C6(c): {r['n_points']} "
        f"points, `across` ∈ [{h['line'][0]:g}, {h['line'][1]:g}], spacing {h['spacing']:.1e}, {integ(r)}) captures "
        f"the interval [{fixed(h['lo'], 3)}, {fixed(h['hi'], 3)}] around upright, **width {h['length']:.3f}** "
        f"({h['outside']} further captured points outside it, in {max(h['runs'] - 1, 0)} fringe run(s)). The square "
        f"{_square()} reaches {c['square_extent_across']:.3f} from upright along this line, so the captured interval "
        f"{'covers' if c['covers_square'] else 'does NOT cover'} the square's extent. Linear (C5): width "
        f"{l['length']:.4f}. **Ratio {num(c['width_ratio'], 3)}**; the square's side over the linear width is "
        f"{num(c['square_side_ratio'], 3)} "
        f"(paper: \"an order of magnitude\", ≥ {c['paper_ratio']:g}).",
    ]
    for size in ("small", "big"):
        a = c["areas"][size]
        body.append(f"- **Areas** on the same {' × '.join(str(n) for n in a['grid_shape'])} grid of the square "
                    f"({'same grid' if a['same_grid'] else 'DIFFERENT grids'}): hybrid {pct(a['hybrid_fraction'])} vs "
                    f"linear {pct(a['linear_fraction'])} captured, ratio **{num(a['ratio'], 3)}**.")
    if figure:
        body += ["", image(figure, rd, "basin maps: linear, literal hybrid, working hybrid"), "",
                 f"Figure: {link(figure, rd)} — linear controller, literal hybrid design, working hybrid design, on "
                 f"the {' × '.join(str(n) for n in c['areas']['big']['grid_shape'])} grid."]
    return _section("C7", "hybrid vs linear: widths and areas", c, body)


def sec_c8(c: dict, rd: Path) -> list[str]:
    s, t, late = c["survey"], c["trajectory"], c["late"]
    inner = late["inner_levels"]
    body = [
        f"- **Survey** (`{s['config']}`: the working barriers without the linear controller, {grid_text(s)}, "
        f"{integ(s)}): {counts_text(s['counts'])} — {pct(c['bounded_fraction'])} bounded, none captured (there is "
        "no linear patch to capture in) and none escaped.",
        f"- **One trajectory** from {_x0()}, p = 0 ({t['outcome']} at t = {t['t_end']:g}, {t['switches']} switches): "
        f"over the last {late['h_window']:g} time units h stays in [{late['h_min']:+.4f}, {late['h_max']:+.4f}] and "
        f"only the modes " + ", ".join(late["late_mode_labels"]) + f" occur — the innermost pair, levels "
        f"{inner[0]:+g} / {inner[1]:+g}"
        + (" (h overshoots them after each switch before turning back" if late["h_max"] > inner[1] else " (")
        + (f"; the next levels {late['next_levels'][0]:+g} / {late['next_levels'][1]:+g} are not reached"
           if late["next_levels"] and late["h_max"] < late["next_levels"][1] and late["h_min"] > late["next_levels"][0]
           else "") + "). "
        f"Over the last {late['window']:g} time units the distance to upright stays in "
        f"[{late['distance_min']:.4f}, {late['distance_max']:.4f}] (the {late['window']:g} before: "
        f"[{num(late['distance_min_prev'])}, {num(late['distance_max_prev'])}]), and h crosses 0 upward "
        f"{late['upcrossings']} times with period {num(late['period'], 5)} (relative spread "
        f"{num(late['period_spread'], 2)}, dt = {late['dt']:g}): a periodic-looking cycle, "
        f"{'as' if c['periodic'] else 'NOT as'} the paper says.",
        "- **Cycle to cycle** the oscillation varies (see the distance panel of the figure). "
        "The same trajectory with finer steps shows how much of that is the automaton's switching delay (a switch "
        "happens at the first RK4 step past a level, an O(dt) jitter); per h cycle over the same late window:",
        "",
        "| dt | period of h | per-cycle min distance | per-cycle max distance | per-cycle max h |",
        "|---|---|---|---|---|",
        *[f"| {f['dt']:g} | {num(f['period'], 5)} | {_rng(f['cycle_min_distance'])} | {_rng(f['cycle_max_distance'])} | "
          f"{_rng(f['cycle_max_h'])} |" for f in c["dt_refinement"]],
        "",
        _refinement_text(c["dt_refinement"]),
        "", "Figures: " + ", ".join(link(f, rd) for f in c["figures"] if f) + ".",
    ]
    return _section("C8", "barriers alone: the limit cycle", c, body)


def _rng(pair) -> str:
    return "—" if not pair else f"{pair[0]:.4f} – {pair[1]:.4f}"


def _refinement_text(rows: list[dict]) -> str:
    def width(r, key):
        return None if not r[key] else r[key][1] - r[key][0]

    first, last = rows[0], rows[-1]
    w0, w1 = width(first, "cycle_max_distance"), width(last, "cycle_max_distance")
    if w0 is None or w1 is None:
        return ""
    shrinks = w1 < w0
    return (f"From dt = {first['dt']:g} to {last['dt']:g} the spread of the per-cycle maximum distance goes from "
            f"{w0:.4f} to {w1:.4f} and the period from {num(first['period'], 5)} to {num(last['period'], 5)}: "
            + ("the modulation shrinks with the step, so it is the switching jitter of the fixed-step automaton, "
               "and the motion tends to one periodic cycle, the limit cycle of §II." if shrinks else
               "the modulation does not shrink with the step (not a discretization effect)."))


def sec_c9(c: dict, rd: Path) -> list[str]:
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
        body.append("- Without hysteresis (exit = enter) the hand-over fails: "
                    + "; ".join(f"{r['enter']:g} / {r['exit']:g}: {pct(r['captured_fraction'])}" for r in nh)
                    + " (" + "; ".join(counts_text(r["counts"]) for r in nh) + ").")
    smaller = [r for r in c["rows"] if r["exit"] < paper.PAPER_EXIT_RADIUS2]
    body.append(
        f"- Is {paper.PAPER_EXIT_RADIUS2:g} ≈ {paper.PAPER_LINEAR_WIDTH:g}² the largest exit radius² that works (the "
        "off-disk must stay inside the linear controller's basin)? " + (
            f"No: at enter {paper.PAPER_ENTER_RADIUS2:g} every tested exit radius² up to "
            f"{max(c['working_exits_at_paper_enter']):g} captures every point. Evidently, once inside the enter disk, "
            "the linear controller does not carry these trajectories out again, so (without noise) the exit disk need "
            f"not lie inside the linear basin's {paper.PAPER_LINEAR_WIDTH:g}-wide band."
            if c["larger_exits_work"] else
            f"Yes: no tested exit radius² above {paper.PAPER_EXIT_RADIUS2:g} captures every point."))
    if smaller:
        body.append(
            "- Smaller exit radii² (the paper's literal word is \"smaller\"): "
            + "; ".join(f"{r['enter']:g} / {r['exit']:g}: {pct(r['captured_fraction'])}" for r in smaller)
            + ". What limits the exit radius from below is the hysteresis gap above the enter radius, not the "
              "size of the linear basin.")
    return _section("C9", "hand-over radii", c, body)


def sec_c10(c: dict, rd: Path) -> list[str]:
    rows = ["| σ (on " + ", ".join(c["noisy_states"]) + ") | captured | bounded | escaped | drop vs σ = 0 |",
            "|---|---|---|---|---|"]
    for r in c["rows"]:
        rows.append(f"| {r['sigma']:g} | {r['counts']['captured']} ({pct(r['captured_fraction'])}) | "
                    f"{r['counts']['bounded']} ({pct(r['bounded_fraction'])}) | "
                    f"{r['counts']['escaped'] + r['counts']['diverged']} ({pct(r['escaped_fraction'])}) | "
                    f"{100 * r['drop']:+.1f} pp |")
    body = [
        f"Measured: `configs/paper/double_pendulum_hybrid_noise.yaml` (the working design; white noise of intensity σ "
        f"on the angular accelerations, Euler–Maruyama, seed {c['seed']}) on a {c['resolution']} × {c['resolution']} "
        f"grid of the square, dt = {c['dt']:g}, t_max = {c['t_max']:g}. Under noise exact convergence is impossible, so "
        f"*captured* = stayed in the linear patch (never crossing |x − upright|² = {c['exit_radius2']:g}) for "
        f"hold_time = {c['hold_time']:g}; *bounded* = still in the barriers' net at the horizon; *escaped* = fell. "
        "The paper gives no noise level; these are ours.", "", *rows, "",
        f"Criterion (ours): \"not significantly diminished\" = the captured fraction drops by at most "
        f"{100 * c['noise_drop_criterion']:g} percentage points. "
        + (f"It holds for σ ≤ {c['largest_fine_sigma']:g}" if c["largest_fine_sigma"] is not None
           else "It holds for no σ > 0")
        + (f" and fails for σ ≥ {min(c['sigmas_bad']):g}" if c["sigmas_bad"] else "") + ". "
        + ("No trajectory escaped at any σ: at the larger noise levels the barriers still keep every trajectory "
           "near upright (bounded), but the linear controller no longer holds it inside the exit disk for the hold "
           "time." if c["never_escaped"] else "Some trajectories escape under noise."),
    ]
    return _section("C10", "noise", c, body)


def sec_c11(c: dict, rd: Path) -> list[str]:
    h, l = c["hybrid"], c["literal"]
    body = [
        f"- **Working design** (`configs/paper/double_pendulum_hybrid.yaml`) from {_x0()}, p = 0, dt = {h['dt']:g}: "
        f"**{h['outcome']}**" + (f" at t = {h['t_capture']:g}" if h["t_capture"] is not None else "")
        + f" after {h['switches']} switches ({h['mode_runs']} mode runs); first entry into the linear patch at "
        f"t = {num(h['first_linear_entry'])}, {h['linear_entries']} entr{'y' if h['linear_entries'] == 1 else 'ies'} "
        f"in all; final distance {num(h['final_distance'], 3)}.",
        f"- **Literal design** (`configs/paper/double_pendulum_literal.yaml`), same start: **{l['outcome']}** at "
        f"t = {l['t_end']:g} after {l['switches']} switches (closest approach to upright {l['min_distance']:.3f}).",
        "", image(h["figure"], rd, "Fig. 4 analogue, working design"), "",
        f"Figures (Fig. 4 analogues: the (q1, q2) projection, two magnifications near upright, h, α, distance and "
        f"mode against time): {link(h['figure'], rd)}, {link(l['figure'], rd)}.",
    ]
    return _section("C11", "the Fig. 4 trajectory", c, body)


def sec_robustness(r: dict, rd: Path) -> list[str]:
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


def sec_design_neighbourhood(c: dict, rd: Path) -> list[str]:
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
        image(c.get("figure"), rd, "heat map of the design neighbourhood"), "",
        "Regenerate:", "", code_block([c["command"]]), ""]
    return body


# --------------------------------------------------------------------------------------------
# the whole report
# --------------------------------------------------------------------------------------------

def _story(claims: dict) -> str:
    """One paragraph under the summary table, from the verdicts."""
    groups = {v: [cid for cid in CLAIM_IDS if claims[cid]["verdict"] == v] for v in _VERDICT_MARK}
    parts = [f"{verdict(v).split(' ', 1)[1]}: {', '.join(ids)}" for v, ids in groups.items() if ids]
    text = ("Verdicts are decided in code from the measured numbers (`hybridstab/reproduce/claims.py`) — "
            + "; ".join(parts) + ".")
    c6 = claims["C6"]
    literal_pairs = c6["variants"][0]["pairs"]
    if c6["verdict"] == "partly" and literal_pairs and not any(p["ok"] for p in literal_pairs):
        text += (" The paper's printed barrier numbers do not give its basin (C6, C11): every printed barrier pair "
                 "is below the paper's own Table I bound. Barriers designed by the paper's method "
                 "(`configs/barriers/designed.yaml`, every pair far above the bound) do, and the claims about the "
                 "hybrid controller (C7–C11 and the robustness section) are measured with that working design.")
    return text


def render_report(doc: dict, report_path: str | Path) -> str:
    """The Markdown text of REPRODUCTION.md for ``doc`` (links relative to ``report_path``'s folder)."""
    rd = Path(report_path).resolve().parent
    meta, claims = doc["meta"], doc["claims"]
    statements = paper_statements()
    lines = ["# Reproduction of Guckenheimer (1995), claims C1–C11", "",
             "J. Guckenheimer, *A Robust Hybrid Stabilization Strategy for Equilibria*, IEEE Trans. Automatic Control "
             "40(2), 1995 (claims as listed in `docs/paper.md`).", ""]
    if meta["quick"]:
        lines += ["> **Quick mode** (`hybridstab reproduce --quick`): tiny grids for the test suite. These are NOT the "
                  "reproduction's numbers; run `hybridstab reproduce` for them.", ""]
    lines += [
        f"Generated by `{meta['command']}` — hybridstab {meta['hybridstab_version']}"
        + (f", commit {meta['git_commit'][:12]}{' + local changes' if meta.get('git_dirty') else ''}"
           if meta.get("git_commit") else "")
        + f", {meta['created']}, {meta['threads']} thread(s), {meta['total_seconds']:.0f} s. "
        f"**Every number on this page was computed by that run** (all of them are in "
        f"{link(meta['json'], rd)}); values labelled *paper* are the paper's own, quoted for comparison. "
        f"`{meta['out_display']}/` is not committed: `hybridstab reproduce` regenerates it and this file. Each "
        "command listed below, run from the repository root, regenerates the numbers beside it through the same "
        "configs, `--set` overrides and library calls.", "",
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
    fig = doc.get("figures", {}).get("side_by_side")
    conv = meta["conventions"]
    lines += ["## Conventions", "",
              f"Outcomes of one trajectory (fixed-step RK4 with the switching logic inline): **captured** = entered "
              f"the linear patch and came within |x − upright|² < {conv['capture_radius2']:g} of upright; **bounded** "
              f"= inside the bounds at the horizon, not captured; **escaped** = |x − upright| > "
              f"{conv['escape_radius']:g}; **diverged** = NaN/Inf. Distances are Euclidean in "
              "(q1 − π, q2 − π, p1, p2) "
              "(docs/paper.md, fact 9). Grids include their end points.", "",
              "Figures: " + ", ".join(link(p, rd, _FIGURE_LABELS.get(name, name))
                                      for name, p in doc.get("figures", {}).items()) + ".", ""]
    renderers = {"C1": sec_c1, "C2": sec_c2, "C3": sec_c3, "C4": sec_c4, "C5": sec_c5, "C6": sec_c6,
                 "C8": sec_c8, "C9": sec_c9, "C10": sec_c10, "C11": sec_c11}
    for cid in CLAIM_IDS:
        if cid == "C7":
            lines += sec_c7(claims[cid], rd, fig)
        else:
            lines += renderers[cid](claims[cid], rd)
    lines += sec_robustness(rob, rd)
    if "design_neighbourhood" in claims:
        lines += sec_design_neighbourhood(claims["design_neighbourhood"], rd)
    lines += ["## Runtime", "",
              f"Total {meta['total_seconds']:.1f} s on {meta['threads']} thread(s); the slowest steps: "
              + ", ".join(f"{t['step']} {t['seconds']:.1f} s" for t in
                          sorted(meta["timings"], key=lambda t: -t["seconds"])[:5]) + ".", ""]
    text = "\n".join(lines)
    while "\n\n\n" in text:
        text = text.replace("\n\n\n", "\n\n")
    return text.rstrip() + "\n"
