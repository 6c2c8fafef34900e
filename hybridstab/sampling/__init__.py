"""Sampled surveys: initial conditions drawn at random or quasi-random (:mod:`.design`) and the
fractions of their outcomes with confidence intervals (:mod:`.intervals`)."""

from .design import LATIN_BLOCK, QMC_METHODS, SampleDesign, planned_size, round_sizes
from .intervals import Fraction, fraction_of, replicate_t, wilson

__all__ = ["LATIN_BLOCK", "QMC_METHODS", "SampleDesign", "planned_size", "round_sizes", "Fraction", "fraction_of",
           "replicate_t", "wilson"]
