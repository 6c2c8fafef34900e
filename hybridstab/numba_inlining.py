"""numba's IR inlining (``inline="always"``) with one copy of the callee's variable scope per
inlined call, not one per block.

To inline a call, numba's ``InlineWorker.inline_ir`` copies the callee's IR block by block, each
block with a ``copy.deepcopy`` of its own. Every variable of a block refers to the function's one
``ir.Scope``, which holds every variable of the function, so each block's deep copy copies the
whole scope again: a callee of B blocks and V variables costs B x V variable copies, twice per
inlined call (the working copy and the unmutated one it returns), and a callee that is itself
the result of inlining has many of both. The kernel inlines its automaton and observation helpers
into a few large functions, where this was a large part of numba's front end: 4-6 s of CPU of the
observing kernel's first compile, and the largest pass of ``step_verdict_call``'s
(docs/performance.md#cold-start).

:func:`install` makes the block copies of one ``inline_ir`` call share one ``deepcopy`` memo, as
one ``copy.deepcopy`` of the whole block mapping would: the scope and each variable are copied
once per copy. The copies hold the same statements, variables and names as before, the callee's
variables are renamed into the caller's scope in the same order under the same names, so the IR
numba goes on with, and the machine code, are the same (tests/test_numba_inlining.py compares
the LLVM IR numba produces with and without it). Only the untyped inlining of ``inline="always"``
functions (``InlineInlinables``) is changed; inlining with type maps (``@overload(inline=...)``)
keeps numba's own copies. It is installed for the numba release ``pyproject.toml`` pins and for no
other (:data:`FOR_NUMBA`), when ``hybridstab.jit`` is imported, before hybridstab compiles
anything.
"""

from __future__ import annotations

import copy
import threading

import numba
from numba.core import inline_closurecall, ir

__all__ = ["FOR_NUMBA", "install", "installed", "uninstall"]

#: the numba release whose ``InlineWorker.inline_ir`` this was written against
FOR_NUMBA = "0.68.1"

_ORIGINAL_INLINE_IR = inline_closurecall.InlineWorker.inline_ir
_ORIGINAL_COPY_MODULE = inline_closurecall.copy
_shared = threading.local()


class _BlockCopies:
    """What ``inline_closurecall`` sees as its ``copy`` module: the standard module's functions,
    except that a ``deepcopy`` of an ``ir.Block`` (with no memo given) inside a shared-memo
    ``inline_ir`` call uses that call's memo."""

    copy = staticmethod(copy.copy)

    @staticmethod
    def deepcopy(x, memo=None):
        shared = getattr(_shared, "memo", None)
        if memo is None and shared is not None and isinstance(x, ir.Block):
            memo = shared
        return copy.deepcopy(x, memo)


def _inline_ir_one_scope_copy(self, *args, **kwargs):
    """``InlineWorker.inline_ir`` with its block copies sharing one memo (module docstring); an
    inlining that updates type maps runs unchanged."""
    if self._permit_update_type_and_call_maps:
        return _ORIGINAL_INLINE_IR(self, *args, **kwargs)
    outer = getattr(_shared, "memo", None)
    _shared.memo = {}
    try:
        return _ORIGINAL_INLINE_IR(self, *args, **kwargs)
    finally:
        _shared.memo = outer


def installed() -> bool:
    """Whether numba's inlining copies one scope per inlined call in this process."""
    return inline_closurecall.InlineWorker.inline_ir is _inline_ir_one_scope_copy


def install() -> bool:
    """Make numba's untyped inlining copy the callee's scope once per copy of its IR, if numba is
    the release :data:`FOR_NUMBA`. Returns whether it is installed."""
    if numba.__version__ != FOR_NUMBA or _ORIGINAL_COPY_MODULE is not copy:
        return False
    inline_closurecall.copy = _BlockCopies
    inline_closurecall.InlineWorker.inline_ir = _inline_ir_one_scope_copy
    return True


def uninstall() -> None:
    """Restore numba's own inlining copies."""
    inline_closurecall.copy = _ORIGINAL_COPY_MODULE
    inline_closurecall.InlineWorker.inline_ir = _ORIGINAL_INLINE_IR
