"""Kernel throughput: RK4 steps per second of the hybridstab kernel on 1 and all threads.

Workload (issue 6's fixed workload): the double pendulum with the paper's literal hybrid
automaton, a 64 x 64 grid on [2.5, 3.7]^2, p = 0, dt = 0.01, 10,000 steps per trajectory, no
early exit (capture and escape switched off). Prints ns per RK4 step per trajectory and the
2-thread speed-up, measured side by side in this run. Usage:

    python benchmarks/kernel_throughput.py [--n 64] [--steps 10000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numba
import numpy as np

from hybridstab.config import load_experiment
from hybridstab.kernel import run_batch
from hybridstab.problem import build_problem
from hybridstab.survey import make_grid, set_threads

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "paper" / "double_pendulum_literal.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    loaded = load_experiment(CONFIG, [
        f"grid.axes.q1.n={args.n}", f"grid.axes.q2.n={args.n}",
        f"integrator.t_max={args.steps * 0.01}", "integrator.dt=0.01",
        "classify.capture_radius2=1.0e-300", "classify.escape_radius=1.0e300",
    ])
    problem = build_problem(loaded.experiment)
    x0 = make_grid(loaded.experiment).points()
    rows = []
    for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
        set_threads(threads)
        run_batch(problem, x0[:8])                       # warm-up (kernel is loaded from cache)
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = run_batch(problem, x0)
            best = min(best, time.perf_counter() - t0)
        steps = int(res.steps.sum())
        rows.append((threads, best, steps))
    base = rows[0][1]
    print(f"workload: {len(x0)} trajectories x {args.steps} steps (steps taken: {rows[0][2]})")
    print(f"{'threads':>7} {'seconds':>9} {'Msteps/s':>9} {'ns/step':>8} {'speed-up':>8}")
    for threads, sec, steps in rows:
        print(f"{threads:>7} {sec:>9.3f} {steps / sec / 1e6:>9.2f} {sec / steps * 1e9 * threads:>8.1f} "
              f"{base / sec:>8.2f}")
    print("(ns/step is per trajectory per thread: wall time x threads / steps)")


if __name__ == "__main__":
    main()
