"""The simulated search as a gymnasium environment, registered as "LEGS/ObjectSearch-v0".

Each reset draws a scene of one of the paper's environments and an instruction of one of the
seven conditions; the agent acts with the six POMDP actions and observes its pose, the cells the
last LOOK detected, and the Bayes belief over the target cell that LEGS keeps for it (so that an
RL policy can condition on the fused evidence without reimplementing Eq. 1-6). Rewards are the
domain's: find_correct / find_wrong for FIND, move and look costs otherwise.

    import gymnasium as gym
    import legs_core.sim.gym_env  # registers the id
    env = gym.make("LEGS/ObjectSearch-v0", environment="medium", condition="multimodal")
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..agent import SearchAgent
from ..config import LegsConfig
from ..domain import Action, pack_pose, step_reward, unpack_pose
from ..planning import PlanningModel
from .episode import detector_cells
from .human import CONDITIONS, instruct
from .scenarios import ENVIRONMENTS, generate

ENV_ID = "LEGS/ObjectSearch-v0"


class ObjectSearchEnv(gym.Env):  # type: ignore[type-arg]
    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium declares it this way)

    def __init__(
        self,
        environment: str = "medium",
        condition: str = "multimodal",
        config: LegsConfig | None = None,
        max_steps: int | None = None,
    ) -> None:
        if environment not in ENVIRONMENTS:
            raise ValueError(f"unknown environment {environment!r}; expected one of {sorted(ENVIRONMENTS)}")
        if condition not in CONDITIONS:
            raise ValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")
        self.spec_env = ENVIRONMENTS[environment]
        self.condition = condition
        self.config = config or LegsConfig()
        self.max_steps = max_steps or self.spec_env.max_steps
        n = self.spec_env.size
        self.action_space = spaces.Discrete(len(Action))
        self.observation_space = spaces.Dict(
            {
                "pose": spaces.MultiDiscrete([n, n, 4]),
                "detections": spaces.MultiBinary((n, n)),
                "belief": spaces.Box(0.0, 1.0, (n, n), dtype=np.float32),
            }
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self.world = generate(self.spec_env, self.np_random, self.config.vision)
        self.model = PlanningModel.build(self.world.static_view(), self.config)
        self.instruction = instruct(self.world, self.condition, self.np_random, self.config)
        self.agent = SearchAgent(self.model, "histogram", planner=None)
        self.agent.observe_human(**self.instruction.likelihoods(self.model.world, self.config))
        self._sought = detector_cells(self.world, self.world.object(self.world.target or "").category)
        self.pose = pack_pose(self.world, self.world.robot)
        self.steps = 0
        return self._observe(frozenset()), {
            "utterance": self.instruction.utterance,
            "scene": self.world.to_dict(),
        }

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        act = Action(int(action))
        detections: frozenset[int] = frozenset()
        found = False
        if act.is_move:
            self.pose = int(self.model.next_pose[self.pose, act])
        elif act == Action.LOOK:
            seen = self.model.sensor.sample(self.pose, self._sought[0], self.np_random, self._sought[1])
            detections = self.agent.observe_look(
                self.pose, seen.detections, self.instruction.kappa_at(self.world, seen.detections)
            ).detections
        else:
            found = self.agent.find(self.pose) == self.world.target_cell
        self.steps += 1
        reward = step_reward(self.config.reward, act, found)
        terminated = act == Action.FIND
        truncated = not terminated and self.steps >= self.max_steps
        return self._observe(detections), float(reward), terminated, truncated, {"found": found}

    def _observe(self, detections: frozenset[int]) -> dict[str, np.ndarray]:
        pose = unpack_pose(self.world, self.pose)
        seen = np.zeros(self.world.n_cells, dtype=np.int8)
        seen[list(detections)] = 1
        return {
            "pose": np.array([pose.x, pose.y, pose.heading], dtype=np.int64),
            "detections": seen.reshape(self.world.shape),
            "belief": self.agent.belief.probabilities().astype(np.float32),
        }


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=ObjectSearchEnv)  # type: ignore[arg-type]
