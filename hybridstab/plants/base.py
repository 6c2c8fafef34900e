"""The plant interface: one fixed numba signature for every right-hand side.

A plant is the vector field ``dx/dt = F(t, x, u; params)`` of a controlled system. Its
right-hand side is a ``@lazy_njit(RHS_SIGNATURE, error_model="numpy")`` function (compiled, or
loaded from numba's cache, on first use; ``.get()`` gives the dispatcher). numpy's error model: a
division by zero yields inf/NaN, which the kernel classifies as diverged, instead of an exception
that would stop a whole chunk of the survey.

    rhs(t, x, u, params, dxdt) -> None      (writes F into ``dxdt``)

with ``x``, ``u``, ``params`` and ``dxdt`` contiguous float64 arrays. Parameters travel as an
array, so one compiled kernel serves every parameter set, and the kernel receives ``rhs`` as a
first-class function value (``RHS_TYPE``), so one compiled kernel serves every plant and
numba's on-disk cache keeps a single entry (measured with numba 0.68: a plant passed as a plain
jitted argument puts its address in the cache key, so every process recompiles; as a module global
or a closure it cannot be cached or goes stale; as a first-class function value it does neither).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
from numba import float64, types, void

from ..jit import lazy_njit  # noqa: F401 (re-exported: plant modules, generated ones too, import it from here)

RHS_SIGNATURE = void(float64, float64[::1], float64[::1], float64[::1], float64[::1])
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
#: rhs_lanes(t, X, U, params, DX): the right-hand side of L trajectories at once, X and DX of
#: shape (n_states, L) (one row per coordinate), t and U of length L (each lane's own time and
#: control: the lanes kernel refills a lane with the next trajectory when one ends, so lanes are
#: at different times).
RHS_LANES_SIGNATURE = void(float64[::1], float64[:, ::1], float64[::1], float64[::1], float64[:, ::1])


@dataclass(frozen=True)
class Plant:
    """Everything the library knows about one registered plant.

    Attributes
    ----------
    name : registry name used in configs (``plant.model``).
    state_names, state_units : one entry per state coordinate, in the order of ``x``.
    angles : names of the state coordinates that are angles (wrapped to (-pi, pi] by the
        ``wrap`` options and mapped through ``sin`` by the linear controller's sine features).
    control_names : the control input's name, or () for an uncontrolled plant (the kernel then
        still passes ``u`` of length 1, holding 0, which ``rhs`` ignores).
    param_names : order of the parameter array; ``default_params`` gives every value.
    rhs : ``lazy_njit`` right-hand side of signature ``RHS_SIGNATURE`` (``.get()`` is the dispatcher).
    upright : function ``params -> target state`` (the equilibrium the paper stabilizes).
    check_params : function ``params -> list of messages`` (empty when valid).
    jacobian : optional analytic ``(x, u, params) -> (A, B)`` with ``A = dF/dx``, ``B = dF/du``
        (shape (n, 0) for an uncontrolled plant).
    rhs_lanes : optional ``lazy_njit`` right-hand side of L trajectories at once
        (RHS_LANES_SIGNATURE), used by the lanes kernel (``integrator.kernel: lanes``, the
        default); it must compute exactly what ``rhs`` computes, lane by lane, so both kernels
        give bitwise the same results.
    autonomous : False when F depends on t (its ``upright`` is then a reference state, not an
        equilibrium).
    discrete : True for a map x_{k+1} = f(x_k, u_k; params): ``rhs`` writes f(x), the next state
        (not a derivative), and the kernels iterate it (``engine.iterate``) instead of integrating;
        ``jacobian`` is then (df/dx, df/du) and ``upright`` a fixed point f(x) = x.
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
    autonomous: bool = True
    discrete: bool = False

    def __post_init__(self):
        problems = plant_problems(self)
        if problems:
            raise ValueError(f"plant {self.name!r} is not valid: " + "; ".join(problems) + ".")

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_controls(self) -> int:
        return len(self.control_names)

    def param_array(self, params: Mapping[str, float] | np.ndarray | None = None) -> np.ndarray:
        """Parameters as the contiguous array ``rhs`` expects (defaults filled in); an array
        (already in ``param_names`` order) is returned as a contiguous float64 copy."""
        if params is not None and not isinstance(params, Mapping):
            p = np.array(params, dtype=np.float64)
            if p.shape != (len(self.param_names),):
                raise ValueError(f"expected {len(self.param_names)} parameters ({', '.join(self.param_names)}), "
                                 f"got shape {p.shape}")
            return p
        merged = dict(self.default_params)
        merged.update(params or {})
        return np.ascontiguousarray([float(merged[k]) for k in self.param_names], dtype=np.float64)

    def angle_mask(self) -> np.ndarray:
        """uint8 mask over state coordinates: 1 where the coordinate is an angle."""
        return np.array([1 if s in self.angles else 0 for s in self.state_names], dtype=np.uint8)

    def evaluate(self, x, u, params: Mapping[str, float] | np.ndarray | None = None, t: float = 0.0) -> np.ndarray:
        """F(t, x, u) as a new array: a convenience for tests and design code, not for hot loops."""
        out = np.empty(self.n_states)
        self.rhs(float(t), np.ascontiguousarray(x, dtype=np.float64),
                 np.ascontiguousarray(np.atleast_1d(u), dtype=np.float64),
                 self.param_array(params), out)
        return out


def plant_problems(plant: Plant) -> list[str]:
    """What makes ``plant`` unusable (empty when it is fine): one control or none, names unique,
    one unit per state, angles among the states, a default for every parameter, callables."""
    out = []
    states = tuple(plant.state_names)
    if not states:
        out.append("it needs at least one state")
    if len(set(states)) != len(states):
        out.append(f"state names repeat: {', '.join(states)}")
    if len(plant.state_units) != len(states):
        out.append(f"{len(plant.state_units)} state_units for {len(states)} states")
    extra = [a for a in plant.angles if a not in states]
    if extra:
        out.append(f"angles {', '.join(extra)} are not states ({', '.join(states)})")
    if len(plant.control_names) > 1:
        out.append(f"it has {len(plant.control_names)} controls; the kernel drives exactly one control or none")
    if len(set(plant.param_names)) != len(plant.param_names):
        out.append(f"parameter names repeat: {', '.join(plant.param_names)}")
    if set(plant.default_params) != set(plant.param_names):
        out.append(f"default_params ({', '.join(plant.default_params)}) must give exactly the parameters "
                   f"({', '.join(plant.param_names)})")
    clash = set(states) & (set(plant.param_names) | set(plant.control_names))
    if clash:
        out.append(f"names used both as a state and as a parameter or control: {', '.join(sorted(clash))}")
    for name in ("rhs", "upright"):
        if not callable(getattr(plant, name)):
            out.append(f"{name} must be callable")
    for name in ("jacobian", "rhs_lanes"):
        if getattr(plant, name) is not None and not callable(getattr(plant, name)):
            out.append(f"{name} must be callable or None")
    return out
