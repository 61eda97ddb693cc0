"""A particle filter over the target cell: N weighted particles and nothing else.

- Update (Eq. 3): each particle's log-weight grows by the fused log-likelihood at its cell.
- Resampling: systematic (Kitagawa 1996; Doucet and Johansen 2009, section 3.4) when the effective
  sample size 1 / sum w^2 falls below `ess_threshold * N`, or when the filter reinvigorates.
- Reinvigoration: Augmented MCL (Thrun, Burgard and Fox, Probabilistic Robotics, 2005, section
  8.3.5, Table 8.3). The filter keeps a short- and a long-term average of how well its particles
  explain the evidence, w_fast and w_slow, updated from w_avg = sum_i w_i L(c_i), the weighted mean
  likelihood of the observation at the particles (a quantity every particle filter has). When the
  evidence explains the particles worse than it used to (w_fast < w_slow), a fraction
  max(0, 1 - w_fast / w_slow) of them is redrawn at resampling from the current observation's
  likelihood over the free cells (sensor resetting, Lenser and Veloso 2000): a detection where no
  particle stood draws particles to it. Redrawn particles enter with the same weight as the
  resampled ones, as in Augmented MCL: the filter kept no record of the evidence before this step
  at cells where it held no particle, so it cannot weigh them better. That is reinvigoration's
  bias, and with few particles it shows (`legs bench particles`).
- Deprivation: when the evidence gives every particle likelihood zero (log -inf) the filter has
  lost the target. It says so (`deprivations` counts it, a warning is logged) and restarts from
  the observation's likelihood alone, forgetting the evidence before it; it may not find the
  target again.
"""

from __future__ import annotations

import logging

import numpy as np

from ..config import BeliefConfig
from ..domain import Action

_LOG = logging.getLogger(__name__)


class ParticleBelief:
    def __init__(self, prior: np.ndarray, cfg: BeliefConfig, rng: np.random.Generator) -> None:
        if prior.ndim != 2 or prior.sum() <= 0 or (prior < 0).any():
            raise ValueError("prior must be a non-negative (H, W) map with positive mass")
        self.shape: tuple[int, int] = (int(prior.shape[0]), int(prior.shape[1]))
        self.cfg = cfg
        self._rng = rng
        self._support = prior.ravel() > 0  # the free cells: the known map, not evidence
        self.cells = rng.choice(prior.size, size=cfg.n_particles, p=prior.ravel() / prior.sum())
        self.log_w = np.zeros(cfg.n_particles)
        self.w_slow = self.w_fast = 0.0
        self.deprivations = 0

    @property
    def weights(self) -> np.ndarray:
        w = np.exp(self.log_w - self.log_w.max())
        return w / w.sum()

    def effective_sample_size(self) -> float:
        return float(1.0 / np.sum(self.weights**2))

    def update(self, action: Action, loglik: np.ndarray) -> None:
        """Reweight by Z(o | s_o) (Eq. 3); resample and reinvigorate as the module says."""
        flat = loglik.ravel()
        at = flat[self.cells]
        log_w = self.log_w + at
        if not np.isfinite(log_w.max()):
            self._deprived(flat)
            return
        w_avg = float(np.exp(at - at.max()) @ self.weights) * float(np.exp(at.max()))
        self._track(w_avg)
        self.log_w = log_w - log_w.max()
        fresh = max(0.0, 1.0 - self.w_fast / self.w_slow) if self.w_slow > 0 else 0.0
        if fresh > 0 or self.effective_sample_size() < self.cfg.ess_threshold * self.cells.size:
            self._resample(flat, fresh)

    def replace(self, cells: np.ndarray) -> None:
        """Take `cells` as the particle set, equally weighted (POMCP's belief from its tree)."""
        if cells.size == 0:
            raise ValueError("a particle belief needs at least one particle")
        self.cells = np.asarray(cells, dtype=np.int64).copy()
        self.log_w = np.zeros(self.cells.size)

    def probabilities(self) -> np.ndarray:
        p = np.bincount(self.cells, weights=self.weights, minlength=self.shape[0] * self.shape[1])
        return p.reshape(self.shape)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.cells[rng.choice(self.cells.size, size=n, p=self.weights)]

    def _track(self, w_avg: float) -> None:
        """Table 8.3's running averages; w_slow starts at w_avg, so the first update injects nothing."""
        if self.w_slow == 0.0:
            self.w_slow = self.w_fast = w_avg
        self.w_slow += self.cfg.alpha_slow * (w_avg - self.w_slow)
        self.w_fast += self.cfg.alpha_fast * (w_avg - self.w_fast)

    def _resample(self, loglik: np.ndarray, fresh: float) -> None:
        """Systematic resampling of N - m particles and m drawn from the observation's likelihood."""
        n = self.cfg.n_particles
        n_new = min(n, round(fresh * n))
        positions = (self._rng.random() + np.arange(n - n_new)) / max(1, n - n_new)
        kept = self.cells[
            np.minimum(np.searchsorted(np.cumsum(self.weights), positions), self.cells.size - 1)
        ]
        self.cells = np.concatenate([kept, self._from_likelihood(loglik, n_new)])
        self.log_w = np.zeros(n)

    def _from_likelihood(self, loglik: np.ndarray, n: int) -> np.ndarray:
        """n cells drawn from exp(loglik) over the free cells."""
        if n == 0:
            return np.empty(0, dtype=np.int64)
        log_q = np.where(self._support, loglik, -np.inf)
        q = np.exp(log_q - log_q.max())
        return self._rng.choice(q.size, size=n, p=q / q.sum())

    def _deprived(self, loglik: np.ndarray) -> None:
        if not np.isfinite(np.where(self._support, loglik, -np.inf).max()):
            raise ValueError("observation rules out every cell; belief left unchanged")
        self.deprivations += 1
        _LOG.warning("every particle ruled out: the filter restarts from this observation alone")
        self.cells = self._from_likelihood(loglik, self.cfg.n_particles)
        self.log_w = np.zeros(self.cells.size)
        self.w_slow = self.w_fast = 0.0
