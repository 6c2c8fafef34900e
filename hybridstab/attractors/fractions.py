"""The share of a survey's points that reaches each attractor.

Categories: every attractor by name, in their order, then ``unresolved`` (label -1). A grid
survey's fractions are plain counts over the grid (method ``grid``, the interval the fraction
itself); a sampled survey's estimate the basin stability of each attractor with its confidence
interval, as :func:`hybridstab.result.category_fractions` does for the outcomes: Wilson for
i.i.d. points, Student t over the replicates of a quasi-random design
(:mod:`hybridstab.sampling.intervals`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..sampling.intervals import Fraction, fraction_of
from .group import UNRESOLVED, Attractor

__all__ = ["UNRESOLVED_NAME", "attractor_counts", "grid_attractor_fractions", "sampled_attractor_fractions"]

#: the category of the points whose attractor is not known
UNRESOLVED_NAME = "unresolved"


def _categories(attractors: Sequence[Attractor]) -> list[tuple[str, int]]:
    return [*((a.name, i) for i, a in enumerate(attractors)), (UNRESOLVED_NAME, UNRESOLVED)]


def attractor_counts(labels: np.ndarray, attractors: Sequence[Attractor]) -> dict[str, int]:
    """The number of points with each label, by attractor name, then ``unresolved``."""
    labels = np.asarray(labels).ravel()
    counts = np.bincount(labels.astype(np.int64) + 1, minlength=len(attractors) + 1)
    return {name: int(counts[code + 1]) for name, code in _categories(attractors)}


def grid_attractor_fractions(labels: np.ndarray, attractors: Sequence[Attractor]) -> dict[str, Fraction]:
    """The fraction of a grid's points with each label (method ``grid``: exact, no interval)."""
    n = np.asarray(labels).size
    return {name: Fraction(count / n, count / n, count / n, "grid")
            for name, count in attractor_counts(labels, attractors).items()}


def sampled_attractor_fractions(labels: np.ndarray, attractors: Sequence[Attractor], design,
                                confidence: float) -> dict[str, Fraction]:
    """The fraction of a sample's points with each label, with its interval at ``confidence``:
    ``design`` is the survey's :class:`hybridstab.sampling.design.SampleDesign` (its replicates,
    when it has them, give Student t intervals)."""
    labels = np.asarray(labels).ravel()
    rep = design.replicate(0, labels.size) if design.replicated else None
    return {name: fraction_of(labels == code, rep, design.replicates, confidence)
            for name, code in _categories(attractors)}
