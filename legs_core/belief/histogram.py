"""The exact histogram belief over target cells, kept in log space (Eq. 3)."""

from __future__ import annotations

import numpy as np

from ..domain import Action


class HistogramBelief:
    """b(s_o) for every cell; obstacles and cells ruled out hold log 0 = -inf."""

    def __init__(self, prior: np.ndarray) -> None:
        if prior.ndim != 2 or prior.sum() <= 0 or (prior < 0).any():
            raise ValueError("prior must be a non-negative (H, W) map with positive mass")
        self.shape: tuple[int, int] = (int(prior.shape[0]), int(prior.shape[1]))
        with np.errstate(divide="ignore"):
            self._log = np.log(prior.ravel() / prior.sum())

    def update(self, action: Action, loglik: np.ndarray) -> None:
        """b'(s_o) ~ Z(o | s_o) b(s_o): the target is static whatever `action` was."""
        log = self._log + loglik.ravel()
        peak = log.max()
        if not np.isfinite(peak):
            raise ValueError("observation rules out every cell; belief left unchanged")
        log -= peak
        log -= np.log(np.exp(log).sum())
        self._log = log

    def probabilities(self) -> np.ndarray:
        return np.exp(self._log).reshape(self.shape)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        cdf = np.cumsum(np.exp(self._log))
        return np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), cdf.size - 1)
