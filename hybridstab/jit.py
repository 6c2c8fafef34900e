"""Compiling on first use: the one decorator every lazily compiled numba function in hybridstab uses
(the kernel's sweeps, the plants' right-hand sides, generated plant modules)."""

from __future__ import annotations

from numba import njit

__all__ = ["lazy_njit"]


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
