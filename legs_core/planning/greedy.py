"""The Greedy baseline (paper section 4.3): FIND as soon as any object is observed.

It explores like the belief heuristic, but FINDs right after a LOOK that detected anything,
naming the detected cell in view with the most belief, whatever its probability.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..domain import Action
from ..observation import VisionObservation
from .base import PlanningModel
from .heuristic import BeliefHeuristic


class Greedy(BeliefHeuristic):
    def __init__(self, model: PlanningModel) -> None:
        super().__init__(model)
        self._saw_object = False

    def should_find(self, probs: np.ndarray, cell: int) -> bool:
        return self._saw_object

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None:
        super().update(action, observation, belief)
        if action == Action.LOOK:
            self._saw_object = observation is not None and bool(observation.detections)
