"""A weighted particle belief over target cells that does not collapse.

Each particle is a cell index with a log-weight. An update reweights particles by the fused
log-likelihood at their cells (Eq. 3), resamples them (systematic) and reinvigorates a fraction m:
redrawn uniformly over free cells. Reinvigoration at every step keeps a target that all particles
left recoverable, even when the evidence against the cell they sit on lowers all their weights
alike (which an effective-sample-size trigger never notices): that collapse is the failure behind
the paper's particle results. It stays unbiased because every particle is then importance-weighted
against the mixture it was drawn from,
    w(c) ~ pi(c) / (n(c) / N + m * u(c)),
with pi the unnormalised posterior (prior times all likelihoods so far, accumulated per cell) and
n(c) the number of resampled particles kept at c.
"""

from __future__ import annotations

import numpy as np

from ..config import BeliefConfig
from ..domain import Action


class ParticleBelief:
    def __init__(self, prior: np.ndarray, cfg: BeliefConfig, rng: np.random.Generator) -> None:
        self.shape: tuple[int, int] = (int(prior.shape[0]), int(prior.shape[1]))
        self.cfg = cfg
        self._rng = rng
        flat = prior.ravel() / prior.sum()
        with np.errstate(divide="ignore"):
            self._log_posterior = np.log(flat)  # unnormalised log pi per cell, for reinvigoration
        self._free = np.flatnonzero(flat > 0)
        self.cells = rng.choice(flat.size, size=cfg.n_particles, p=flat)
        self.log_w = np.zeros(cfg.n_particles)

    @property
    def weights(self) -> np.ndarray:
        w = np.exp(self.log_w - self.log_w.max())
        return w / w.sum()

    def effective_sample_size(self) -> float:
        w = self.weights
        return float(1.0 / np.sum(w**2))

    def update(self, action: Action, loglik: np.ndarray) -> None:
        """Reweight by Z(o | s_o), then resample and reinvigorate."""
        flat = loglik.ravel()
        log_w = self.log_w + flat[self.cells]
        if not np.isfinite(log_w.max()):
            raise ValueError("observation rules out every particle; belief left unchanged")
        self.log_w = log_w - log_w.max()
        self._log_posterior = self._log_posterior + flat
        self._resample()

    def _resample(self) -> None:
        n = self.cells.size
        positions = (self._rng.random() + np.arange(n)) / n
        kept = self.cells[np.minimum(np.searchsorted(np.cumsum(self.weights), positions), n - 1)]
        m = self.cfg.reinvigorate
        n_new = round(m * n)
        fresh = self._rng.choice(self._free, size=n_new)
        self._rng.shuffle(kept)
        kept = kept[: n - n_new]
        counts = np.bincount(kept, minlength=self._log_posterior.size)
        self.cells = np.concatenate([kept, fresh])
        proposal = counts[self.cells] / n + (n_new / n) / self._free.size
        self.log_w = self._log_posterior[self.cells] - np.log(proposal)
        self.log_w -= self.log_w.max()

    def probabilities(self) -> np.ndarray:
        p = np.bincount(self.cells, weights=self.weights, minlength=self.shape[0] * self.shape[1])
        return p.reshape(self.shape)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.cells[rng.choice(self.cells.size, size=n, p=self.weights)]
