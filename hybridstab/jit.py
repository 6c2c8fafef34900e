"""Compiling on first use: the one decorator every lazily compiled numba function in hybridstab uses
(the kernel's sweeps, the plants' right-hand sides, generated plant modules), and the vector width
the compiler may use for them."""

from __future__ import annotations

import gc
import threading

import numba
from numba import njit
from numba.core import event

from . import numba_inlining

__all__ = ["COMPILE_GC_THRESHOLD", "FewerCollectionsWhileCompiling", "host_cpu_features", "lazy_njit",
           "prefer_full_width_vectors"]

#: LLVM's tuning flag that keeps the loop vectorizer at 256 bits on AVX-512 CPUs (Skylake-SP and later)
_PREFER_256 = "prefer-256-bit"


def host_cpu_features() -> frozenset[str]:
    """The instruction-set features of the CPU this process runs on, as LLVM names them
    (``avx2``, ``fma``, ``avx512f``, ...): the machine's own, whatever ``NUMBA_CPU_FEATURES`` says."""
    import llvmlite.binding as ll

    return frozenset(name for name, on in ll.get_host_cpu_features().items() if on)


def prefer_full_width_vectors() -> str | None:
    """Let numba vectorize with the CPU's widest registers: on an AVX-512 machine, remove LLVM's
    ``prefer-256-bit`` tuning, which otherwise keeps the lanes kernel's loops over trajectories
    at 4 doubles a vector instead of 8 (benchmarks/README.md has the measured difference).

    Results do not change: every lane's arithmetic is the same IEEE operations whatever the
    vector width (no reduction runs across lanes, and numba never contracts to FMA), which
    tests/test_vector_width.py checks bitwise against a build at the default width.

    Sets ``numba.config.CPU_FEATURES`` to the host's features plus ``-prefer-256-bit``, which
    numba reads once, when it sets up its compiler; so this is done at import of
    :mod:`hybridstab.jit`, before anything is compiled. It leaves things alone when the user set
    ``NUMBA_CPU_FEATURES``, when the CPU has no AVX-512, or when numba has already compiled
    something in this process (its compiler is then set up). The features are part of numba's
    cache key, so the cache holds the kernel once per setting. Returns the features set, or None.
    """
    from numba.core import codegen
    from numba.core.registry import cpu_target

    if numba.config.CPU_FEATURES is not None or "_toplevel_target_context" in vars(cpu_target):
        return None
    if "avx512f" not in host_cpu_features():
        return None
    features = codegen.get_host_cpu_features()
    numba.config.CPU_FEATURES = f"{features},-{_PREFER_256}"
    return numba.config.CPU_FEATURES


prefer_full_width_vectors()
numba_inlining.install()

#: the garbage collector's first threshold (allocations between two collections of the youngest
#: generation; Python's default is 700) while numba compiles
COMPILE_GC_THRESHOLD = 20_000


class FewerCollectionsWhileCompiling(event.Listener):
    """Raise the garbage collector's first threshold to :data:`COMPILE_GC_THRESHOLD` while numba
    compiles (from the start of the outermost ``numba:compile`` event to its end), then restore it.

    numba's front end allocates millions of short-lived objects; at Python's default threshold
    every 700 of them start a collection, and every 100th of those a full one that walks every
    object of the process (a ``hybridstab run`` holds about 95 000 before it compiles): the
    lanes kernel's first compile ran 14 full collections, and 2 at the raised threshold, for
    1.5-2 s less CPU and about 15 MB more peak memory (docs/performance.md#cold-start). The
    collector stays enabled (a threshold of 0, collection off, is left alone), so cycles are still
    freed while compiling; what is compiled does not change."""

    def __init__(self):
        self._lock = threading.Lock()
        self._depth = 0
        self._saved: tuple[int, ...] | None = None

    def on_start(self, ev):
        with self._lock:
            self._depth += 1
            if self._depth == 1:
                self._saved = gc.get_threshold()
                if self._saved[0] > 0:             # 0: automatic collection is off, and stays off
                    gc.set_threshold(max(COMPILE_GC_THRESHOLD, self._saved[0]), *self._saved[1:])

    def on_end(self, ev):
        with self._lock:
            self._depth -= 1
            if self._depth == 0 and self._saved is not None:
                gc.set_threshold(*self._saved)
                self._saved = None


#: the listener every numba compile of the process reports to
COMPILE_COLLECTIONS = FewerCollectionsWhileCompiling()
event.register("numba:compile", COMPILE_COLLECTIONS)


class lazy_njit:
    """``@lazy_njit(signature, **options)``: compile with ``njit(signature, cache=True, ...)`` on
    first use instead of at import (an explicit signature otherwise compiles eagerly), for code
    that only some runs need. ``.get()`` returns the compiled dispatcher (to pass into jitted code
    as a first-class function); calling the object calls it. The function stays in its own source
    file, so numba's on-disk cache works as for ``njit``."""

    def __init__(self, signature, **options):
        self.signature, self.options = signature, {"cache": True, **options}
        self.py_func = None
        self._compiled = None

    def __call__(self, *args):
        if self.py_func is None:                 # decorating
            self.py_func = args[0]
            self.__doc__ = self.py_func.__doc__
            self.__name__ = self.py_func.__name__
            return self
        return self.get()(*args)

    def get(self):
        if self._compiled is None:
            self._compiled = njit(self.signature, **self.options)(self.py_func)
        return self._compiled
