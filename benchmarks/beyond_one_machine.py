#!/usr/bin/env python
"""What a dask.distributed run costs against a local one, measured side by side in one run.

One command (see benchmarks/README.md; needs the extra: pip install 'hybridstab[dask]'):

    python benchmarks/beyond_one_machine.py            # 401 x 401 hybrid square: several minutes on 2 cores
    python benchmarks/beyond_one_machine.py --smoke    # 41 x 41, a few tasks (the test)

1. Per-task overhead. One tiny tile (``--tiny-points`` points of the hybrid pendulum, horizon cut
   to ``--tiny-steps`` steps) computed ``--repeat`` times: locally with
   :func:`hybridstab.kernel.run_batch`, and as one dask task at a time
   (:func:`hybridstab.execution.tasks.compute_tile` through ``client.submit``, result fetched),
   on a LocalCluster of 1 worker process whose problem and kernel are already loaded. The
   overhead is the median difference: scheduling, serialization and the two network hops.
2. The hybrid square. ``configs/paper/double_pendulum_hybrid.yaml`` at ``--n`` x ``--n`` points,
   through :func:`hybridstab.surveys.run_survey` locally on 1 and on all threads, and on
   LocalClusters of 1 and 2 single-threaded worker processes. Timed apart: the cluster's start-up,
   and the cold workers' cost (each builds the problem and loads the kernel from numba's cache,
   what its first tile would pay), then the survey on warm workers. Every distributed result is
   checked equal, point by point, to the local one.
3. The prediction for N single-threaded workers (this machine has 2 cores; more were not run):
   with the default tile b(N) for N worker threads (:func:`~hybridstab.execution.backends.distributed_tile_size`)
   there are m = ceil(P / b) tasks for P points, and with T_1 the one-worker survey time
       T(N) ~ ceil(m / N) x (T_1 / m + overhead)     (start-up and cold workers apart):
   the makespan of m equal tasks on N workers, each paying its round trip (the tasks are not
   equal, so the measured 2-worker time against this model says how much the imbalance costs).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "configs" / "paper" / "double_pendulum_hybrid.yaml"


def _cluster(workers: int):
    import distributed

    return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                                    silence_logs=50)


def task_overhead(tiny_points: int, tiny_steps: int, repeat: int) -> dict:
    import distributed

    from hybridstab.config import load_experiment
    from hybridstab.execution.tasks import compute_tile, prepared
    from hybridstab.kernel import run_batch
    from hybridstab.execution.backends import set_threads

    loaded = load_experiment(CONFIG, [f"integrator.t_max={tiny_steps * 0.01}", "grid.axes.q1.n=41",
                                      "grid.axes.q2.n=41", "classify.capture_radius2=1e-300"])
    set_threads(1)
    problem, design = prepared(loaded.yaml_text, 1681)
    x0 = design.points(0, tiny_points)
    run_batch(problem, x0)
    local = []
    for _ in range(repeat):
        t = time.perf_counter()
        run_batch(problem, x0)
        local.append(time.perf_counter() - t)
    remote = []
    with _cluster(1) as cluster, distributed.Client(cluster) as client:
        client.submit(compute_tile, loaded.yaml_text, 1681, (0, tiny_points), 1, pure=False).result()   # warm
        for _ in range(repeat):
            t = time.perf_counter()
            client.submit(compute_tile, loaded.yaml_text, 1681, (0, tiny_points), 1, pure=False).result()
            remote.append(time.perf_counter() - t)
    return {"tiny_points": tiny_points, "tiny_steps": tiny_steps, "repeat": repeat,
            "local_median_s": statistics.median(local), "dask_median_s": statistics.median(remote),
            "overhead_s": statistics.median(remote) - statistics.median(local)}


def _warm(config_yaml: str, n_points: int) -> None:
    """Run on every worker: build the problem and load the kernel (what a cold worker's first tile pays)."""
    from hybridstab.execution.tasks import prepared

    prepared(config_yaml, n_points)


def square(n: int) -> dict:
    import distributed

    from hybridstab.config import load_experiment
    from hybridstab.execution.backends import DaskBackend
    from hybridstab.kernel import load_kernel
    from hybridstab.problem import build_problem
    from hybridstab.surveys import run_survey

    loaded = load_experiment(CONFIG, [f"grid.axes.q1.n={n}", f"grid.axes.q2.n={n}"])
    problem = build_problem(loaded.experiment)
    load_kernel(problem)
    out = {"n": n, "points": n * n, "runs": {}}
    reference = None
    import numba

    for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
        t = time.perf_counter()
        result = run_survey(loaded, threads=threads, problem=problem)
        out["runs"][f"local_{threads}_thread"] = {"wall_s": time.perf_counter() - t}
        reference = result if reference is None else reference
    for workers in (1, 2):
        t = time.perf_counter()
        with _cluster(workers) as cluster, distributed.Client(cluster) as client:
            startup = time.perf_counter() - t
            backend = DaskBackend(client, None, f"local:{workers}")
            tile = backend.tile_size(n * n, 8192)
            t = time.perf_counter()
            client.run(_warm, loaded.yaml_text, n * n)
            cold = time.perf_counter() - t
            t = time.perf_counter()
            result = run_survey(loaded, backend=backend, problem=problem)
            wall = time.perf_counter() - t
        same = all(np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
                   for (_, a), (_, b) in zip(result.points.items(), reference.points.items()))
        out["runs"][f"dask_{workers}_worker"] = {"wall_s": wall, "startup_s": startup, "cold_worker_s": cold, "tile": tile,
                                                 "tasks": -(-n * n // tile), "identical_to_local": same}
    return out


def predict(doc: dict, workers=(1, 2, 4, 8, 16, 32, 64, 128)) -> dict:
    """The model of the module docstring (part 3) from a run's numbers."""
    from hybridstab.execution.backends import distributed_tile_size
    from hybridstab.execution.tiles import DEFAULT_TILE

    points = doc["square"]["points"]
    t1 = doc["square"]["runs"]["dask_1_worker"]["wall_s"]
    overhead = doc["task_overhead"]["overhead_s"]
    out = {}
    for n in workers:
        tile = distributed_tile_size(points, n, DEFAULT_TILE)
        tasks = -(-points // tile)
        out[str(n)] = {"tile": tile, "tasks": tasks,
                       "seconds": -(-tasks // n) * (t1 / tasks + overhead)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=401)
    ap.add_argument("--tiny-points", type=int, default=64)
    ap.add_argument("--tiny-steps", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--smoke", action="store_true", help="41 x 41, 5 repeats")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers to this file")
    args = ap.parse_args(argv)
    if args.smoke:
        args.n, args.repeat = 41, 5
    doc = {"task_overhead": task_overhead(args.tiny_points, args.tiny_steps, args.repeat), "square": square(args.n)}
    o = doc["task_overhead"]
    print(f"per-task overhead: {o['tiny_points']} points x {o['tiny_steps']} steps: local {o['local_median_s'] * 1e3:.2f} ms, "
          f"one dask task {o['dask_median_s'] * 1e3:.2f} ms (median of {o['repeat']}): "
          f"overhead {o['overhead_s'] * 1e3:.2f} ms per task")
    sq = doc["square"]
    base = sq["runs"]["local_1_thread"]["wall_s"]
    print(f"hybrid square {sq['n']} x {sq['n']} ({sq['points']} points):")
    for name, r in sq["runs"].items():
        extra = (f", cluster start-up {r['startup_s']:.2f} s, cold workers {r['cold_worker_s']:.2f} s (problem and "
                 f"kernel, before the survey), {r['tasks']} tasks of {r['tile']} points, "
                 f"identical to local: {r['identical_to_local']}") if "startup_s" in r else ""
        print(f"  {name:<16} {r['wall_s']:8.2f} s  (x{base / r['wall_s']:.2f} of local 1 thread){extra}")
    doc["prediction"] = predict(doc)
    print(f"measured on 2 workers: {sq['runs']['dask_2_worker']['wall_s']:.1f} s; predicted survey wall time on N "
          "single-thread workers (ceil(m / N) x (T_1 / m + overhead); start-up apart): "
          + ", ".join(f"N={k}: {v['seconds']:.1f} s ({v['tasks']} tasks)" for k, v in doc["prediction"].items()))
    if args.json is not None:
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
    ok = all(r.get("identical_to_local", True) for r in sq["runs"].values())
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
