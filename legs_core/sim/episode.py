"""One search episode in the simulated world: the robot plans, acts, looks and finally FINDs.

The task (docs/architecture.md, "The task"): the robot is told the category of the object to
find, the target's. Its detector fires on objects of that category with the fan's P_v (Eq. 4),
on objects of other categories at the confusion rate, and on empty cells with the false-positive
rate; it cannot tell objects of one category apart. The agent is built on the world's static
view (map and landmarks, no objects, no target). Human input arrives before the first step as
the instruction's log-likelihood maps over the known map; the words' kappa for an object reaches
the agent when a LOOK detects it. The episode ends at FIND or after `max_steps` actions (a failure).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..agent import SearchAgent
from ..belief import entropy, max_belief
from ..domain import Action, pack_pose, step_reward
from ..observation import VisionObservation
from ..world import World
from .human import Instruction


@dataclass
class StepRecord:
    action: str
    max_belief: float
    target_belief: float
    entropy: float


@dataclass
class EpisodeResult:
    success: bool
    steps: int
    seconds: float
    discounted_reward: float
    named_cell: int
    trace: list[StepRecord] = field(default_factory=list)


def run_episode(
    agent: SearchAgent,
    world: World,
    rng: np.random.Generator,
    instruction: Instruction | None = None,
    max_steps: int = 200,
) -> EpisodeResult:
    """Run one episode of `agent` in the true `world`, whose `target` names the intended object.

    `rng` is the sensor's own stream (the scene and the human draw from others)."""
    target = world.target_cell
    if target is None:
        raise ValueError(f"scene {world.name!r} has no target: a simulated episode needs one")
    if agent.model.world.objects:
        raise ValueError("the agent must be built on world.static_view(): it may not know the objects")
    sought, confusers = detector_cells(world, world.object(world.target or "").category)
    model, reward_cfg = agent.model, agent.model.config.reward
    pose = pack_pose(world, world.robot)
    if instruction is not None:
        agent.observe_human(**instruction.likelihoods(model.world, model.config))
    trace = [_record("START", agent, target)]
    reward, discount, named = 0.0, 1.0, -1
    start = time.perf_counter()
    for _ in range(max_steps):
        action = agent.plan(pose)
        observation: VisionObservation | None = None
        if action.is_move:
            pose = int(model.next_pose[pose, action])
        elif action == Action.LOOK:
            seen = model.sensor.sample(pose, sought, rng, confusers).detections
            kappa = instruction.kappa_at(world, seen) if instruction is not None else None
            observation = agent.observe_look(pose, seen, kappa)
        else:
            named = agent.find(pose)
        reward += discount * step_reward(reward_cfg, action, named == target)
        discount *= reward_cfg.gamma
        trace.append(_record(action.name, agent, target))
        if action == Action.FIND:
            break
        agent.update(action, observation)
    return EpisodeResult(named == target, len(trace) - 1, time.perf_counter() - start, reward, named, trace)


def detector_cells(world: World, category: str) -> tuple[np.ndarray, np.ndarray]:
    """The cells of the objects a detector for `category` fires on with P_v, and of the others,
    which it fires on at the confusion rate."""
    cells = np.array([world.cell_index(*o.cell) for o in world.objects], dtype=np.int64)
    same = np.array([o.category == category for o in world.objects], dtype=bool)
    return cells[same], cells[~same]


def _record(action: str, agent: SearchAgent, target: int) -> StepRecord:
    p = agent.belief.probabilities()
    return StepRecord(action, max_belief(p)[1], float(p.flat[target]), entropy(p))
