"""``design_report``: everything ``hybridstab design`` shows, as a JSON-serializable dict.

The linear controller acts on features: ``alpha = gains . phi(x)``. With ``features=None`` (or
``"linear"``) ``phi(x) = x - target``; with ``"sine"`` the angle coordinates enter as
``sin(q - q_target)`` (the kernel's sine features; at the upright target q = pi this is the paper's
``-sin q``, §IV: ``(-sin q1, -sin q2, p1, p2)``), whose derivative at the target is 1 for any
target, so the gains computed from (A, v) apply unchanged; ``gains_state = gains * feature_scale``
(elementwise) is kept for feature maps whose derivative at the target is not 1.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from .barrier_cycle import barrier_cycle, cycle_threshold
from .gains import closed_loop_matrix, place_poles_paper, solve_lqr
from .linearize import resolve_params, linearize
from .normal_form import barrier_pair_normal_form, normal_form
from .spectrum import sorted_eigenvalues
from .switching import switching_normal


def _floats(a) -> list:
    """A nested list of Python floats (None for NaN/inf) from an array-like."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 0:
        x = float(arr)
        return x if math.isfinite(x) else None
    return [_floats(x) for x in arr]


def _num(x):
    return None if x is None or not math.isfinite(float(x)) else float(x)


def eigenvalue_pairs(M) -> list[list[float]]:
    """Eigenvalues of ``M`` as ``[re, im]`` pairs, by decreasing real part (then imaginary part)."""
    return [[float(z.real), float(z.imag)] for z in sorted_eigenvalues(M)]


def feature_scale(plant, target, features: str | None) -> np.ndarray:
    """Derivative of the feature map at ``target`` per coordinate (module docstring): all ones.

    Both feature maps the kernel implements, ``x - target`` and ``sin(x - target)`` on angles,
    have unit derivative at the target.
    """
    if features not in (None, "linear", "identity", "sine"):
        raise ValueError(f"features must be None, 'identity' or 'sine', got {features!r}")
    return np.ones(plant.n_states)


def _state_gains(A, v, poles, lqr, gains, scale) -> tuple[np.ndarray | None, str | None]:
    given = [k for k, x in (("poles", poles), ("lqr", lqr), ("gains", gains)) if x is not None]
    if len(given) > 1:
        raise ValueError(f"give at most one of poles, lqr, gains (got {', '.join(given)})")
    if not given:
        return None, None
    if poles is not None:
        return place_poles_paper(A, v, poles), "poles"
    if lqr is not None:
        if not isinstance(lqr, Mapping) or set(lqr) - {"Q", "R"} or "Q" not in lqr:
            raise ValueError("lqr must be a mapping with keys 'Q' (matrix or diagonal) and optional 'R' (scalar)")
        return np.array(solve_lqr(A, v, lqr["Q"], lqr.get("R", 1.0)).gamma), "lqr"
    g = np.asarray(gains, dtype=np.float64)
    if g.shape != (A.shape[0],):
        raise ValueError(f"gains must have length {A.shape[0]}, got shape {g.shape}")
    return g * scale, "given"


