"""A session: one robot, its world, belief, planner and the loop that drives them (DESIGN.md step 2).

The loop does what `legs_core.sim.episode.run_episode` does, one step at a time and with a Robot:
plan -> act -> on LOOK the robot's detections of the kind of object the instruction asks for (its
look-alikes) become a VisionObservation, scored against the look-alike map, fused (Eq. 1) into the
belief (Eq. 3) -> FIND names `model.find_target`. Planning runs on the session's planner thread and
robot calls on worker threads, so the event loop (REST, websockets, STOP) never waits on them.

Human input (language, gesture) is kept as per-modality evidence, the sum of each modality's
log-likelihood maps. The belief is their fusion with the current weights: changing a weight
rebuilds the belief from the evidence, so the effect of a weight shows at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import copy
import logging
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from legs_core.belief import BELIEFS, Belief, entropy, make_belief, max_belief
from legs_core.config import LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.observation import GestureCone, LookalikeMap, VisionObservation, fuse
from legs_core.perception.settings import PerceptionSettings
from legs_core.planning import PLANNERS, Planner, PlanningModel, PlanStats, make_planner
from legs_core.world import Pose, World
from robot_bridge import BridgeState, LookResult, Robot, RobotError

from .grounding import Grounding, gesture_layer, ground_instruction, language_layer
from .recording import Recorder
from .stream import Frame, likelihood_layer, quantise

_LOG = logging.getLogger(__name__)
MODALITIES = ("vision", "gesture", "language")
LAYERS = ("belief", *MODALITIES)
RobotFactory = Callable[[World], Robot]
FrameListener = Callable[[Frame], None]


class SessionError(Exception):
    """A request the session cannot honour now (the message says why); the API answers 409."""


@dataclass
class LoopSettings:
    """What the operator changes live, besides the engine's config."""

    solver: str = "pouct"
    belief: str = "histogram"
    step_interval_s: float = 0.5  # at least this long between loop steps, so people can follow
    continuous: bool = False  # after FIND search again from the start, same input (kiosks, benchmarks)
    pause_after_find_s: float = 2.0  # continuous mode: how long a result stays up before the next episode
    reveal_target: bool = False  # show the true target (simulation only) to everyone
    layer: str = "belief"  # which map the 3D view shows: the fused belief or one modality
    use_embeddings: bool = True  # ground language with the embedding model when it is installed


@dataclass
class Episode:
    """Everything that a reset forgets."""

    recording: int
    pose: Pose
    lookalikes: LookalikeMap  # where look-alikes of the target have been seen (the vision model's)
    step: int = 0
    status: str = "paused"  # running | paused | done
    action: str | None = None
    evidence: dict[str, np.ndarray] = field(default_factory=dict)
    cone: GestureCone | None = None
    instruction: str | None = None
    grounding: Grounding | None = None
    look: LookResult | None = None
    detections: list[dict[str, Any]] = field(default_factory=list)
    found: dict[str, Any] | None = None
    history: list[tuple[int, float, float, float | None]] = field(default_factory=list)
    error: str | None = None


