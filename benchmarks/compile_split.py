#!/usr/bin/env python
"""Where a cold first run's compile time goes: the kernel of one config compiled in a fresh numba
cache (``hybridstab.kernel.load_kernel``, what ``hybridstab run`` does before its survey), split
per compiled function and specialization from numba's own events (``numba.core.event``):

* ``self``: the seconds of that function's compile, less the compiles it triggered (its callees);
* ``llvm``: of those, the seconds numba held LLVM's lock (LLVM's optimizer and code generator,
  and the IR's parsing and linking);
* ``front``: the rest (numba's front end: bytecode analysis, typing, the IR passes, lowering);
* ``inline``: of the front end, numba's IR inlining passes (``InlineInlinables``,
  ``InlineOverloads``: what ``inline="always"`` costs in the caller), and ``parfor`` the
  ``parallel=True`` passes (``ParforPass`` and its pre- and post-passes, the parfor lowering).

    python benchmarks/compile_split.py                       # the quick start's config
    python benchmarks/compile_split.py CONFIG.yaml --set grid.axes.q1.n=5
    python benchmarks/compile_split.py --env NUMBA_OPT=0     # LLVM's share at another opt level
    python benchmarks/compile_split.py --json out.json

The compile runs in a child process with a private temporary ``NUMBA_CACHE_DIR``; the child's
process CPU time (user + sys) of ``load_kernel`` is printed too, the figure to compare on a
shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "paper" / "double_pendulum_hybrid.yaml"
EVENTS = ("numba:compile", "numba:run_pass", "numba:llvm_lock")
INLINE_PASSES = ("inline_inlinables", "inline_overloads")
PARFOR_PASSES = ("pre_parfor_pass", "parfor_pass", "parfor_fusion_pass", "parfor_prelowering_pass",
                 "native_parfor_lowering")


def cpu_recorder():
    """A numba event listener that stamps every event with this thread's CPU time (the compile
    runs in the thread that calls the kernel first), so the split holds on a loaded machine."""
    from numba.core import event

    class CpuRecorder(event.Listener):
        def __init__(self):
            self.buffer = []

        def on_start(self, ev):
            self.buffer.append((time.thread_time(), ev))

        def on_end(self, ev):
            self.buffer.append((time.thread_time(), ev))

    return CpuRecorder()


def child(config: str, overrides: list[str]) -> dict:
    """In the child: build the config's problem, then compile its kernel under numba's event
    recorders; each compile's self, LLVM, inlining and parfor seconds."""
    import resource

    from numba.core import event

    from hybridstab.config.loading import load_experiment
    from hybridstab.kernel import load_kernel
    from hybridstab.problem import build_problem

    problem = build_problem(load_experiment(config, overrides).experiment)
    recorder = cpu_recorder()
    for kind in EVENTS:
        event.register(kind, recorder)
    usage = resource.getrusage(resource.RUSAGE_SELF)
    wall = time.perf_counter()
    load_kernel(problem)
    wall = time.perf_counter() - wall
    after = resource.getrusage(resource.RUSAGE_SELF)
    for kind in EVENTS:
        event.unregister(kind, recorder)
    return {"cpu_seconds": (after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime),
            "wall_seconds": wall, "compiles": split(recorder.buffer)}


