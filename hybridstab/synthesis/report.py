"""``synthesize``: the safety net of largest captured fraction under an actuator limit, and its
files (docs/commands.md, "Synthesis under an actuator limit").

The survey region is the config's ``sample:`` region, or the box of its grid's axes (sampled
with Sobol points). Every candidate is judged by the kernel on the same points (``search``);
the winner is the first of the best STEP_CHECKED distinct candidates whose outcomes on those
points change on at most MAX_STEP_CHANGE of them with the step halved (``choose_step_robust``:
a basin that depends on the step is no winner), then re-measured on fresh points (the sample's
seed + 1) and checked with the step halved there too (``verify``).

The search judges the nominal plant (the config's ``uncertain:`` block set aside), or with
``robust`` the population of plants ``uncertain:`` draws: each point keeps its own drawn plant for
every candidate (the draws are a function of the point's index), so the candidates still meet the
same points and plants (common random numbers), and the fresh check draws a fresh population
(noise.seed + 1). The gains and the switching normal stay those designed for the nominal plant:
the controller does not know which plant it drives.
"""

from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from ..config import ConfigError, LoadedConfig, experiment_from_mapping
from ..io.atomic import atomic_write_text, refuse_existing
from ..kernel import CAPTURED
from ..problem import build_problem, linearization
from .construction import Design, first_design, theory_bound
from .search import (RATIO_SPAN, Evaluator, Space, choose_step_robust, farthest_r2, ranked_distinct,
                     search_designs)

#: c/e of the constructed pairs over the theory's bound, and the least c/e the search may use
MARGIN = 1.25
#: the linear law when the config has none: LQR with Q = I, R = 1
DEFAULT_LQR_R = 1.0
#: the hand-over radii when the config's linear law has none (the paper's, §IV)
DEFAULT_RADII = (0.002, 0.005)
#: the best distinct candidates checked at half the step, in order of fraction
STEP_CHECKED = 10
#: the largest share of the search's points whose outcome may change at dt/2 (verify's default max_flip)
MAX_STEP_CHANGE = 0.01


@dataclass(frozen=True)
class SynthesisReport:
    """What ``synthesize`` wrote and found: ``summary`` is synthesis.json's content."""

    files: dict[str, Path]
    summary: dict


def synthesis_files(exp, out_dir: str | Path, tag: str = "") -> dict[str, Path]:
    """The files a synthesis of ``exp`` writes in ``out_dir``: ``<name>_synth<tag>`` with the
    suffixes _barriers.yaml, .yaml, .json and .png (``tag`` names one limit of a limit curve)."""
    out = Path(out_dir)
    return {kind: out / f"{exp.name}_synth{tag}{suffix}" for kind, suffix in
            (("barriers", "_barriers.yaml"), ("config", ".yaml"), ("json", ".json"), ("figure", ".png"))}


