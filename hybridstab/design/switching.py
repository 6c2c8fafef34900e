"""The switching normal of paper §II remark 2: barriers tangent to E_s and the control curve.

For a saddle with a two-dimensional unstable manifold (see ``spectrum.unstable_pair``) the barrier
hyperplanes ``h = n . (x - target) = level`` contain the stable eigenspace ``E_s`` (dimension
n - 2) and the tangent ``t = -A^{-1} v`` of the curve of equilibria. ``span(E_s, t)`` has dimension
n - 1, so its annihilator is a line: ``n`` is computed as the null vector of ``[Z_s, t]^T`` where
the columns of ``Z_s`` are an orthonormal basis of ``E_s`` (ordered real Schur form, robust for
complex stable eigenvalues).

With one unstable eigenvalue (beyond the paper) the barriers cross the control curve instead of
containing it: ``n`` annihilates ``E_s`` (dimension n - 1) alone, the unstable mode's left
eigenvector, so that ``h`` is the normal form's ``-X`` (``normal_form``).

Orientation convention: ``n . v > 0``, i.e. a positive control pushes ``h`` up near the control
curve (there ``h' = (n . v) (alpha - s)`` at the equilibrium ``x*(s)``); this matches the normal
form's ``X2 - X1`` (``normal_form.NormalForm``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ._arrays import control_vector, frozen, square_matrix
from .linearize import control_curve_tangent
from .spectrum import unstable_eigenvalues


@dataclass(frozen=True, eq=False)
class CovectorMatch:
    """A covector scaled to best match a reference: ``scaled = factor * unit``.

    ``factor`` minimizes ``|factor * unit - reference|`` (least squares, sign included);
    ``angle_deg`` is the angle between the two lines (0..90 degrees); ``rel_residual`` is
    ``|scaled - reference| / |reference|``.
    """

    scaled: np.ndarray
    factor: float
    angle_deg: float
    rel_residual: float


def match_covector(n, reference) -> CovectorMatch:
    """Scale ``n`` by the least-squares factor ``(n . r)/(n . n)`` onto ``reference`` ``r``; see ``CovectorMatch``."""
    a = np.asarray(n, dtype=np.float64)
    r = np.asarray(reference, dtype=np.float64)
    if a.shape != r.shape:
        raise ValueError(f"reference covector must have shape {a.shape}, got {r.shape}")
    na, nr = np.linalg.norm(a), np.linalg.norm(r)
    if na == 0 or nr == 0:
        raise ValueError("cannot match a zero covector")
    factor = float(a @ r) / float(a @ a)
    scaled = factor * a
    cosine = min(1.0, abs(float(a @ r)) / (na * nr))
    angle = float(np.degrees(np.arccos(cosine)))
    # arccos is ill-conditioned near 0; use the sine form for small angles
    sine = np.linalg.norm(r / nr - (a @ r) / (na * na * nr) * a)
    if sine < 0.5:
        angle = float(np.degrees(np.arcsin(min(1.0, sine))))
    return CovectorMatch(scaled=frozen(scaled), factor=factor, angle_deg=angle,
                         rel_residual=float(np.linalg.norm(scaled - r) / nr))


@dataclass(frozen=True, eq=False)
class SwitchingNormal:
    """Result of ``switching_normal``.

    ``normal``: the covector as requested (unit length, or matched to ``reference``);
    ``unit``: unit length, oriented ``unit . v > 0``; ``match``: the ``CovectorMatch`` against the
    reference (None without one); ``stable_basis``: orthonormal basis of E_s (columns);
    ``tangent``: the control-curve tangent ``-A^{-1} v``.
    """

    normal: np.ndarray
    unit: np.ndarray
    match: CovectorMatch | None
    stable_basis: np.ndarray
    tangent: np.ndarray

    @property
    def angle_deg(self) -> float | None:
        return None if self.match is None else self.match.angle_deg


def switching_normal(A, v, *, reference=None, rtol: float = 1e-9) -> SwitchingNormal:
    """The covector annihilating ``E_s`` and ``-A^{-1} v`` (module docstring, §II remark 2).

    Without ``reference`` the normal has unit length and ``n . v > 0``; with one it is scaled by
    the least-squares factor onto ``reference`` and the angle between them is reported. Raises
    ValueError unless ``A`` is a saddle with one or two real distinct unstable eigenvalues, or when
    the control curve lies in ``E_s`` or along an unstable eigendirection (uncontrollable pair).
    """
    M = square_matrix(A)
    n = M.shape[0]
    w = control_vector(v, n)
    lams = unstable_eigenvalues(M, rtol=rtol)
    t = control_curve_tangent(M, w)
    _, Z, sdim = scipy.linalg.schur(M, output="real", sort="lhp")
    Zs = Z[:, :sdim]
    if len(lams) == 1:                       # the annihilator of E_s alone (a line)
        normal = scipy.linalg.null_space(Zs.T)[:, 0]
    else:
        U, sv, _ = np.linalg.svd(np.column_stack([Zs, t / np.linalg.norm(t)]), full_matrices=True)
        if sv[-1] <= 1e-9 * sv[0]:
            raise ValueError("the control-curve tangent -A^{-1} v lies in the stable eigenspace: the "
                             "control does not move the equilibrium off E_s (unstable pair uncontrollable)")
        normal = U[:, -1]
    # both unstable modes must be controllable: n must not annihilate either unstable eigenvector
    for lam in lams:
        ev = scipy.linalg.null_space(M - lam * np.eye(n), rcond=1e-9)[:, 0]
        if abs(normal @ ev) <= 1e-9 * np.linalg.norm(ev):
            raise ValueError(f"the control curve is tangent to span(E_s, eigenvector of {lam:.6g}): the "
                             "control moves the equilibrium along an eigendirection (§II condition 2)")
    if len(lams) == 1 and abs(normal @ w) <= 1e-9 * np.linalg.norm(w):
        raise ValueError(f"the unstable mode with eigenvalue {lams[0]:.6g} is not controllable (l . v = 0)")
    if normal @ w < 0:
        normal = -normal
    if reference is None:
        return SwitchingNormal(normal=frozen(normal), unit=frozen(normal), match=None,
                               stable_basis=frozen(Zs), tangent=frozen(t))
    match = match_covector(normal, reference)
    return SwitchingNormal(normal=match.scaled, unit=frozen(normal), match=match,
                           stable_basis=frozen(Zs), tangent=frozen(t))
