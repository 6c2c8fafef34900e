"""Smoke test of benchmarks/basin_stability.py: the convergence benchmark runs on its tiny workload
(3 seeds, n = 2^9 ... 2^11) and reports every method and size with sensible numbers. No timing
assertions."""

import json
import math
import subprocess
import sys

from .conftest import REPO

METHODS = ("uniform", "sobol", "halton", "latin")
SIZES = [512, 1024, 2048]


def test_convergence_benchmark_runs_on_a_tiny_workload(tmp_path):
    out = tmp_path / "x.json"
    script = REPO / "benchmarks" / "basin_stability.py"
    proc = subprocess.run([sys.executable, str(script), "--smoke", "--json", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    log = json.loads(out.read_text())
    assert log["exact"] == math.pi / 6.25 and log["sizes"] == SIZES
    assert set(log["methods"]) == set(METHODS)
    for method in METHODS:
        rows = log["methods"][method]["rows"]
        assert [r["n"] for r in rows] == SIZES, method
        for r in rows:
            assert math.isfinite(r["rmse"]) and 0.0 <= r["coverage"] <= 1.0, (method, r["n"])
        # an estimate of a fraction from >= 512 of these points is never off by 0.05
        assert rows[-1]["rmse"] < 0.05, method
        assert math.isfinite(log["methods"][method]["fit"]["alpha"]), method
