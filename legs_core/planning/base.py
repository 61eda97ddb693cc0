"""The Planner interface and the planning model shared by every planner.

A planner maps a belief (and, when there is one, the map of look-alikes seen so far) and the
robot's packed pose to an action. After the action is executed,
`update` hands it the observation that followed (a VisionObservation after LOOK, else None) so
that tree planners reuse their subtree and reactive planners remember what they saw.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..belief import Belief
from ..config import LegsConfig
from ..domain import Action, transition_table
from ..observation import FanSensor, LookalikeMap, VisionObservation
from ..world import World
from . import _search


@dataclass
class PlanStats:
    """What the last `plan` call did: simulations run, deepest tree depth, root action statistics."""

    simulations: int = 0
    depth: int = 0
    seconds: float = 0.0
    nodes: int = 0
    action_values: dict[str, float] = field(default_factory=dict)
    action_visits: dict[str, int] = field(default_factory=dict)


class Planner(Protocol):
    stats: PlanStats

    def plan(self, belief: Belief, pose: int, lookalikes: LookalikeMap | None = None) -> Action: ...

    def update(self, action: Action, observation: VisionObservation | None, belief: Belief) -> None: ...


@dataclass(frozen=True, eq=False)
class PlanningModel:
    """The known parts of the POMDP as arrays: transitions, the fan table of Eq. 4, rewards."""

    world: World
    config: LegsConfig
    sensor: FanSensor
    next_pose: np.ndarray  # (n_poses, 4)
    rewards: np.ndarray  # (move, look, find_correct, find_wrong)

    @classmethod
    def build(cls, world: World, config: LegsConfig, sensor: FanSensor | None = None) -> PlanningModel:
        r = config.reward
        return cls(
            world,
            config,
            sensor or FanSensor(world, config.vision),
            transition_table(world),
            np.array([r.move, r.look, r.find_correct, r.find_wrong]),
        )

    def find_target(self, probs: np.ndarray, pose: int) -> int:
        """The cell FIND names from `pose`: the one in view with the most belief, -1 if none."""
        cells, _ = self.sensor.fan(pose)
        if cells.size == 0:
            return -1
        return int(cells[np.argmax(probs.ravel()[cells])])

    def search_model(self, fan_q: np.ndarray) -> _search.Model:
        """The compiled search's view of the model, with `fan_q` the look-alikes it expects."""
        s = self.sensor
        return _search.Model(
            self.next_pose,
            s.start,
            s.cells,
            s.p,
            fan_q,
            self.rewards,
            self.config.reward.gamma,
            self.world.width,
        )

    def best_cells_in_view(self, probs: np.ndarray) -> np.ndarray:
        """`find_target` for every pose at once."""
        return _search.best_cell_in_view(probs.ravel(), self.sensor.start, self.sensor.cells)
