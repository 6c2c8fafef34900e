#!/usr/bin/env python
"""Instructions per RK4 step of the lanes kernel, counted exactly by valgrind's callgrind.

    python benchmarks/instructions.py                      # both workloads, AVX2 code (znver3)
    python benchmarks/instructions.py --workload fixed --n 32 --steps 1000
    python benchmarks/instructions.py --json out.json

Wall and CPU times on a shared machine move by 10% and more between runs; an instruction count
does not: the same code on the same input executes the same instructions. For each workload this
runs two processes with the same numba settings (one thread, a fixed target CPU): the first
compiles the kernel or loads it from numba's cache, the second runs under ``valgrind
--tool=callgrind --instr-atstart=no`` and counts only the kernel call (``run_batch``, between
the client requests of callgrind_shim.c, loaded with ctypes), less the count of the same call on
no points (numba's dispatch and run_batch's set-up, about 1e6 instructions). It prints those
instructions, the RK4 steps the result says were taken, their ratio, and a digest of the results
(outcome, time to capture, final state, mode, switches, steps, target), which must not change
when only the speed does.

Workloads: ``fixed``, the fixed-step workload of workload.py (``--n`` x ``--n`` points,
``--steps`` steps each, nothing exits early); ``hybrid``, the shipped working design of
workload.load_hybrid_survey on ``--hybrid-n`` x ``--hybrid-n`` points, of which every
``--hybrid-stride``-th is integrated (a sample of the whole grid, its trajectories whole).

valgrind 3.19 cannot run AVX-512 code, so the kernel is compiled for ``--cpu`` (LLVM's CPU name,
znver3 by default: AVX2 and FMA, 256-bit vectors) through NUMBA_CPU_NAME; numba's cache keeps that
build apart from the machine's own. The counts are those of the AVX2 build: a guide to what a
change removes, not the AVX-512 build's numbers. Run it against another checkout of hybridstab
with ``PYTHONPATH=CHECKOUT`` and a ``NUMBA_CACHE_DIR`` of its own (benchmarks/README.md).

Needs valgrind and its header valgrind/callgrind.h, and a C compiler.
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402

SHIM = HERE / "callgrind_shim.c"


def build_shim() -> Path:
    """benchmarks/build/callgrind_shim.so, compiled from callgrind_shim.c."""
    import workload as W

    compiler = W.cc()
    if compiler is None:
        raise SystemExit("instructions.py: no C compiler found ($CC, cc or gcc)")
    W.BUILD.mkdir(exist_ok=True)
    out = W.BUILD / "callgrind_shim.so"
    proc = subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(out), str(SHIM)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"instructions.py: building {SHIM.name} failed (is valgrind's header "
                         f"valgrind/callgrind.h installed?): {proc.stderr.strip()[:400]}")
    return out


def workload_points(args):
    """(problem, x0) of ``args.workload``."""
    import workload as W

    if args.workload == "fixed":
        _, problem, x0 = W.load_workload(n=args.n, steps=args.steps)
        return problem, x0
    problem, x0 = W.load_hybrid_survey(n=args.hybrid_n)
    return problem, np.ascontiguousarray(x0[::args.hybrid_stride])


def digest(res) -> str:
    """sha256 of the per-point results, field by field (the same bits give the same digest)."""
    h = hashlib.sha256()
    for name in ("outcome", "time_to_capture", "final_state", "final_mode", "switches", "steps", "target"):
        h.update(np.ascontiguousarray(getattr(res, name)).tobytes())
    return h.hexdigest()[:16]


def child(args) -> None:
    """Load the workload and the kernel; with ``--count``, run the kernel between the shim's
    start and stop and print what the parent needs as one JSON line."""
    import numba
    from hybridstab.kernel import run_batch

    numba.set_num_threads(1)
    problem, x0 = workload_points(args)
    run_batch(problem, x0[:1])                         # compile, or load from the cache
    if not args.count:
        return
    shim = ctypes.CDLL(args.count)
    shim.hs_count_start()
    run_batch(problem, x0[:0])                         # the call's fixed cost: dispatch, no point
    shim.hs_count_stop()
    shim.hs_count_start()
    res = run_batch(problem, x0)
    shim.hs_count_stop()
    import hybridstab

    print(json.dumps({"points": int(x0.shape[0]), "steps": int(np.sum(res.steps)), "digest": digest(res),
                      "hybridstab": str(Path(hybridstab.__file__).resolve().parent.parent)}))


def child_command(args, workload: str) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--child", "--workload", workload, "--n", str(args.n),
            "--steps", str(args.steps), "--hybrid-n", str(args.hybrid_n), "--hybrid-stride", str(args.hybrid_stride)]


def callgrind_total(path: Path) -> int:
    """The instruction count (event Ir) of a callgrind output file."""
    for line in path.read_text().splitlines():
        if line.startswith("totals:"):
            return int(line.split()[1])
    raise RuntimeError(f"no totals in {path}")


def count(args, workload: str, shim: Path) -> dict:
    """Instructions of the kernel call on ``workload``, and its steps and result digest."""
    env = {**os.environ, "PYTHONHASHSEED": "0", "NUMBA_NUM_THREADS": "1", "NUMBA_CPU_NAME": args.cpu, "NUMBA_CPU_FEATURES": ""}
    cmd = child_command(args, workload)
    subprocess.run(cmd, env=env, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        proc = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
                               *cmd, "--count", str(shim)], env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"instructions.py: the counted run failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
        info = json.loads(proc.stdout.strip().splitlines()[-1])
        info["call_cost"] = callgrind_total(out.with_name(out.name + ".1"))
        info["instructions"] = callgrind_total(out.with_name(out.name + ".2")) - info["call_cost"]
    info["per_step"] = info["instructions"] / max(info["steps"], 1)
    info["workload"] = workload
    return info


def simd_build(cpu: str) -> Path:
    """simd.c (the vectorized C bar) built as workload.py builds it for an AVX2 CPU, for ``cpu``
    instead of -march=native: benchmarks/build/c_simd_counted."""
    import workload as W

    flags = [f"-march={cpu}" if f == "-march=native" else f for f in W.simd_flags({"avx", "avx2"})]
    exe = W.BUILD / "c_simd_counted"
    subprocess.run([W.cc(), *flags, "-o", str(exe), str(HERE / "simd.c"), "-lm", "-lmvec"], check=True)
    return exe


def count_c(args, exe: Path) -> dict:
    """Instructions of the vectorized C bar on the fixed workload (the whole program, less the same
    program on a horizon of 0 steps: reading the input, writing the output)."""
    import workload as W

    _, problem, x0 = W.load_workload(n=args.n, steps=args.steps)
    totals = []
    with tempfile.TemporaryDirectory() as tmp:
        for steps in (0, args.steps):
            fin, fout, cg = Path(tmp) / "in", Path(tmp) / "out", Path(tmp) / "callgrind.out"
            W.write_input(fin, W.with_steps(problem, steps), x0)
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", str(exe), str(fin),
                            str(fout), "1"], check=True, capture_output=True)
            totals.append(callgrind_total(cg))
    steps = x0.shape[0] * args.steps
    return {"workload": "fixed, C", "points": int(x0.shape[0]), "steps": steps, "call_cost": totals[0],
            "instructions": totals[1] - totals[0], "per_step": (totals[1] - totals[0]) / steps}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workload", choices=("fixed", "hybrid", "both"), default="both")
    ap.add_argument("--n", type=int, default=32, help="fixed workload: points per axis (32)")
    ap.add_argument("--steps", type=int, default=1000, help="fixed workload: RK4 steps per trajectory (1000)")
    ap.add_argument("--hybrid-n", type=int, default=61, help="hybrid survey: grid points per axis (61)")
    ap.add_argument("--hybrid-stride", type=int, default=8, help="hybrid survey: every k-th point integrated (8)")
    ap.add_argument("--cpu", default="znver3", help="LLVM CPU the kernel is compiled for (znver3: AVX2)")
    ap.add_argument("--c", action="store_true", help="also count the vectorized C bar (simd.c) on the fixed workload")
    ap.add_argument("--json", type=Path, help="also write the numbers to this file")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--count", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args)
        return 0
    if shutil.which("valgrind") is None:
        raise SystemExit("instructions.py: valgrind is not installed")
    shim = build_shim()
    rows = []
    for workload in (("fixed", "hybrid") if args.workload == "both" else (args.workload,)):
        info = count(args, workload, shim)
        rows.append(info)
        print(f"{workload:7s} {info['points']:6d} points {info['steps']:11d} steps {info['instructions']:14d} "
              f"instructions {info['per_step']:9.2f} per step  results {info['digest']}  ({info['hybridstab']})",
              flush=True)
    if args.c:
        info = count_c(args, simd_build(args.cpu))
        rows.append(info)
        print(f"C simd  {info['points']:6d} points {info['steps']:11d} steps {info['instructions']:14d} "
              f"instructions {info['per_step']:9.2f} per step  (benchmarks/simd.c, -march={args.cpu})", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"cpu": args.cpu, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
