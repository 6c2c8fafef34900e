#!/usr/bin/env python
"""Cold start against warm start: the wall time of one small ``hybridstab run`` in a fresh numba
cache (every kernel compiled) and again with that cache filled (every kernel loaded), side by side.

    python benchmarks/cache_start.py             # one cold run, then the best of 2 warm runs
    python benchmarks/cache_start.py --warm 5    # the best of 5 warm runs
    python benchmarks/cache_start.py --json out.json

Each run is a separate process, ``hybridstab run`` on configs/paper/double_pendulum_literal.yaml
with a 3 x 3 grid and a 1 s horizon (the survey itself takes milliseconds: the time is the
imports and the kernels), writing into a temporary folder, with ``NUMBA_CACHE_DIR`` pointing at
a private temporary cache. tests/test_cache.py checks what the warm start reuses (numba's
cache statistics and files); this script measures what it saves.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "paper" / "double_pendulum_literal.yaml"
OVERRIDES = ("integrator.t_max=1.0", "grid.axes.q1.n=3", "grid.axes.q2.n=3")


def timed_run(cache_dir: Path, out_dir: Path) -> float:
    """Wall seconds of one ``hybridstab run`` process with ``cache_dir`` as numba's cache."""
    args = [sys.executable, "-m", "hybridstab", "run", str(CONFIG), "--out", str(out_dir), "--no-plot", "--quiet"]
    for item in OVERRIDES:
        args += ["--set", item]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"hybridstab run failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}")
    return seconds


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=int, default=2, help="warm runs, best kept (2)")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hybridstab-cache-start-") as tmp:
        cache = Path(tmp) / "numba"
        cold = timed_run(cache, Path(tmp) / "cold")
        warm = [timed_run(cache, Path(tmp) / f"warm{i}") for i in range(args.warm)]
    out = {"cold_seconds": cold, "warm_seconds": warm, "best_warm_seconds": min(warm),
           "saved_seconds": cold - min(warm)}
    print(f"hybridstab run, 3 x 3 grid, 1 s horizon, fresh numba cache then the same cache ({os.cpu_count()} CPUs)")
    print(f"  cold start (compiles)  {cold:7.2f} s")
    print(f"  warm start (loads)     {min(warm):7.2f} s   (runs: {', '.join(f'{t:.2f}' for t in warm)} s)")
    print(f"  saved by the cache     {out['saved_seconds']:7.2f} s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
