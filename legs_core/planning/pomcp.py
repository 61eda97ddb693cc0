"""POMCP (Silver and Veness, 2010): PO-UCT whose belief lives in the tree as particles.

Root states are drawn from the particle belief's particles; every node keeps a reservoir of the
states that passed through it, and after a step the reused root's reservoir joins the pool, so the
tree's own particles carry belief across steps as in the original algorithm.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from .pouct import TreeSearchPlanner


class POMCP(TreeSearchPlanner):
    keep_particles = True

    def _root_pool(self, belief: Belief) -> np.ndarray:
        pool = belief.sample(self.model.config.belief.n_particles, self._rng)
        if self._root >= 0:
            n = int(min(self._part_n[self._root], self._part.shape[1]))
            pool = np.concatenate([pool, self._part[self._root, :n]])
        return pool.astype(np.int64)
