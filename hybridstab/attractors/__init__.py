"""Attractors of a survey: the trajectories' orbit summaries (:mod:`hybridstab.orbits`) grouped
into named attractors by an order-independent rule (:mod:`.group`), and the fraction of the
points that reach each (:mod:`.fractions`). Pure numpy/scipy: no kernel, no config, no files."""

from .fractions import attractor_counts, grid_attractor_fractions, sampled_attractor_fractions
from .group import ATTRACTOR_KINDS, UNRESOLVED, Attractor, Tolerances, find_attractors

__all__ = ["ATTRACTOR_KINDS", "UNRESOLVED", "Attractor", "Tolerances", "attractor_counts", "find_attractors",
           "grid_attractor_fractions", "sampled_attractor_fractions"]
