"""The Belief interface shared by the histogram and the particle belief.

A belief is over the hidden target cell s_o only: the robot pose is known and T leaves s_o
unchanged (section 3.1), so the Bayes update of Eq. 3, b'(s') ~ Z(o|s') sum_s T(s'|s,a) b(s),
reduces to b'(s_o) ~ Z(o|s_o) b(s_o) with log Z the fused log-likelihood of Eq. 1.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..domain import Action


class Belief(Protocol):
    shape: tuple[int, int]

    def update(self, action: Action, loglik: np.ndarray) -> None:
        """Eq. 3 with the fused log-likelihood map (H, W) of the observation that followed `action`."""

    def probabilities(self) -> np.ndarray:
        """(H, W) probability of each cell being the target cell; sums to one."""

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n target cell indices (row-major) drawn from the belief."""


def entropy(p: np.ndarray) -> float:
    """Shannon entropy in nats of a probability map."""
    nz = p[p > 0]
    return float(-(nz * np.log(nz)).sum())


def max_belief(p: np.ndarray) -> tuple[int, float]:
    """The most likely cell (row-major index) and its probability."""
    cell = int(np.argmax(p))
    return cell, float(p.flat[cell])


def uniform_prior(free: np.ndarray) -> np.ndarray:
    """Uniform over free cells, zero on obstacles."""
    prior = free.astype(float)
    return prior / prior.sum()