def synthesize(loaded: LoadedConfig, out_dir: str | Path, *, u_max: float | None = None, pairs: int = 3,
               budget: int = 200, seed: int = 0, points: int | None = None, force: bool = False,
               progress: Callable[[int, float], None] | None = None, tag: str = "",
               robust: bool = False, search_linear: bool = False) -> SynthesisReport:
    """Construct, search and check a safety net for ``loaded`` (module docstring); ``points``
    initial conditions judge each candidate (default: the config's sample.n, else 1024); the
    files are :func:`synthesis_files` with ``tag``; ``robust`` judges the robust fraction (over
    the plants of the config's ``uncertain:``); ``search_linear`` searches the linear law too (LQR
    with Q = diag(q), R = 1, the first design's Q = I) instead of keeping the config's."""
    exp = loaded.experiment
    u = actuator_limit(exp, u_max)
    check_budget(budget)
    check_robust(exp, robust)
    files = synthesis_files(exp, out_dir, tag)
    for path in files.values():
        refuse_existing(path, force=force)
    from ..design.normal_form import normal_form

    try:
        nf = normal_form(*linearization(exp))
    except ValueError as exc:
        raise ConfigError(f"synthesize {exp.name}: the linearization has no normal form for barriers ({exc}); "
                          "synthesize needs one control and one or two real unstable eigenvalues.") from None
    bound = theory_bound(nf)
    enter, exit_ = _radii(exp)
    n_states = exp.plant_model.n_states
    first = first_design(bound, u, pairs, MARGIN, enter, exit_, lqr_q=(1.0,) * n_states if search_linear else None)
    tree = _search_tree(exp, u, first, points, seed_shift=0, robust=robust)
    search_loaded = experiment_from_mapping(tree, origin=f"synthesis of {loaded.path}")
    from ..initial_conditions import make_design

    design_points = make_design(search_loaded.experiment)
    evaluate = Evaluator(build_problem(search_loaded.experiment), design_points.points(),
                         lqr_gains=_lqr_law(search_loaded.experiment) if search_linear else None)
    space = Space(pairs=pairs, u_max=u, ratio_low=MARGIN * bound, ratio_high=RATIO_SPAN * bound, enter_r2=enter,
                  region_r2=farthest_r2(evaluate.problem, evaluate.points), lqr_states=n_states if search_linear else 0)
    started = time.perf_counter()
    first_fraction = evaluate(first)
    search_designs(evaluate, space, first, budget - 1, seed, progress)
    seconds = time.perf_counter() - started
    dt = float(search_loaded.experiment.integrator.dt)
    half = Evaluator(build_problem(experiment_from_mapping(tree, overrides=[f"integrator.dt={dt / 2!r}"],
                                                           origin=f"synthesis of {loaded.path}").experiment),
                     evaluate.points, lqr_gains=evaluate.lqr_gains)
    chosen, checks = choose_step_robust(ranked_distinct(evaluate.history, STEP_CHECKED),
                                        lambda d: _changed_at_half_step(evaluate, half, d), MAX_STEP_CHANGE)
    best, best_fraction = chosen.design, chosen.fraction
    best_tree = _search_tree(exp, u, best, points, seed_shift=0, robust=robust)
    fresh, verification = _check(best_tree, loaded)
    summary = {
        "config": str(loaded.path), "u_max": u, "pairs": pairs, "budget": budget, "seed": seed,
        "robust": robust, "uncertain": tree.get("uncertain"), "search_linear": search_linear,
        "points": int(evaluate.points.shape[0]), "region": tree["sample"]["region"],
        "normal_form": {"dim": nf.dim, "lambda": nf.ratio, "bound": bound, "margin": MARGIN},
        "enter_radius2_range": [math.exp(x) for x in space.bounds()[2 * pairs]],
        "evaluations": len(evaluate.history), "search_seconds": seconds,
        "evaluations_per_second": len(evaluate.history) / seconds if seconds > 0 else None,
        "first": _entry(first, first_fraction, bound, u),
        "step_check": {"rule": f"the first of the {STEP_CHECKED} best distinct candidates (by fraction at dt) whose "
                                f"outcomes on the search's points change on at most {MAX_STEP_CHANGE:.0%} of them "
                                "at dt/2; when none does, the one with the fewest changed",
                       "dt": dt, "dt_factor": 0.5, "max_share": MAX_STEP_CHANGE, "top": STEP_CHECKED,
                       "passed": chosen.passes(MAX_STEP_CHANGE),
                       "checked": [{**_entry(c.design, c.fraction, bound, u), **c.as_dict(MAX_STEP_CHANGE, c is chosen)}
                                   for c in checks]},
        "best": {**_entry(best, best_fraction, bound, u), "step_changed": chosen.changed, "step_rank": chosen.rank,
                 "fresh": fresh, "verify": verification},
        "candidates": [_entry(d, f, bound, u) for d, f in evaluate.history],
    }
    _write(files, best, best_tree, summary, evaluate, first, design_points.names, tag)
    return SynthesisReport(files=files, summary=summary)


