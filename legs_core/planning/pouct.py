"""PO-UCT (Silver and Veness, 2010): UCB1 tree search from states sampled at the root belief,
random rollouts, discounting, and the subtree reused across steps. Compiled in `_search`.
"""

from __future__ import annotations

import time

import numpy as np

from ..belief import Belief
from ..config import PlannerConfig
from ..domain import Action
from ..observation import LookalikeMap, VisionObservation, object_probability
from . import _search
from .base import PlanningModel, PlanStats
from .heuristic import BeliefHeuristic

_BATCH = 256  # simulations between clock checks under a time budget


class TreeSearchPlanner:
    """Shared machinery of PO-UCT and POMCP: the node arrays, budgets, statistics, tree reuse."""

    keep_particles = False

    def __init__(self, model: PlanningModel, cfg: PlannerConfig | None = None, particles_per_node: int = 32):
        self.model = model
        self.cfg = cfg or model.config.planner
        self.stats = PlanStats()
        self._rng = np.random.default_rng(self.cfg.seed)
        v = self.cfg.max_nodes
        self._meta = np.zeros(2, dtype=np.int64)
        self._node_n = np.zeros(v, dtype=np.int64)
        self._q_n = np.zeros((v, len(Action)), dtype=np.int64)
        self._q_v = np.zeros((v, len(Action)))
        self._q_child = np.full((v, len(Action)), -1, dtype=np.int64)
        self._edge_obs = np.zeros(v, dtype=np.int64)
        self._edge_node = np.zeros(v, dtype=np.int64)
        self._edge_next = np.zeros(v, dtype=np.int64)
        k = particles_per_node if self.keep_particles else 1
        self._part = np.zeros((v if self.keep_particles else 1, k), dtype=np.int64)
        self._part_n = np.zeros(v, dtype=np.int64)
        self._root = -1
        self._guide = BeliefHeuristic(model)
        self._checking = False  # a FIND waits while the robot takes a good look at a candidate
        self._confirming = -1  # a FIND waits while the robot goes to look again at this cell
        sensor_reach = int(model.config.vision.max_range // model.world.cell_size)
        self._leaf_reach = sensor_reach if self.cfg.leaf_value else -1

    def reset(self) -> None:
        """Forget the tree (a new episode, or the belief was replaced)."""
        self._meta[:] = 0
        self._root = -1
        self._checking, self._confirming = False, -1

    def _root_pool(self, belief: Belief) -> np.ndarray:
        return np.empty(0, dtype=np.int64)

    def plan(self, belief: Belief, pose: int, lookalikes: LookalikeMap | None = None) -> Action:
        if self._root < 0 or self._meta[0] > 0.9 * self.cfg.max_nodes:
            self.reset()
            self._root = self._new_node()
        probs = belief.probabilities().ravel()
        cdf = np.cumsum(probs)
        pool = self._root_pool(belief)
        find_cell = self.model.best_cells_in_view(probs)
        fan_q = self.model.sensor.known_lookalike_q(lookalikes)
        _search.seed(int(self._rng.integers(2**31)))
        start = time.perf_counter()
        sims, deepest = 0, 0
        budget = self.cfg.time_budget_s
        while True:
            n = _BATCH if budget > 0 else self.cfg.num_sims
            deepest = max(deepest, self._run(n, pose, probs, cdf, pool, find_cell, fan_q))
            sims += n
            if budget <= 0 or time.perf_counter() - start >= budget:
                break
        self._record(sims, deepest, time.perf_counter() - start)
        return self._best_action(belief, pose, lookalikes)

    def _run(
        self,
        n: int,
        pose: int,
        probs: np.ndarray,
        cdf: np.ndarray,
        pool: np.ndarray,
        find_cell: np.ndarray,
        fan_q: np.ndarray,
    ) -> int:
        m, cfg = self.model, self.cfg
        return int(
            _search.search(
                n,
                self._root,
                pose,
                cdf,
                probs,
                pool,
                find_cell,
                cfg.find_min_belief,
                m.next_pose,
                m.sensor.start,
                m.sensor.cells,
                m.sensor.p,
                fan_q,
                m.rewards,
                m.config.reward.gamma,
                cfg.exploration,
                cfg.max_depth,
                m.world.width,
                cfg.rollout_explore,
                self._leaf_reach,
                self._meta,
                self._node_n,
                self._q_n,
                self._q_v,
                self._q_child,
                self._edge_obs,
                self._edge_node,
                self._edge_next,
                self._part,
                self._part_n,
                self.keep_particles,
            )
        )

    def _new_node(self) -> int:
        return int(
            _search.new_node(self._meta, self._node_n, self._q_n, self._q_v, self._q_child, self._part_n)
        )

    def _best_action(self, belief: Belief, pose: int, lookalikes: LookalikeMap | None) -> Action:
        """The action of highest value, with five rules from the belief heuristic.

        - Ties: within the tie margin the heuristic's action wins. Under a flat belief every
          direction looks alike to the search, and following its noise step after step is a
          random walk; the heuristic commits to a goal instead.
        - No plan: when the best value is negative the search sees only costs ahead (no FIND
          worth the risk within its horizon) and the heuristic's sweep toward the likeliest
          cells not yet looked at takes over, unless it would FIND.
        - Exhausted: once the cells that have not had a good look hold less than
          `exhausted_mass`, the robot names its best guess (`BeliefHeuristic.commit`). With
          rewards of +-100 a FIND at the belief that look-alikes leave (1/3 for three) is worth
          less than searching on until the step limit, so the search would never name one;
          the person asked for the object, and more looking cannot tell look-alikes apart.
        - Check: FIND waits while a cell that has not had a good look holds `candidate_belief`;
          the robot goes and looks at it first (`_check_before_find`). A look-alike seen from
          close by outweighs a target that was only glimpsed at the edge of the fan, and naming
          it then is the commonest wrong FIND among look-alikes.
        - Confirm: whichever way a FIND comes, it waits until the cell it names holds an object
          with probability `confirm_object` (`object_probability`); until then the robot walks
          to the nearest pose that gives the cell a good look and looks again (`_confirm`).
          One or two false positives on an empty cell score like a sighting, and were the
          commonest wrong FIND without look-alikes; a real object's next LOOK sees it again.
        """
        probs = belief.probabilities().ravel()
        confirm = self._confirm(probs, pose, lookalikes, self._confirming)
        if confirm is not None:
            return confirm
        action = self._search_or_guide(belief, probs, pose, lookalikes)
        if action == Action.FIND:
            confirm = self._confirm(probs, pose, lookalikes, self.model.find_target(probs, pose))
        return action if confirm is None else confirm

    def _search_or_guide(
        self, belief: Belief, probs: np.ndarray, pose: int, lookalikes: LookalikeMap | None
    ) -> Action:
        if self._guide.exhausted(probs, self.cfg.exhausted_mass):
            return self._guide.commit(probs, pose)
        visits = self._q_n[self._root]
        values = np.where(visits > 0, self._q_v[self._root], -np.inf)
        best = Action(int(np.argmax(values)))
        guided = self._guide.plan(belief, pose, lookalikes)
        if values[best] < 0 and guided != Action.FIND:
            return guided
        check = self._check_before_find(best, probs, pose)
        if check is not None:
            return check
        if self.cfg.tie_margin > 0 and values[guided] >= values[best] - self.cfg.tie_margin:
            return guided
        return best

    def _confirm(
        self, probs: np.ndarray, pose: int, lookalikes: LookalikeMap | None, cell: int
    ) -> Action | None:
        """The step toward another good look at `cell` (the one FIND would name), kept up until
        that LOOK, while the cell holds an object less surely than `confirm_object`; None once it
        does, or when no pose can look again."""
        self._confirming = -1
        if cell < 0:
            return None
        occ = float(self.model.sensor.occupancy(cell, lookalikes))
        if object_probability(float(probs[cell]), occ) >= self.cfg.confirm_object:
            return None
        step = self._guide.look_at(cell, pose)
        if step is not None and step != Action.LOOK:
            self._confirming = cell
        return step

    def _check_before_find(self, best: Action, probs: np.ndarray, pose: int) -> Action | None:
        """The step toward a good look at a candidate the search would FIND past, kept up until
        that look is taken (the search would turn back toward its FIND at every step)."""
        if best != Action.FIND and not self._checking:
            return None
        check = self._guide.check_candidate(probs, pose, self.cfg.candidate_belief)
        self._checking = check is not None
        return check

    def _record(self, sims: int, deepest: int, seconds: float) -> None:
        r = self._root
        self.stats = PlanStats(
            simulations=sims,
            depth=deepest,
            seconds=seconds,
            nodes=int(self._meta[0]),
            action_values={a.name: float(self._q_v[r, a]) for a in Action if self._q_n[r, a] > 0},
            action_visits={a.name: int(self._q_n[r, a]) for a in Action},
        )

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None:
        """Move the root to the child of (action, observation), or drop the tree if there is none."""
        self._guide.update(action, observation, belief)
        if self._root < 0 or action == Action.FIND:
            self._root = -1
            return
        obs = self.tree_observation(observation, belief)
        self._root = int(
            _search.child_of(
                self._root, int(action), obs, self._q_child, self._edge_obs, self._edge_node, self._edge_next
            )
        )

    @staticmethod
    def tree_observation(observation: VisionObservation | None, belief: Belief) -> int:
        """The tree's view of a real observation: the detected cell with most belief, or -1."""
        if observation is None or not observation.detections:
            return -1
        probs = belief.probabilities().ravel()
        return max(observation.detections, key=lambda c: probs[c])


class POUCT(TreeSearchPlanner):
    """PO-UCT: root states drawn from the belief's probability map (histogram or particles)."""
