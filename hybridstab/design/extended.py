"""Design values to the last bit on every CPU: linear-algebra results refined in extended
precision and rounded once.

LAPACK and BLAS choose CPU-specific kernels (OpenBLAS picks them by processor), so a gain from
``numpy.linalg.solve`` or ``scipy.linalg.solve_continuous_are`` can differ in its last bits
between two machines, and the hybrid closed loop is sensitive enough that such a difference moves
the step at which a trajectory is captured. Every value the kernel takes from a linear-algebra
computation (the §IV gains, LQR gains, the normal-form rows behind ``normal: auto``) is therefore
refined here by mixed-precision iterative refinement (Wilkinson; Higham, *Accuracy and Stability
of Numerical Algorithms*, ch. 12):

    x_{k+1} = x_k + d_k,     M~ d_k = b - M x_k   (residual in ``PRECISION`` bits, d_k in float64),

where ``M~`` is the float64 matrix. The residual is evaluated with mpmath (pure Python: the same
digits on every machine); each step shrinks the error by about cond(M) 2^-53, and the iteration
stops once the correction is below 2^-(``PRECISION`` - 16) of the solution. The limit is the exact
solution for the float64 inputs, whatever the CPU-dependent starting point and corrections, so
rounding it to float64 gives the same bits everywhere (unless the exact value lay within
2^-176 of a rounding tie).
"""

from __future__ import annotations

import threading
from typing import Callable

import mpmath
import numpy as np
import scipy.linalg

#: working precision of the residuals, in bits
PRECISION = 192
#: refinement steps allowed before a problem is declared too ill-conditioned to refine
MAX_STEPS = 40

_contexts = threading.local()
#: the class of every mpmath context's matrices
MATRIX = mpmath.matrices.matrices._matrix


def mp() -> mpmath.ctx_mp.MPContext:
    """This thread's mpmath context at :data:`PRECISION` bits (mpmath's global context is shared
    by all threads, and changing its precision in one would change another's arithmetic; surveys
    of several configs build their problems in parallel threads)."""
    ctx = getattr(_contexts, "ctx", None)
    if ctx is None:
        ctx = _contexts.ctx = mpmath.MPContext()
        ctx.prec = PRECISION
    return ctx


def to_mp(a) -> mpmath.matrix:
    """A numpy vector or matrix (real or complex) as a matrix of :func:`mp`, entry by entry exactly."""
    arr = np.asarray(a)
    rows = arr.reshape(arr.shape[0], -1) if arr.ndim else arr.reshape(1, 1)
    kind = complex if np.iscomplexobj(arr) else float
    return mp().matrix([[kind(x) for x in row] for row in rows])


def to_numpy(m: mpmath.matrix, *, vector: bool = False) -> np.ndarray:
    """An mpmath matrix rounded to float64 (complex128 when an entry is complex), entry by entry
    to nearest. ``vector`` returns a column as a 1-D array."""
    entries = [[m[i, j] for j in range(m.cols)] for i in range(m.rows)]
    is_complex = any(hasattr(x, "imag") and x.imag != 0 for row in entries for x in row)
    out = np.array([[complex(x) if is_complex else float(x.real if hasattr(x, "real") else x) for x in row]
                    for row in entries])
    return out[:, 0] if vector else out


def _converged(step: np.ndarray, x: np.ndarray) -> bool:
    scale = float(np.max(np.abs(x))) if x.size else 0.0
    return float(np.max(np.abs(step))) <= 2.0 ** (16 - PRECISION) * scale if step.size else True


def refine(residual: Callable[[mpmath.matrix], mpmath.matrix], correct: Callable[[np.ndarray], np.ndarray],
           start: mpmath.matrix) -> mpmath.matrix:
    """Iterate ``x <- x + correct(residual(x))`` from ``start`` (in ``PRECISION`` bits) until the
    correction is below 2^-(``PRECISION`` - 16) of ``x``; ValueError if it does not get there in
    ``MAX_STEPS`` steps (a problem too ill-conditioned for a float64 correction)."""
    x = start
    for _ in range(MAX_STEPS):
        r = to_numpy(residual(x))
        if not np.all(np.isfinite(r)):
            break
        step = correct(r)
        if not np.all(np.isfinite(step)):
            break
        x = x + to_mp(step)
        if _converged(step, to_numpy(x)):
            return x
    raise ValueError("the linear algebra is too ill-conditioned to give the same bits on every CPU "
                     "(iterative refinement in extended precision did not converge)")


