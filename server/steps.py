"""One step of an episode with a robot: the robot acts and the agent observes what followed.

The live counterpart of a step of `legs_core.sim.episode.run_episode`: a move runs on the robot
and the planner is told; a LOOK's detections of the look-alikes of what the words describe
become a VisionObservation (Eq. 4, 1, 3); FIND names `SearchAgent.find`'s cell. Every call on
the agent goes through the agent thread; the caller holds the session's act lock.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import replace

import numpy as np

from legs_core.agent import SearchAgent
from legs_core.domain import Action, pack_pose
from legs_core.perception.settings import PerceptionSettings
from legs_core.world import World
from robot_bridge import LookResult, RobotError

from .episode import Episode, Mode
from .frame import FrameDetection, FramePlan, detection, found
from .grounding import Grounding, ground_instruction
from .recording import Event
from .robot_link import RobotLink
from .settings import SessionError
from .workers import AgentThread, in_thread


async def act(
    ep: Episode, action: Action, world: World, robot: RobotLink, agents: AgentThread
) -> tuple[list[Event], bool]:
    """Carry out `action`; the episode takes what happened at once (its step, pose, belief, look,
    FIND's answer, or why a move failed). Returns the step's events after its action's, and
    whether it went as planned (False: a move the robot did not complete)."""
    pose, events, ok = pack_pose(world, ep.pose), list[Event](), True
    if action.is_move:
        result, after = await robot.execute(action)
        # a move that did not complete: the tree assumed it, so a fresh planner (and belief)
        work = (lambda a: a.update(action)) if result.ok else (lambda a: a.reconfigure())
        _, ep.state = await agents.call(ep.agent, work)
        ep.pose, ok = after, result.ok
        if not ok:
            ep.error = f"{action.name} did not complete: {result.reason}"
    elif action == Action.LOOK:
        look = await robot.look()
        detections, cells = look_detections(world, look, ep.human.grounding)
        _, ep.state = await agents.call(
            ep.agent, lambda a: a.update(Action.LOOK, a.observe_look(pose, cells))
        )
        ep.look, ep.detections = look, detections
        events.append(look_event(detections, cells))
    else:
        cell, ep.state = await agents.call(ep.agent, lambda a: find(a, pose))
        ep.found, ep.status = found(world, cell), "done"
    ep.step, ep.action = ep.step + 1, action
    return events, ok


async def ground(
    world: World,
    text: str,
    robot: RobotLink,
    pool: Executor,
    use_embeddings: bool,
    perception: PerceptionSettings,
) -> tuple[Grounding, LookResult | None]:
    """An instruction grounded (in `pool`) on the scene's objects and the robot's latest camera
    frames, and those frames. Without frames the objects' kappa still grounds it; `mark_error`
    says why there are no marks."""
    try:
        look, problem = await robot.latest_look(), None
    except (RobotError, SessionError) as exc:
        look, problem = None, f"no camera frame: {exc}"
    grounding = await in_thread(pool, ground_instruction, world, text, look, use_embeddings, perception)
    return (grounding if problem is None else replace(grounding, mark_error=problem)), look


def observe_human(agent: SearchAgent, mode: Mode, **logliks: np.ndarray) -> None:
    """Human evidence that joins what the person said or showed (`add`) or replaces it (Eq. 1, 3)."""
    if mode == "add":
        agent.observe_human(**logliks)
    else:  # until SearchAgent.replace_human (agent-requests.md): through its public evidence
        agent.evidence.update(logliks)
        agent.reconfigure()


def find(agent: SearchAgent, pose: int) -> int:
    """FIND from packed `pose`: the cell named; the planner is told."""
    cell = agent.find(pose)
    agent.update(Action.FIND)
    return cell


def look_detections(
    world: World, look: LookResult, grounding: Grounding | None
) -> tuple[tuple[FrameDetection, ...], set[int]]:
    """A LOOK's detections and the cells of those that count for Eq. 4: the look-alikes of what the
    words describe best, any object before words (`World.detectable`, as in legs_core.sim.episode)."""
    sought = {o.id for o in world.detectable(grounding.kappa if grounding else None)}
    detections = tuple(detection(d, world, sought) for d in look.detections)
    cells = {world.cell_index(*d.cell) for d in detections if d.sought and d.cell is not None}
    return detections, cells


def action_event(ep: Episode, action: Action, solver: str) -> Event:
    pose = [ep.pose.x, ep.pose.y, ep.pose.heading]
    plan = FramePlan.of(ep.state.plan).model_dump()
    return Event("action", {"action": action.name, "pose": pose, "solver": solver, "plan": plan})


def look_event(detections: tuple[FrameDetection, ...], cells: set[int]) -> Event:
    dumped = [d.model_dump(mode="json") for d in detections]
    return Event("observation", {"modality": "vision", "detected_cells": sorted(cells), "detections": dumped})
