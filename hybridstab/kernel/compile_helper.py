"""A first run's compile on two cores: while this process compiles a kernel, a helper process
compiles the functions the kernel takes as first-class values into numba's on-disk cache, and
this process then loads them from there.

numba compiles one function at a time in a process (its compiler lock is global), and the lanes
sweep's first compile is most of a first run (docs/performance.md#cold-start). Its chunk takes
``refill_lanes`` and ``settle_lanes`` as first-class function values, so neither compile needs
the other's result: with a second core, both run at once.

The helper starts only when this process misses numba's cache for the kernel (a first run, or a
run after the kernel's source changed), and only on a machine with more than one core available
to this process. It imports the same ``hybridstab`` package in the same environment (the
``NUMBA_*`` variables included), so it compiles under the cache keys this process looks up. It
saves time and never changes what is compiled: if it fails, is stopped, or cannot write the
cache, this process compiles the functions itself when it needs them.
``HYBRIDSTAB_COMPILE_HELPER=0`` keeps every compile in this process.

    python -m hybridstab.kernel.compile_helper MODULE NAME [NAME ...]

compiles (or loads) each ``lazy_njit`` function ``MODULE.NAME``: what the helper runs.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import subprocess
import sys
import threading
from pathlib import Path

import numba
from numba.core import event

__all__ = ["HELPER_VARIABLE", "CompileHelper", "helper_allowed", "helper_environment"]

#: the environment variable that, set to 0, keeps every compile in this process
HELPER_VARIABLE = "HYBRIDSTAB_COMPILE_HELPER"

#: the directory that holds the ``hybridstab`` package this process runs (first on the helper's path)
PACKAGE_ROOT = Path(__file__).resolve().parents[2]


def helper_allowed() -> bool:
    """Whether a helper process may compile: more than one core available to this process, and
    ``HYBRIDSTAB_COMPILE_HELPER`` not set to 0."""
    if os.environ.get(HELPER_VARIABLE, "").strip() == "0":
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                      # no affinity masks on this platform
        cores = os.cpu_count() or 1
    return cores > 1


def helper_environment() -> dict[str, str]:
    """The helper's environment: this process's, with this ``hybridstab`` package first on the
    path and the CPU name and features numba compiles for here (``hybridstab.jit`` may have set
    the features in code, e.g. ``prefer_full_width_vectors``), so both compile for the same target."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE_ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    for variable, value in (("NUMBA_CPU_NAME", numba.config.CPU_NAME),
                            ("NUMBA_CPU_FEATURES", numba.config.CPU_FEATURES)):
        if value:
            env[variable] = str(value)
    return env


class CompileHelper:
    """A helper process that compiles the ``lazy_njit`` functions ``functions`` (each defined at
    the top of its module) into numba's cache, started at most once: by :meth:`start`, or by the
    first compile inside :meth:`start_on_cache_miss`. :meth:`join` waits for it to end."""

    def __init__(self, functions):
        self.functions = tuple(functions)
        self.process: subprocess.Popen | None = None
        self._lock = threading.Lock()
        self._started = False

    def command(self) -> list[str]:
        """The helper's command line (one module: every function of a kernel lives in one)."""
        modules = {function.py_func.__module__ for function in self.functions}
        if len(modules) != 1:
            raise ValueError(f"the helper compiles the functions of one module, got {sorted(modules)}")
        return [sys.executable, "-m", __name__, modules.pop(), *(f.py_func.__name__ for f in self.functions)]

    def start(self) -> None:
        """Start the helper, unless it was started before or is not allowed here (helper_allowed);
        a helper that cannot start is no helper (this process compiles everything)."""
        with self._lock:
            if self._started or not self.functions:
                return
            self._started = True
            if not helper_allowed():
                return
            env = helper_environment()
            try:
                self.process = subprocess.Popen(self.command(), env=env, stdin=subprocess.DEVNULL,
                                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            except OSError:
                self.process = None

    @contextlib.contextmanager
    def start_on_cache_miss(self):
        """Within this block, the first function numba compiles in this process (a miss of its
        cache) starts the helper; loads from the cache do not."""
        with event.install_listener("numba:compile", _StartOnCompile(self)):
            yield

    def join(self) -> int | None:
        """Wait for the helper to end; its exit code, None if none was started. Interrupted
        (Ctrl-C), the helper is killed before the interrupt goes on."""
        process = self.process
        if process is None:
            return None
        try:
            return process.wait()
        except BaseException:
            process.kill()
            process.wait()
            raise


class _StartOnCompile(event.Listener):
    """A ``numba:compile`` listener that starts ``helper`` when a compile begins."""

    def __init__(self, helper: CompileHelper):
        self.helper = helper

    def on_start(self, ev):
        self.helper.start()

    def on_end(self, ev):
        """Nothing: the helper runs on after the compile that started it."""


def main(argv: list[str]) -> int:
    module_name, *names = argv
    module = importlib.import_module(module_name)
    for name in names:
        getattr(module, name).get()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