def split(buffer) -> list[dict]:
    """The recorded events as one row per compile: its self seconds (less its callees' compiles),
    LLVM's seconds, and each pass's seconds less the LLVM and callee compiles inside it. Innermost
    attribution: a second counts for the compile (and pass) it ran in, not for those around it."""
    rows, stack = [], []
    for stamp, ev in buffer:
        if ev.kind == "numba:compile":
            if ev.is_start:
                dispatcher = ev.data["dispatcher"]
                name = getattr(getattr(dispatcher, "py_func", None), "__qualname__", str(dispatcher))
                stack.append({"function": name, "signature": str(ev.data["args"]), "start": stamp,
                              "children": 0.0, "llvm": 0.0, "passes": {}, "open": [], "llvm_open": None})
                continue
            row = stack.pop()
            total = stamp - row["start"]
            if stack:
                stack[-1]["children"] += total
                for open_pass in stack[-1]["open"]:
                    open_pass[1] += total
            rows.append({"function": row["function"], "signature": row["signature"],
                         "self": total - row["children"], "llvm": row["llvm"], "passes": row["passes"]})
        elif not stack:
            continue
        elif ev.kind == "numba:llvm_lock":
            top = stack[-1]
            if ev.is_start:
                top["llvm_open"] = stamp
            elif top["llvm_open"] is not None:
                seconds = stamp - top["llvm_open"]
                top["llvm"] += seconds
                top["llvm_open"] = None
                for open_pass in top["open"]:
                    open_pass[1] += seconds
        else:                                         # numba:run_pass
            top = stack[-1]
            name = ev.data["name"].split(" ")[0]
            if ev.is_start:
                top["open"].append([stamp, 0.0])
            else:
                start, nested = top["open"].pop()
                seconds = stamp - start - nested
                top["passes"][name] = top["passes"].get(name, 0.0) + seconds
                for open_pass in top["open"]:
                    open_pass[1] += stamp - start
    return rows


def pass_seconds(row: dict, names) -> float:
    """The seconds of ``row``'s passes among ``names``."""
    return sum(seconds for name, seconds in row["passes"].items() if name in names)


def table(result: dict) -> str:
    """The compiles as a text table, the costliest first, with the totals and the costliest passes."""
    by_function = defaultdict(lambda: {"n": 0, "self": 0.0, "llvm": 0.0, "inline": 0.0, "parfor": 0.0,
                                       "signatures": set()})
    by_pass = defaultdict(float)
    for row in result["compiles"]:
        entry = by_function[row["function"]]
        entry["n"] += 1
        entry["signatures"].add(row["signature"])
        entry["self"] += row["self"]
        entry["llvm"] += row["llvm"]
        entry["inline"] += pass_seconds(row, INLINE_PASSES)
        entry["parfor"] += pass_seconds(row, PARFOR_PASSES)
        for name, seconds in row["passes"].items():
            by_pass[name] += seconds
    totals = {key: sum(entry[key] for entry in by_function.values())
              for key in ("n", "self", "llvm", "inline", "parfor")}
    head = (f"{'function':<34} {'compiles':>8} {'self s':>7} {'share':>6} {'llvm s':>7} {'front s':>7} "
            f"{'inline s':>8} {'parfor s':>8}")
    lines = [head]
    for name, entry in sorted(by_function.items(), key=lambda item: -item[1]["self"]) + [("total", totals)]:
        lines.append(f"{name:<34} {entry['n']:>8} {entry['self']:7.2f} {entry['self'] / totals['self']:6.1%} "
                     f"{entry['llvm']:7.2f} {entry['self'] - entry['llvm']:7.2f} {entry['inline']:8.2f} "
                     f"{entry['parfor']:8.2f}")
    for name, entry in by_function.items():
        if len(entry["signatures"]) > 1 or entry["n"] > 1:
            lines.append(f"  {name}: {entry['n']} compiles, {len(entry['signatures'])} signatures")
    passes = sorted(by_pass.items(), key=lambda item: -item[1])[:8]
    lines.append("front end's costliest passes (all functions): " + ", ".join(f"{n} {s:.2f} s" for n, s in passes))
    lines.append(f"load_kernel: process CPU {result['cpu_seconds']:.2f} s, wall {result['wall_seconds']:.2f} s "
                 "(the table: CPU seconds of the compiling thread)")
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(CONFIG))
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--env", action="append", default=[], metavar="NAME=VALUE", help="for the child (NUMBA_OPT=0 ...)")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.config, args.overrides)))
        return {}
    with tempfile.TemporaryDirectory(prefix="hybridstab-compile-split-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp, **dict(item.split("=", 1) for item in args.env))
        cmd = [sys.executable, str(Path(__file__).resolve()), args.config, "--child"]
        cmd += [f"--set={item}" for item in args.overrides]
        proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        sys.exit(f"the compile failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    print(table(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
