"""Linear feedback gains for ``x' = A x + v alpha`` with ``alpha = gamma . x`` (paper §IV).

The closed loop is ``A + v gamma^T``. Pole placement follows the paper's formula: an eigenvalue
``lambda_i`` of the closed loop, not an eigenvalue of ``A``, has eigenvector
``w_i ~ (A - lambda_i I)^{-1} v`` and

    gamma . (A - lambda_i I)^{-1} v = -1 ,       i = 1..n,                       (§IV)

a linear system for ``gamma`` (because det(lambda I - A - v gamma^T) =
det(lambda I - A) (1 + gamma^T (A - lambda I)^{-1} v)). A conjugate pair ``lambda, conj(lambda)``
contributes the two real rows Re and Im of ``(A - lambda I)^{-1} v`` with right-hand sides -1 and 0,
so ``gamma`` is real. ``scipy.signal.place_poles`` returns ``K`` with ``A - B K``: ``gamma = -K``.

Both gains (the §IV formula and LQR) are refined in extended precision and rounded once
(:mod:`.extended`), so they have the same bits on every CPU.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from . import extended
from ._arrays import control_vector, format_eigenvalues, frozen, square_matrix


def closed_loop_matrix(A, v, gamma) -> np.ndarray:
    """``A + v gamma^T``: the linearization under ``alpha = gamma . x``."""
    M = square_matrix(A)
    n = M.shape[0]
    return M + np.outer(control_vector(v, n), control_vector(gamma, n, "gamma"))


def controllability_rank(A, v) -> int:
    """Rank of ``[v, A v, ..., A^{n-1} v]`` (n means (A, v) is controllable)."""
    M = square_matrix(A)
    n = M.shape[0]
    w = control_vector(v, n)
    cols = [w]
    for _ in range(n - 1):
        cols.append(M @ cols[-1])
    C = np.column_stack(cols)
    # scale columns so the rank test is not fooled by the growth of A^k v
    norms = np.linalg.norm(C, axis=0)
    norms[norms == 0] = 1.0
    return int(np.linalg.matrix_rank(C / norms, tol=1e-10))


def _conjugate_pairs(poles: np.ndarray, tol: float) -> list[complex]:
    """Representatives of ``poles``: reals, and one member (Im > 0) of each conjugate pair."""
    remaining = list(poles)
    reps = []
    while remaining:
        z = remaining.pop(0)
        if abs(z.imag) <= tol * max(1.0, abs(z)):
            reps.append(complex(z.real, 0.0))
            continue
        partner = [k for k, w in enumerate(remaining) if abs(w - np.conj(z)) <= tol * max(1.0, abs(z))]
        if not partner:
            raise ValueError(f"complex pole {z} has no conjugate partner: complex poles must come in "
                             "conjugate pairs for the gains to be real")
        remaining.pop(partner[0])
        reps.append(complex(z.real, abs(z.imag)))
    return reps


_BRUTE_FORCE_MATCHING = 7   # up to 7! = 5040 permutations


def _pole_mismatch(achieved, wanted) -> float:
    """Largest distance between two pole sets under the best one-to-one matching (least total distance).

    The matching is found by trying every permutation for up to ``_BRUTE_FORCE_MATCHING`` poles,
    else by ``scipy.optimize.linear_sum_assignment`` (importing scipy.optimize takes ~0.3 s, which
    a survey run, placing 2 or 4 poles, should not pay).
    """
    cost = np.abs(np.asarray(achieved)[:, None] - np.asarray(wanted)[None, :])
    n = cost.shape[0]
    rows = np.arange(n)
    if n <= _BRUTE_FORCE_MATCHING:
        perms = np.array(list(itertools.permutations(range(n))), dtype=np.intp)
        cols = perms[int(np.argmin(cost[rows, perms].sum(axis=1)))]
    else:
        from scipy.optimize import linear_sum_assignment

        rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def place_poles_paper(A, v, poles, *, rtol: float = 1e-10) -> np.ndarray:
    """Gains ``gamma`` with closed-loop eigenvalues ``poles`` by the §IV formula (module docstring).

    Raises ValueError when a pole is (numerically) an eigenvalue of ``A`` (``A - lambda_i I``
    singular: the formula does not apply, although the pole may be placeable), when a complex pole
    lacks its conjugate, when poles repeat, when the linear system for ``gamma`` is singular
    because ``(A, v)`` is not controllable, or when the solve is so ill-conditioned that the closed
    loop misses the requested poles by more than 1e-4 (relative).
    """
    M = square_matrix(A)
    n = M.shape[0]
    w = control_vector(v, n)
    p = np.asarray(poles, dtype=np.complex128).ravel()
    if p.size != n:
        raise ValueError(f"need {n} poles for a {n}-state system, got {p.size}")
    if not np.all(np.isfinite(p)):
        raise ValueError("poles must be finite")
    for i in range(n):
        for j in range(i + 1, n):
            if abs(p[i] - p[j]) <= 1e-9 * max(1.0, abs(p[i])):
                raise ValueError(f"repeated pole {p[i]}: the paper's formula gives identical rows for "
                                 "repeated poles (singular system); perturb the poles slightly or use "
                                 "scipy.signal.place_poles")
    reps = _conjugate_pairs(p, 1e-12)
    eigs = np.linalg.eigvals(M)
    rows, rhs = [], []
    I = np.eye(n)
    for lam in reps:
        shifted = M - lam * I
        s = np.linalg.svd(shifted, compute_uv=False)
        if s[-1] <= rtol * max(1.0, s[0]):
            raise ValueError(f"pole {lam:.6g} is (numerically) an eigenvalue of A (eigenvalues "
                             f"{format_eigenvalues(eigs)}): A - lambda I is singular and the paper's "
                             "formula gamma.(A - lambda I)^-1 v = -1 does not apply; move the pole")
        r = extended.solve(extended.shifted(M, lam), w)
        rows.append([x.real for x in r])
        rhs.append(-1.0)
        if lam.imag != 0.0:
            rows.append([x.imag for x in r])
            rhs.append(0.0)
    system = extended.mp().matrix(rows)
    rank = controllability_rank(M, w)
    if rank < n or np.linalg.cond(extended.to_numpy(system)) > 1e13:
        reason = (f"(A, v) is not controllable (controllability rank {rank} < {n})" if rank < n
                  else "the poles are (nearly) repeated")
        raise ValueError(f"the linear system gamma.(A - lambda_i I)^-1 v = -1 is singular: {reason}")
    gamma = extended.to_numpy(extended.solve(system, np.array(rhs)), vector=True)
    # guard against an ill-conditioned solve: the closed loop must have the requested poles
    achieved = np.linalg.eigvals(M + np.outer(w, gamma))
    scale = max(1.0, float(np.abs(p).max()), float(np.linalg.norm(M, 2)))
    if _pole_mismatch(achieved, p) > 1e-4 * scale:
        raise ValueError(f"pole placement is ill-conditioned here: the computed gains give closed-loop "
                         f"eigenvalues {format_eigenvalues(achieved)} instead of {format_eigenvalues(p)}")
    return gamma


@dataclass(frozen=True, eq=False)
class LQRSolution:
    """Continuous LQR for ``x' = A x + v alpha``, cost ``int x'Qx + R alpha^2``.

    ``P`` solves the algebraic Riccati equation ``A^T P + P A - P v R^{-1} v^T P + Q = 0``;
    the optimal control is ``alpha = gamma . x`` with ``gamma = -R^{-1} v^T P``.
    """

    gamma: np.ndarray
    P: np.ndarray


def _weights(Q, R, n: int) -> tuple[np.ndarray, np.ndarray]:
    Qm = np.asarray(Q, dtype=np.float64)
    if Qm.ndim == 1:
        Qm = np.diag(Qm)
    if Qm.shape != (n, n):
        raise ValueError(f"Q must be an ({n}, {n}) matrix or a length-{n} diagonal, got shape {Qm.shape}")
    if not np.allclose(Qm, Qm.T, rtol=0, atol=1e-12 * max(1.0, np.abs(Qm).max())):
        raise ValueError("Q must be symmetric")
    if np.linalg.eigvalsh(Qm).min() < -1e-12 * max(1.0, np.abs(Qm).max()):
        raise ValueError("Q must be positive semidefinite")
    Rm = np.atleast_2d(np.asarray(R, dtype=np.float64))
    if Rm.shape != (1, 1) or not Rm[0, 0] > 0:
        raise ValueError(f"R must be a positive scalar (single input), got {R!r}")
    return Qm, Rm


def solve_lqr(A, v, Q, R) -> LQRSolution:
    """LQR gains and Riccati solution (see ``LQRSolution``): ``scipy.linalg.solve_continuous_are``,
    refined by Newton's method in extended precision (:func:`.extended.riccati`)."""
    M = square_matrix(A)
    n = M.shape[0]
    w = control_vector(v, n)
    Qm, Rm = _weights(Q, R, n)
    B = w[:, None]
    try:
        P = scipy.linalg.solve_continuous_are(M, B, Qm, Rm)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"the Riccati equation has no stabilizing solution ((A, v) not stabilizable "
                         f"or (A, Q) not detectable?): {exc}") from None
    P_exact = extended.riccati(M, B, Qm, Rm, P)
    gamma = -(extended.to_mp(B).T * P_exact) / extended.mp().mpf(float(Rm[0, 0]))
    gamma = extended.to_numpy(gamma.T, vector=True)
    return LQRSolution(gamma=frozen(gamma), P=frozen(extended.to_numpy(P_exact)))


def lqr_gains(A, v, Q, R) -> np.ndarray:
    """``gamma = -R^{-1} v^T P`` of the LQR problem (``solve_lqr`` also returns ``P``)."""
    return np.array(solve_lqr(A, v, Q, R).gamma)