def shifted(M, lam: complex) -> mpmath.matrix:
    """``M - lam I`` exactly (real when ``lam`` is real)."""
    ctx = mp()
    shift = ctx.mpf(complex(lam).real) if complex(lam).imag == 0 else ctx.mpc(complex(lam))
    return to_mp(M) - shift * ctx.eye(np.asarray(M).shape[0])


def solve(M, b) -> mpmath.matrix:
    """The solution of ``M x = b`` (numpy or mpmath inputs, real or complex) to ``PRECISION`` bits."""
    Mm = M if isinstance(M, MATRIX) else to_mp(M)
    bm = b if isinstance(b, MATRIX) else to_mp(b)
    Mf = to_numpy(Mm)
    lu = scipy.linalg.lu_factor(Mf)
    x0 = scipy.linalg.lu_solve(lu, to_numpy(bm))
    if not np.all(np.isfinite(x0)):
        raise ValueError("the linear system is singular: no solution to refine")
    return refine(lambda x: bm - Mm * x, lambda r: scipy.linalg.lu_solve(lu, r), to_mp(x0))


def left_eigenpair(A, lam: float, ell) -> tuple[mpmath.mpf, mpmath.matrix]:
    """The real eigenvalue near ``lam`` of ``A`` and its left eigenvector (``l A = lam l``, scaled
    so that ``c . l = 1`` with ``c = ell / |ell|^2``) to ``PRECISION`` bits, from the float64
    estimates ``lam``, ``ell``. Newton's method on ``[(A^T - lam I) l; c . l - 1] = 0`` with the
    Jacobian frozen at the estimates. Anything built from ``l`` that does not depend on its scale
    (the normal-form rows ``-lam l / (l . v)``) is the same on every CPU."""
    A = np.asarray(A, dtype=np.float64)
    n = A.shape[0]
    ell = np.asarray(ell, dtype=np.float64)
    c = ell / float(ell @ ell)
    J = np.zeros((n + 1, n + 1))
    J[:n, :n] = A.T - lam * np.eye(n)
    J[:n, n] = -ell
    J[n, :n] = c
    lu = scipy.linalg.lu_factor(J)
    At, cm = to_mp(A.T), to_mp(c)

    def residual(z):
        l, mu = z[:n, 0], z[n, 0]
        r = At * l - mu * l
        return mp().matrix([*(-r[i] for i in range(n)), 1 - sum(cm[i] * l[i] for i in range(n))])

    z = refine(residual, lambda r: scipy.linalg.lu_solve(lu, r), to_mp(np.append(ell, lam)))
    return z[n, 0], z[:n, 0]


def riccati(A, B, Q, R, P) -> mpmath.matrix:
    """The stabilizing solution of ``A^T P + P A - P B R^-1 B^T P + Q = 0`` to ``PRECISION`` bits,
    by Newton's method from the float64 solution ``P``: each correction solves the Lyapunov
    equation ``(A - B K)^T D + D (A - B K) = -residual`` (``K = R^-1 B^T P``) in float64."""
    A, B, Q, R, P = (np.asarray(m, dtype=np.float64) for m in (A, B, Q, R, P))
    K = np.linalg.solve(R, B.T @ P)
    closed_t = (A - B @ K).T
    ctx = mp()
    Am, Bm, Qm, Rinv = to_mp(A), to_mp(B), to_mp(Q), ctx.inverse(to_mp(R))
    n = A.shape[0]

    def residual(p):
        Pm = ctx.matrix(n, n)
        for i in range(n):
            for j in range(n):
                Pm[i, j] = p[i * n + j, 0]
        G = Pm * Bm
        res = Am.T * Pm + Pm * Am - G * Rinv * G.T + Qm
        return ctx.matrix([res[i, j] for i in range(n) for j in range(n)])

    def correct(r):
        D = scipy.linalg.solve_continuous_lyapunov(closed_t, -r.reshape(n, n))
        return (0.5 * (D + D.T)).ravel()

    p = refine(residual, correct, to_mp(P.ravel()))
    out = ctx.matrix(n, n)
    for i in range(n):
        for j in range(n):
            out[i, j] = p[i * n + j, 0]
    return out
