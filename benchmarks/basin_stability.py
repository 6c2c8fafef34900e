#!/usr/bin/env python
"""How fast the sampled basin-stability estimate converges, per sampling method, on a system whose
exact fraction is known.

One command (see benchmarks/README.md):

    python benchmarks/basin_stability.py            # full run: 24 seeds, n = 2^9 ... 2^16
    python benchmarks/basin_stability.py --smoke    # 3 seeds, n = 2^9 ... 2^11 (the test)

The system. The equation plant x' = -x (1 - x² - y²), y' = -y (1 - x² - y²), no controller: the
radius obeys r' = -r (1 - r²), so inside the unit circle trajectories go to the origin (captured)
and outside they escape; the circle is a circle of equilibria. Fixed-step RK4 keeps every ray and
the circle invariant exactly, so the captured fraction of the square [-1.25, 1.25]² is exactly
p = π / 2.5² = π / 6.25.

The estimator. For a design of n points x_1 ... x_n in the square the estimate is the fraction
p̂_n = (1/n) Σ 1[x_i captured] (for the quasi-random designs the mean of the fractions of the
k = 8 interleaved replicates, the same number since they have equal sizes). Its reported 95%
interval is the library's (:func:`hybridstab.sampling.fraction_of`): Wilson for i.i.d. uniform
points, Student t over the k independently scrambled replicates for Sobol, Halton and Latin
hypercube (p̄ ± t_{k-1} s / √k).

What is measured. For R seeds s and each size n: RMSE(n) = sqrt(mean_s (p̂_n(s) - p)²), the mean
reported half-width, and the coverage (the fraction of seeds whose interval contains p). Point i
of a design is a pure function of (seed, i), and for these sizes (powers of two, n / k >= 64: a
power of two per Sobol replicate, whole Latin blocks) the first n points of the largest design
are exactly the n-point design (checked for every method at the first seed), so each (method,
seed) is integrated once at the largest n and every smaller n is evaluated on its prefix.

The fit. Least squares of log RMSE on log n over the sizes: RMSE ≈ C n^-α. From it the n a method
needs for a 95% half-width of h = 0.005, read as 1.96 C n^-α = h, i.e. n = (1.96 C / h)^(1/α).
Expected: α = 1/2 for i.i.d. points; about 3/4 for scrambled Sobol and Halton on the indicator of
a set with a smooth boundary in 2-D (n^-1/2 - 1/(2d)); 1/2 for Latin hypercubes, with a smaller
constant (stratifying each coordinate removes only the additive part of the variance).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from hybridstab.config import SampleConfig, load_experiment
from hybridstab.kernel import run_batch
from hybridstab.problem import build_problem
from hybridstab.sampling import fraction_of, planned_size
from hybridstab.initial_conditions import make_design

HERE = Path(__file__).resolve().parent
DEFAULT_FIGURE = HERE / "results" / "basin_stability_convergence.png"

#: the disk flow, shipped as an example whose captured fraction is known exactly
CONFIG = HERE.parent / "configs" / "examples" / "unit_disk_sample.yaml"
EXACT = math.pi / 6.25
SYSTEM = "x' = -x (1 - x^2 - y^2), y' = -y (1 - x^2 - y^2) on [-1.25, 1.25]^2"

METHODS = ("uniform", "sobol", "halton", "latin")
#: replicates of the quasi-random designs: the library's default ``scramblings``
REPLICATES = SampleConfig.model_fields["scramblings"].default
EXPECTED_ALPHA = {"uniform": 0.5, "sobol": 0.75, "halton": 0.75, "latin": 0.5}
CONFIDENCE = 0.95
Z95 = 1.96
TARGET_HALF_WIDTH = 0.005

FULL = {"seeds": 24, "min_log2": 9, "max_log2": 16}
SMOKE = {"seeds": 3, "min_log2": 9, "max_log2": 11}

COLORS = {"uniform": "#0072B2", "sobol": "#D55E00", "halton": "#009E73", "latin": "#CC79A7"}
MARKERS = {"uniform": "o", "sobol": "s", "halton": "^", "latin": "D"}


def experiment(method: str):
    """The disk experiment sampled with ``method``, validated by the library."""
    return load_experiment(CONFIG, [f"sample.method={method}"]).experiment


def seeded_design(exp, n: int, seed: int):
    return dataclasses.replace(make_design(exp, n), seed=seed)


def check_prefix(exp, sizes: list[int], seed: int) -> None:
    """Assert that the first n points of the largest design are the n-point design, for every n."""
    full = seeded_design(exp, sizes[-1], seed).points()
    for n in sizes:
        assert np.array_equal(seeded_design(exp, n, seed).points(), full[:n]), (exp.sample.method, n)


def estimates(problem, design, sizes: list[int]) -> list:
    """The captured fraction with its interval on each prefix ``sizes`` of ``design``'s points."""
    hits = run_batch(problem, design.points()).outcome == 0
    replicate = design.replicate(0, design.n_points) if design.replicated else None
    return [fraction_of(hits[:n], None if replicate is None else replicate[:n], design.replicates, CONFIDENCE)
            for n in sizes]


