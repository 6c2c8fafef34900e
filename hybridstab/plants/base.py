"""The plant interface: one fixed numba signature for every right-hand side.

A plant is the vector field ``dx/dt = F(t, x, u; params)`` of a controlled system. Its
right-hand side is a ``@lazy_njit(RHS_SIGNATURE, error_model="numpy")`` function (compiled, or
loaded from numba's cache, on first use; ``.get()`` gives the dispatcher). numpy's error model: a
division by zero yields inf/NaN, which the kernel classifies as diverged, instead of an exception
that could not cross the kernel's ``prange``.

    rhs(t, x, u, params, dxdt) -> None      (writes F into ``dxdt``)

with ``x``, ``u``, ``params`` and ``dxdt`` contiguous float64 arrays. Parameters travel as an
array, so one compiled kernel serves every parameter set, and the kernel receives ``rhs`` as a
first-class function value (``RHS_TYPE``), so one compiled kernel serves every plant and
numba's on-disk cache keeps a single entry (see STYLE.md, "passing plants into one kernel").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
from numba import float64, njit, types, void

RHS_SIGNATURE = void(float64, float64[::1], float64[::1], float64[::1], float64[::1])
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
#: rhs_lanes(t, X, U, params, DX): the right-hand side of L trajectories at once, X and DX of
#: shape (n_states, L) (one row per coordinate), t and U of length L (each lane's own time and
#: control: the lanes kernel refills a lane with the next trajectory when one ends, so lanes are
#: at different times).
RHS_LANES_SIGNATURE = void(float64[::1], float64[:, ::1], float64[::1], float64[::1], float64[:, ::1])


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


@dataclass(frozen=True)
class Plant:
    """Everything the library knows about one registered plant.

    Attributes
    ----------
    name : registry name used in configs (``plant.model``).
    state_names, state_units : one entry per state coordinate, in the order of ``x``.
    angles : names of the state coordinates that are angles (wrapped to (-pi, pi] by the
        ``wrap`` options and mapped through ``sin`` by the linear controller's sine features).
    control_names : one entry per control input, in the order of ``u``.
    param_names : order of the parameter array; ``default_params`` gives every value.
    rhs : ``lazy_njit`` right-hand side of signature ``RHS_SIGNATURE`` (``.get()`` is the dispatcher).
    upright : function ``params -> target state`` (the equilibrium the paper stabilizes).
    check_params : function ``params -> list of messages`` (empty when valid).
    jacobian : optional analytic ``(x, u, params) -> (A, B)`` with ``A = dF/dx``, ``B = dF/du``.
    rhs_lanes : optional ``lazy_njit`` right-hand side of L trajectories at once
        (RHS_LANES_SIGNATURE), used by the lanes kernel (``integrator.kernel: lanes``, the
        default); it must compute exactly what ``rhs`` computes, lane by lane, so both kernels
        give bitwise the same results.
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    angles: tuple[str, ...]
    control_names: tuple[str, ...]
    param_names: tuple[str, ...]
    default_params: Mapping[str, float]
    rhs: Callable
    upright: Callable[[np.ndarray], np.ndarray]
    check_params: Callable[[Mapping[str, float]], list[str]] = field(default=lambda p: [])
    jacobian: Callable | None = None
    rhs_lanes: Callable | None = None

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_controls(self) -> int:
        return len(self.control_names)

    def param_array(self, params: Mapping[str, float] | None = None) -> np.ndarray:
        """Parameters as the contiguous array ``rhs`` expects (defaults filled in)."""
        merged = dict(self.default_params)
        merged.update(params or {})
        return np.ascontiguousarray([float(merged[k]) for k in self.param_names], dtype=np.float64)

    def angle_mask(self) -> np.ndarray:
        """uint8 mask over state coordinates: 1 where the coordinate is an angle."""
        return np.array([1 if s in self.angles else 0 for s in self.state_names], dtype=np.uint8)

    def evaluate(self, x, u, params: Mapping[str, float] | None = None, t: float = 0.0) -> np.ndarray:
        """F(t, x, u) as a new array: a convenience for tests and design code, not for hot loops."""
        out = np.empty(self.n_states)
        self.rhs(float(t), np.ascontiguousarray(x, dtype=np.float64),
                 np.ascontiguousarray(np.atleast_1d(u), dtype=np.float64),
                 self.param_array(params), out)
        return out