class Session:
    """One robot and its search; all public methods run on the event loop thread."""

    def __init__(
        self,
        world: World,
        config: LegsConfig,
        robot_factory: RobotFactory,
        robot_kind: str,
        recorder: Recorder,
        perception_pool: Executor,
        settings: LoopSettings | None = None,
        seed: int = 0,
        perception: PerceptionSettings | None = None,
    ) -> None:
        self.world = world
        self.config = config
        self.settings = settings or LoopSettings()
        self.perception = perception or PerceptionSettings.from_env()
        self.robot_kind = robot_kind
        self.recorder = recorder
        self._robot_factory = robot_factory
        self._perception_pool = perception_pool
        self._plan_pool = ThreadPoolExecutor(1, thread_name_prefix="legs-planner")
        self._record_pool = ThreadPoolExecutor(1, thread_name_prefix="legs-recorder")
        self._rng = np.random.default_rng(seed)
        self._act_lock = asyncio.Lock()
        self._running = asyncio.Event()
        self._listeners: list[FrameListener] = []
        self._task: asyncio.Task[None] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.model = PlanningModel.build(world, config)
        self.robot: Robot | None = None
        self.belief: Belief = make_belief(self.settings.belief, world, config, self._rng)
        self.planner: Planner = make_planner(self.settings.solver, self.model)
        self.plan_stats = PlanStats()
        self.episode = Episode(recording=0, pose=world.robot, lookalikes=LookalikeMap(world, config.vision))
        self.step_seconds: deque[float] = deque(maxlen=500)  # work time of recent loop steps (no pacing)
        self.loop_steps = 0  # steps the loop has taken since the server started

    # --- lifecycle -------------------------------------------------------------------------
    async def open(self) -> None:
        """Connect the robot, start a recording and the background loop."""
        self._loop = asyncio.get_running_loop()
        await self._new_episode(self.world, new_robot=True)
        self._task = asyncio.create_task(self._run(), name="legs-session-loop")

    async def close(self) -> None:
        self._running.clear()
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        if self.robot is not None:
            await asyncio.to_thread(self.robot.close)
        self._plan_pool.shutdown(wait=True)
        self._record_pool.shutdown(wait=True)

    def add_listener(self, listener: FrameListener) -> None:
        """Call `listener(frame)` on the event loop for every published frame."""
        self._listeners.append(listener)

    # --- control ---------------------------------------------------------------------------
    async def start(self) -> None:
        """Run the loop; resumes a robot paused by STOP (the operator asked for motion)."""
        if self.episode.status == "done":
            raise SessionError("the episode has ended with FIND: reset to start a new one")
        robot = self._robot()
        if robot.state is BridgeState.PAUSED:
            try:
                await asyncio.to_thread(robot.resume)
            except RobotError as exc:
                raise SessionError(str(exc)) from None
        self.episode.status, self.episode.error = "running", None
        self._running.set()
        await self._control("start")

    async def pause(self) -> None:
        self._halt()
        await self._control("pause")

    async def stop(self) -> None:
        """STOP: halt the loop and the robot at once, ahead of anything queued."""
        self._halt()
        await asyncio.to_thread(self._robot().stop)
        await self._control("stop")

    async def step(self) -> None:
        """One plan-act step while the loop is paused."""
        if self.episode.status == "running":
            raise SessionError("the loop is running: pause it to step")
        await self._plan_and_act(from_loop=False)

    async def reset(self, world: World | None = None) -> None:
        """A new episode (and a new recording): fresh belief, planner and, for a sim, robot."""
        self._halt()
        async with self._act_lock:
            await self._new_episode(
                world or self.world, new_robot=world is not None or self.robot_kind == "sim"
            )

    async def command(self, action: Action) -> None:
        """One operator-chosen primitive, handled like a planned one (the planner follows along)."""
        if self.episode.status == "running":
            raise SessionError("the loop is running: pause it before driving the robot by hand")
        if self.episode.status == "done":
            raise SessionError("the episode has ended with FIND: reset to start a new one")
        async with self._act_lock:
            await self._act(action, self.planner)

    async def posture(self, name: str) -> None:
        """stand or sit."""
        robot = self._robot()
        await asyncio.to_thread(robot.stand if name == "stand" else robot.sit)
        await self._control(name)

    def heartbeat(self) -> None:
        if self.robot is not None:
            self.robot.heartbeat()

    async def configure(self, changes: dict[str, Any]) -> None:
        """Live changes: solver, belief, fusion weights, planner budget, loop settings, view."""
        engine: dict[str, Any] = {k: changes.pop(k) for k in ("fusion", "planner") if k in changes}
        settings = replace(self.settings, **changes)
        _check_choice("solver", settings.solver, sorted(PLANNERS))
        _check_choice("belief", settings.belief, BELIEFS)
        _check_choice("layer", settings.layer, LAYERS)
        rebuild = (
            bool(engine) or settings.solver != self.settings.solver or settings.belief != self.settings.belief
        )
        self.settings = settings
        if engine:
            self.config = self.config.replace(**engine)
            self.model = PlanningModel.build(self.world, self.config, sensor=self.model.sensor)
        if rebuild:
            await self._rebuild()
        await self._control("configure", {**changes, **engine})

    # --- human input ----------------------------------------------------------------------
    async def instruct(self, text: str) -> Grounding:
        """A typed or transcribed instruction: kappa per scene object and per Set-of-Marks mark of
        the robot's latest camera frames -> kappa per cell -> Eq. 5 -> the belief."""
        try:
            look, problem = await self._latest_look(), None
        except (RobotError, SessionError) as exc:  # no frames: the objects' kappa still grounds it
            look, problem = None, f"no camera frame: {exc}"
        loop = asyncio.get_running_loop()
        grounding = await loop.run_in_executor(
            self._perception_pool,
            ground_instruction,
            self.world,
            text,
            look,
            self.settings.use_embeddings,
            self.perception,
        )
        if problem is not None:
            grounding = replace(grounding, mark_error=problem)
        self.episode.instruction, self.episode.grounding = text, grounding
        await self._human_input(
            "language",
            language_layer(self.world, grounding, self.config),
            {"text": text, **grounding.to_json()},
        )
        return grounding

    async def point(self, cone: GestureCone, source: str) -> None:
        """A pointing gesture as a cone in the map frame -> Eq. 6 -> the belief."""
        self.episode.cone = cone
        await self._human_input(
            "gesture", gesture_layer(self.world, cone), {"source": source, **cone_json(cone)}
        )

    def record_input(self, payload: dict[str, Any]) -> None:
        """An input that changes nothing by itself (e.g. a transcript), kept in the recording."""
        self._record("input", payload)

    async def latest_camera_pose(self) -> np.ndarray:
        """The map_T_camera of the robot's camera now (looking if it has not looked yet)."""
        look = await self._latest_look()
        if not look.frames:
            raise SessionError("the robot has no camera frame to place the gesture image in the map")
        return look.frames[0].map_T_camera

    # --- frames ----------------------------------------------------------------------------
    def frame(self) -> Frame:
        """The session as the viewers see it now."""
        ep, world = self.episode, self.world
        p = self.belief.probabilities()
        belief, peak = quantise(p)
        cell, best = max_belief(p)
        layers = {name: quantise(likelihood_layer(ll))[0] for name, ll in ep.evidence.items()}  # type: ignore[arg-type]
        pose = pack_pose(world, ep.pose)
        data: dict[str, Any] = {
            "type": "frame",
            "recording": ep.recording,
            "step": ep.step,
            "status": ep.status,
            "shape": list(world.shape),
            "pose": [ep.pose.x, ep.pose.y, ep.pose.heading],
            "action": ep.action,
            "belief": belief,
            "belief_peak": peak,
            "layers": layers,
            "layer": self.settings.layer,
            "cone": None if ep.cone is None else cone_json(ep.cone),
            "fan": self.model.sensor.fan(pose)[0].tolist(),
            "detections": ep.detections,
            "entropy": entropy(p),
            "max_belief": best,
            "max_cell": cell,
            "found": ep.found,
            "instruction": ep.instruction,
            "grounder": ep.grounding.grounder if ep.grounding else None,
            "marks": ep.grounding.marks_json() if ep.grounding else None,
            "solver": self.settings.solver,
            "plan": _plan_json(self.plan_stats),
            "error": ep.error,
        }
        if self.settings.reveal_target and world.target is not None:
            data["target"] = world.target
            data["target_belief"] = float(p.flat[world.target_cell or 0])
        return Frame(data)

    def state(self) -> dict[str, Any]:
        """Session state for GET /api/session."""
        robot = self.robot
        health = robot.health() if robot is not None else None
        return {
            "scene": _scene_json(self.world, self.settings.reveal_target),
            "config": self.config.to_dict(),
            "settings": self.settings.__dict__.copy(),
            "robot": {
                "kind": self.robot_kind,
                "state": health.state.value if health else "disconnected",
                "battery": health.battery if health else None,
                "last_error": health.last_error if health else None,
            },
            "frame": self.frame().data,
            "history": self.history(),
            "solvers": sorted(PLANNERS),
            "beliefs": list(BELIEFS),
            "layers": list(LAYERS),
        }

    def history(self) -> list[list[float | None]]:
        """[step, entropy, max belief, target belief] per step; the target's only when revealed."""
        reveal = self.settings.reveal_target
        return [[step, h, m, t if reveal else None] for step, h, m, t in self.episode.history]

    # --- internals -------------------------------------------------------------------------
    def _robot(self) -> Robot:
        if self.robot is None:
            raise SessionError("the robot is not connected")
        return self.robot

    async def _latest_look(self) -> LookResult:
        """The episode's latest look, or, before its first, the robot's camera frames now (kept as
        the latest look, for the viewers; not a LOOK observation: the belief does not change)."""
        look = self.episode.look
        if look is None or not look.frames:
            look = await asyncio.to_thread(self._robot().look)
            if self.episode.look is None:
                self.episode.look = look
        return look

    def _halt(self) -> None:
        self._running.clear()
        if self.episode.status == "running":
            self.episode.status = "paused"

    async def _run(self) -> None:
        while True:
            await self._running.wait()
            started = time.perf_counter()
            try:
                await self._plan_and_act(from_loop=True)
            except Exception as exc:  # keep the loop alive; show the operator what happened
                _LOG.exception("session step failed")
                self._halt()
                self.episode.error = f"step failed: {exc}"
                self._publish()
            elapsed = time.perf_counter() - started
            self.step_seconds.append(elapsed)
            self.loop_steps += 1
            await asyncio.sleep(max(0.0, self.settings.step_interval_s - elapsed))
            if self.episode.status == "done" and self.settings.continuous and self._running.is_set():
                await self._continue_after_find()

    async def _continue_after_find(self) -> None:
        """The same search again from the start: a new episode that keeps the human's input."""
        await asyncio.sleep(self.settings.pause_after_find_s)
        if not self._running.is_set():
            return
        old = self.episode
        async with self._act_lock:
            await self._new_episode(self.world, new_robot=self.robot_kind == "sim")
            ep = self.episode
            ep.evidence = {m: old.evidence[m] for m in ("gesture", "language") if m in old.evidence}
            ep.cone, ep.instruction, ep.grounding = old.cone, old.instruction, old.grounding
            if ep.evidence:
                self._record(
                    "input",
                    {
                        "modality": "carried over",
                        "from_recording": old.recording,
                        "instruction": old.instruction,
                        "modalities": sorted(ep.evidence),
                    },
                )
                await self._rebuild()
            ep.status = "running"
            self._publish()

    async def _plan_and_act(self, from_loop: bool) -> None:
        async with self._act_lock:
            if self.episode.status == "done":
                raise SessionError("the episode has ended with FIND: reset to start a new one")
            planner, pose = self.planner, pack_pose(self.world, self.episode.pose)
            # the planner thinks on copies: input may change the live belief while it plans
            belief, lookalikes = copy.deepcopy(self.belief), copy.deepcopy(self.episode.lookalikes)
            loop = asyncio.get_running_loop()
            action = await loop.run_in_executor(self._plan_pool, planner.plan, belief, pose, lookalikes)
            self.plan_stats = planner.stats
            if from_loop and not self._running.is_set():
                return  # paused or STOPped while it planned: the plan is dropped, nothing moves
            await self._act(action, planner)

    async def _act(self, action: Action, planner: Planner) -> None:
        ep, robot = self.episode, self._robot()
        ep.step += 1
        ep.action = action.name
        self._record(
            "action",
            {
                "action": action.name,
                "pose": [ep.pose.x, ep.pose.y, ep.pose.heading],
                "solver": self.settings.solver,
                "plan": _plan_json(self.plan_stats),
            },
        )
        current = planner is self.planner  # a live change may have replaced it while it planned
        if action.is_move:
            result = await asyncio.to_thread(robot.execute, action)
            after = result.pose if result.pose is not None else await asyncio.to_thread(robot.pose)
            ep.pose = after.grid
            if not result.ok:
                ep.error = f"{action.name} did not complete: {result.reason}"
                self._halt()
                await self._rebuild()
            elif current:
                planner.update(action, None, self.belief)
        elif action == Action.LOOK:
            await self._look(planner if current else None)
        else:
            self._find()
            if current:
                planner.update(action, None, self.belief)
        self._publish()

    async def _look(self, planner: Planner | None) -> None:
        ep = self.episode
        look = await asyncio.to_thread(self._robot().look)
        pose = pack_pose(self.world, ep.pose)
        cells_by_id = {o.id: o.cell for o in self.world.objects}
        ep.detections = [
            {
                "object_id": d.object_id,
                "label": d.label,
                "bbox": list(d.bbox),
                "score": d.score,
                "cell": cells_by_id.get(d.object_id or ""),
            }
            for d in look.detections
        ]
        sought = self._sought()
        for d in ep.detections:
            d["sought"] = d["cell"] is not None and d["object_id"] in sought
        cells = {self.world.cell_index(*d["cell"]) for d in ep.detections if d["sought"]}
        observation = VisionObservation(pose, frozenset(cells))
        loglik = self.model.sensor.loglik(observation, ep.lookalikes)
        ep.look = look
        ep.evidence["vision"] = loglik + ep.evidence.get("vision", 0.0)
        self.belief.update(Action.LOOK, fuse(self.config.fusion, vision=loglik))
        if planner is not None:
            planner.update(Action.LOOK, observation, self.belief)
        self._record(
            "observation",
            {"modality": "vision", "detected_cells": sorted(cells), "detections": ep.detections},
        )

    def _sought(self) -> set[str]:
        """The objects a LOOK's detector fires on (`World.detectable`), as in `legs_core.sim.episode`:
        the look-alikes of what the words describe best; any object before words."""
        grounding = self.episode.grounding
        return {o.id for o in self.world.detectable(grounding.kappa if grounding else None)}

    def _find(self) -> None:
        ep, world = self.episode, self.world
        named = self.model.find_target(self.belief.probabilities(), pack_pose(world, ep.pose))
        obj = world.object_at(*world.cell_xy(named)) if named >= 0 else None
        success = None if world.target_cell is None else named == world.target_cell
        ep.found = {"cell": named, "object_id": obj.id if obj else None, "success": success}
        ep.status = "done"
        if not self.settings.continuous:
            self._running.clear()

    async def _human_input(self, modality: str, loglik: np.ndarray, payload: dict[str, Any]) -> None:
        ep = self.episode
        ep.evidence[modality] = loglik + ep.evidence.get(modality, 0.0)
        self.belief.update(Action.LOOK, fuse(self.config.fusion, **{modality: loglik}))
        await self._new_planner()
        self._record("input", {"modality": modality, **payload})
        self._publish()

    async def _rebuild(self) -> None:
        """The belief from the evidence under the current weights, and a fresh planner."""
        belief = make_belief(self.settings.belief, self.world, self.config, self._rng)
        if self.episode.evidence:
            belief.update(Action.LOOK, fuse(self.config.fusion, **self.episode.evidence))
        self.belief = belief
        await self._new_planner()

    async def _new_planner(self) -> None:
        """A planner without a tree: its old tree was grown for a belief that has changed."""
        loop = asyncio.get_running_loop()
        self.planner = await loop.run_in_executor(
            self._plan_pool, make_planner, self.settings.solver, self.model
        )

    async def _new_episode(self, world: World, new_robot: bool) -> None:
        if new_robot:
            if self.robot is not None:
                await asyncio.to_thread(self.robot.close)
            if world is not self.world:
                self.world, self.model = world, PlanningModel.build(world, self.config)
            robot = self._robot_factory(world)
            await asyncio.to_thread(robot.connect)
            robot.add_listener(self._on_robot_state)
            self.robot = robot
        pose = (await asyncio.to_thread(self._robot().pose)).grid
        recording = await asyncio.get_running_loop().run_in_executor(
            self._record_pool,
            self.recorder.start,
            _scene_json(self.world, True),
            self.config.to_dict(),
            self.robot_kind,
        )
        self.episode = Episode(
            recording=recording, pose=pose, lookalikes=LookalikeMap(self.world, self.config.vision)
        )
        self.plan_stats = PlanStats()
        await self._rebuild()
        self._publish()

    def _on_robot_state(self, state: BridgeState, reason: str | None) -> None:
        """From a bridge thread: a robot that paused (STOP, watchdog, fault) pauses the loop."""
        if state is BridgeState.PAUSED and self._loop is not None:
            self._loop.call_soon_threadsafe(self._robot_paused, reason)

    def _robot_paused(self, reason: str | None) -> None:
        self._halt()
        self.episode.error = f"robot paused: {reason}"

    async def _control(self, name: str, payload: dict[str, Any] | None = None) -> None:
        self._record("control", {"control": name, **(payload or {})})
        self._publish()

    def _publish(self) -> None:
        frame = self.frame()
        ep = self.episode
        target = frame.data.get("target_belief")
        if self.world.target_cell is not None:
            target = float(self.belief.probabilities().flat[self.world.target_cell])
        if not ep.history or ep.history[-1][0] != ep.step:
            ep.history.append((ep.step, frame.data["entropy"], frame.data["max_belief"], target))
        for listener in self._listeners:
            listener(frame)
        self._record("frame", frame.text)

    def _record(self, kind: str, payload: dict[str, Any] | str) -> None:
        """Queue one event for the recorder's thread: written in order within milliseconds, without
        the loop waiting on the disk (a crash loses at most the events of the step in flight)."""
        future = self._record_pool.submit(
            self.recorder.append, self.episode.recording, self.episode.step, kind, payload
        )
        future.add_done_callback(_log_failure)


def _log_failure(future: Future[None]) -> None:
    if future.exception() is not None:
        _LOG.error("recording an event failed: %s", future.exception())


def cone_json(cone: GestureCone) -> dict[str, Any]:
    return {
        "apex": [round(float(v), 4) for v in cone.apex],
        "axis": [round(float(v), 4) for v in cone.axis],
        "sigma_deg": round(float(np.degrees(cone.sigma)), 3),
    }


def _check_choice(name: str, value: str, allowed: Any) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: {value!r} is not one of {list(allowed)}")


def _plan_json(stats: PlanStats) -> dict[str, Any]:
    return {
        "simulations": stats.simulations,
        "depth": stats.depth,
        "seconds": round(stats.seconds, 5),
        "values": {k: round(v, 2) for k, v in stats.action_values.items()},
    }


def _scene_json(world: World, reveal: bool) -> dict[str, Any]:
    """The scene for viewers; the true target only when revealed."""
    data = world.to_dict()
    if not reveal:
        data.pop("target", None)
    data["descriptions"] = {o.id: o.description for o in world.objects}
    return data