def size_row(n: int, fractions: list) -> dict:
    """RMSE, bias, mean half-width and coverage over the seeds at one size, with the per-seed numbers."""
    est = np.array([f.fraction for f in fractions])
    half = np.array([f.half_width for f in fractions])
    covered = [f.low <= EXACT <= f.high for f in fractions]
    return {"n": n, "rmse": float(np.sqrt(np.mean((est - EXACT) ** 2))), "bias": float(np.mean(est - EXACT)),
            "mean_half_width": float(half.mean()), "coverage": float(np.mean(covered)),
            "fraction": est.tolist(), "low": [f.low for f in fractions], "high": [f.high for f in fractions],
            "interval": [f.method for f in fractions]}


def fit_rate(sizes: list[int], rmse: list[float]) -> tuple[float, float, float]:
    """(alpha, C, standard error of alpha) of the least-squares line log RMSE = log C - alpha log n."""
    x, y = np.log(sizes), np.log(rmse)
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (intercept + slope * x)
    se = math.sqrt(resid @ resid / (len(x) - 2) / np.sum((x - x.mean()) ** 2))
    return float(-slope), float(math.exp(intercept)), se


def n_for_half_width(alpha: float, c: float) -> float | None:
    """The n solving 1.96 C n^-alpha = TARGET_HALF_WIDTH (None when the fitted RMSE does not decrease)."""
    return (Z95 * c / TARGET_HALF_WIDTH) ** (1.0 / alpha) if alpha > 0 else None


def method_result(method: str, sizes: list[int], seeds: list[int]) -> dict:
    """Every size's row over the seeds and the fitted rate of one method."""
    exp = experiment(method)
    problem = build_problem(exp)
    per_seed = [estimates(problem, seeded_design(exp, sizes[-1], seed), sizes) for seed in seeds]
    rows = [size_row(n, [fractions[j] for fractions in per_seed]) for j, n in enumerate(sizes)]
    alpha, c, alpha_se = fit_rate(sizes, [r["rmse"] for r in rows])
    below = [r["n"] for r in rows if r["mean_half_width"] < TARGET_HALF_WIDTH]
    return {"rows": rows,
            "fit": {"alpha": alpha, "alpha_se": alpha_se, "C": c, "expected_alpha": EXPECTED_ALPHA[method],
                    "n_for_target_from_rmse_fit": n_for_half_width(alpha, c),
                    "first_n_mean_half_width_below_target": below[0] if below else None}}


def print_report(results: dict, sizes: list[int], n_seeds: int) -> None:
    print(f"system: {SYSTEM}; exact captured fraction pi/6.25 = {EXACT:.6f}")
    print(f"{n_seeds} seeds per (method, n); {100 * CONFIDENCE:g}% intervals: Wilson (uniform), Student t over "
          f"{REPLICATES} scrambled replicates (sobol, halton, latin)")
    print(f"\n{'method':<8} {'n':>6} {'RMSE':>10} {'mean half-width':>16} {'coverage':>9}")
    for method, res in results.items():
        for r in res["rows"]:
            print(f"{method:<8} {r['n']:>6} {r['rmse']:>10.3e} {r['mean_half_width']:>16.3e} {r['coverage']:>9.3f}")
    print(f"\nfitted rate, least squares of log RMSE on log n over n = {sizes[0]} ... {sizes[-1]}: RMSE ~ C n^-alpha")
    print(f"n(fit) = n for a 95% half-width of {TARGET_HALF_WIDTH} from the RMSE fit: 1.96 C n^-alpha = "
          f"{TARGET_HALF_WIDTH}")
    print(f"n(measured) = first measured n whose mean reported half-width is below {TARGET_HALF_WIDTH}")
    print(f"\n{'method':<8} {'alpha':>6} {'+- se':>6} {'expected':>8} {'C':>8} {'n(fit)':>9} {'n(measured)':>12}")
    for method, res in results.items():
        f = res["fit"]
        fitted, measured = f["n_for_target_from_rmse_fit"], f["first_n_mean_half_width_below_target"]
        fitted = "never" if fitted is None else f"{fitted:.0f}"
        measured = f"> {sizes[-1]}" if measured is None else str(measured)
        print(f"{method:<8} {f['alpha']:>6.3f} {f['alpha_se']:>6.3f} {f['expected_alpha']:>8.2f} {f['C']:>8.3f} "
              f"{fitted:>9} {measured:>12}")


