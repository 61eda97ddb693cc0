"""Beliefs over the hidden target cell: exact histogram and particles, one interface."""

from __future__ import annotations

import numpy as np

from ..config import LegsConfig
from ..world import World
from .base import Belief, entropy, max_belief, uniform_prior
from .histogram import HistogramBelief
from .particles import ParticleBelief

BELIEFS = ("histogram", "particles")


def make_belief(kind: str, world: World, config: LegsConfig, rng: np.random.Generator) -> Belief:
    """A belief of `kind` (one of BELIEFS), uniform over the world's free cells."""
    prior = uniform_prior(~world.obstacles)
    if kind == "histogram":
        return HistogramBelief(prior)
    if kind == "particles":
        return ParticleBelief(prior, config.belief, rng)
    raise ValueError(f"unknown belief {kind!r}; expected one of {BELIEFS}")


__all__ = [
    "BELIEFS",
    "Belief",
    "HistogramBelief",
    "ParticleBelief",
    "entropy",
    "make_belief",
    "max_belief",
    "uniform_prior",
]
