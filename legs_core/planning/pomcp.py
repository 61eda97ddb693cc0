"""POMCP (Silver and Veness, 2010): PO-UCT whose belief is the tree's particle set.

- The root's belief is a set of particles (target cells): every simulation starts from one of
  them, and every node keeps a reservoir of the states that passed through it.
- After a real LOOK and its observation, the matching child becomes the root and its particles
  become the belief. The tree keeps at most `particles_per_node` states a node, so the set is
  topped up to N by rejection sampling through the generative model from the previous belief:
  states whose simulated observation matches the real one (the paper's belief update, section
  3.2, and its particle reinvigoration). Moves observe nothing and leave the target where it is,
  so they leave the particle set as it is.
- The tree's observation of a real LOOK is the detected cell of most belief, or nothing
  (`tree_observation`); what else the LOOK saw is lost to POMCP, the approximation it makes.
  Since the tree updates the belief, its LOOK fires on every visible cell that is not the target
  with Eq. 4's q = occ p + (1 - occ) fp (false positives and look-alikes, seen or not), where
  PO-UCT's plans only with look-alikes already seen: without them one false positive would
  pull every particle onto an empty cell.
- Human input arrives as a reweighting of the particles before the search (the particle filter's
  update): the tree has no model of what a person says.
- Deprivation: when no state of the previous belief produces the real observation within
  `max_tries` draws, POMCP has lost its belief. It counts it (`deprivations`) and `update_belief`
  answers False: the agent then applies the LOOK's full likelihood (Eq. 4) to the previous
  particles, the particle filter's own update, with its reinvigoration.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief, ParticleBelief
from ..config import PlannerConfig
from ..domain import Action
from ..observation import LookalikeMap, VisionObservation
from . import _search
from .base import PlanningModel
from .pouct import TreeSearchPlanner

TRIES_PER_PARTICLE = 100


class POMCP(TreeSearchPlanner):
    keep_particles = True
    owns_belief = True  # SearchAgent: a LOOK's belief update is `update_belief`

    def __init__(self, model: PlanningModel, cfg: PlannerConfig | None = None, particles_per_node: int = 64):
        super().__init__(model, cfg, particles_per_node)
        self.deprivations = 0
        self._look: tuple[int, int] | None = None  # (previous root, tree observation) of the last LOOK

    def _fan_q(self, lookalikes: LookalikeMap | None) -> np.ndarray:
        sensor = self.model.sensor
        return sensor.elsewhere(sensor.p, sensor.occupancy(sensor.cells, lookalikes))

    def _root_pool(self, belief: Belief) -> np.ndarray:
        particles = _particles(belief)
        if np.ptp(particles.log_w) == 0.0:
            return particles.cells
        return particles.sample(particles.cells.size, self._rng)  # weighted after human input

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None:
        self._look = None
        if action == Action.LOOK and self._searched is not None:
            self._look = (self._root, self.tree_observation(observation, belief))
        super().update(action, observation, belief)

    def update_belief(self, belief: Belief) -> bool:
        """After `update` with a LOOK: the new root's particles, topped up by rejection sampling
        from the previous belief, become `belief`. False, and `belief` unchanged, when no state of
        the previous belief explains the observation (deprivation)."""
        particles = _particles(belief)
        if self._look is None or self._searched is None:
            return False
        _, obs = self._look
        model, root = self._searched
        n = self.model.config.belief.n_particles
        kept = np.empty(0, dtype=np.int64)
        if self._root >= 0:
            kept = self._tree.part[
                self._root, : min(int(self._tree.part_n[self._root]), self._tree.part.shape[1])
            ]
        fresh = _search.consistent_states(
            model, root, root.pool if root.pool.size else particles.cells, int(Action.LOOK), obs,
            n - kept.size, TRIES_PER_PARTICLE * n,
        )  # fmt: skip
        if kept.size + fresh.size == 0:
            self.deprivations += 1
            return False
        particles.replace(np.concatenate([kept, fresh]))
        return True


def _particles(belief: Belief) -> ParticleBelief:
    if not isinstance(belief, ParticleBelief):
        raise TypeError("POMCP keeps its belief as particles in its tree: use the 'particles' belief")
    return belief