def convergence_figure(results: dict, sizes: list[int], n_seeds: int):
    """Log-log RMSE against n per method (markers, fitted line), with n^-1/2 and n^-3/4 references."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    n = np.array(sizes, dtype=float)
    for method, res in results.items():
        f = res["fit"]
        ax.plot(n, [r["rmse"] for r in res["rows"]], MARKERS[method], color=COLORS[method],
                label=f"{method}: $\\alpha$ = {f['alpha']:.2f}")
        ax.plot(n, f["C"] * n ** -f["alpha"], "-", color=COLORS[method], linewidth=1.0)
    anchor = 1.5 * max(res["rows"][0]["rmse"] for res in results.values())     # references above the data
    for exponent, label, dashes in ((0.5, "$n^{-1/2}$", (6, 3)), (0.75, "$n^{-3/4}$", (2, 2))):
        ax.plot(n, anchor * (n / n[0]) ** -exponent, "--", dashes=dashes, color="0.5", linewidth=1.0, label=label)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("number of points n")
    ax.set_ylabel(f"RMSE of the captured fraction over {n_seeds} seeds")
    ax.grid(True, which="major", color="0.9", linewidth=0.6)
    ax.legend(fontsize="small", loc="lower left", framealpha=0.85)
    ax.set_title(f"$x' = -x\\,(1 - x^2 - y^2)$, $y' = -y\\,(1 - x^2 - y^2)$ on $[-1.25, 1.25]^2$\n"
                 f"exact captured fraction $\\pi/6.25$ = {EXACT:.5f}", fontsize="medium")
    return fig


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, help=f"independent seeds (default {FULL['seeds']})")
    parser.add_argument("--min-log2", type=int, help=f"smallest n = 2^M (default {FULL['min_log2']})")
    parser.add_argument("--max-log2", type=int, help=f"largest n = 2^M (default {FULL['max_log2']})")
    parser.add_argument("--json", type=Path, help="write every number to this file")
    parser.add_argument("--figure", type=Path,
                        help="the PNG (default benchmarks/results/basin_stability_convergence.png; none with --smoke)")
    parser.add_argument("--smoke", action="store_true", help="tiny run: 3 seeds, n = 2^9 ... 2^11, writes nothing "
                                                             "unless --json / --figure are given")
    args = parser.parse_args(argv)
    defaults = SMOKE if args.smoke else FULL
    for key, value in defaults.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    if args.figure is None and not args.smoke:
        args.figure = DEFAULT_FIGURE
    if args.seeds < 1 or args.max_log2 < args.min_log2 + 2:
        parser.error("expected --seeds >= 1 and --max-log2 >= --min-log2 + 2 (the fit needs three sizes)")
    args.sizes = [2 ** k for k in range(args.min_log2, args.max_log2 + 1)]
    if any(planned_size(m, n, REPLICATES) != n for m in METHODS for n in args.sizes):
        parser.error(f"every n must be a valid size of every method ({REPLICATES} replicates, whole Latin blocks)")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    sizes = args.sizes
    seeds = list(range(1, args.seeds + 1))
    start = time.perf_counter()
    for method in METHODS:
        check_prefix(experiment(method), sizes, seeds[0])
    results = {method: method_result(method, sizes, seeds) for method in METHODS}
    elapsed = time.perf_counter() - start
    print_report(results, sizes, len(seeds))
    print(f"\n{elapsed:.1f} s (prefix check and {len(METHODS)} x {len(seeds)} runs of {sizes[-1]} points)")
    if args.json is not None:
        record = {"system": SYSTEM, "exact": EXACT, "confidence": CONFIDENCE, "z": Z95,
                  "target_half_width": TARGET_HALF_WIDTH, "replicates": REPLICATES,
                  "sizes": sizes, "seeds": seeds, "elapsed_s": elapsed, "methods": results}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {args.json}")
    if args.figure is not None:
        from hybridstab.plots.output import save_png

        args.figure.parent.mkdir(parents=True, exist_ok=True)
        print(f"wrote {save_png(convergence_figure(results, sizes, len(seeds)), args.figure)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
