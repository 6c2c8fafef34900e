"""Table I of paper §II: the least ``b = c/e`` of Theorem 2.1 for ``lambda = lambda1/lambda2``.

The trajectory of the control-``c`` field from the tangency point ``p_+`` passes through ``(0, e)``
when (docs/paper.md, fact 1; the OCR swaps the exponents)

    b^lambda2 / (b - 1)^lambda1 = (lambda1 - lambda2)^(lambda1 - lambda2) lambda2^lambda2 / lambda1^lambda1 .

Only the ratio matters (raise both sides to 1/lambda2); with ``lambda2 = 1``, ``lambda1 = lambda``,
in logarithms with ``s = log(b - 1)``:

    g(s) = log(1 + e^s) - lambda s  =  C(lambda) = (lambda - 1) log(lambda - 1) - lambda log(lambda).

Root and bracket: ``g' = e^s/(1 + e^s) - lambda < 0``, so the root is unique. ``C < 0`` for
``lambda > 1`` (``-C = 1 + int_{lambda-1}^{lambda} log x dx > 0``) while ``g(0) = log 2 > 0``: the root
has ``s > 0``, i.e. ``b > 2``. For ``s >= 0``, ``log(1 + e^s) <= s + log 2``, so
``g(s) <= log 2 - (lambda - 1) s``, and ``-C <= 1 + log(lambda)``; hence ``g(s_hi) <= C`` at
``s_hi = (log 2 + 1 + log(lambda)) / (lambda - 1)``. ``brentq`` on ``[0, s_hi]``.
"""

from __future__ import annotations

import math

import numpy as np

# scipy.optimize and scipy.special are imported inside the functions that use them: importing them
# takes ~0.3 s, which importing hybridstab.design (as every survey run does) should not pay.


def table1_rhs_log(lam: float) -> float:
    """``C(lambda) = (lambda - 1) log(lambda - 1) - lambda log(lambda)`` (the log of the right side)."""
    from scipy.special import xlogy

    lam = float(lam)
    return float(xlogy(lam - 1.0, lam - 1.0) - lam * math.log(lam))


def table1_residual(b: float, lam: float) -> float:
    """``log b - lambda log(b - 1) - C(lambda)``: zero at the Table I value (log form of the equation)."""
    return math.log(b) - lam * math.log(b - 1.0) - table1_rhs_log(lam)


def table1_bound(lam: float) -> float:
    """The least ``c/e > 1`` of Theorem 2.1 for eigenvalue ratio ``lam = lambda1/lambda2 > 1`` (module docstring)."""
    from scipy.optimize import brentq

    lam = float(lam)
    if not (lam > 1.0 and math.isfinite(lam)):
        raise ValueError(f"Table I needs lambda = lambda1/lambda2 > 1 (finite), got {lam!r}")
    C = table1_rhs_log(lam)

    def g(s: float) -> float:
        return float(np.logaddexp(0.0, s)) - lam * s - C

    s_hi = (math.log(2.0) + 1.0 + math.log(lam)) / (lam - 1.0)
    s = brentq(g, 0.0, s_hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=500)
    return 1.0 + math.exp(s)
