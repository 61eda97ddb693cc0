"""One step of an episode with a robot: the robot acts and the agent observes what followed.

The live counterpart of a step of `legs_core.sim.episode.run_episode`: a move runs on the robot
and the planner is told; a LOOK's detections of the objects of the task's category (what the
words describe) become a VisionObservation (Eq. 4, 1, 3); FIND names `SearchAgent.find`'s cell. What the robot
did with a primitive (`robot_bridge.Outcome`) decides whether it is a step: the step count counts
what the robot did. Also the evidence of human input, and grounding an instruction. Every call
on the agent goes through the agent thread; the caller holds the session's act lock.
"""

from __future__ import annotations

from collections.abc import Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, replace

import numpy as np

from legs_core.agent import SearchAgent
from legs_core.config import LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.observation import language_loglik
from legs_core.perception.grounding import kappa_by_cell
from legs_core.perception.settings import PerceptionSettings
from legs_core.world import Pose, World
from robot_bridge import LookResult, Outcome, PrimitiveResult, RobotError

from .episode import Episode, HumanInput
from .frame import FrameDetection, FrameOutcome, FramePlan, detection, found
from .grounding import InstructionGrounding, gesture_layer, ground_instruction
from .recording import Event
from .robot_link import RobotLink
from .settings import SessionError
from .workers import AgentThread, in_thread

RECENTRE = "RECENTRE"  # the robot drives back to the nearest cell centre (after an interrupted move)


@dataclass(frozen=True)
class StepResult:
    """What a primitive came to: its events (the step's, or a note of the attempt when nothing
    happened), whether the loop must stop (the robot did not do what was asked), and, when the
    robot refused it (nothing happened, no step), why."""

    events: list[Event]
    halt: bool = False
    refused: str | None = None


async def act(ep: Episode, action: Action, world: World, robot: RobotLink, agents: AgentThread) -> StepResult:
    """Carry out `action`; the episode takes what happened at once (step, pose, belief, look,
    FIND's answer, the robot's outcome, or why it failed). A step is counted when the robot did
    something: a move done or one that moved the body, a LOOK, a FIND."""
    pose, attempt = pack_pose(world, ep.pose), action_event(ep, action.name)
    if action.is_move:
        return await _move(ep, action, robot, agents, attempt)
    if action == Action.LOOK:
        look = await robot.look()
        detections, cells = look_detections(world, look, ep.human.grounding)
        seen = {
            world.cell_index(*d.cell): d.object_id for d in detections if d.sought and d.cell and d.object_id
        }
        kappa = words_at(ep.human.grounding, seen)  # the words reach the belief at detection (Eq. 5)
        _, ep.state = await agents.call(
            ep.agent, lambda a: a.update(action, a.observe_look(pose, cells, kappa))
        )
        ep.look, ep.detections = look, detections
        ep.seen.update(seen)
        events = [attempt, look_event(detections, cells)]
    else:
        cell, ep.state = await agents.call(ep.agent, lambda a: find(a, pose))
        ep.found, ep.status, events = found(world, cell), "done", [attempt]
    ep.step, ep.action, ep.outcome = ep.step + 1, action.name, None
    return StepResult(events)


async def recentre(ep: Episode, robot: RobotLink) -> StepResult:
    """Back to the nearest cell centre and grid heading, a step of its own (the agent's pose is
    that cell's already: the robot's grid pose is its nearest centre)."""
    attempt = action_event(ep, RECENTRE)
    result, after = await robot.recenter()
    return _outcome(ep, RECENTRE, result, after, attempt)


async def _move(
    ep: Episode, action: Action, robot: RobotLink, agents: AgentThread, attempt: Event
) -> StepResult:
    result, after = await robot.execute(action)
    if result.outcome is not Outcome.REFUSED:
        # done or map-blocked: the model's transition; else the tree assumed a move that did not happen
        work = (lambda a: a.update(action)) if result.ok else (lambda a: a.forget_plan())
        _, ep.state = await agents.call(ep.agent, work)
    return _outcome(ep, action.name, result, after, attempt)


def _outcome(ep: Episode, name: str, result: PrimitiveResult, after: Pose, attempt: Event) -> StepResult:
    """The episode after a robot primitive: a step if the robot did something, else a note."""
    ep.outcome, ep.pose = FrameOutcome.of(name, result), after
    if not result.ok:
        ep.error = f"{name} {result.outcome.value}: {result.reason}"
    if result.outcome is Outcome.DONE or result.moved:
        ep.step, ep.action = ep.step + 1, name
        events = [attempt]
    else:  # nothing moved: not a step
        events = [Event("control", {"control": result.outcome.value, **ep.outcome.model_dump()})]
    refused = ep.error if result.outcome is Outcome.REFUSED else None
    return StepResult(events, halt=not result.ok, refused=refused)


