"""Small array helpers shared by the design modules (validation, read-only copies)."""

from __future__ import annotations

import numpy as np


def frozen(a) -> np.ndarray:
    """A read-only float64 copy of ``a`` (so frozen dataclasses really are immutable)."""
    out = np.array(a, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def square_matrix(A, name: str = "A") -> np.ndarray:
    """``A`` as a finite float64 (n, n) array, or ValueError."""
    M = np.asarray(A, dtype=np.float64)
    if M.ndim != 2 or M.shape[0] != M.shape[1] or M.shape[0] == 0:
        raise ValueError(f"{name} must be a square (n, n) matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} has non-finite entries")
    return M


def control_vector(v, n: int, name: str = "v") -> np.ndarray:
    """``v`` as a finite float64 vector of length ``n`` (an (n, 1) column is accepted), or ValueError."""
    w = np.asarray(v, dtype=np.float64)
    if w.ndim == 2 and w.shape[1] == 1:
        w = w[:, 0]
    if w.shape != (n,):
        raise ValueError(f"{name} must be a vector of length {n} (single-input control direction), got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name} has non-finite entries")
    return w


def format_eigenvalues(eigs) -> str:
    """Eigenvalues as a short human-readable list for error messages."""
    parts = []
    for z in eigs:
        z = complex(z)
        parts.append(f"{z.real:.6g}" if abs(z.imag) < 1e-12 else f"{z.real:.6g}{z.imag:+.6g}j")
    return "[" + ", ".join(parts) + "]"
