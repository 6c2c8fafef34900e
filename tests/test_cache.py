"""numba's on-disk cache: a second process loads the compiled kernel instead of compiling it.

Both processes use a fresh, private NUMBA_CACHE_DIR, so the first one compiles from scratch
(the cold start) and the second must find everything in the cache (the warm start). The plant
is passed to the kernel as a first-class function value, so the kernel's cache entry does not
depend on which plant runs: the second process runs a different plant than the first.
"""

import json
import os
import subprocess
import sys
import textwrap

from .conftest import REPO

SCRIPT = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    import numpy as np
    from hybridstab.kernel import engine, run_batch
    from hybridstab.problem import build_problem
    from tests.conftest import experiment, linear_tree
    plant = sys.argv[1]
    if plant == "linear_2d":
        exp = experiment(linear_tree(controller={"linear": {"gains": [-1.0, -1.0]}}))
    else:
        exp = experiment({"name": "nf", "plant": {"model": "normal_form"},
                          "controller": {"barriers": {"normal": [-1, 1], "levels": [-1, 1], "controls": [7, -7]}},
                          "integrator": {"dt": 0.01, "t_max": 1.0},
                          "grid": {"axes": {"x1": {"min": -1, "max": 1, "n": 3}}}})
    pb = build_problem(exp)
    res = run_batch(pb, np.zeros((4, 2)))
    seconds = time.perf_counter() - t0
    import dataclasses
    from hybridstab.kernel import run_trajectory
    lanes = run_batch(dataclasses.replace(pb, kernel="lanes"), np.zeros((4, 2)))
    run_trajectory(pb, np.zeros(2), n_steps=3)
    stats = {name: (sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))
             for name, k in (("sweep", engine.sweep.get()), ("sweep_lanes", engine.sweep_lanes.get()),
                             ("trajectory", engine.trajectory.get()), ("rhs_lanes", pb.plant.rhs_lanes.get()))}
    print(json.dumps({"hits": stats["sweep"][0], "misses": stats["sweep"][1], "seconds": seconds,
                      "stats": stats, "outcomes": res.outcome.tolist(), "lanes": lanes.outcome.tolist()}))
""")


def _run(cache_dir, plant):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", SCRIPT, plant], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_hits_the_cache(tmp_path):
    cold = _run(tmp_path, "linear_2d")
    warm = _run(tmp_path, "normal_form")
    assert cold["misses"] == 1 and cold["hits"] == 0
    assert warm["hits"] == 1 and warm["misses"] == 0
    assert warm["outcomes"] == [1, 1, 1, 1] and warm["lanes"] == warm["outcomes"]
    # the lazily compiled kernels (lanes sweep, recorded trajectory) are cached the same way;
    # the lanes right-hand side is the second process's own plant, compiled there for the first time
    for name in ("sweep_lanes", "trajectory"):
        assert cold["stats"][name] == [0, 1] and warm["stats"][name] == [1, 0], name
    print(f"cold start {cold['seconds']:.1f} s, warm start {warm['seconds']:.1f} s")
    assert warm["seconds"] < cold["seconds"]
