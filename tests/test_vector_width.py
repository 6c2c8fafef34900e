"""The vector width numba may use (hybridstab.jit.prefer_full_width_vectors) does not change results."""

import json
import os
import subprocess
import sys

import numpy as np
from numba.core import codegen

from hybridstab.config import load_experiment
from hybridstab.kernel import run_batch
from hybridstab.problem import build_problem
from hybridstab.initial_conditions import make_grid

from .conftest import PAPER_CONFIGS

CONFIG = PAPER_CONFIGS / "double_pendulum_hybrid.yaml"
OVERRIDES = ["grid.axes.q1.n=9", "grid.axes.q2.n=9", "integrator.t_max=30.0"]

#: run in a fresh process: the features numba compiles with there, and (with argument "run") the
#: lanes kernel's results on CONFIG with OVERRIDES
_PROBE = """
import json, sys
import numba
import hybridstab.jit
out = {"features": numba.config.CPU_FEATURES}
if sys.argv[1] == "run":
    import numpy as np
    from hybridstab.config import load_experiment
    from hybridstab.kernel import run_batch
    from hybridstab.problem import build_problem
    from hybridstab.initial_conditions import make_grid
    loaded = load_experiment(sys.argv[2], sys.argv[3:])
    r = run_batch(build_problem(loaded.experiment), make_grid(loaded.experiment).points())
    out.update(final_state=np.asarray(r.final_state).tobytes().hex(), steps=np.asarray(r.steps).tolist(),
               switches=np.asarray(r.switches).tolist())
print(json.dumps(out))
"""


def _probe(env, *args):
    out = subprocess.run([sys.executable, "-c", _PROBE, *args], env={**os.environ, **env},
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_full_width_vectors_are_asked_for_on_avx512_only_and_never_over_the_users_choice():
    import numba

    host = codegen.get_host_cpu_features()
    expected = f"{host},-prefer-256-bit" if "+avx512f" in host.split(",") else None
    assert numba.config.CPU_FEATURES == expected                      # this process imported hybridstab
    assert _probe({"NUMBA_CPU_FEATURES": host}, "features")["features"] == host   # the user's setting is kept


def test_results_are_bitwise_the_same_at_either_vector_width():
    """The lanes kernel compiled with the host's default tuning (256-bit vectors on AVX-512, the
    user's NUMBA_CPU_FEATURES) against this process's build: the same bits at every point."""
    loaded = load_experiment(CONFIG, OVERRIDES)
    here = run_batch(build_problem(loaded.experiment), make_grid(loaded.experiment).points())
    other = _probe({"NUMBA_CPU_FEATURES": codegen.get_host_cpu_features()}, "run", str(CONFIG), *OVERRIDES)
    assert np.asarray(here.final_state).tobytes().hex() == other["final_state"]
    assert np.asarray(here.steps).tolist() == other["steps"] and np.asarray(here.switches).tolist() == other["switches"]
    assert max(other["switches"]) > 8                                  # trajectories that switch, not trivial ones
