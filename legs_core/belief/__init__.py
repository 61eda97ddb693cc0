"""Beliefs over the hidden target cell: exact histogram and particles, one interface."""

from .base import Belief, entropy, max_belief, uniform_prior
from .histogram import HistogramBelief
from .particles import ParticleBelief

__all__ = ["Belief", "HistogramBelief", "ParticleBelief", "entropy", "max_belief", "uniform_prior"]
