"""Linearization of a plant at a point: ``A = dF/dx``, ``B = dF/du``, and the control curve.

The jacobian is the plant's analytic one when it declares ``Plant.jacobian``; otherwise a
fourth-order central difference (error O(h^4) + O(eps/h), a few 1e-12 relative on the plants here):

    f'(z) ~ [ f(z - 2h) - 8 f(z - h) + 8 f(z + h) - f(z + 2h) ] / (12 h),
    h = 2^round(log2(eps^(1/5) * max(1, |z|)))     (a power of two, so z +- h is exact)
"""

from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from ._arrays import control_vector, square_matrix

_STEP_FACTOR = np.finfo(float).eps ** 0.2  # ~7.4e-4: balances h^4 truncation against eps/h rounding


def resolve_params(plant, params) -> np.ndarray:
    """``params`` (a mapping, None for the defaults, or a ready parameter array) as the rhs expects it."""
    if params is None or isinstance(params, Mapping):
        return plant.param_array(params)
    p = np.ascontiguousarray(params, dtype=np.float64)
    if p.shape != (len(plant.param_names),):
        raise ValueError(f"parameter array for {plant.name!r} must have length {len(plant.param_names)} "
                         f"({', '.join(plant.param_names)}), got shape {p.shape}")
    return p


def fd_step(z: float) -> float:
    """The finite-difference step for a coordinate of value ``z`` (a power of two, ~eps^(1/5) relative)."""
    return float(2.0 ** np.round(np.log2(_STEP_FACTOR * max(1.0, abs(float(z))))))


def fd_jacobian(f: Callable[[np.ndarray], np.ndarray], z) -> np.ndarray:
    """Jacobian of ``f`` at ``z`` by the fourth-order central stencil of the module docstring."""
    z = np.asarray(z, dtype=np.float64)
    f0 = np.asarray(f(z), dtype=np.float64)
    J = np.empty((f0.size, z.size))
    for j in range(z.size):
        h = fd_step(z[j])
        values = []
        for k in (-2, -1, 1, 2):
            zk = z.copy()
            zk[j] += k * h
            values.append(np.asarray(f(zk), dtype=np.float64))
        J[:, j] = (values[0] - 8.0 * values[1] + 8.0 * values[2] - values[3]) / (12.0 * h)
    return J


def linearize(plant, x, u, params=None, *, method: str = "auto", t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` with ``A = dF/dx`` (n, n) and ``B = dF/du`` (n, m) of ``plant`` at ``(x, u)``.

    ``params`` is a mapping (defaults filled in), None (defaults) or a parameter array in
    ``plant.param_names`` order. ``method``: ``"auto"`` (analytic when ``plant.jacobian`` exists,
    else finite differences), ``"analytic"`` or ``"fd"``. For the single-input plants of the
    paper, the control direction ``v = dF/dalpha`` of §IV is ``B[:, 0]``.
    """
    p = resolve_params(plant, params)
    x = np.ascontiguousarray(x, dtype=np.float64)
    u = np.ascontiguousarray(np.atleast_1d(u), dtype=np.float64)
    if x.shape != (plant.n_states,):
        raise ValueError(f"x must have length {plant.n_states} ({', '.join(plant.state_names)}), got shape {x.shape}")
    if u.shape != (plant.n_controls,):
        raise ValueError(f"u must have length {plant.n_controls} ({', '.join(plant.control_names)}), got shape {u.shape}")
    if method not in ("auto", "analytic", "fd"):
        raise ValueError(f"method must be 'auto', 'analytic' or 'fd', got {method!r}")
    if method == "analytic" and plant.jacobian is None:
        raise ValueError(f"plant {plant.name!r} has no analytic jacobian; use method='fd' or 'auto'")
    if method in ("auto", "analytic") and plant.jacobian is not None:
        try:
            A, B = plant.jacobian(x, u, p)
        except (ZeroDivisionError, OverflowError, ValueError) as exc:
            why = "division by zero" if isinstance(exc, ZeroDivisionError) else f"{type(exc).__name__}: {exc}"
            raise SingularLinearization(_point(plant, x), f"their Jacobian dF/dx cannot be evaluated there ({why})") \
                from None
        A = np.array(A, dtype=np.float64).reshape(plant.n_states, plant.n_states)
        B = np.array(B, dtype=np.float64).reshape(plant.n_states, plant.n_controls)
        return _finite(plant, x, A, B)

    def rhs(xx, uu):
        out = np.empty(plant.n_states)
        plant.rhs(float(t), np.ascontiguousarray(xx), np.ascontiguousarray(uu), p, out)
        return out

    A = fd_jacobian(lambda xx: rhs(xx, u), x)
    B = fd_jacobian(lambda uu: rhs(x, uu), u)
    return _finite(plant, x, A, B)


class SingularLinearization(ValueError):
    """The plant has no linearization at the point: its Jacobian cannot be evaluated there (e.g.
    1/x or sqrt(x) at x = 0), or is not finite. ``point`` names the state, ``reason`` says why."""

    def __init__(self, point: str, reason: str):
        super().__init__(f"the equations are singular at {point}: {reason}")
        self.point, self.reason = point, reason


def _point(plant, x) -> str:
    return "(" + ", ".join(f"{name} = {v:.6g}" for name, v in zip(plant.state_names, x)) + ")"


def _finite(plant, x, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)``, or SingularLinearization naming the entries d f_i / d z_j that are not finite."""
    names = [*plant.state_names, *plant.control_names]
    bad = [f"d {plant.state_names[i]}'/d {names[j]} = {M[i, k]:g}"
           for M, offset in ((A, 0), (B, plant.n_states))
           for i, k in zip(*np.nonzero(~np.isfinite(M))) for j in [k + offset]]
    if bad:
        raise SingularLinearization(_point(plant, x), f"their Jacobian is not finite there ({', '.join(bad[:4])}"
                                                      f"{', ...' if len(bad) > 4 else ''})")
    return A, B


def control_curve_tangent(A, v) -> np.ndarray:
    """Tangent ``dx*/dalpha = -A^{-1} v`` of the curve of equilibria under constant control.

    Differentiating ``F(x*(alpha), alpha) = 0`` at the equilibrium gives ``A dx* + v dalpha = 0``
    (paper §II remark 2, "the tangent to the control curve"). Raises ValueError when ``A`` is singular.
    """
    M = square_matrix(A)
    w = control_vector(v, M.shape[0])
    if np.linalg.cond(M) > 1e12:
        raise ValueError("A is (numerically) singular: the equilibrium does not move along a curve "
                         "x*(alpha) = -A^{-1} v alpha under constant control")
    return -np.linalg.solve(M, w)
