"""The saddle structure the barrier strategy needs (paper §II, remark 2).

The barrier strategy of §II applies to an equilibrium whose linearization ``A`` is hyperbolic and
has exactly two unstable eigenvalues, real and distinct, ``lambda1 > lambda2 > 0``; the remaining
``n - 2`` eigenvalues span the stable eigenspace ``E_s``. Beyond the paper, the same construction
with one real unstable eigenvalue (``unstable_eigenvalues``; e.g. a single pendulum or a
cart-pole) gives a one-dimensional normal form (``normal_form.NormalForm``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._arrays import format_eigenvalues, square_matrix


@dataclass(frozen=True)
class UnstablePair:
    """The two real unstable eigenvalues ``lambda1 > lambda2 > 0`` of a saddle; ``ratio = lambda1/lambda2``."""

    lambda1: float
    lambda2: float

    @property
    def ratio(self) -> float:
        return self.lambda1 / self.lambda2


def sorted_eigenvalues(A) -> np.ndarray:
    """Eigenvalues of ``A`` sorted by decreasing real part, then decreasing imaginary part."""
    eigs = np.linalg.eigvals(square_matrix(A))
    order = np.lexsort((-eigs.imag, -eigs.real))
    return eigs[order]


def unstable_eigenvalues(A, *, rtol: float = 1e-9) -> tuple[float, ...]:
    """The unstable eigenvalues of ``A`` when there are one or two, real and distinct, in
    decreasing order (ValueError naming the eigenvalues otherwise: an eigenvalue on the imaginary
    axis, no or more than two unstable eigenvalues, a complex or a repeated pair)."""
    M = square_matrix(A)
    eigs = sorted_eigenvalues(M)
    tol = rtol * max(1.0, float(np.linalg.norm(M, 2)))
    shown = format_eigenvalues(eigs)
    if np.any(np.abs(eigs.real) <= tol):
        raise ValueError(f"A has an eigenvalue on the imaginary axis (eigenvalues {shown}); "
                         "the stable/unstable splitting of §II needs a hyperbolic equilibrium")
    unstable = eigs[eigs.real > 0]
    if unstable.size not in (1, 2):
        raise ValueError(f"the barrier strategy needs a one- or two-dimensional unstable manifold; "
                         f"A has {unstable.size} unstable eigenvalue(s) (eigenvalues {shown})")
    if np.any(np.abs(unstable.imag) > tol):
        raise ValueError(f"the unstable eigenvalues must be real for the normal form (1) of §II; "
                         f"got a complex pair (eigenvalues {shown})")
    lams = sorted((float(x) for x in unstable.real), reverse=True)
    if len(lams) == 2 and lams[0] - lams[1] <= tol:
        raise ValueError(f"the unstable eigenvalues must be distinct (normal form (1) of §II needs "
                         f"lambda1 > lambda2); got {lams[0]:.6g} and {lams[1]:.6g}")
    return tuple(lams)


def unstable_pair(A, *, rtol: float = 1e-9) -> UnstablePair:
    """Check the saddle structure of ``A`` and return its unstable pair ``lambda1 > lambda2 > 0``.

    Raises ValueError, naming the eigenvalues, when ``A`` has an eigenvalue on the imaginary axis
    (|Re| <= rtol * max(1, ||A||)), when the unstable manifold is not two-dimensional, or when the
    two unstable eigenvalues are complex or (numerically) equal.
    """
    M = square_matrix(A)
    eigs = sorted_eigenvalues(M)
    scale = max(1.0, float(np.linalg.norm(M, 2)))
    tol = rtol * scale
    shown = format_eigenvalues(eigs)
    if np.any(np.abs(eigs.real) <= tol):
        raise ValueError(f"A has an eigenvalue on the imaginary axis (eigenvalues {shown}); "
                         "the stable/unstable splitting of §II needs a hyperbolic equilibrium")
    unstable = eigs[eigs.real > 0]
    if unstable.size != 2:
        raise ValueError(f"the barrier strategy needs exactly a two-dimensional unstable manifold; "
                         f"A has {unstable.size} unstable eigenvalue(s) (eigenvalues {shown})")
    if np.any(np.abs(unstable.imag) > tol):
        raise ValueError(f"the unstable eigenvalues must be real for the normal form (1) of §II; "
                         f"got a complex pair (eigenvalues {shown})")
    lam1, lam2 = sorted(unstable.real, reverse=True)
    if lam1 - lam2 <= tol:
        raise ValueError(f"the unstable eigenvalues must be distinct (normal form (1) of §II needs "
                         f"lambda1 > lambda2); got {lam1:.6g} and {lam2:.6g}")
    return UnstablePair(float(lam1), float(lam2))