def _barrier_pairs(nf, used_normal, levels, controls, ct) -> list[dict]:
    levels = [float(x) for x in levels]
    controls = [float(x) for x in (controls if controls is not None else [])]
    K = len(levels)
    if len(controls) != K:
        raise ValueError(f"levels and controls must have equal length, got {K} and {len(controls)}")
    if K % 2:
        raise ValueError(f"barrier levels must come in pairs (levels[i], levels[K-1-i]); got K = {K}")
    lam = nf.ratio
    out = []
    for i in range(K // 2):
        j = K - 1 - i
        pair = barrier_pair_normal_form(nf, used_normal, (levels[i], levels[j]), (controls[i], controls[j]))
        if nf.dim == 1:            # one unstable mode: the strip is trapping exactly for c/e > 1
            traps = bool(pair.oriented and pair.c_over_e > 1.0)
            out.append({
                "pair": [i, j], "level": levels[j], "control": controls[j],
                "levels": [levels[i], levels[j]], "controls": [controls[i], controls[j]],
                "e": pair.e, "c": pair.c, "c_over_e": pair.c_over_e, "k": pair.k,
                "bound": 1.0, "threshold": 1.0, "threshold_origin": None,
                "oriented": pair.oriented, "symmetric": pair.symmetric, "ok": traps,
                "cycle_exists": traps, "attracts_origin": None, "multiplier": None,
            })
            continue
        cyc = barrier_cycle(lam, pair.c_over_e)
        out.append({
            "pair": [i, j], "level": levels[j], "control": controls[j],
            "levels": [levels[i], levels[j]], "controls": [controls[i], controls[j]],
            "e": pair.e, "c": pair.c, "c_over_e": pair.c_over_e, "k": pair.k,
            "bound": ct.bound, "threshold": ct.threshold, "threshold_origin": _num(ct.threshold_origin),
            "oriented": pair.oriented, "symmetric": pair.symmetric,
            "ok": bool(pair.oriented and pair.c_over_e > ct.bound),
            "cycle_exists": bool(pair.oriented and cyc.exists),
            "attracts_origin": bool(pair.oriented and cyc.attracts_origin),
            "multiplier": _num(cyc.multiplier),
        })
    return out


def design_report(plant, params: Mapping[str, float] | None = None, target=None, control: float = 0.0,
                  poles: Sequence | None = None, lqr: Mapping | None = None, gains: Sequence | None = None,
                  normal=None, levels: Sequence[float] | None = None, controls: Sequence[float] | None = None,
                  *, features: str | None = None, method: str = "auto") -> dict:
    """Linearization, gains, switching normal, normal form and barrier pairs of one design (JSON-ready).

    Parameters: ``params`` mapping (defaults filled in); ``target`` state (default
    ``plant.upright``); ``control`` the constant control at which to linearize; at most one of
    ``poles`` (§IV formula), ``lqr`` ({"Q": matrix or diagonal, "R": scalar}) or ``gains``
    (feature-space gains to evaluate); ``normal`` the configured switching normal (None or "auto":
    the computed one is used for the barrier pairs); ``levels``/``controls`` the barrier design,
    paired as (levels[i], levels[K-1-i]); ``features``: see the module docstring.

    Keys: ``plant``, ``target``, ``control``, ``equilibrium_residual`` (|F(target, control)|),
    ``A``, ``B`` (the n x 1 input matrix dF/du, python-control's name), ``v`` (its column, the
    paper's name; kept for one release), ``eigenvalues`` and ``closed_loop_eigenvalues`` (lists of [re, im] pairs, by
    decreasing real part), ``gain_method``, ``gains`` (feature space), ``gains_state``,
    ``feature_scale``, ``closed_loop_stable``, ``switching_normal`` ({computed (unit, n.v > 0, or
    scaled onto configured), configured, angle_deg, scale} or {error}), ``normal_form`` ({matrix,
    lambda1, lambda2, lambda, k, normal_residual, bound, threshold, threshold_origin,
    threshold_edge_point} or {error}) and ``barrier_pairs`` (per pair: level, control, levels,
    controls, e, c, c_over_e, k, bound, threshold, threshold_origin, oriented, symmetric, ok =
    oriented and c_over_e > bound, cycle_exists, attracts_origin, multiplier).
    """
    p = resolve_params(plant, params)
    x0 = np.asarray(plant.upright(p) if target is None else target, dtype=np.float64)
    A, B = linearize(plant, x0, control, p, method=method)
    v = B[:, 0]
    residual = float(np.linalg.norm(plant.evaluate(x0, control, dict(zip(plant.param_names, p)))))
    scale = feature_scale(plant, x0, features)
    report: dict = {
        "plant": plant.name, "target": _floats(x0), "control": float(control),
        "equilibrium_residual": residual, "A": _floats(A), "B": _floats(B), "v": _floats(v),
        "eigenvalues": eigenvalue_pairs(A), "feature_scale": _floats(scale),
    }
    gx, how = _state_gains(A, v, poles, lqr, gains, scale)
    report["gain_method"] = how
    if gx is None:
        report.update(gains=None, gains_state=None, closed_loop_eigenvalues=None, closed_loop_stable=None)
    else:
        cl = eigenvalue_pairs(closed_loop_matrix(A, v, gx))
        report.update(gains=_floats(gx / scale), gains_state=_floats(gx), closed_loop_eigenvalues=cl,
                      closed_loop_stable=bool(max(z[0] for z in cl) < 0))
    configured = None if normal is None or (isinstance(normal, str) and normal == "auto") else np.asarray(normal, float)
    try:
        sn = switching_normal(A, v, reference=configured)
        report["switching_normal"] = {
            "computed": _floats(sn.normal), "unit": _floats(sn.unit),
            "configured": None if configured is None else _floats(configured),
            "angle_deg": sn.angle_deg, "scale": None if sn.match is None else sn.match.factor,
        }
    except ValueError as exc:
        sn = None
        report["switching_normal"] = {"error": str(exc)}
    report["normal_form"], report["barrier_pairs"] = _normal_form_block(A, v, configured, sn, levels, controls)
    return report


def _normal_form_block(A, v, configured, sn, levels, controls) -> tuple[dict, list | None]:
    """The ``normal_form`` and ``barrier_pairs`` entries (an ``{error}`` block when there is no normal form)."""
    try:
        nf = normal_form(A, v)
    except ValueError as exc:
        return {"error": str(exc)}, None
    if nf.dim == 1:
        ct = None
        block = {"matrix": _floats(nf.matrix), "dim": 1, "lambda1": nf.lambda1, "lambda2": None, "lambda": None,
                 "bound": 1.0, "threshold": 1.0, "threshold_origin": None, "threshold_edge_point": None,
                 "k": None, "normal_residual": None}
    else:
        ct = cycle_threshold(nf.ratio)
        block = {"matrix": _floats(nf.matrix), "dim": 2, "lambda1": nf.lambda1, "lambda2": nf.lambda2,
                 "lambda": nf.ratio, "bound": ct.bound, "threshold": ct.threshold,
                 "threshold_origin": _num(ct.threshold_origin),
                 "threshold_edge_point": _num(ct.threshold_edge_point), "k": None, "normal_residual": None}
    used = configured if configured is not None else (None if sn is None else np.array(sn.unit))
    if used is None:
        return block, None
    k, res = nf.switching_scale(used)
    block.update(k=k, normal_residual=res)
    pairs = None if levels is None else _barrier_pairs(nf, used, levels, controls, ct)
    return block, pairs
