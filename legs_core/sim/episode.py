"""One search episode in the simulated world: the robot plans, acts, looks and finally FINDs.

Human input (gesture, language) arrives as log-likelihood maps before the first step, the way an
instruction precedes the search; vision arrives after every LOOK from the fan sensor drawn against
the true objects. The detector fires on the objects in `detected` and on no others: an instruction's
`Instruction.detectable` (the look-alikes of what the words describe best, every object without
words), or by default the target's look-alikes (same category and attributes, `World.lookalikes`),
a robot told exactly what kind of object to find. Telling the detected objects apart is what the
human's words and pointing are for, and words that describe the wrong object send the detector
after the wrong kind. The episode ends at FIND or after `max_steps` actions (a failure).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..agent import SearchAgent
from ..belief import entropy, max_belief
from ..domain import Action, pack_pose, step_reward
from ..observation import VisionObservation
from ..world import SceneObject, World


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
    human: Mapping[str, np.ndarray] | None = None,
    max_steps: int = 200,
    detected: Sequence[SceneObject] | None = None,
) -> EpisodeResult:
    """Run one episode of `agent` in the true `world`, whose `target` must name the intended object.

    `human` holds the instruction's per-modality log-likelihood maps (`gesture`, `language`)."""
    target = world.target_cell
    if target is None:
        raise ValueError(f"scene {world.name!r} has no target: a simulated episode needs one")
    assert world.target is not None
    if detected is None:
        detected = world.lookalikes(world.target)
    object_cells = np.array([world.cell_index(*o.cell) for o in detected])
    model, reward_cfg = agent.model, agent.model.config.reward
    pose = pack_pose(world, world.robot)
    agent.observe_human(**(human or {}))
    trace = [_record("START", agent, target)]
    reward, discount, named = 0.0, 1.0, -1
    start = time.perf_counter()
    for _ in range(max_steps):
        action = agent.plan(pose)
        observation: VisionObservation | None = None
        if action.is_move:
            pose = int(model.next_pose[pose, action])
        elif action == Action.LOOK:
            observation = agent.observe_look(pose, model.sensor.sample(pose, object_cells, rng).detections)
        else:
            named = agent.find(pose)
        reward += discount * step_reward(reward_cfg, action, named == target)
        discount *= reward_cfg.gamma
        trace.append(_record(action.name, agent, target))
        if action == Action.FIND:
            break
        agent.update(action, observation)
    return EpisodeResult(named == target, len(trace) - 1, time.perf_counter() - start, reward, named, trace)


def _record(action: str, agent: SearchAgent, target: int) -> StepRecord:
    p = agent.belief.probabilities()
    return StepRecord(action, max_belief(p)[1], float(p.flat[target]), entropy(p))