async def ground(
    world: World,
    text: str,
    robot: RobotLink,
    pool: Executor,
    use_embeddings: bool,
    perception: PerceptionSettings,
) -> tuple[InstructionGrounding, LookResult | None]:
    """An instruction grounded (in `pool`) on the scene's objects and the robot's latest camera
    frames, and those frames. Without frames the objects' kappa still grounds it; `mark_error`
    says why there are no marks."""
    try:
        look, problem = await robot.latest_look(), None
    except (RobotError, SessionError) as exc:
        look, problem = None, f"no camera frame: {exc}"
    grounding = await in_thread(pool, ground_instruction, world, text, look, use_embeddings, perception)
    return (grounding if problem is None else replace(grounding, mark_error=problem)), look


def hear(
    agent: SearchAgent,
    known: World,
    grounding: InstructionGrounding,
    seen: Mapping[int, str],
    cfg: LegsConfig,
) -> None:
    """The words in effect into the agent, replacing the words before them: their marks now
    (`seen_language`), and their kappa for the objects detected so far (`seen`: cell -> object id)."""
    agent.replace_human(words_at(grounding, seen), language=seen_language(known, grounding, cfg))


def human_layers(known: World, human: HumanInput, cfg: LegsConfig) -> dict[str, np.ndarray]:
    """The log-likelihood maps of what the person gave, from what the robot knows before it looks
    (`known`: the map without objects): the cone at the floor and furniture tops (Eq. 6) and the
    words' Set-of-Marks marks on its own camera frames (`seen_language`)."""
    layers = {} if human.cone is None else {"gesture": gesture_layer(known, human.cone)}
    if human.grounding is not None:
        layers["language"] = seen_language(known, human.grounding, cfg)
    return layers


def seen_language(known: World, grounding: InstructionGrounding, cfg: LegsConfig) -> np.ndarray:
    """(H, W) log P_l of Eq. 5 at instruction time at the cells under the Set-of-Marks marks of the
    robot's camera frames (seen, so evidence now), relative to the `background_kappa` that Eq. 5's
    kappa map gives a cell no mark covers; zero elsewhere. The scene objects' kappa reaches the
    belief when a LOOK detects them (`act`)."""
    lang = cfg.language
    cells, scores = np.array([m.cell for m in grounding.marks]), np.array([m.kappa for m in grounding.marks])
    kappa = np.full(known.n_cells, lang.background_kappa)
    for cell, k in kappa_by_cell(cells, scores).items():
        kappa[cell] = k
    background = language_loglik(np.array(lang.background_kappa), lang)
    return (language_loglik(kappa, lang) - background).reshape(known.shape)


def words_at(grounding: InstructionGrounding | None, seen: Mapping[int, str]) -> dict[int, float] | None:
    """The words' kappa for the objects detected at cells `seen` (cell -> object id); None without words."""
    if grounding is None:
        return None
    return {cell: grounding.kappa[oid] for cell, oid in seen.items() if oid in grounding.kappa}


def find(agent: SearchAgent, pose: int) -> int:
    """FIND from packed `pose`: the cell named; the planner is told."""
    cell = agent.find(pose)
    agent.update(Action.FIND)
    return cell


def look_detections(
    world: World, look: LookResult, grounding: InstructionGrounding | None
) -> tuple[tuple[FrameDetection, ...], set[int]]:
    """A LOOK's detections and the cells of those that count for Eq. 4: the objects of the task's
    category (`task_category`), any object before words."""
    category = task_category(world, grounding)
    detections = tuple(detection(d, world, category) for d in look.detections)
    cells = {world.cell_index(*d.cell) for d in detections if d.sought and d.cell is not None}
    return detections, cells


def task_category(world: World, grounding: InstructionGrounding | None) -> str | None:
    """The category of object the robot is told to find (docs/architecture.md, "The task"): that of
    the objects the words describe best, when they share one; None (any object) otherwise."""
    if grounding is None or not grounding.kappa:
        return None
    best = max(grounding.kappa.values())
    kinds = {world.object(oid).category for oid, k in grounding.kappa.items() if k == best}
    return kinds.pop() if len(kinds) == 1 else None


def action_event(ep: Episode, name: str) -> Event:
    """The action as recorded: from where, and what the planner's last search said."""
    pose = [ep.pose.x, ep.pose.y, ep.pose.heading]
    return Event("action", {"action": name, "pose": pose, "plan": FramePlan.of(ep.state.plan).model_dump()})


def look_event(detections: tuple[FrameDetection, ...], cells: set[int]) -> Event:
    dumped = [d.model_dump(mode="json") for d in detections]
    return Event("observation", {"modality": "vision", "detected_cells": sorted(cells), "detections": dumped})
