"""numba's on-disk cache: a second process loads the compiled kernel instead of compiling it.

Both processes use a fresh, private NUMBA_CACHE_DIR, so the first one compiles from scratch
(the cold start) and the second must find everything in the cache (the warm start). The plant
is passed to the kernel as a first-class function value, so the kernel's cache entry does not
depend on which plant runs: the second process runs a different plant than the first.
Reuse is checked by numba's own cache statistics and by the cache folder: the second process
rewrites none of the first one's index or code files and adds only its own plant's. The time
the cache saves is measured by ``benchmarks/cache_start.py``, not asserted here.
"""

import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from .conftest import REPO

pytestmark = pytest.mark.slow          # a cold compile of every kernel in a fresh cache

SCRIPT = textwrap.dedent("""
    import json, sys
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
    import dataclasses
    from numba.core import event
    from hybridstab.kernel import run_trajectory
    recorder = event.RecordingListener()
    event.register("numba:compile", recorder)
    lanes = run_batch(dataclasses.replace(pb, kernel="lanes"), np.zeros((4, 2)))
    event.unregister("numba:compile", recorder)
    survey_compiled = sorted({ev.data["dispatcher"].py_func.__name__ for _, ev in recorder.buffer
                              if ev.is_start and hasattr(ev.data["dispatcher"], "py_func")})
    res = run_batch(dataclasses.replace(pb, kernel="reference"), np.zeros((4, 2)))
    run_trajectory(pb, np.zeros(2), n_steps=3)
    stats = {name: (sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))
             for name, k in (("sweep", engine.sweep.get()), ("sweep_lanes_chunk", engine.sweep_lanes.get()),
                             ("trajectory", engine.trajectory.get()), ("rhs_lanes", pb.plant.rhs_lanes.get()))}
    print(json.dumps({"hits": stats["sweep"][0], "misses": stats["sweep"][1],
                      "stats": stats, "outcomes": res.outcome.tolist(), "lanes": lanes.outcome.tolist(),
                      "survey_compiled": survey_compiled,
                      "helper": (None if engine.sweep_lanes.helper.process is None
                                 else engine.sweep_lanes.helper.process.returncode),
                      "lanes_parallel": bool(engine.sweep_lanes.get().targetoptions.get("parallel", False))}))
""")


def _run(cache_dir, plant):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", SCRIPT, plant], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cache_files(cache_dir: Path) -> dict[str, tuple[int, str]]:
    """Every file of a numba cache folder (relative path) with its modification time and digest."""
    return {str(p.relative_to(cache_dir)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(cache_dir.rglob("*")) if p.is_file()}


def test_second_process_hits_the_cache(tmp_path):
    cold = _run(tmp_path, "linear_2d")
    after_cold = _cache_files(tmp_path)
    warm = _run(tmp_path, "normal_form")
    after_warm = _cache_files(tmp_path)
    assert cold["misses"] == 1 and cold["hits"] == 0
    assert warm["hits"] == 1 and warm["misses"] == 0
    assert warm["outcomes"] == [1, 1, 1, 1] and warm["lanes"] == warm["outcomes"]
    # the lazily compiled kernels (lanes sweep, recorded trajectory) are cached the same way;
    # the lanes right-hand side is the second process's own plant, compiled there for the first time
    for name in ("sweep_lanes_chunk", "trajectory"):
        assert cold["stats"][name] == [0, 1] and warm["stats"][name] == [1, 0], name
    names = {Path(f).name.split("-")[0] for f in after_cold}
    assert {"engine.sweep_chunk", "engine.sweep_lanes_chunk", "engine.trajectory", "linear.linear_rhs"} <= names
    # only runs that observe orbits compile the observing kernel
    assert not {"engine.sweep_observed_chunk", "engine.integrate_observed"} & names
    assert all(f.endswith((".nbi", ".nbc")) for f in after_warm)
    # nothing the first process wrote is written again (no kernel compiled twice) ...
    assert {f: after_warm[f] for f in after_cold} == after_cold
    # ... and what the second adds is its own plant's code only
    added = {Path(f).name.split("-")[0] for f in set(after_warm) - set(after_cold)}
    assert added == {"normal_form.normal_form_rhs", "normal_form.normal_form_rhs_lanes"}
    # a lanes survey in the fresh cache (no noise, no attractors, no trajectory) compiled the lanes
    # sweep's chunk, its plant's lanes right-hand side and the do-nothing noise pass, and none of the
    # kernels it does not run (the noise pass that draws, add_noise_lanes, among them)
    compiled = set(cold["survey_compiled"])
    expected = {"sweep_lanes_chunk", "linear_rhs_lanes", "rk4_lanes", "no_noise_lanes"}
    assert expected <= compiled, compiled
    # ... and the chunk's first-class functions: refill_lanes here, after the chunk, and the others
    # in the helper process on a machine with two cores (hybridstab.kernel.compile_helper), else
    # here too; the second process started no helper
    helped = {"settle_lanes", "begin_point"}
    assert {"engine.refill_lanes", "engine.settle_lanes", "engine.begin_point"} <= names
    assert "refill_lanes" in compiled
    # begin_point's out-of-line step_verdict has cache files of its own, apart from the inlined one's
    assert "engine.step_verdict_call" in names and "engine.step_verdict" not in names
    if cold["helper"] == 0:
        assert not (helped | {"step_verdict_call"}) & compiled, compiled
    else:
        assert cold["helper"] is None and helped <= compiled, (cold["helper"], compiled)
    assert warm["helper"] is None
    unused = {"sweep_chunk", "integrate", "trajectory", "sweep_observed_chunk", "integrate_observed", "add_noise",
              "add_noise_lanes", "linear_rhs", "switching_series"}
    assert not unused & compiled, unused & compiled
    # the lanes sweep's chunks run from Python threads: its kernel is not compiled with numba's
    # parallel=True (the parfor passes and lowering were half of this compile)
    assert cold["lanes_parallel"] is False

