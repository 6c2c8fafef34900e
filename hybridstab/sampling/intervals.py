"""Fractions of sampled points with confidence intervals (basin stability, Menck et al. 2013).

The basin stability of an outcome is the probability that an initial condition drawn from the
sampling law ends with it; a sampled survey estimates it by the fraction of its points that do.

* **Wilson score interval** (i.i.d. points: ``uniform`` and Gaussian sampling). With x of n
  points, p̂ = x / n and z = Φ⁻¹((1 + c) / 2) for confidence c:

      center = (p̂ + z²/(2n)) / (1 + z²/n),
      half   = z / (1 + z²/n) · sqrt(p̂ (1 - p̂) / n + z² / (4 n²)).

  Unlike p̂ ± z sqrt(p̂(1 - p̂)/n) it stays inside [0, 1] and is not empty at x = 0 or x = n
  (there: [0, z²/(n + z²)] and [n/(n + z²), 1]).
* **Student t over replicates** (quasi-random designs): k independently scrambled replicates of
  equal size give fractions p_1 ... p_k, unbiased and independent; the estimate is their mean p̄
  and the interval p̄ ± t_{k-1,(1+c)/2} · s / sqrt(k) (s their sample standard deviation),
  clipped to [0, 1]. When every replicate has the same fraction (s = 0, e.g. no point at all
  with that outcome) the spread says nothing, and the Wilson interval of the pooled points is
  reported instead (method ``wilson``).

``method`` names the interval in every output: ``wilson`` or ``student_t``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _quantile(confidence: float, dof: int | None = None) -> float:
    """The two-sided quantile of ``confidence``: normal (z) or Student t with ``dof`` degrees."""
    from scipy import stats       # scipy.stats only once a fraction is computed (start-up cost)

    q = 0.5 + 0.5 * confidence
    return float(stats.norm.ppf(q) if dof is None else stats.t.ppf(q, dof))


@dataclass(frozen=True)
class Fraction:
    """An estimated fraction with its confidence interval [low, high]."""

    fraction: float
    low: float
    high: float
    method: str

    @property
    def half_width(self) -> float:
        return 0.5 * (self.high - self.low)

    def as_dict(self) -> dict:
        """The four keys of every output: fraction, low, high, method."""
        return {"fraction": self.fraction, "low": self.low, "high": self.high, "method": self.method}


def wilson(count: int, n: int, confidence: float = 0.95) -> Fraction:
    """Wilson score interval of ``count`` successes in ``n`` i.i.d. trials (module doc)."""
    if n <= 0:
        raise ValueError("a fraction needs n >= 1 points")
    z = _quantile(confidence)
    p = count / n
    z2n = z * z / n
    center = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z / (1.0 + z2n) * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    # exact ends where rounding would leave them a few ulp off (x = 0: low = 0; x = n: high = 1)
    low = 0.0 if count == 0 else min(p, center - half)
    high = 1.0 if count == n else max(p, center + half)
    return Fraction(p, max(0.0, low), min(1.0, high), "wilson")


def replicate_t(replicate_fractions, confidence: float = 0.95, *, pooled: tuple[int, int] | None = None) -> Fraction:
    """Student t interval over independent replicate fractions (module doc); ``pooled`` =
    (count, n) of all points, for the Wilson fallback when the replicates agree exactly."""
    f = np.asarray(replicate_fractions, dtype=float)
    k = f.size
    if k < 2:
        raise ValueError("a replicate interval needs at least two replicates")
    mean = float(f.mean())
    s = float(f.std(ddof=1))
    if s == 0.0 and pooled is not None:
        w = wilson(*pooled, confidence)
        return Fraction(mean, w.low, w.high, "wilson")
    half = _quantile(confidence, k - 1) * s / math.sqrt(k)
    return Fraction(mean, max(0.0, mean - half), min(1.0, mean + half), "student_t")


def fraction_of(hits: np.ndarray, replicate: np.ndarray | None, replicates: int, confidence: float) -> Fraction:
    """The fraction of True in ``hits`` (one bool per point) with its interval: Wilson when
    ``replicate`` is None (i.i.d. points), else Student t over the ``replicates`` groups."""
    hits = np.asarray(hits, dtype=bool)
    n = hits.size
    count = int(hits.sum())
    if replicate is None:
        return wilson(count, n, confidence)
    per_count = np.bincount(replicate, weights=hits, minlength=replicates)
    per_n = np.bincount(replicate, minlength=replicates)
    return replicate_t(per_count / per_n, confidence, pooled=(count, n))