def _lqr_law(exp) -> Callable[[tuple[float, ...]], np.ndarray]:
    """q -> the gains of the LQR law of ``exp``'s linearization with Q = diag(q), R = 1 (the gains
    ``controller.linear: {lqr: {Q: q, R: 1}}`` resolves to)."""
    from ..design.gains import lqr_gains

    A, v = linearization(exp)
    return lambda q: lqr_gains(A, v, np.diag(np.asarray(q, dtype=float)), np.array([[1.0]]))


def _changed_at_half_step(evaluate: Evaluator, half: Evaluator, design: Design) -> tuple[int, int]:
    """(points whose outcome under ``design`` differs between ``evaluate``'s step and ``half``'s,
    points)."""
    return int(np.sum(evaluate.outcomes(design) != half.outcomes(design))), int(evaluate.points.shape[0])


def check_budget(budget: int) -> None:
    """ConfigError unless ``budget`` allows one population of differential evolution."""
    if budget < 5:
        raise ConfigError(f"--budget: expected at least 5 evaluations (one population of differential evolution), "
                          f"got {budget}.")


def check_robust(exp, robust: bool) -> None:
    """ConfigError when a robust synthesis has no ``uncertain:`` plants to judge over."""
    if robust and not exp.uncertain:
        raise ConfigError(f"--robust: synthesize {exp.name} judges designs over the plants its uncertain: block "
                          "draws, and this config has none; add uncertain: (docs/configs.md, \"Uncertain plant "
                          "parameters\") or leave out --robust.")


def actuator_limit(exp, u_max: float | None) -> float:
    """The limit U a synthesis of ``exp`` works under: ``u_max``, else the config's
    controller.u_max (ConfigError when there is none, it is not a finite number > 0, or the
    plant has no control)."""
    u = exp.controller.u_max if u_max is None else u_max
    if u is None:
        raise ConfigError(f"synthesize {exp.name}: no actuator limit; give --u-max U or controller.u_max.")
    if not (isinstance(u, (int, float)) and math.isfinite(u) and u > 0):
        raise ConfigError(f"--u-max: expected a finite limit > 0, got {u!r}.")
    if not exp.plant_model.control_names:
        raise ConfigError(f"synthesize {exp.name}: plant {exp.plant_model.name} has no control input.")
    return float(u)


def _radii(exp) -> tuple[float, float]:
    lin = exp.controller.linear
    if lin is not None and lin.enter_radius2 is not None and math.isfinite(lin.exit_radius2):
        return float(lin.enter_radius2), float(lin.exit_radius2)
    return DEFAULT_RADII


def _region(exp) -> dict:
    """The ``sample:`` block the search draws its points from (the config's, or its grid's box)."""
    if exp.sample is not None:
        return exp.sample.model_dump(mode="json")
    for name, axis in exp.grid.axes.items():
        if axis.along is not None:
            raise ConfigError(f"key grid.axes.{name}: synthesize needs a region of state coordinates; an axis "
                              "along a direction has none (give a sample: region instead).")
    region = {name: {"min": axis.min, "max": axis.max} for name, axis in exp.grid.axes.items()}
    return {"n": 1024, "seed": 0, "method": "sobol", "region": region, "fixed": dict(exp.grid.fixed)}


def _search_tree(exp, u: float, design: Design, points: int | None, seed_shift: int, robust: bool) -> dict:
    """The experiment config of ``design``: the config's plant, target, integrator and
    classification, its linear law (or LQR), the design's barriers and radii, the actuator limit,
    the search's sample, and its ``uncertain:`` plants when ``robust`` (else the nominal plant)."""
    tree = copy.deepcopy(exp.model_dump(mode="json"))
    tree.pop("grid", None)
    if not robust:
        tree.pop("uncertain", None)
    sample = _region(exp)
    if points is not None:
        sample["n"] = int(points)
    sample["seed"] = int(sample["seed"]) + seed_shift
    sample.pop("precision", None)
    sample.pop("n_max", None)
    tree["sample"] = sample
    levels, controls = design.chain()
    lin = tree["controller"].get("linear")
    if lin is None:
        n = exp.plant_model.n_states
        lin = {"lqr": {"Q": [1.0] * n, "R": DEFAULT_LQR_R},
               "features": "sine" if any(exp.plant_model.angle_mask()) else "identity"}
    lin = {k: v for k, v in lin.items() if v is not None}
    if design.lqr_q is not None:
        lin = {"lqr": {"Q": [float(q) for q in design.lqr_q], "R": 1.0}, "features": lin["features"]}
    lin.update(enter_radius2=float(design.enter_r2), exit_radius2=float(design.exit_r2))
    tree["controller"] = {"linear": lin, "barriers": {"normal": "auto", "levels": levels, "controls": controls,
                                                      "initial_patch": "nearest"},
                          "wrap_angles": exp.controller.wrap_angles, "u_max": u}
    return tree


