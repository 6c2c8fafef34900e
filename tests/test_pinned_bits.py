"""Same results on every x86-64 CPU: a handful of surveys pinned to stored bits.

``tests/data/pinned_surveys.json`` holds, for each case below, every point's outcome, steps,
switches, capturing target and final state (as hexadecimal floats), computed once and committed.
A CPU whose libm, BLAS or vector units change any of them fails here, on the machine where it
happens. Regenerate (only when a change of results is intended, with a version bump) with

    python -m tests.test_pinned_bits
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import REPO

PINNED = Path(__file__).with_name("data") / "pinned_surveys.json"

#: (config, overrides): each small, each through another part of the numerics
CASES = {
    # §IV gains and normal: auto (extended-precision refinement), barriers, the linear patch
    "hybrid": ("configs/paper/double_pendulum_hybrid.yaml",
               ["grid.axes.q1.n=3", "grid.axes.q2.n=3"]),
    "literal": ("configs/paper/double_pendulum_literal.yaml",
                ["grid.axes.q1.n=3", "grid.axes.q2.n=3"]),
    # LQR gains (Riccati refinement), the linear law everywhere
    "lqr": ("configs/paper/double_pendulum_linear.yaml",
            ["grid.axes.q1.n=2", "grid.axes.q2.n=2", "integrator.t_max=40",
             "controller.linear={lqr: {Q: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]], R: 1}, features: sine}"]),
    # one unstable eigenvalue, the cart
    "cart_pole": ("configs/examples/cart_pole_hybrid.yaml", ["grid.axes.theta.n=3", "grid.axes.omega.n=3"]),
    # the noise generator (Box-Muller with the package's log and sin/cos)
    "noise": ("configs/paper/double_pendulum_hybrid_noise.yaml",
              ["grid.axes.q1.n=2", "grid.axes.q2.n=2", "integrator.t_max=60"]),
    # an equation plant (generated code), two extra targets
    "duffing": ("configs/examples/duffing_basins.yaml", ["grid.axes.x.n=3", "grid.axes.v.n=3"]),
}


def _record(name: str) -> dict:
    import hybridstab as hs

    config, overrides = CASES[name]
    loaded = hs.load_config(REPO / config, set=overrides)
    r = hs.survey(loaded, threads=1)
    p = r.points
    return {"outcome": p.outcome.ravel().tolist(), "steps": p.steps.ravel().tolist(),
            "switches": p.switches.ravel().tolist(), "target": p.target.ravel().tolist(),
            "final_state": [float(x).hex() for x in p.final_state.ravel()],
            "gains": [float(x).hex() for x in (r.gains if r.gains is not None else [])],
            "normal": [float(x).hex() for x in (r.normal if r.normal is not None else [])]}


def _stored() -> dict:
    return json.loads(PINNED.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_survey_has_the_stored_bits(name):
    """Every per-point number of the case equals the committed one, bit for bit."""
    stored = _stored()[name]
    got = _record(name)
    for key in ("gains", "normal", "outcome", "steps", "switches", "target"):
        assert got[key] == stored[key], f"{name}: {key} differs from the stored bits"
    differ = [i for i, (a, b) in enumerate(zip(got["final_state"], stored["final_state"])) if a != b]
    assert not differ, (f"{name}: final_state differs from the stored bits at {len(differ)} entries, e.g. "
                        f"{got['final_state'][differ[0]]} vs {stored['final_state'][differ[0]]}")


def _blas_kinds() -> list[str]:
    """OpenBLAS kernel families this CPU can run (each selects other BLAS/LAPACK code paths)."""
    from hybridstab.jit import host_cpu_features

    flags = host_cpu_features()
    kinds = ["Prescott"]
    if "avx" in flags:
        kinds.append("Sandybridge")
    if {"avx2", "fma"} <= flags:
        kinds.append("Haswell")
    if {"avx512f", "avx512dq", "avx512bw", "avx512vl"} <= flags:
        kinds.append("SkylakeX")
    return kinds


_PROBE = """
import hashlib, json, sys
import numpy as np
from hybridstab.config import load_experiment
from hybridstab.problem import build_problem
out = {}
for cfg in sys.argv[1:]:
    h = hashlib.sha256()
    def walk(a):
        if isinstance(a, (tuple, list)):
            for b in a:
                walk(b)
        else:
            h.update(np.ascontiguousarray(a).tobytes())
    walk(build_problem(load_experiment(cfg).experiment).kernel_args())
    out[cfg] = h.hexdigest()
print(json.dumps(out))
"""


def test_kernel_inputs_do_not_depend_on_the_blas_kernels():
    """The arrays the kernel takes (gains from poles, the normal from the linearization, ...) have
    the same bits whichever OpenBLAS kernels (and numpy SIMD paths) compute them."""
    configs = [str(REPO / c) for c in ("configs/paper/double_pendulum_hybrid.yaml",
                                        "configs/examples/cart_pole_hybrid.yaml",
                                        "configs/paper/double_pendulum_linear.yaml")]
    seen = {}
    runs = [(kind, {}) for kind in _blas_kinds()] + [("Prescott", {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"})]
    for kind, extra in runs:
        env = {**os.environ, "OPENBLAS_CORETYPE": kind, **extra}
        proc = subprocess.run([sys.executable, "-c", _PROBE, *configs], env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        seen[f"{kind} {extra}"] = json.loads(proc.stdout)
    first = next(iter(seen.values()))
    for label, digests in seen.items():
        assert digests == first, f"kernel inputs differ under {label}"
    assert len(runs) >= 2


if __name__ == "__main__":
    PINNED.parent.mkdir(exist_ok=True)
    PINNED.write_text(json.dumps({name: _record(name) for name in sorted(CASES)}, indent=1) + "\n")
    print(f"wrote {PINNED}")
