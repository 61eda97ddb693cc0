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
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..belief import Belief, HistogramBelief, ParticleBelief, entropy, max_belief, uniform_prior
from ..config import LegsConfig
from ..domain import Action, pack_pose, step_reward
from ..observation import LookalikeMap, VisionObservation, fuse
from ..planning import PLANNERS, Planner, PlanningModel
from ..world import SceneObject, World

BELIEFS = ("histogram", "particles")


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


def make_belief(kind: str, world: World, config: LegsConfig, rng: np.random.Generator) -> Belief:
    prior = uniform_prior(~world.obstacles)
    if kind == "histogram":
        return HistogramBelief(prior)
    if kind == "particles":
        return ParticleBelief(prior, config.belief, rng)
    raise ValueError(f"unknown belief {kind!r}; expected one of {BELIEFS}")


def make_planner(name: str, model: PlanningModel) -> Planner:
    try:
        return PLANNERS[name](model)  # type: ignore[no-any-return]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; expected one of {sorted(PLANNERS)}") from None


def run_episode(
    model: PlanningModel,
    planner: Planner,
    belief: Belief,
    rng: np.random.Generator,
    instructions: Sequence[np.ndarray] = (),
    max_steps: int = 200,
    detected: Sequence[SceneObject] | None = None,
) -> EpisodeResult:
    """Run one episode on `model.world`, whose `target` must name the intended object."""
    world, cfg = model.world, model.config
    target = world.target_cell
    if target is None:
        raise ValueError(f"scene {world.name!r} has no target: a simulated episode needs one")
    assert world.target is not None
    if detected is None:
        detected = world.lookalikes(world.target)
    object_cells = np.array([world.cell_index(*o.cell) for o in detected])
    pose = pack_pose(world, world.robot)
    lookalikes = LookalikeMap(world, cfg.vision)
    for loglik in instructions:
        belief.update(Action.LOOK, loglik)
    trace = [_record("START", belief, target)]
    reward, discount, named = 0.0, 1.0, -1
    start = time.perf_counter()
    for _ in range(max_steps):
        action = planner.plan(belief, pose, lookalikes)
        observation: VisionObservation | None = None
        if action.is_move:
            pose = int(model.next_pose[pose, action])
        elif action == Action.LOOK:
            observation = model.sensor.sample(pose, object_cells, rng)
            belief.update(action, fuse(cfg.fusion, vision=model.sensor.loglik(observation, lookalikes)))
        else:
            named = model.find_target(belief.probabilities(), pose)
        reward += discount * step_reward(cfg.reward, action, named == target)
        discount *= cfg.reward.gamma
        trace.append(_record(action.name, belief, target))
        if action == Action.FIND:
            break
        planner.update(action, observation, belief)
    return EpisodeResult(named == target, len(trace) - 1, time.perf_counter() - start, reward, named, trace)


def _record(action: str, belief: Belief, target: int) -> StepRecord:
    p = belief.probabilities()
    return StepRecord(action, max_belief(p)[1], float(p.flat[target]), entropy(p))
