#!/usr/bin/env python
"""Cost of additive noise in the kernel: ns per RK4 step with and without noise, side by side.

    python benchmarks/noise_overhead.py                 # 32 x 32 points, 2000 steps, 1 thread
    python benchmarks/noise_overhead.py --json out.json # also write the numbers

The workload is workload.py's (the double pendulum's literal design, nothing exits early); the
noisy problem is the same config with ``noise.sigma`` on p1 and p2 and a hold time longer than the
horizon (noise needs the hold rule; this one never captures, so every trajectory takes every
step in both problems). The two are timed interleaved (A B A B ...) in one process on the
default kernel (``integrator.kernel``, the lanes kernel unless overridden); each keeps its best
time. ns per step = best wall time / RK4 steps taken.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import workload as W  # noqa: E402


def noisy_overrides(sigma: float, steps: int, coords=("p1", "p2"), seed: int = 1) -> tuple[str, ...]:
    """Noise on ``coords`` (p1 and p2: the paper's noise, on the angular accelerations), and a hold
    time (required with noise) twice the horizon."""
    per = ", ".join(f"{c}: {sigma!r}" for c in coords)
    return (f"noise={{sigma: {{{per}}}, seed: {seed}}}", f"classify.hold_time={2 * steps * W.DT!r}")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32, help="grid points per axis (32)")
    ap.add_argument("--steps", type=int, default=2000, help="RK4 steps per trajectory (2000)")
    ap.add_argument("--sigma", type=float, default=1e-3, help="noise sigma on p1 and p2 (1e-3)")
    ap.add_argument("--coords", default="p1,p2",
                    help="coordinates with noise (p1,p2; q1,q2,p1,p2 draws twice the normals)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repeats, best kept (3)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)

    from hybridstab import __version__
    from hybridstab.kernel import run_batch
    from hybridstab.execution.backends import set_threads

    _, quiet, x0 = W.load_workload(args.n, args.steps)
    _, noisy, _ = W.load_workload(args.n, args.steps, extra=noisy_overrides(args.sigma, args.steps, tuple(args.coords.split(","))))
    assert noisy.has_noise and not quiet.has_noise
    set_threads(args.threads)
    problems = {"without noise": quiet, "with noise": noisy}
    for pb in problems.values():                         # compile (one kernel serves both)
        run_batch(pb, x0[:2])
    times = {name: [] for name in problems}
    steps = {}
    for _ in range(args.repeat):
        for name, pb in problems.items():
            t0 = time.perf_counter()
            res = run_batch(pb, x0)
            times[name].append(time.perf_counter() - t0)
            steps[name] = int(res.steps.sum())
            assert steps[name] == x0.shape[0] * args.steps, (name, steps[name])
    ns = {name: 1e9 * min(times[name]) / steps[name] for name in problems}
    out = {"version": __version__, "kernel": quiet.kernel, "n": args.n, "steps": args.steps,
           "sigma": args.sigma, "coords": args.coords, "threads": args.threads, "repeat": args.repeat,
           "seconds": times, "ns_per_step": ns, "ratio": ns["with noise"] / ns["without noise"]}
    print(f"hybridstab {__version__}, {quiet.kernel} kernel, {args.n}x{args.n} points, {args.steps} steps, "
          f"{args.threads} thread(s), best of {args.repeat} interleaved, noise on {args.coords}")
    for name in problems:
        print(f"  {name:14s} {ns[name]:8.1f} ns/step   (runs: {', '.join(f'{t:.3f}' for t in times[name])} s)")
    print(f"  ratio noisy / noiseless: {out['ratio']:.2f}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
