"""Normal-form coordinates of the unstable pair (paper §II, eq. (1)) and barrier pairs in them.

Let ``l_i`` be left eigenvectors of ``A`` for the unstable eigenvalues ``lambda1 > lambda2 > 0``
(``l_i A = lambda_i l_i``; they annihilate E_s). For ``xi = x - target`` under constant control
``alpha``, ``xi' = A xi + v alpha`` gives ``(l_i . xi)' = lambda_i (l_i . xi) + (l_i . v) alpha``.
With the rows

    r_i = -lambda_i l_i / (l_i . v),      X_i = r_i . xi ,

the equilibrium ``x*(alpha) = -A^{-1} v alpha`` sits at ``(X1, X2) = (alpha, alpha)`` and

    X_i' = lambda_i (X_i - alpha)                                               (eq. (1), c = alpha)

so the control of the normal form is the plant's control itself. A switching covector ``n`` that
annihilates E_s and the control-curve tangent is ``n = k (r_2 - r_1)``: ``h = n . xi = k (X2 - X1)``
(docs/paper.md, fact 5: ``k = 1/6`` for the pendulum). A barrier at level ``l`` on ``h`` is the line
``X2 - X1 = l / k`` of the normal form, so a symmetric pair ``h = +-l`` with controls ``-+alpha``
is the §II pair with ``e = |l / k|`` and ``c = |alpha|``.

One unstable eigenvalue (beyond the paper). With a single real unstable ``lambda1`` the normal
form is one-dimensional, ``X' = lambda1 (X - alpha)`` with ``X = r_1 . xi``, and the switching
function is ``h = -X`` (oriented like ``X2 - X1``: a positive control raises h near the control
line). A symmetric pair ``h = +-e`` with controls ``-+c`` keeps ``|X| <= e`` for good exactly when
``c > e``: at ``h = e`` the control ``-c`` gives ``h' = lambda1 (e - c) < 0`` and symmetrically
below, and every state with ``|X| < c`` reaches the strip, so the bound on c/e is 1 (there is
no ratio lambda and no Table I). The strip's relay cycle switches every ~2e / (lambda1 c) time
units; for c >> e the stable coordinates see a control of mean ~0 and settle near the target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from . import extended
from ._arrays import control_vector, frozen, square_matrix
from .spectrum import unstable_eigenvalues


@dataclass(frozen=True, eq=False)
class NormalForm:
    """The linear map ``xi -> (X1, X2)`` (``matrix``, shape (2, n)) and ``lambda1 > lambda2 > 0``;
    or, for one unstable eigenvalue, ``xi -> X`` (shape (1, n)) and ``lambda2 = None``.

    ``ratio`` is ``lambda = lambda1 / lambda2``, the argument of Table I (None in one dimension).
    """

    matrix: np.ndarray
    lambda1: float
    lambda2: float | None

    @property
    def dim(self) -> int:
        return int(self.matrix.shape[0])

    @property
    def ratio(self) -> float | None:
        return None if self.lambda2 is None else self.lambda1 / self.lambda2

    def coordinates(self, xi) -> np.ndarray:
        """``(X1, X2)`` of the displacement(s) ``xi = x - target`` (last axis = state)."""
        return np.asarray(xi, dtype=np.float64) @ self.matrix.T

    @property
    def switching_covector(self) -> np.ndarray:
        """``r_2 - r_1``: the covector of ``X2 - X1`` (the normal form's ``h``); ``-r_1`` (h = -X)
        in one dimension."""
        if self.dim == 1:
            return -self.matrix[0]
        return self.matrix[1] - self.matrix[0]

    def switching_scale(self, normal) -> tuple[float, float]:
        """``(k, rel_residual)`` with ``normal ~ k (r_2 - r_1)`` by least squares.

        ``rel_residual = |normal - k (r_2 - r_1)| / |normal|`` measures how far ``normal`` is from
        annihilating E_s and the control-curve tangent (0 for an exact switching normal; ~1e-10 for
        a configured normal rounded to 10 digits).
        """
        n = np.asarray(normal, dtype=np.float64)
        d = self.switching_covector
        if n.shape != d.shape:
            raise ValueError(f"normal must have length {d.size}, got shape {n.shape}")
        if not np.linalg.norm(n) > 0:
            raise ValueError("normal must be nonzero")
        k = float(n @ d) / float(d @ d)
        return k, float(np.linalg.norm(n - k * d) / np.linalg.norm(n))


def _left_eigenvector(A: np.ndarray, lam: float) -> np.ndarray:
    """A unit left eigenvector ``l`` (``l A = lam l``) from the null space of ``(A - lam I)^T``."""
    ns = scipy.linalg.null_space((A - lam * np.eye(A.shape[0])).T, rcond=1e-9)
    if ns.shape[1] != 1:
        raise ValueError(f"eigenvalue {lam:.6g} does not have a one-dimensional eigenspace")
    return ns[:, 0]


def normal_form(A, v, *, rtol: float = 1e-9) -> NormalForm:
    """Normal-form map of the unstable pair (or the one unstable mode) of ``(A, v)`` (module docstring).

    The eigenvalues and the rows ``r_i`` are refined in extended precision and rounded once
    (:func:`.extended.left_eigenpair`; ``r_i`` does not depend on the scale of ``l_i``), so they
    have the same bits on every CPU. Raises ValueError when ``A`` is not a saddle with one or two real distinct unstable
    eigenvalues, or when an unstable mode is uncontrollable (``l_i . v = 0``: the control moves the
    equilibrium along an eigendirection, §II condition 2).
    """
    M = square_matrix(A)
    w = control_vector(v, M.shape[0])
    lams = unstable_eigenvalues(M, rtol=rtol)
    rows, exact_lams = [], []
    for lam in lams:
        ell = _left_eigenvector(M, lam)
        lv = float(ell @ w)
        if abs(lv) <= 1e-9 * np.linalg.norm(w):
            raise ValueError(f"the unstable mode with eigenvalue {lam:.6g} is not controllable (l . v = 0): "
                             "no normal form (1) exists")
        mu, l_exact = extended.left_eigenpair(M, lam, ell)
        lv_exact = extended.mp().fsum(l_exact[i] * float(w[i]) for i in range(len(w)))
        rows.append(extended.to_numpy(-mu * l_exact / lv_exact, vector=True))
        exact_lams.append(float(mu))
    return NormalForm(matrix=frozen(np.array(rows)), lambda1=exact_lams[0],
                      lambda2=exact_lams[1] if len(exact_lams) == 2 else None)


@dataclass(frozen=True)
class BarrierPairNF:
    """A barrier pair in normal-form units (§II): half-width ``e``, control ``c``, ``c_over_e``.

    ``levels``/``controls`` are the given pair in h units, ``k`` the factor of ``h = k (X2 - X1)``;
    ``upper``/``lower`` are the barriers' positions ``X2 - X1 = level / k``; ``center`` is their
    midpoint (0 for a symmetric pair). ``oriented`` is True when the control at the upper barrier is
    negative and at the lower positive (each barrier pushes back into the strip; a positive control
    raises ``X2 - X1`` near the control line). ``symmetric``: ``center ~ 0`` and controls opposite.
    """

    levels: tuple[float, float]
    controls: tuple[float, float]
    k: float
    upper: float
    lower: float
    e: float
    c: float
    center: float
    oriented: bool
    symmetric: bool

    @property
    def c_over_e(self) -> float:
        return self.c / self.e


def barrier_pair_normal_form(nf: NormalForm, normal, levels, controls, *, rtol: float = 1e-9) -> BarrierPairNF:
    """Express the pair (``levels = (l_a, l_b)`` on ``h = normal . xi``, with ``controls = (a_a, a_b)``) as ``(e, c)``.

    ``e = (upper - lower) / 2`` and ``c = (|a_a| + |a_b|) / 2`` (for a symmetric pair
    ``h = +-l``, ``alpha = -+a``: ``e = |l / k|``, ``c = |a|``). See ``BarrierPairNF``.
    """
    la, lb = (float(x) for x in levels)
    ca, cb = (float(x) for x in controls)
    if la == lb:
        raise ValueError(f"a barrier pair needs two different levels, got {la} twice")
    k, _ = nf.switching_scale(normal)
    if k == 0:
        raise ValueError("normal is orthogonal to the normal form's X2 - X1: it is not a switching normal")
    pos = ((la / k, ca), (lb / k, cb))
    (lower, c_lower), (upper, c_upper) = sorted(pos)
    e = 0.5 * (upper - lower)
    c = 0.5 * (abs(ca) + abs(cb))
    center = 0.5 * (upper + lower)
    symmetric = abs(center) <= rtol * e and abs(ca + cb) <= rtol * max(c, 1.0)
    return BarrierPairNF(levels=(la, lb), controls=(ca, cb), k=k, upper=upper, lower=lower, e=e, c=c,
                         center=center, oriented=(c_upper < 0 < c_lower), symmetric=bool(symmetric))