def _check(tree: dict, loaded: LoadedConfig) -> tuple[dict, dict]:
    """The winner re-measured on fresh points (seed + 1) with its interval, and verify's flips
    with the step halved."""
    from ..surveys import run_survey
    from ..workflows.verify import verify_result

    fresh_tree = copy.deepcopy(tree)
    fresh_tree["sample"]["seed"] += 1
    if fresh_tree.get("uncertain"):
        fresh_tree["noise"]["seed"] += 1
    result = run_survey(experiment_from_mapping(fresh_tree, origin=f"synthesis of {loaded.path}"))
    f = result.fractions["captured"]
    fresh = {"seed": fresh_tree["sample"]["seed"], "n": int(result.points.size), "fraction": f.fraction,
             "low": f.low, "high": f.high, "method": f.method}
    v = verify_result(result, dt_factor=0.5, sample=min(1000, int(result.points.size)))
    group = v.groups["sample"]
    return fresh, {"dt": v.dt, "dt_factor": 0.5, "n": group["n"], "flips": group["flips"], "share": group["share"],
                   "low": group["low"], "high": group["high"], "passed": bool(v.passed)}


def _entry(design: Design, fraction: float, bound: float, u: float) -> dict:
    chain = design.chain()
    return {"fraction": fraction, "controls": list(design.controls), "c_over_e": list(design.ratios),
            "half_levels": [float(x) for x in design.half_levels], "enter_radius2": design.enter_r2,
            "exit_radius2": design.exit_r2, "lqr_q": None if design.lqr_q is None else list(design.lqr_q),
            "levels": None if chain is None else chain[0], "barrier_controls": None if chain is None else chain[1],
            "constraints": {"max_abs_control_over_u_max": max(design.controls) / u,
                            "least_c_over_e_over_bound": min(design.ratios) / bound,
                            "feasible": chain is not None}}


def _write(files, best: Design, best_tree: dict, summary: dict, evaluate: Evaluator, first: Design,
           names, tag: str) -> None:
    barriers = best_tree["controller"]["barriers"]
    atomic_write_text(files["barriers"], "# barriers found by hybridstab synthesize (synthesis.json: the search)\n"
                      + yaml.safe_dump(barriers, sort_keys=False, default_flow_style=None))
    config = copy.deepcopy(best_tree)
    config["controller"]["barriers"] = files["barriers"].name
    config["name"] = f"{best_tree['name']}_synth{tag}"
    atomic_write_text(files["config"], yaml.safe_dump(config, sort_keys=False, default_flow_style=None))
    atomic_write_text(files["json"], json.dumps(summary, indent=1) + "\n")
    from ..plots.output import save_png
    from ..plots.synthesis import synthesis_figure

    idx = [evaluate.problem.plant.state_names.index(n) for n in names[:2]]
    shown = evaluate.points[:, idx] if len(idx) == 2 else np.column_stack([evaluate.points[:, idx[0]],
                                                                          np.zeros(len(evaluate.points))])
    panels = [("best design", evaluate.outcomes(best) == CAPTURED),
              ("constructed design", evaluate.outcomes(first) == CAPTURED),
              ("linear law alone", evaluate.outcomes(None) == CAPTURED)]
    best_so_far = np.maximum.accumulate([f for _, f in evaluate.history])
    save_png(synthesis_figure(shown, (list(names) + ["-"])[:2], panels, best_so_far), files["figure"])
