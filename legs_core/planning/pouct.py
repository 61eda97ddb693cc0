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
    owns_belief = False  # POMCP's tree, not the agent, updates the belief after a LOOK

    def __init__(self, model: PlanningModel, cfg: PlannerConfig | None = None, particles_per_node: int = 32):
        self.model = model
        self.cfg = cfg or model.config.planner
        self.stats = PlanStats()
        self._rng = np.random.default_rng(self.cfg.seed)
        v = self.cfg.max_nodes
        k = particles_per_node if self.keep_particles else 1
        self._tree = _search.Tree(
            meta=np.zeros(2, dtype=np.int64),
            node_n=np.zeros(v, dtype=np.int64),
            q_n=np.zeros((v, len(Action)), dtype=np.int64),
            q_v=np.zeros((v, len(Action))),
            q_child=np.full((v, len(Action)), -1, dtype=np.int64),
            edge_obs=np.zeros(v, dtype=np.int64),
            edge_node=np.zeros(v, dtype=np.int64),
            edge_next=np.zeros(v, dtype=np.int64),
            part=np.zeros((v if self.keep_particles else 1, k), dtype=np.int64),
            part_n=np.zeros(v, dtype=np.int64),
        )
        self._root = -1
        self._searched: tuple[_search.Model, _search.Root] | None = None  # the last plan's model and root
        self._guide = BeliefHeuristic(model)
        self._checking = False  # a FIND waits while the robot takes a good look at a candidate
        self._confirming = -1  # a FIND waits while the robot goes to look again at this cell
        sensor_reach = int(model.config.vision.max_range // model.world.cell_size)
        self._params = _search.Params(
            c=float(self.cfg.exploration),
            max_depth=int(self.cfg.max_depth),
            explore=float(self.cfg.rollout_explore),
            reach=sensor_reach if self.cfg.leaf_value else -1,
            find_min=float(self.cfg.find_min_belief),
            keep_particles=self.keep_particles,
        )

    def reset(self) -> None:
        """Forget the tree (a new episode, or the belief was replaced)."""
        self._tree.meta[:] = 0
        self._root = -1
        self._checking, self._confirming = False, -1

    def _root_pool(self, belief: Belief) -> np.ndarray:
        return np.empty(0, dtype=np.int64)

    def plan(self, belief: Belief, pose: int, lookalikes: LookalikeMap | None = None) -> Action:
        if self._root < 0 or self._tree.meta[0] > 0.9 * self.cfg.max_nodes:
            self.reset()
            self._root = self._new_node()
        probs = belief.probabilities().ravel()
        root = _search.Root(
            pose, np.cumsum(probs), probs, self._root_pool(belief), self.model.best_cells_in_view(probs)
        )
        model = self.model.search_model(self._fan_q(lookalikes))
        self._searched = (model, root)
        _search.seed(int(self._rng.integers(2**31)))
        start = time.perf_counter()
        sims, deepest = 0, 0
        budget = self.cfg.time_budget_s
        while True:
            n = _BATCH if budget > 0 else self.cfg.num_sims
            deepest = max(deepest, int(_search.search(model, root, self._params, self._tree, self._root, n)))
            sims += n
            if budget <= 0 or time.perf_counter() - start >= budget:
                break
        self._record(sims, deepest, time.perf_counter() - start)
        return self._best_action(belief, pose, lookalikes)

    def _fan_q(self, lookalikes: LookalikeMap | None) -> np.ndarray:
        """What a simulated LOOK detects besides the target: look-alikes already seen."""
        return self.model.sensor.known_lookalike_q(lookalikes)

    def _new_node(self) -> int:
        return int(_search.new_node(self._tree))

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
        visits = self._tree.q_n[self._root]
        values = np.where(visits > 0, self._tree.q_v[self._root], -np.inf)
        best = Action(int(np.argmax(values)))
        guided = self._guide.plan(belief, pose, lookalikes)
        if self.cfg.negative_to_heuristic and values[best] < 0 and guided != Action.FIND:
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
        r, t = self._root, self._tree
        self.stats = PlanStats(
            simulations=sims,
            depth=deepest,
            seconds=seconds,
            nodes=int(t.meta[0]),
            action_values={a.name: float(t.q_v[r, a]) for a in Action if t.q_n[r, a] > 0},
            action_visits={a.name: int(t.q_n[r, a]) for a in Action},
        )

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None:
        """Move the root to the child of (action, observation), or drop the tree if there is none."""
        self._guide.update(action, observation, belief)
        if self._root < 0 or action == Action.FIND:
            self._root = -1
            return
        obs = self.tree_observation(observation, belief)
        self._root = int(_search.child_of(self._tree, self._root, int(action), obs))

    @staticmethod
    def tree_observation(observation: VisionObservation | None, belief: Belief) -> int:
        """The tree's view of a real observation: the detected cell with most belief, or -1."""
        if observation is None or not observation.detections:
            return -1
        probs = belief.probabilities().ravel()
        return max(observation.detections, key=lambda c: probs[c])


class POUCT(TreeSearchPlanner):
    """PO-UCT: root states drawn from the belief's probability map (histogram or particles)."""
