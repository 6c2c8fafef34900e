"""Smoke test of benchmarks/run.py: the whole benchmark (C reference, lanes and SIMD builds,
kernel, numpy, solve_ivp, the plant's sincos error, agreement checks) executes on a tiny workload
(4 x 4 grid, 50 steps) and the implementations that should be bitwise equal to the kernel are. No
timing assertions: the numbers depend on the machine and its load."""

import json
import shutil
import subprocess
import sys

import pytest

from .conftest import REPO


def _has_cc() -> bool:
    return any(shutil.which(c) for c in ("cc", "gcc"))


@pytest.mark.slow                      # builds every C program of the benchmark and runs them all
@pytest.mark.skipif(not _has_cc(), reason="no C compiler: the benchmark's C reference cannot be built")
def test_benchmark_runs_on_a_tiny_workload(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "run.py"), "--smoke", "--json", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "ns per RK4 step per trajectory" in proc.stdout
    log = json.loads(out.read_text())
    names = {r["name"] for r in log["rows"]}
    assert {"hybridstab kernel", "hybridstab reference kernel", "C -O3 -march=native", "C -O3 -march=native OpenMP",
            "C, kernel's sincos", "numpy, vectorized over trajectories", "C omp simd + libmvec, fast-math"} <= names
    assert any(line.startswith(("PASS", "FAIL")) and "vectorized C" in line for line in log["targets"])
    assert any(r["name"].startswith("solve_ivp") for r in log["rows"])
    short = {a["name"]: a for a in log["agreement_short"]}
    for name in ("kernel, all threads", "reference kernel", "c_nofma", "numpy"):
        assert short[name]["bitwise"] == short[name]["n"], name          # same operations, same bits
    for name in ("c_nofma", "numpy"):
        assert short[name]["mode_seq_eq"] == short[name]["n"], name      # same mode every step
    for a in log["agreement_short"]:                                     # everyone: same automaton path
        assert a["mode_eq"] == a["n"] and a["switch_eq"] == a["n"] and a["max_abs"] < 1e-9, a["name"]
    assert log["reference"]["early_exits"] == 0 and log["reference"]["nonfinite"] == 0
    sincos = log["sincos_error"]                                         # the plant's sincos: within 2 ulp of libm
    assert sincos["n"] > 0 and sincos["max_ulp_sin"] <= 2 and sincos["max_ulp_cos"] <= 2
    assert all(line.startswith(("PASS", "FAIL")) for line in log["targets"])
    W = _workload()
    skipped = {name: W.unsupported(name) for name in W.C_BUILDS if W.unsupported(name)}
    assert log.get("skipped_builds", {}) == skipped                      # what this CPU cannot run, said
    for name, reason in skipped.items():
        assert f"skipped {name}: {reason}" in proc.stdout
    assert log["cpu"]["vector_bits"] in (128, 256, 512) and "vectorized C" in " ".join(log["targets"])
    assert any(log["cpu"]["model"] in line for line in log["targets"])


def _workload():
    sys.path.insert(0, str(REPO / "benchmarks"))
    import workload

    return workload


def test_c_builds_follow_the_cpu():
    """An AVX2-only CPU gets no AVX-512 libmvec build (it would die with SIGILL) and a vectorized
    C bar at 256 bits; an AVX-512 CPU gets both at 512 bits."""
    W = _workload()
    avx2 = {"sse2", "avx", "avx2", "fma"}
    assert W.unsupported("c_lanes8", avx2) and W.unsupported("c_lanes8_omp", avx2)
    assert W.unsupported("c_lanes4", avx2) is None and W.unsupported("c_simd", avx2) is None
    assert {"-mprefer-vector-width=256", "-DLANES=4"} <= set(W.simd_flags(avx2))
    avx512 = avx2 | {"avx512f"}
    assert W.unsupported("c_lanes8", avx512) is None
    assert {"-mprefer-vector-width=512", "-DLANES=8"} <= set(W.simd_flags(avx512))


def test_noise_overhead_benchmark_runs(tmp_path):
    """benchmarks/noise_overhead.py on a tiny workload: it runs both problems, every trajectory
    takes every step (asserted inside), and the numbers it writes and prints are its timings
    divided by that step count, n^2 x steps."""
    n, steps, repeat = 4, 20, 2
    out = tmp_path / "noise.json"
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "noise_overhead.py"), "--n", str(n),
                           "--steps", str(steps), "--repeat", str(repeat), "--json", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    log = json.loads(out.read_text())
    assert (log["n"], log["steps"], log["repeat"], log["coords"]) == (n, steps, repeat, "p1,p2")
    names = ("with noise", "without noise")
    assert set(log["seconds"]) == set(log["ns_per_step"]) == set(names)
    for name in names:
        runs = log["seconds"][name]
        assert len(runs) == repeat and all(t > 0 for t in runs), name
        assert log["ns_per_step"][name] == pytest.approx(1e9 * min(runs) / (n * n * steps), rel=1e-12), name
        assert f"{name:14s} {log['ns_per_step'][name]:8.1f} ns/step" in proc.stdout, name
    assert log["ratio"] == pytest.approx(log["ns_per_step"]["with noise"] / log["ns_per_step"]["without noise"],
                                         rel=1e-12)
    assert f"ratio noisy / noiseless: {log['ratio']:.2f}" in proc.stdout
