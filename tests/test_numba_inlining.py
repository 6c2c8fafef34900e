"""hybridstab.numba_inlining: numba's inlining with one scope copy per inlined call compiles to the
same code as numba's own, and is installed for the pinned numba release.

The reference is numba itself: two fresh processes compile the same functions in the same order
in empty caches, one with numba's own inlining copies (uninstalled) and one with the shared-memo
copies, and the LLVM IR numba produces must be the same text."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import pytest
from numba.core import inline_closurecall

from hybridstab import numba_inlining

REPO = Path(__file__).resolve().parents[1]

#: compiled in each process: a small function with nested inline="always" helpers, loops and
#: branches (many blocks, variables of the same names in caller and callees), and the kernel's
#: step_verdict_call (the automaton and the extra targets inlined into it)
COMPILE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from numba import njit, float64, int64
    from hybridstab import numba_inlining
    from hybridstab.kernel import engine       # imports hybridstab.jit, which installs it
    if sys.argv[1] == "numba":
        numba_inlining.uninstall()

    @njit(inline="always")
    def inner(x, k):
        s = 0.0
        for i in range(x.shape[0]):
            if x[i] > k:
                s += x[i] * k
            else:
                s -= x[i]
        return s, k + 1

    @njit(inline="always")
    def middle(x, k):
        s, k = inner(x, k)
        if s > 0:
            t, k = inner(x, k)
            s += t
        while k < 10:
            k += 3
        return s, k

    @njit((float64[::1], int64))
    def outer(x, k):
        total = 0.0
        for j in range(3):
            s, k = middle(x, k + j)
            total += s
            if total > 100.0:
                break
        u, _ = inner(x, k)
        return total + u

    begin = engine.begin_point.get()
    verdict = engine.step_verdict_call
    outer_ir = outer.inspect_llvm(outer.signatures[0])
    print(json.dumps({"installed": numba_inlining.installed(), "outer": outer_ir,
                      "begin_point": begin.inspect_llvm(begin.signatures[0]),
                      "step_verdict_call": verdict.inspect_llvm(verdict.signatures[0]),
                      "outer_value": outer(np.linspace(-1.0, 2.0, 7), 2)}))
""")


def compiled(mode: str, tmp_path: Path) -> dict:
    """The LLVM IR and value of the test functions compiled in a fresh process (``mode`` "numba":
    numba's own inlining copies; "shared": hybridstab's)."""
    cache = tmp_path / mode
    # numba names a string constant after Python's hash of the string, which differs between
    # processes unless the hash seed is fixed
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(REPO), PYTHONHASHSEED="0")
    proc = subprocess.run([sys.executable, "-c", COMPILE, mode], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def test_installed_for_the_pinned_numba():
    assert numba.__version__ == numba_inlining.FOR_NUMBA
    assert numba_inlining.installed()
    assert inline_closurecall.copy is not __import__("copy")


def test_uninstall_restores_numbas_own_and_install_is_repeatable():
    original_copy = __import__("copy")
    try:
        numba_inlining.uninstall()
        assert not numba_inlining.installed()
        assert inline_closurecall.copy is original_copy
        assert numba_inlining.install() and numba_inlining.install()
        assert numba_inlining.installed()
    finally:
        numba_inlining.install()


@pytest.mark.slow
def test_same_llvm_ir_as_numbas_own_inlining(tmp_path):
    own = compiled("numba", tmp_path)
    shared = compiled("shared", tmp_path)
    assert not own["installed"] and shared["installed"]
    assert shared["outer"] == own["outer"]
    assert shared["outer_value"] == own["outer_value"]
    for name in ("begin_point", "step_verdict_call"):
        assert len(own[name]) > 10_000
        assert shared[name] == own[name], name
