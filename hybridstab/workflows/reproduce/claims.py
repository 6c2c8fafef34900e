"""Measure every claim C1-C11 of the paper (docs/paper.md) and the robustness of the working design.

Each ``claim_*`` function runs its steps (:mod:`hybridstab.workflows.reproduce.steps`: the library calls of
the ``hybridstab`` commands it lists) and returns a JSON-ready dict: ``id``, ``verdict`` (one of
:data:`VERDICTS`), ``criterion`` (the text of the claim's criterion), ``verdict_inputs`` (the
measured numbers the verdict is decided from), ``key`` (the one number of the summary table, as
text) and the measured numbers and commands. The verdict is
``verdicts.decide(id, verdict_inputs)``: a pure function of those numbers, one per claim, in
:mod:`hybridstab.workflows.reproduce.verdicts` with the criteria (ours, not the paper's: the
paper gives no tolerances). The report (:mod:`hybridstab.workflows.reproduce.report`) is
written from these dicts only.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
import numpy as np

from ...config import load_experiment
from . import paper
from .steps import (Context, finite, fmt_value, named_run, run_basin, run_bound_step, run_design_step,
                    run_phase_step, run_sweep_step, run_trajectory_step, vary_text)
from .verdicts import (C2_SPREAD_TOL, C3_GAIN_TOL, CRITERIA, NOISE_DROP, VERDICTS, c2_checks, c5_agrees, c8_periodic,
                       decide, near)

CONFIGS = {
    "normal_form": "configs/paper/normal_form.yaml",
    "linear": "configs/paper/double_pendulum_linear.yaml",
    "literal": "configs/paper/double_pendulum_literal.yaml",
    "hybrid": "configs/paper/double_pendulum_hybrid.yaml",
    "barriers_only": "configs/paper/double_pendulum_barriers_only.yaml",
    "noise": "configs/paper/double_pendulum_hybrid_noise.yaml",
    "linear_width": "configs/paper/linear_band_width.yaml",
    "linear_length": "configs/paper/linear_band_length.yaml",
    "hybrid_width": "configs/paper/hybrid_band_width.yaml",
}

#: C9: hand-over radii tried (the paper's 0.002 / 0.005 among them); combinations with
#: exit < enter are not valid configs (no hysteresis the wrong way round) and are not run.
ENTER_RADII2 = (0.0005, 0.001, 0.002, 0.004)
EXIT_RADII2 = (0.002, 0.005, 0.01, 0.05, 0.5)
#: C10 and robustness: noise intensities on p1 and p2.
NOISE_SIGMAS = (0.0, 0.001, 0.003, 0.01, 0.03)
#: C8: the barriers-only trajectory is also run with the step divided by these factors.
C8_DT_REFINEMENTS = (2, 5, 10)
#: robustness: relative perturbation of each plant parameter, one at a time.
PLANT_PERTURBATION = 0.10
#: design neighbourhood: the working design's levels and controls each scaled by these factors.
DESIGN_SCALES = (0.5, 0.75, 1.0, 1.5, 2.0)
#: designs the tool finds: the shipped synthesized design (re-measured) and the committed limit
#: curve (read: one synthesis per limit takes minutes, written by ``hybridstab synthesize``)
SYNTHESIZED = "configs/examples/double_pendulum_synthesized_u5.yaml"
LIMIT_CURVE = "results/double_pendulum_hybrid_limit_curve.json"


@dataclass(frozen=True)
class Plan:
    """Grid sizes of a reproduction (None: the config's own grid)."""

    quick: bool
    map_n: int | None            # the basin maps of the square ("41 x 41")
    big_n: int                   # the fine basin maps ("201 x 201")
    line_n: int | None           # points on the linear band lines
    hybrid_line_n: int | None    # points on the hybrid band line
    sweep_resolution: int        # C9
    noise_resolution: int        # C10
    normal_form_n: int | None    # C2's survey of the normal form window
    robust_n: int | None         # robustness maps
    synthesized_n: int | None    # points of the synthesized design's sample (None: the config's)
    basin_png: bool              # a PNG beside every survey's .h5 (as `hybridstab run` writes)
    c8_t_max: float | None       # horizon of C8's trajectory (None: the config's)
    c8_window: float             # C8: late window for the distance band and the period of h
    c8_h_window: float           # C8: late window for the range of h and the modes


FULL_PLAN = Plan(quick=False, map_n=None, big_n=201, line_n=None, hybrid_line_n=None, sweep_resolution=21,
                 noise_resolution=41, normal_form_n=None, robust_n=None, synthesized_n=None, basin_png=True,
                 c8_t_max=None,
                 c8_window=100.0, c8_h_window=50.0)
QUICK_PLAN = Plan(quick=True, map_n=5, big_n=7, line_n=41, hybrid_line_n=25, sweep_resolution=3,
                  noise_resolution=3, normal_form_n=9, robust_n=5, synthesized_n=16, basin_png=False,
                  c8_t_max=60.0,
                  c8_window=20.0, c8_h_window=10.0)


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------

def verdict_fields(cid: str, inputs: dict) -> dict:
    """``verdict``, ``criterion`` and ``verdict_inputs`` of claim ``cid`` (the verdict decided from ``inputs``)."""
    return {"verdict": decide(cid, inputs), "criterion": CRITERIA[cid], "verdict_inputs": dict(inputs)}


def public(d: dict) -> dict:
    """``d`` without the in-memory objects (keys starting with ``_``)."""
    return {k: v for k, v in d.items() if not k.startswith("_")}


def basin_entry(run: dict) -> dict:
    """The numbers of one survey that the report quotes."""
    keep = ("name", "n_points", "grid_shape", "axes", "counts", "captured_fraction", "attractors", "wall_seconds",
            "dt", "t_max", "command", "output", "figure", "config", "overrides")
    return {k: run[k] for k in keep if k in run}


def interval_around(values, mask, center: float = 0.0) -> dict:
    """The maximal run of ``mask`` (captured points of a line survey) around the point nearest ``center``.

    ``length = hi - lo`` is the distance between the extreme captured grid points of the run; the
    true edges of the set lie within one grid ``spacing`` outside them, so the length is resolved
    to 2 spacings (``length <= true length < length + 2 spacing``). ``runs`` counts the maximal runs
    of captured points on the whole line (1: contiguous); ``outside`` counts captured points that
    are not in the central run; ``at_end`` says the run reaches an end of the line (then the true
    interval may be longer).
    """
    v = np.asarray(values, dtype=float)
    m = np.asarray(mask, dtype=bool)
    spacing = float((v[-1] - v[0]) / (len(v) - 1))
    padded = np.concatenate(([0], m.astype(np.int8), [0]))
    runs = int(np.count_nonzero(np.diff(padded) == 1))
    i0 = int(np.argmin(np.abs(v - center)))
    base = {"spacing": spacing, "runs": runs, "n_line": int(v.size), "captured_total": int(m.sum()),
            "line": [float(v[0]), float(v[-1])]}
    if not m[i0]:
        return base | {"contains_center": False, "lo": None, "hi": None, "length": 0.0, "n_points": 0,
                       "outside": int(m.sum()), "at_end": False}
    lo = i0
    while lo > 0 and m[lo - 1]:
        lo -= 1
    hi = i0
    while hi < len(m) - 1 and m[hi + 1]:
        hi += 1
    n = hi - lo + 1
    return base | {"contains_center": True, "lo": float(v[lo]), "hi": float(v[hi]),
                   "length": float(v[hi] - v[lo]), "n_points": int(n), "outside": int(m.sum() - n),
                   "at_end": bool(lo == 0 or hi == len(m) - 1)}


def line_interval(run: dict) -> dict:
    result = run["_result"]
    return interval_around(result.grid.values[0], result.outcome == 0, 0.0)


def fraction(counts: dict, key: str) -> float:
    n = sum(counts.values())
    return counts[key] / n if n else float("nan")


def pairs_summary(design: dict) -> list[dict]:
    return [{"levels": p["levels"], "controls": p["controls"], "c_over_e": finite(p["c_over_e"]),
             "bound": finite(p["bound"]), "threshold": finite(p["threshold"]), "ok": p["ok"],
             "oriented": p["oriented"], "symmetric": p["symmetric"], "cycle_exists": p["cycle_exists"]}
            for p in (design.get("barrier_pairs") or [])]


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def angle_deg(a, b) -> float:
    """Angle between the lines spanned by ``a`` and ``b`` in degrees (0..90), accurate near 0
    (``2 asin(|a - b| / 2)`` of the unit vectors, not ``acos``, which loses half the digits)."""
    a, b = _unit(a), _unit(b)
    if a @ b < 0:
        b = -b
    return math.degrees(2.0 * math.asin(min(1.0, float(np.linalg.norm(a - b)) / 2.0)))


# --------------------------------------------------------------------------------------------
# C1  Table I
# --------------------------------------------------------------------------------------------

def claim_c1(ctx: Context) -> dict:
    lambdas = [lam for lam, _ in paper.PAPER_TABLE1]
    bound = ctx.timed("bound", lambda: run_bound_step(lambdas))
    rows = []
    scale = 10 ** paper.PAPER_TABLE1_DECIMALS
    for (lam, printed), r in zip(paper.PAPER_TABLE1, bound["rows"]):
        rounded = round(r["bound"] * scale) / scale
        rows.append({"lambda": lam, "paper": printed, "computed": r["bound"], "rounded": rounded,
                     "difference": r["bound"] - printed, "matches": bool(abs(rounded - printed) < 0.5 / scale),
                     "threshold": r["threshold"], "multiplier_at_bound": finite(r["multiplier_at_bound"])})
    n_match = sum(r["matches"] for r in rows)
    worst = max(rows, key=lambda r: abs(r["difference"]))
    lsd = 1.0 / scale
    for r in rows:
        r["within_last_digit"] = bool(abs(r["rounded"] - r["paper"]) <= lsd + 1e-12)
    decided = verdict_fields("C1", {"n_rows": len(rows), "n_match": n_match,
                                    "n_within_last_digit": sum(r["within_last_digit"] for r in rows)})
    mismatches = [r for r in rows if not r["matches"]]
    key = f"{n_match}/{len(rows)} rows to the printed {paper.PAPER_TABLE1_DECIMALS} decimals"
    if mismatches:
        key += "; " + ", ".join(f"λ = {r['lambda']:g}: {r['rounded']:.{paper.PAPER_TABLE1_DECIMALS}f} vs printed "
                                f"{r['paper']:.{paper.PAPER_TABLE1_DECIMALS}f}" for r in mismatches)
    return {"id": "C1", **decided, "key": key, "rows": rows, "n_match": n_match,
            "largest_difference": worst["difference"], "largest_difference_lambda": worst["lambda"],
            "decimals": paper.PAPER_TABLE1_DECIMALS, "commands": [bound["command"]]}


# --------------------------------------------------------------------------------------------
# C2  normal form limit cycle
# --------------------------------------------------------------------------------------------

def claim_c2(ctx: Context, plan: Plan) -> dict:
    pp = run_phase_step(ctx, CONFIGS["normal_form"])
    survey = named_run(ctx, CONFIGS["normal_form"], [], plan.normal_form_n, plot=plan.basin_png)
    lib, sim, reg = pp["library"], pp["simulation"], pp["trapping_region"]
    check = reg["check"] or {}
    limits = [v for v in (sim or {}).get("iterate_limits_u", []) if v is not None]
    spread = (max(limits) - min(limits)) if limits else None
    n_starts = len((sim or {}).get("iterate_limits_u", []))
    multiplier = lib["multiplier"] if lib else None
    inputs = {"cycle_exists": bool(pp["cycle_exists"]),
              "sign_changes": sim["sign_changes_of_P_minus_u"] if sim else None,
              "n_starts": n_starts, "n_converged": len(limits), "iterate_spread": spread,
              "multiplier_library": multiplier, "multiplier_simulation": sim["multiplier"] if sim else None,
              "region_trapping": bool(reg["trapping"]), "tube_worst_steps": check.get("tube_worst_steps"),
              "uniform_starts_all_bounded": bool(check.get("any_all_bounded", False))}
    checks = c2_checks(**inputs)
    exists = checks["exists"]
    one_point = bool(limits) and len(limits) == n_starts and spread < C2_SPREAD_TOL
    if exists:
        key = (f"cycle multiplier {multiplier:.4f} (c/e = {pp['c_over_e']:g}, λ = {pp['lambda']:g}); "
               f"{len(limits)}/{n_starts} iterated starts → "
               + ("one fixed point" if one_point else f"limits spread over {spread:.1e}" if limits else "no limit"))
    else:
        key = "no cycle"
    return {"id": "C2", **verdict_fields("C2", inputs), "key": key, **checks, "iterate_spread": spread,
            "n_starts": n_starts, "n_converged": len(limits),
            "phase": pp, "survey": basin_entry(survey),
            "commands": [pp["command"], survey["command"]], "figures": [pp["figure"], survey["figure"]]}


# --------------------------------------------------------------------------------------------
# C3 gains, C4 switching normal
# --------------------------------------------------------------------------------------------

def claim_c3_c4(ctx: Context) -> tuple[dict, dict, dict]:
    from scipy.signal import place_poles

    from ...design import control_curve_tangent

    design = ctx.timed("design literal", lambda: run_design_step(ctx, CONFIGS["literal"]))
    exp = load_experiment(ctx.config(CONFIGS["literal"])).experiment
    poles = [float(p) for p in exp.controller.linear.poles]
    gains = np.array(design["gains"], dtype=float)
    paper_gains = np.array(paper.PAPER_GAINS)
    A = np.array(design["A"], dtype=float)
    v = np.array(design["v"], dtype=float)
    scipy_gains = -place_poles(A, v[:, None], np.array(poles)).gain_matrix.ravel()
    cl = sorted(re for re, _ in design["closed_loop_eigenvalues"])
    diff = gains - paper_gains
    max_diff = float(np.max(np.abs(diff)))
    digits4 = bool(np.all(np.abs(diff) < C3_GAIN_TOL))
    pole_err = float(np.max(np.abs(np.array(cl) - np.array(sorted(poles)))))
    c3_inputs = {"poles_as_paper": list(poles) == list(paper.PAPER_POLES), "max_gain_difference": max_diff,
                 "pole_error": pole_err}
    c3 = {"id": "C3", **verdict_fields("C3", c3_inputs),
          "key": "γ = (" + ", ".join(f"{g:.4f}" for g in gains) + f"); max |γ − paper| = {max_diff:.1e}",
          "poles": poles, "paper_poles": list(paper.PAPER_POLES), "gains": gains.tolist(),
          "paper_gains": list(paper.PAPER_GAINS), "max_difference": max_diff, "agree_4_decimals": digits4,
          "scipy_place_poles_gains": scipy_gains.tolist(),
          "scipy_max_difference": float(np.max(np.abs(scipy_gains - gains))),
          "closed_loop_eigenvalues": cl, "pole_error": pole_err, "A": A.tolist(), "v": v.tolist(),
          "eigenvalues": [re for re, _ in design["eigenvalues"]],
          "paper_control_direction": list(paper.PAPER_CONTROL_DIRECTION),
          "commands": [design["command"]]}

    sn = design["switching_normal"]
    n_paper = np.array(paper.PAPER_NORMAL)
    n_unit = _unit(sn["computed"])
    w, V = np.linalg.eig(A)
    stable = V[:, np.real(w) < 0].real
    on_stable = float(np.max(np.abs(n_unit @ (stable / np.linalg.norm(stable, axis=0)))))
    tangent = control_curve_tangent(A, v)
    on_tangent = float(abs(n_unit @ _unit(tangent)))
    on_v = float(abs(n_unit @ _unit(v)))
    angle_paper = angle_deg(n_paper, n_unit)
    c4_inputs = {"angle_deg": angle_paper, "max_on_stable_eigenvectors": on_stable,
                 "on_control_curve_tangent": on_tangent}
    c4 = {"id": "C4", **verdict_fields("C4", c4_inputs),
          "key": f"angle between the paper's h and the computed normal {angle_paper:.1e}°",
          "computed_normal": [float(x) for x in sn["computed"]], "paper_normal": n_paper.tolist(),
          "angle_deg": angle_paper, "configured_angle_deg": finite(sn.get("angle_deg")),
          "max_on_stable_eigenvectors": on_stable, "on_control_curve_tangent": on_tangent,
          "control_curve_tangent": _unit(tangent).tolist(), "on_control_direction": on_v,
          "paper_control_direction": list(paper.PAPER_CONTROL_DIRECTION),
          "normal_form_k": finite(design["normal_form"].get("k")),
          "normal_form_lambda": finite(design["normal_form"].get("lambda")),
          "table1_bound": finite(design["normal_form"].get("bound")),
          "commands": [design["command"]]}
    return c3, c4, design


# --------------------------------------------------------------------------------------------
# C5 linear basin
# --------------------------------------------------------------------------------------------

def claim_c5(ctx: Context, plan: Plan) -> dict:
    width_run = named_run(ctx, CONFIGS["linear_width"], [], plan.line_n, plot=plan.basin_png)
    length_run = named_run(ctx, CONFIGS["linear_length"], [], plan.line_n, plot=plan.basin_png)
    small = named_run(ctx, CONFIGS["linear"], [], plan.map_n, plot=plan.basin_png)
    big = named_run(ctx, CONFIGS["linear"], [], plan.big_n, plot=plan.basin_png)
    width = line_interval(width_run)
    length = line_interval(length_run)
    inputs = {"width": width["length"], "width_contains_upright": bool(width["contains_center"]),
              "length": length["length"], "length_contains_upright": bool(length["contains_center"])}
    w_ok = c5_agrees(width["length"], width["contains_center"], paper.PAPER_LINEAR_WIDTH)
    l_ok = c5_agrees(length["length"], length["contains_center"], paper.PAPER_LINEAR_LENGTH)
    half_length = max(abs(length["lo"] or 0.0), abs(length["hi"] or 0.0))
    half_ok = near(half_length, paper.PAPER_LINEAR_LENGTH)
    key = (f"width {width['length']:.4f} (paper ≈ {paper.PAPER_LINEAR_WIDTH:g}); "
           f"length {length['length']:.3f} (paper ≈ {paper.PAPER_LINEAR_LENGTH:g})")
    return {"id": "C5", **verdict_fields("C5", inputs), "key": key, "width": width, "length": length,
            "width_ok": bool(w_ok), "length_ok": bool(l_ok), "half_length": half_length,
            "half_length_matches_paper_length": bool(half_ok),
            "length_q1_extent": length["length"] / math.sqrt(2.0),
            "width_run": basin_entry(width_run), "length_run": basin_entry(length_run),
            "map_small": basin_entry(small), "map_big": basin_entry(big),
            "commands": [width_run["command"], length_run["command"], small["command"], big["command"]],
            "_small": small, "_big": big, "_width": width}


# --------------------------------------------------------------------------------------------
# C6 hybrid basin contains the square
# --------------------------------------------------------------------------------------------

def literal_variants(ctx: Context) -> list[tuple[str, str, list[str]]]:
    """The readings of the literal design tried in C6(b): (suffix, description, overrides)."""
    bar = load_experiment(ctx.config(CONFIGS["literal"])).experiment.controller.barriers
    flipped = "[" + ", ".join(fmt_value(-c) for c in bar.controls) + "]"
    ocr = "[" + ", ".join(fmt_value(c) for c in paper.PAPER_ALPHA_OCR) + "]"
    other = [r for r in ("nearest", "lower", "upper") if r != bar.initial_patch]
    out = [("", f"as configured (initial_patch: {bar.initial_patch})", [])]
    out += [(f"initial_{r}", f"initial_patch: {r}", [f"controller.barriers.initial_patch={r}"]) for r in other]
    out += [("sign_flipped", "controls negated (the opposite sign convention for alpha)",
             [f"controller.barriers.controls={flipped}"]),
            ("ocr_alpha", "the OCR's literal alpha list " + ", ".join(f"{c:g}" for c in paper.PAPER_ALPHA_OCR),
             [f"controller.barriers.controls={ocr}"]),
            ("wrap_angles", "angle coordinates wrapped into [-π, π)", ["controller.wrap_angles=true"]),
            ("normal_form_units", "levels read in normal-form units (normal: auto, h = X2 − X1, same level "
                                  "and control numbers)", ["controller.barriers.normal=auto"])]
    return out


def claim_c6(ctx: Context, plan: Plan) -> dict:
    lit_small = named_run(ctx, CONFIGS["literal"], [], plan.map_n, plot=plan.basin_png)
    lit_big = named_run(ctx, CONFIGS["literal"], [], plan.big_n, plot=plan.basin_png)
    variants = []
    for suffix, what, overrides in literal_variants(ctx):
        run = lit_small if not overrides else named_run(ctx, CONFIGS["literal"], overrides, plan.map_n, suffix,
                                                        plot=plan.basin_png)
        design = run_design_step(ctx, CONFIGS["literal"], overrides)
        pairs = pairs_summary(design)
        variants.append({"suffix": suffix, "reading": what, "overrides": overrides, "run": basin_entry(run),
                         "captured_fraction": run["captured_fraction"], "counts": run["counts"],
                         "pairs": pairs, "all_pairs_ok": bool(pairs and all(p["ok"] for p in pairs)),
                         "design_command": design["command"]})
    lit_exp = load_experiment(ctx.config(CONFIGS["literal"])).experiment
    lit_bar, lit_lin = lit_exp.controller.barriers, lit_exp.controller.linear
    base_design = run_design_step(ctx, CONFIGS["literal"])
    hyb_small = named_run(ctx, CONFIGS["hybrid"], [], plan.map_n, plot=plan.basin_png)
    hyb_big = named_run(ctx, CONFIGS["hybrid"], [], plan.big_n, plot=plan.basin_png)
    hyb_design = run_design_step(ctx, CONFIGS["hybrid"])
    reproducing = [v["reading"] for v in variants if v["captured_fraction"] == 1.0]
    best = max(variants, key=lambda v: v["captured_fraction"])
    inputs = {"literal_fine_fraction": lit_big["captured_fraction"], "best_reading_fraction": best["captured_fraction"],
              "working_coarse_fraction": hyb_small["captured_fraction"],
              "working_fine_fraction": hyb_big["captured_fraction"]}
    key = (f"literal: {100 * lit_big['captured_fraction']:.2f}% of {lit_big['n_points']} points; "
           f"working design: {hyb_big['counts']['captured']}/{hyb_big['n_points']} captured")
    return {"id": "C6", **verdict_fields("C6", inputs), "key": key, "square": list(paper.PAPER_SQUARE),
            "literal_levels": list(lit_bar.levels), "literal_controls": list(lit_bar.controls),
            "literal_normal": list(lit_bar.normal), "literal_initial_patch": lit_bar.initial_patch,
            "literal_enter": lit_lin.enter_radius2, "literal_exit": lit_lin.exit_radius2,
            "paper_h_k": finite(base_design["normal_form"].get("k")),
            "literal_small": basin_entry(lit_small), "literal_big": basin_entry(lit_big),
            "variants": variants, "variants_reproducing": reproducing, "best_variant": best["reading"],
            "best_variant_fraction": best["captured_fraction"],
            "hybrid_small": basin_entry(hyb_small), "hybrid_big": basin_entry(hyb_big),
            "hybrid_pairs": pairs_summary(hyb_design), "hybrid_design_command": hyb_design["command"],
            "hybrid_normal": hyb_design["switching_normal"].get("computed"),
            "table1_bound": finite(hyb_design["normal_form"].get("bound")),
            "commands": [lit_small["command"], lit_big["command"],
                         *[cmd for v in variants for cmd in ((v["run"]["command"], v["design_command"])
                                                             if v["overrides"] else (v["design_command"],))],
                         hyb_small["command"], hyb_big["command"], hyb_design["command"]],
            "_lit_big": lit_big, "_hyb_small": hyb_small, "_hyb_big": hyb_big}


# --------------------------------------------------------------------------------------------
# C7 width and area ratios
# --------------------------------------------------------------------------------------------

def claim_c7(ctx: Context, plan: Plan, c5: dict, c6: dict) -> dict:
    run = named_run(ctx, CONFIGS["hybrid_width"], [], plan.hybrid_line_n, plot=plan.basin_png)
    hyb = line_interval(run)
    lin = c5["_width"]
    ratio = hyb["length"] / lin["length"] if lin["length"] > 0 else None
    areas = {}
    for size, lin_run, hyb_run in (("small", c5["_small"], c6["_hyb_small"]), ("big", c5["_big"], c6["_hyb_big"])):
        same = lin_run["grid_shape"] == hyb_run["grid_shape"] and lin_run["axes"] == hyb_run["axes"]
        lf, hf = lin_run["captured_fraction"], hyb_run["captured_fraction"]
        areas[size] = {"grid_shape": hyb_run["grid_shape"], "same_grid": bool(same), "linear_fraction": lf,
                       "hybrid_fraction": hf, "ratio": hf / lf if lf > 0 else None,
                       "linear_counts": lin_run["counts"], "hybrid_counts": hyb_run["counts"]}
    big_ratio = areas["big"]["ratio"]
    key = f"width ratio {ratio:.1f}" if ratio is not None else "no linear width"
    if big_ratio is not None:
        key += f"; area ratio {big_ratio:.1f} on {areas['big']['grid_shape'][0]}×{areas['big']['grid_shape'][1]}"
    lo, hi = paper.PAPER_SQUARE
    extent = math.sqrt(2.0) * min(hi - math.pi, math.pi - lo)    # the square along (1, -1) through upright
    covers = bool(hyb["contains_center"] and hyb["lo"] <= -extent and hyb["hi"] >= extent)
    return {"id": "C7", **verdict_fields("C7", {"width_ratio": ratio}), "key": key, "hybrid_width": hyb,
            "linear_width": lin,
            "width_ratio": ratio, "areas": areas, "paper_ratio": paper.PAPER_WIDTH_RATIO,
            "square_extent_across": extent, "covers_square": covers,
            "square_side_ratio": (hi - lo) / lin["length"] if lin["length"] > 0 else None,
            "hybrid_width_run": basin_entry(run),
            "commands": [run["command"], c5["width_run"]["command"], c5["map_small"]["command"],
                         c6["hybrid_small"]["command"], c5["map_big"]["command"], c6["hybrid_big"]["command"]]}


# --------------------------------------------------------------------------------------------
# C8 barriers alone: the limit cycle
# --------------------------------------------------------------------------------------------

def late_motion(rec, window: float = 100.0, h_window: float = 50.0) -> dict:
    """Late-time statistics of one trajectory: h range and modes over the last ``h_window``, distance
    band over the last and the previous ``window``, period of h from its up-crossings of 0."""
    t, h, d, mode = rec.t, rec.h, rec.distance, rec.mode
    t_end = float(t[-1])
    last = t >= t_end - window
    prev = (t >= t_end - 2 * window) & (t < t_end - window)
    late_h = t >= t_end - h_window
    K = rec.n_patches
    modes = sorted({int(m) for m in mode[late_h][:-1]})
    inner = [K // 2 - 1, K // 2] if K >= 2 else []
    hh, tt = h[last], t[last]
    i = np.flatnonzero((hh[:-1] < 0) & (hh[1:] >= 0))
    tz = tt[i] - hh[i] * (tt[i + 1] - tt[i]) / (hh[i + 1] - hh[i])
    periods = np.diff(tz)
    period = float(periods.mean()) if periods.size else None
    spread = float(periods.std() / periods.mean()) if periods.size > 1 else None
    dl = d[last]
    cycles = list(zip(i[:-1], i[1:]))            # one h cycle between consecutive up-crossings
    cyc_min = [float(dl[a:b + 1].min()) for a, b in cycles]
    cyc_max = [float(dl[a:b + 1].max()) for a, b in cycles]
    cyc_h = [float(hh[a:b + 1].max()) for a, b in cycles]
    return {
        "t_end": t_end, "window": window, "h_window": h_window,
        "h_min": float(np.min(h[late_h])), "h_max": float(np.max(h[late_h])),
        "inner_levels": [float(rec.levels[j]) for j in inner],
        "next_levels": [float(rec.levels[K // 2 - 2]), float(rec.levels[K // 2 + 1])] if K >= 4 else [],
        "late_modes": modes, "late_mode_labels": [rec.label(m) for m in modes],
        "only_inner_pair": bool(modes and set(modes) <= set(inner)),
        "distance_min": float(np.min(d[last])), "distance_max": float(np.max(d[last])),
        "distance_min_prev": float(np.min(d[prev])) if prev.any() else None,
        "distance_max_prev": float(np.max(d[prev])) if prev.any() else None,
        "upcrossings": int(tz.size), "period": period, "period_spread": spread,
        "cycle_min_distance": [min(cyc_min), max(cyc_min)] if cycles else None,
        "cycle_max_distance": [min(cyc_max), max(cyc_max)] if cycles else None,
        "cycle_max_h": [min(cyc_h), max(cyc_h)] if cycles else None,
        "dt": float(rec.dt),
    }


def claim_c8(ctx: Context, plan: Plan) -> dict:
    survey = named_run(ctx, CONFIGS["barriers_only"], [], plan.map_n, plot=plan.basin_png)
    horizon = [] if plan.c8_t_max is None else [f"integrator.t_max={fmt_value(plan.c8_t_max)}"]
    tr = run_trajectory_step(ctx, CONFIGS["barriers_only"], paper.PAPER_X0, horizon)
    late = late_motion(tr["_record"], window=plan.c8_window, h_window=plan.c8_h_window)
    # the same trajectory with finer steps: how much of the cycle-to-cycle modulation is the
    # automaton's switching delay (a switch happens at the first step past a level, an O(dt) jitter)
    dt0 = load_experiment(ctx.config(CONFIGS["barriers_only"])).experiment.integrator.dt
    fine = [{"dt": dt0, **{k: late[k] for k in ("period", "period_spread", "cycle_min_distance",
                                                "cycle_max_distance", "cycle_max_h")}, "command": tr["command"]}]
    for factor in C8_DT_REFINEMENTS:
        dt = dt0 / factor
        ov = [*horizon, f"integrator.dt={fmt_value(dt)}",
              f"name=double_pendulum_barriers_only_dt_{fmt_value(dt)}"]
        tf = run_trajectory_step(ctx, CONFIGS["barriers_only"], paper.PAPER_X0, ov, plot=False)
        lf = late_motion(tf["_record"], window=plan.c8_window, h_window=plan.c8_h_window)
        fine.append({"dt": dt, **{k: lf[k] for k in ("period", "period_spread", "cycle_min_distance",
                                                     "cycle_max_distance", "cycle_max_h")},
                     "command": tf["command"]})
    counts = survey["counts"]
    bounded = fraction(counts, "bounded")
    periodic = c8_periodic(late["period_spread"])
    found = [a for a in survey.get("attractors", []) if a["kind"] is not None]
    one_cycle = (len(found) == 1 and found[0]["kind"] == "periodic orbit" and found[0]["count"] == survey["n_points"])
    inputs = {"bounded_fraction": bounded, "n_captured": counts["captured"],
              "only_inner_pair": bool(late["only_inner_pair"]), "period_spread": late["period_spread"],
              "one_periodic_attractor": one_cycle}
    key = (f"{100 * bounded:.0f}% bounded, {counts['captured']} captured; "
           + (f"one attractor, a periodic orbit of period {found[0]['period']:.3f}, reached by every point; "
              if one_cycle else f"{len(found)} attractors; ")
           + "late period of h " + (f"{late['period']:.3f}" if late["period"] else "—"))
    return {"id": "C8", **verdict_fields("C8", inputs), "key": key, "survey": basin_entry(survey),
            "bounded_fraction": bounded, "trajectory": {k: v for k, v in public(tr).items()
                                                        if k in ("outcome", "t_end", "switches", "command",
                                                                 "output", "figure", "dt", "t_max")},
            "late": late, "periodic": bool(periodic), "dt_refinement": fine,
            "commands": [survey["command"], *[f["command"] for f in fine]],
            "figures": [survey["figure"], tr["figure"]]}


# --------------------------------------------------------------------------------------------
# C9 hand-over radii
# --------------------------------------------------------------------------------------------

def claim_c9(ctx: Context, plan: Plan) -> dict:
    groups: dict[tuple, list[float]] = {}
    for enter in ENTER_RADII2:
        valid = tuple(e for e in EXIT_RADII2 if e >= enter)
        groups.setdefault(valid, []).append(enter)
    sweeps, rows = [], []
    full = tuple(EXIT_RADII2)
    for exits, enters in groups.items():
        vary = [vary_text("controller.linear.enter_radius2", enters),
                vary_text("controller.linear.exit_radius2", exits)]
        out = None if exits == full else ctx.out / ("c9_enter_" + "_".join(fmt_value(e) for e in enters))
        sw = run_sweep_step(ctx, CONFIGS["hybrid"], vary, plan.sweep_resolution, out=out)
        sweeps.append({"command": sw["command"], "csv": sw["csv"], "figure": sw["figure"], "enters": enters,
                       "exits": list(exits)})
        for r in sw["rows"]:
            enter = r["values"]["controller.linear.enter_radius2"]
            exit_ = r["values"]["controller.linear.exit_radius2"]
            rows.append({"enter": enter, "exit": exit_, "counts": r["counts"], "n_points": r["n_points"],
                         "captured_fraction": r["captured_fraction"], "command": sw["command"]})
    rows.sort(key=lambda r: (r["enter"], r["exit"]))
    skipped = [{"enter": en, "exit": ex} for en in ENTER_RADII2 for ex in EXIT_RADII2 if ex < en]
    paper_row = next(r for r in rows if r["enter"] == paper.PAPER_ENTER_RADIUS2 and r["exit"] == paper.PAPER_EXIT_RADIUS2)
    at_paper_enter = [r for r in rows if r["enter"] == paper.PAPER_ENTER_RADIUS2]
    working_exits = [r["exit"] for r in at_paper_enter if r["captured_fraction"] == 1.0]
    larger_work = [e for e in working_exits if e > paper.PAPER_EXIT_RADIUS2]
    no_hysteresis = [r for r in rows if r["exit"] == r["enter"]]
    all_full = [r for r in rows if r["captured_fraction"] == 1.0]
    inputs = {"paper_pair_fraction": paper_row["captured_fraction"], "larger_exits_working": larger_work}
    key = (f"{paper.PAPER_ENTER_RADIUS2:g} / {paper.PAPER_EXIT_RADIUS2:g}: "
           f"{100 * paper_row['captured_fraction']:.0f}% captured; "
           + (f"exit radii² up to {max(larger_work):g} capture every point too" if larger_work else
              f"no exit radius² above {paper.PAPER_EXIT_RADIUS2:g} captures every point"))
    return {"id": "C9", **verdict_fields("C9", inputs), "key": key, "resolution": plan.sweep_resolution,
            "rows": rows,
            "skipped": skipped, "paper_row": paper_row, "working_exits_at_paper_enter": working_exits,
            "larger_exits_work": larger_work, "no_hysteresis_rows": no_hysteresis,
            "n_full": len(all_full), "n_rows": len(rows), "paper_exit_radius": math.sqrt(paper.PAPER_EXIT_RADIUS2),
            "paper_linear_width": paper.PAPER_LINEAR_WIDTH, "sweeps": sweeps,
            "commands": [s["command"] for s in sweeps]}


# --------------------------------------------------------------------------------------------
# C10 noise
# --------------------------------------------------------------------------------------------

def claim_c10(ctx: Context, plan: Plan) -> dict:
    exp = load_experiment(ctx.config(CONFIGS["noise"])).experiment
    names = [n for n in (exp.noise.sigma if isinstance(exp.noise.sigma, dict) else {"p1": 0, "p2": 0})]
    values = [{n: s for n in names} for s in NOISE_SIGMAS]
    vary = [vary_text("noise.sigma", values)]
    sw = run_sweep_step(ctx, CONFIGS["noise"], vary, plan.noise_resolution, save_results=True)
    rows = []
    for sigma, r in zip(NOISE_SIGMAS, sw["rows"]):
        c = r["counts"]
        rows.append({"sigma": sigma, "counts": c, "n_points": r["n_points"],
                     "captured_fraction": r["captured_fraction"], "bounded_fraction": fraction(c, "bounded"),
                     "escaped_fraction": fraction(c, "escaped") + fraction(c, "diverged"),
                     "output": r["output"]})
    base = rows[0]["captured_fraction"]
    for r in rows:
        r["drop"] = base - r["captured_fraction"]
    fine = [r["sigma"] for r in rows[1:] if r["drop"] <= NOISE_DROP]
    bad = [r["sigma"] for r in rows[1:] if r["drop"] > NOISE_DROP]
    never_fall = all(r["escaped_fraction"] == 0.0 for r in rows)
    inputs = {"sigmas": [r["sigma"] for r in rows[1:]], "drops": [r["drop"] for r in rows[1:]]}
    captured = ", ".join(f"{100 * r['captured_fraction']:.0f}%" for r in rows)
    sigmas = ", ".join(f"{r['sigma']:g}" for r in rows)
    key = f"captured {captured} at σ = {sigmas}"
    return {"id": "C10", **verdict_fields("C10", inputs), "key": key, "rows": rows, "sigmas_fine": fine,
            "sigmas_bad": bad,
            "largest_fine_sigma": max(fine) if fine else None, "never_escaped": bool(never_fall),
            "noise_drop_criterion": NOISE_DROP, "hold_time": exp.classify.hold_time, "seed": exp.noise.seed,
            "noisy_states": names, "resolution": plan.noise_resolution, "dt": exp.integrator.dt,
            "t_max": exp.integrator.t_max, "exit_radius2": exp.controller.linear.exit_radius2,
            "commands": [sw["command"]], "csv": sw["csv"]}


# --------------------------------------------------------------------------------------------
# C11 the Fig. 4 trajectory
# --------------------------------------------------------------------------------------------

def _trajectory_numbers(tr: dict) -> dict:
    rec = tr["_record"]
    K = rec.n_patches
    lin_runs = rec.runs.start_time[rec.runs.mode == K] if rec.has_linear and K else np.zeros(0)
    return {"outcome": rec.outcome_name, "t_capture": finite(rec.t_capture), "t_end": float(rec.t[-1]),
            "switches": int(rec.switches), "mode_runs": len(rec.runs),
            "first_linear_entry": float(lin_runs[0]) if lin_runs.size else None,
            "linear_entries": int(lin_runs.size), "min_distance": float(np.nanmin(rec.distance)),
            "final_distance": finite(rec.final_distance), "dt": float(rec.dt), "t_max": float(rec.t_max),
            "command": tr["command"], "output": tr["output"], "figure": tr["figure"]}


def claim_c11(ctx: Context) -> dict:
    hyb = _trajectory_numbers(run_trajectory_step(ctx, CONFIGS["hybrid"], paper.PAPER_X0))
    lit = _trajectory_numbers(run_trajectory_step(ctx, CONFIGS["literal"], paper.PAPER_X0))
    key = (f"working design: {hyb['outcome']}" + (f" at t = {hyb['t_capture']:g}" if hyb["t_capture"] else "")
           + f"; literal: {lit['outcome']} at t = {lit['t_end']:g}")
    decided = verdict_fields("C11", {"literal_outcome": lit["outcome"], "working_outcome": hyb["outcome"]})
    return {"id": "C11", **decided, "key": key, "x0": list(paper.PAPER_X0), "hybrid": hyb, "literal": lit,
            "commands": [hyb["command"], lit["command"]], "figures": [hyb["figure"], lit["figure"]]}


# --------------------------------------------------------------------------------------------
# robustness of the working design
# --------------------------------------------------------------------------------------------

def pinned_controller(ctx: Context) -> list[str]:
    """Overrides fixing the nominal design's gains and switching normal (computed, not typed), so a
    perturbed plant runs the *nominal* controller (the config's ``poles`` and ``normal: auto`` would
    otherwise be re-derived from the perturbed plant's linearization)."""
    from ...problem import resolve_gains, resolve_normal

    exp = load_experiment(ctx.config(CONFIGS["hybrid"])).experiment
    gains, normal = resolve_gains(exp), resolve_normal(exp)
    return ["controller.linear.poles=null",
            "controller.linear.gains=[" + ", ".join(fmt_value(g) for g in gains) + "]",
            "controller.barriers.normal=[" + ", ".join(fmt_value(x) for x in normal) + "]"]


def robustness(ctx: Context, plan: Plan, c6: dict, c10: dict) -> dict:
    exp = load_experiment(ctx.config(CONFIGS["hybrid"])).experiment
    nominal = dict(exp.plant_model.default_params) | dict(exp.plant.params)
    rows = []
    dt = exp.integrator.dt / 2
    run = named_run(ctx, CONFIGS["hybrid"], [f"integrator.dt={fmt_value(dt)}"], plan.robust_n, f"dt_{fmt_value(dt)}",
                    plot=plan.basin_png)
    rows.append({"what": f"dt halved ({fmt_value(exp.integrator.dt)} → {fmt_value(dt)})", "kind": "dt",
                 "run": basin_entry(run), "captured_fraction": run["captured_fraction"], "counts": run["counts"]})
    pin = pinned_controller(ctx)
    for name in ("l1", "l2", "m1", "m2"):
        for sign in (-1, 1):
            value = round(nominal[name] * (1 + sign * PLANT_PERTURBATION), 12)
            overrides = [f"plant.params.{name}={fmt_value(value)}", *pin]
            run = named_run(ctx, CONFIGS["hybrid"], overrides, plan.robust_n, f"{name}_{fmt_value(value)}",
                            plot=plan.basin_png)
            rows.append({"what": f"{name} = {fmt_value(value)} ({'+' if sign > 0 else '−'}"
                                 f"{100 * PLANT_PERTURBATION:g}%)", "kind": "plant", "param": name,
                         "value": value, "nominal": nominal[name], "run": basin_entry(run),
                         "captured_fraction": run["captured_fraction"], "counts": run["counts"]})
    nominal_run = c6["hybrid_small"]
    worst = min(rows, key=lambda r: r["captured_fraction"])
    return {"id": "robustness", "nominal": {"captured_fraction": nominal_run["captured_fraction"],
                                            "counts": nominal_run["counts"], "command": nominal_run["command"],
                                            "grid_shape": nominal_run["grid_shape"]},
            "rows": rows, "pinned_overrides": pin, "perturbation": PLANT_PERTURBATION,
            "nominal_params": nominal, "worst": worst["what"], "worst_fraction": worst["captured_fraction"],
            "noise": [{"sigma": r["sigma"], "captured_fraction": r["captured_fraction"]} for r in c10["rows"]],
            "commands": [r["run"]["command"] for r in rows]}


def design_neighbourhood(ctx: Context, plan: Plan) -> dict:
    """``hybridstab sweep`` of the working design's levels and controls, each scaled by
    DESIGN_SCALES (all pairs together): how the captured fraction depends on the barrier geometry
    (levels) and strength (controls), with the Table I verdict of the scaled inner pair."""
    from ..design import design_from_experiment

    exp = load_experiment(ctx.config(CONFIGS["hybrid"])).experiment
    bar = exp.controller.barriers
    def scaled(values, f):
        return [round(v * f, 10) for v in values]
    level_values = [scaled(bar.levels, f) for f in DESIGN_SCALES]
    control_values = [scaled(bar.controls, f) for f in DESIGN_SCALES]
    vary = [vary_text("controller.barriers.levels", level_values),
            vary_text("controller.barriers.controls", control_values)]
    doc = run_sweep_step(ctx, CONFIGS["hybrid"], vary, plan.sweep_resolution, out=ctx.out / "design_neighbourhood")
    inner = design_from_experiment(exp)["barrier_pairs"][-1]
    rows = []
    for row in doc["rows"]:
        lv, cs = row["values"]["controller.barriers.levels"], row["values"]["controller.barriers.controls"]
        fl = next(f for f in DESIGN_SCALES if np.allclose(lv, np.array(bar.levels) * f))
        fc = next(f for f in DESIGN_SCALES if np.allclose(cs, np.array(bar.controls) * f))
        rows.append({"level_scale": fl, "control_scale": fc, "captured_fraction": row["captured_fraction"],
                     "counts": row["counts"], "inner_c_over_e": inner["c_over_e"] * fc / fl})
    full = [r for r in rows if r["captured_fraction"] == 1.0]
    return {"id": "design_neighbourhood", "resolution": plan.sweep_resolution, "scales": list(DESIGN_SCALES),
            "rows": rows, "n_full": len(full), "bound": inner["bound"], "threshold": inner["threshold"],
            "command": doc["command"], "figure": doc.get("figure")}


def designs_found(ctx: Context, plan: Plan) -> dict:
    """The shipped synthesized design surveyed on its sample (``plan.synthesized_n`` points, else
    the config's), its largest control against the working design's, and the limit curve read
    from its committed JSON (None when the file is absent)."""
    overrides = [] if plan.synthesized_n is None else [f"sample.n={plan.synthesized_n}"]
    run = run_basin(ctx, SYNTHESIZED, overrides, plot=plan.basin_png)
    exp = run["_loaded"].experiment
    working = load_experiment(ctx.config(CONFIGS["hybrid"])).experiment
    curve_path = ctx.root / LIMIT_CURVE
    curve = json.loads(curve_path.read_text()) if curve_path.is_file() else None
    return {"id": "designs_found", "run": basin_entry(run), "captured": run["fractions"]["captured"],
            "sample": run["sample"], "u_max": exp.controller.u_max,
            "largest_control": max(abs(c) for c in exp.controller.barriers.controls),
            "working_largest_control": max(abs(c) for c in working.controller.barriers.controls),
            "pairs": len(exp.controller.barriers.levels) // 2, "linear_law": linear_law(exp.controller.linear),
            "curve_file": LIMIT_CURVE, "curve": curve, "command": run["command"]}


def linear_law(lin) -> dict:
    """How a config's linear law is given: ``{"poles": [...]}``, ``{"lqr_q": diagonal, "lqr_r": R}``
    (Q diagonal), or ``{"gains": [...]}`` (explicit gains, or an LQR Q with off-diagonal terms)."""
    if lin.poles is not None:
        return {"poles": [float(x) for x in lin.poles]}
    if lin.lqr is not None:
        q = np.asarray(lin.lqr.Q, dtype=float)
        if np.count_nonzero(q - np.diag(np.diag(q))) == 0:
            return {"lqr_q": np.diag(q).tolist(), "lqr_r": float(np.asarray(lin.lqr.R, dtype=float).ravel()[0])}
    return {"gains": None if lin.gains is None else [float(x) for x in lin.gains]}


def run_all(ctx: Context, plan: Plan) -> tuple[dict, dict]:
    """Every claim in order; returns (claims by id, in-memory runs needed for the figures)."""
    ctx.log("C1 Table I")
    c1 = claim_c1(ctx)
    ctx.log("C2 normal form cycle")
    c2 = claim_c2(ctx, plan)
    ctx.log("C3/C4 gains and switching normal")
    c3, c4, _ = claim_c3_c4(ctx)
    ctx.log("C5 linear basin")
    c5 = claim_c5(ctx, plan)
    ctx.log("C6 hybrid basin (literal, readings, working design)")
    c6 = claim_c6(ctx, plan)
    ctx.log("C7 width and area ratios")
    c7 = claim_c7(ctx, plan, c5, c6)
    ctx.log("C8 barriers alone")
    c8 = claim_c8(ctx, plan)
    ctx.log("C9 hand-over radii")
    c9 = claim_c9(ctx, plan)
    ctx.log("C10 noise")
    c10 = claim_c10(ctx, plan)
    ctx.log("C11 Fig. 4 trajectories")
    c11 = claim_c11(ctx)
    ctx.log("robustness of the working design")
    rob = robustness(ctx, plan, c6, c10)
    ctx.log("design neighbourhood")
    nbh = design_neighbourhood(ctx, plan)
    ctx.log("designs the tool finds")
    found = designs_found(ctx, plan)
    memory = {"linear_big": c5["_big"], "literal_big": c6["_lit_big"], "hybrid_big": c6["_hyb_big"]}
    claims = {c["id"]: public(c) for c in (c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11)}
    claims["robustness"] = public(rob)
    claims["design_neighbourhood"] = public(nbh)
    claims["designs_found"] = public(found)
    return claims, memory


__all__ = ["CONFIGS", "FULL_PLAN", "QUICK_PLAN", "Plan", "VERDICTS", "interval_around", "late_motion", "run_all"]
