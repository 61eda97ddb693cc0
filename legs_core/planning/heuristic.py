"""The belief heuristic (paper section 4.3): go toward the most likely cell, look, find when sure.

Each step it takes the most likely cell that some reachable pose can see (ties broken by the
fewest primitives to get it into view). If that cell is in view it FINDs when its belief reaches
the threshold and LOOKs otherwise; if not, it takes the first primitive of a shortest path to a
pose that sees it.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..domain import Action
from ..observation import VisionObservation
from .base import PlanningModel, PlanStats
from .navigation import first_moves, viewing_poses


class BeliefHeuristic:
    def __init__(self, model: PlanningModel, threshold: float | None = None) -> None:
        self.model = model
        self.threshold = model.config.planner.heuristic_find_threshold if threshold is None else threshold
        self.stats = PlanStats()
        self._viewers = viewing_poses(model.sensor.start, model.sensor.cells, model.world.n_cells)

    def plan(self, belief: Belief, pose: int) -> Action:
        probs = belief.probabilities().ravel()
        in_view = self.model.find_target(probs, pose)
        if in_view >= 0 and self.should_find(probs, in_view):
            return Action.FIND
        dist, first = first_moves(self.model.next_pose, pose)
        goal, goal_pose = self._goal(probs, dist)
        if goal < 0:
            return Action.FIND if in_view >= 0 else Action.TURN_LEFT
        if goal_pose == pose:
            return Action.LOOK
        return Action(int(first[goal_pose]))

    def should_find(self, probs: np.ndarray, cell: int) -> bool:
        return bool(probs[cell] >= self.threshold)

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
        """The heuristic keeps no state between steps."""
