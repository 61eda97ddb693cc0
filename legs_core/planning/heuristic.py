"""The belief heuristic (paper section 4.3): go toward the most likely cell, look, find when sure.

Each step it takes the most likely cell it has not yet had a good look at (ties broken by the
fewest primitives to get it into view; "a good look" means the cell was in the fan with
P_v >= 0.5, or the best P_v any pose gives it, during a LOOK; a cell that no pose sees counts as
looked). If the best cell in view reaches the find threshold it FINDs; if the goal
is in view it LOOKs; otherwise it takes the first primitive of a shortest path to a pose that sees
the goal. Once every cell has had its look, looking again cannot tell a look-alike from the target,
so it goes to the most likely cell and FINDs it.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..domain import Action
from ..observation import LookalikeMap, VisionObservation
from .base import PlanningModel, PlanStats
from .navigation import first_moves, viewing_poses

GOOD_LOOK = 0.5


class BeliefHeuristic:
    def __init__(self, model: PlanningModel, threshold: float | None = None) -> None:
        self.model = model
        self.threshold = model.config.planner.heuristic_find_threshold if threshold is None else threshold
        self.stats = PlanStats()
        sensor = model.sensor
        best_p = np.zeros(model.world.n_cells)
        np.maximum.at(best_p, sensor.cells, sensor.p)
        self._good_look = np.minimum(GOOD_LOOK, best_p)  # as good a look as any pose gives the cell
        self._viewers = viewing_poses(sensor.start, sensor.cells, sensor.p, self._good_look)
        self._looked = best_p == 0.0

    def plan(self, belief: Belief, pose: int, lookalikes: LookalikeMap | None = None) -> Action:
        probs = belief.probabilities().ravel()
        in_view = self.model.find_target(probs, pose)
        if in_view >= 0 and self.should_find(probs, in_view):
            return Action.FIND
        dist, first = first_moves(self.model.next_pose, pose)
        unlooked = np.where(self._looked, 0.0, probs)
        goal, goal_pose = self._goal(unlooked if unlooked.max() > 0 else probs, dist)
        if goal < 0:
            return Action.FIND if in_view >= 0 else Action.TURN_LEFT
        if goal_pose == pose:
            return Action.FIND if self._looked[goal] else Action.LOOK
        return Action(int(first[goal_pose]))

    def check_candidate(self, probs: np.ndarray, pose: int, min_belief: float) -> Action | None:
        """The next step toward a good look at the likeliest cell, after the likeliest of all, that
        has not had one and holds at least `min_belief` of the flat belief `probs`; None when no
        such cell can be viewed from a reachable pose."""
        top = int(np.argmax(probs))
        probs = np.where(self._looked, 0.0, probs)
        probs[top] = 0.0
        candidates = np.flatnonzero(probs >= min_belief)
        if candidates.size == 0:
            return None
        for cell in candidates[np.argsort(-probs[candidates], kind="stable")]:
            step = self.look_at(int(cell), pose)
            if step is not None:
                return step
        return None

    def look_at(self, cell: int, pose: int) -> Action | None:
        """LOOK if `pose` is the nearest pose that gives `cell` a good look, else the first step
        toward it; None when no reachable pose does."""
        dist, first = first_moves(self.model.next_pose, pose)
        viewer = self._nearest_viewer(cell, dist)
        if viewer < 0:
            return None
        return Action.LOOK if viewer == pose else Action(int(first[viewer]))

    def should_find(self, probs: np.ndarray, cell: int) -> bool:
        return bool(probs[cell] >= self.threshold)

    def exhausted(self, probs: np.ndarray, mass: float) -> bool:
        """Whether the cells that have not had a good look hold less than `mass` of the belief:
        looking more can then only re-check objects already seen, which cannot tell a look-alike
        from the target."""
        return bool(probs[~self._looked].sum() < mass)

    def commit(self, probs: np.ndarray, pose: int) -> Action:
        """Go to the likeliest cell of the flat belief `probs` and FIND it: the best guess, once
        looking has nothing left to settle."""
        in_view = self.model.find_target(probs, pose)
        if in_view >= 0 and probs[in_view] >= probs.max() * (1 - 1e-9):
            return Action.FIND
        dist, first = first_moves(self.model.next_pose, pose)
        goal, goal_pose = self._goal(probs, dist)
        if goal < 0 or goal_pose == pose:
            return Action.FIND
        return Action(int(first[goal_pose]))

    def _goal(self, probs: np.ndarray, dist: np.ndarray) -> tuple[int, int]:
        """The most likely viewable cell and the nearest pose that views it."""
        best = (-1.0, 0, -1, -1)  # (belief, -distance, cell, pose)
        for cell in np.flatnonzero(probs >= probs.max() * (1 - 1e-9) - 1e-12):
            candidate = self._nearest_viewer(int(cell), dist)
            if candidate >= 0:
                key = (probs[cell], -dist[candidate], int(cell), candidate)
                best = max(best, key)
        if best[2] < 0:  # no most-likely cell is viewable: fall back to any viewable cell
            for cell in np.argsort(-probs):
                candidate = self._nearest_viewer(int(cell), dist)
                if candidate >= 0:
                    return int(cell), candidate
            return -1, -1
        return best[2], best[3]

    def _nearest_viewer(self, cell: int, dist: np.ndarray) -> int:
        viewers = self._viewers[cell]
        reach = dist[viewers]
        ok = reach >= 0
        if not ok.any():
            return -1
        return int(viewers[ok][np.argmin(reach[ok])])

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None:
        """Remember which cells have had a good look."""
        if action == Action.LOOK and observation is not None:
            cells, p = self.model.sensor.fan(observation.pose)
            self._looked[cells[p >= self._good_look[cells]]] = True
