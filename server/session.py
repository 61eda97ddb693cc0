"""A session: one robot, its episode and the loop that drives the episode's `SearchAgent`.

The session does the asynchronous work around the search (a step is `server.steps`'s): threads,
the robot, recording, publishing (docs/architecture.md, "The server"). Its rules:

- Threads. Public methods, the loop and publishing run on the event loop; every call on the agent
  runs on the one agent thread (`server.workers.AgentThread`), so a plan needs no copy of the
  belief; robot calls run on worker threads. REST, websockets and STOP wait on none.
- Order. The act lock orders changes to the episode: a step holds it from plan to publish, so
  human input, a settings change or a reset waits for the step in flight (at most one planning
  budget and one primitive). STOP and pause take no lock: they halt the loop and the robot at
  once (STOP then waits for the primitive it cut short to be recorded); a plan in flight is dropped.
- Episodes. A new episode (recording, agent with carried-over evidence, pose) is built completely
  before it is swapped in. Frames are built from the episode and the agent's latest snapshot, and
  committed to the recording before they are published (`server.stream.Publisher`).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections import deque
from collections.abc import Awaitable, Callable
from concurrent.futures import Executor
from dataclasses import astuple, replace
from typing import Any

import numpy as np

from legs_core.agent import SearchAgent
from legs_core.config import LegsConfig
from legs_core.domain import Action, pack_pose
from legs_core.observation import GestureCone
from legs_core.perception.settings import PerceptionSettings
from legs_core.planning import PlanningModel
from legs_core.world import World
from robot_bridge import CameraFrame

from .episode import Carried, Episode, HumanInput, Mode, check_mode
from .frame import Published, cone_json, joined, scene_json
from .grounding import InstructionGrounding, gesture_layer
from .recording import Event, Recorder
from .robot_link import RobotFactory, RobotLink
from .settings import CHOICES, ENGINE, LoopSettings, SessionError
from .steps import StepResult, act, ground, hear, human_layers, recentre
from .stream import Publisher
from .workers import AgentThread, RecorderThread

__all__ = ["LoopSettings", "Session", "SessionError", "cone_json"]

_LOG = logging.getLogger(__name__)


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
        self.world, self.config = world, config
        self.settings = settings or LoopSettings()
        self.perception = perception or PerceptionSettings.from_env()
        self.robot_kind = robot_kind
        self.model = PlanningModel.build(world.static_view(), config)  # the agent never sees the objects
        self._robot = RobotLink(robot_factory, robot_kind, self._background)
        self._perception_pool = perception_pool
        self._agents, self._recorder = AgentThread(), RecorderThread(recorder)
        self._publisher = Publisher(self._recorder)
        self._rng = np.random.default_rng(seed)
        self._act_lock = asyncio.Lock()
        self._acting = asyncio.Lock()  # held while a primitive is carried out and published
        self._running = asyncio.Event()
        self._tasks: set[asyncio.Task[None]] = set()
        self._episode: Episode | None = None
        self.step_seconds: deque[float] = deque(maxlen=500)  # work time of recent loop steps (no pacing)
        self.loop_steps = 0  # steps the loop has taken since the server started

    @property
    def episode(self) -> Episode:
        if self._episode is None:
            raise SessionError("the session is not open")
        return self._episode

    async def open(self) -> None:
        """Connect the robot, start a recording and the background loop."""
        async with self._act_lock:
            await self._robot.connect(self.world)
            await self._begin()
        self._tasks.add(asyncio.create_task(self._run(), name="legs-session-loop"))

    async def close(self) -> None:
        self._running.clear()
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        if self._episode is not None:
            await self._recorder.finish(self._episode.recording)
        await self._robot.close()
        self._agents.shutdown()
        self._recorder.shutdown()

    def add_listener(self, listener: Callable[[Published], None]) -> None:
        """Call `listener(published)` on the event loop for every published frame."""
        self._publisher.add_listener(listener)

    async def start(self) -> None:
        """Run the loop; resumes a robot paused by STOP (the operator asked for motion)."""
        ep = self._live()
        await self._robot.resume()
        ep.status, ep.error = "running", None
        self._running.set()
        await self._control("start")

    async def pause(self) -> None:
        self._halt()
        await self._control("pause")

    async def stop(self) -> None:
        """STOP: halt the loop and the robot at once; answers once the primitive it cut short is recorded."""
        self._halt()
        await self._robot.stop()
        async with self._acting:
            await self._control("stop")

    async def step(self) -> None:
        """One plan-act step while the loop is paused."""
        if self.episode.status == "running":
            raise SessionError("the loop is running: pause it to step")
        await self._step(from_loop=False)

    async def reset(self, world: World | None = None) -> None:
        """A new episode (and a new recording): fresh agent and, for a sim or a new scene, robot."""
        self._halt()
        async with self._act_lock:
            if world is not None and world is not self.world:  # a new scene: the agent's new map
                self.world, self.model = world, PlanningModel.build(world.static_view(), self.config)
            if world is not None or self.robot_kind == "sim":
                await self._robot.connect(self.world)
            await self._begin()

    async def command(self, action: Action) -> None:
        """One operator-chosen primitive, handled like a planned one (the planner follows along)."""
        if self.episode.status == "running":
            raise SessionError("the loop is running: pause it before driving the robot by hand")
        async with self._act_lock:
            await self._act(self._live(), action, manual=True)

    async def posture(self, name: str) -> None:
        """stand or sit."""
        await self._robot.posture(name)
        await self._control(name)

    def heartbeat(self) -> None:
        self._robot.heartbeat()

    async def configure(self, changes: dict[str, Any]) -> None:
        """Live changes: solver, belief, fusion weights, planner budget, loop settings, view."""
        engine: dict[str, Any] = {k: changes.pop(k) for k in ENGINE if k in changes}
        settings = self.settings.changed(changes)
        async with self._act_lock:
            old, self.settings = self.settings, settings
            if engine:
                self.config = self.config.replace(**engine)
                known = self.world.static_view()
                self.model = PlanningModel.build(known, self.config, sensor=self.model.sensor)
            if engine or settings.rebuilds(old):
                model, ep = self.model, self.episode
                _, ep.state = await self._agents.call(
                    ep.agent, lambda a: a.reconfigure(model, settings.belief, settings.solver)
                )
            await self._control("configure", {**changes, **engine})

    async def instruct(self, text: str, mode: Mode = "replace") -> InstructionGrounding:
        """A typed or transcribed instruction that replaces the ones in effect or (`mode="add"`)
        joins them: the words in effect are grounded together (kappa per scene object and per
        Set-of-Marks mark of the robot's latest camera frames) and replace the words before them;
        the marks' cells -> Eq. 5 -> the belief now, each object's kappa when it is detected."""
        check_mode(mode)
        ep, world, known = self.episode, self.world, self.world.static_view()
        words = joined((*ep.human.instructions, text) if mode == "add" else (text,)) or text
        grounding, look = await ground(
            world, words, self._robot, self._perception_pool, self.settings.use_embeddings, self.perception
        )
        ep.look, config = ep.look or look, self.config  # for the viewers; not a LOOK observation
        await self._human(
            lambda a: hear(a, known, grounding, ep.seen, config),
            lambda human: human.instructed(text, grounding, mode),
            {"modality": "language", "mode": mode, "text": text, "words": words, **grounding.to_json()},
        )
        return grounding

    async def point(self, cone: GestureCone, source: str) -> None:
        """A pointing gesture (a cone in the map frame) that replaces the last -> Eq. 6 -> the belief."""
        known = self.world.static_view()
        await self._human(
            lambda a: a.replace_human(gesture=gesture_layer(known, cone)),
            lambda human: replace(human, cone=cone),
            {"modality": "gesture", "source": source, **cone_json(cone)},
        )

    def record_input(self, payload: dict[str, Any]) -> None:
        """An input that changes nothing by itself (e.g. a transcript), kept in the recording."""
        self._recorder.queue(self.episode.recording, self.episode.step, [Event("input", payload)])

    async def latest_camera(self) -> CameraFrame:
        """The robot's latest camera frame, with its intrinsics and map_T_camera (looking if none yet)."""
        return await self._robot.camera()

    def state(self) -> dict[str, Any]:
        """Session state for GET /api/session; `frame` is the latest published one."""
        return {
            "scene": scene_json(self.world, self.settings.reveal_target),
            "config": self.config.to_dict(),
            "settings": self.settings.__dict__.copy(),
            "robot": self._robot.health(),
            "frame": self._publisher.latest_json(),
            "history": [list(astuple(p)) for p in self.episode.visible_history(self.settings.reveal_target)],
            **CHOICES,
        }

    async def _run(self) -> None:
        while True:
            await self._running.wait()
            started = time.perf_counter()
            try:
                await self._step(from_loop=True)
                elapsed = time.perf_counter() - started
                self.step_seconds.append(elapsed)
                self.loop_steps += 1
                await asyncio.sleep(max(0.0, self.settings.step_interval_s - elapsed))
                if self.episode.status == "done" and self.settings.continuous and self._running.is_set():
                    await self._continue_after_find()
            except Exception as exc:  # keep the loop alive; show the operator what happened
                _LOG.exception("session step failed")
                await self._fail(f"step failed: {exc}")

    async def _continue_after_find(self) -> None:
        """The same search again from the start: a new episode that keeps the human's input."""
        await asyncio.sleep(self.settings.pause_after_find_s)
        async with self._act_lock:
            old = self.episode
            if not self._running.is_set() or old.status != "done":
                return  # paused, or reset meanwhile
            if self.robot_kind == "sim":
                await self._robot.connect(self.world)
            await self._begin(old.carried(human_layers(self.world.static_view(), old.human, self.config)))

    async def _human(
        self,
        observe: Callable[[SearchAgent], None],
        human: Callable[[HumanInput], HumanInput],
        payload: dict[str, Any],
    ) -> None:
        """Human evidence into the agent, the episode's human input updated, the input recorded."""
        async with self._act_lock:
            ep = self.episode
            _, ep.state = await self._agents.call(ep.agent, observe)
            ep.human = human(ep.human)
            await self._publish(Event("input", payload))

    async def _step(self, from_loop: bool) -> None:
        async with self._act_lock:
            ep = self._live()
            pose = pack_pose(self.world, ep.pose)
            action, ep.state = await self._agents.call(ep.agent, lambda a: a.plan(pose))
            if from_loop and not self._running.is_set():
                return  # paused or STOPped while it planned: the plan is dropped, nothing moves
            await self._act(ep, action, manual=not from_loop)

    async def _act(self, ep: Episode, action: Action, manual: bool) -> None:
        """Carry out `action` (the act lock held), re-centring the robot first if the last move left
        it off a cell centre (a step of its own); each step is published. A `manual` primitive the
        robot refused (nothing happened) answers SessionError with why."""
        async with self._acting:
            result = None
            if action != Action.FIND and self._robot.needs_recentre:
                result = await self._published(ep, recentre(ep, self._robot))
            if result is None or not result.halt:
                result = await self._published(ep, act(ep, action, self.world, self._robot, self._agents))
        if manual and result.refused is not None:
            raise SessionError(result.refused)

    async def _published(self, ep: Episode, step: Awaitable[StepResult]) -> StepResult:
        result = await step
        if result.halt or (ep.status == "done" and not self.settings.continuous):
            self._halt()
        await self._publish(*result.events)
        return result

    async def _begin(self, carried: Carried | None = None) -> None:
        """A new episode, built completely (its recording, its agent with any `carried` evidence,
        the robot's pose) before it is swapped in and published; the old one's recording ends. One
        that carries over a search (continuous mode) runs at once."""
        human, evidence, events = carried or (HumanInput(), {}, ())
        pose = await self._robot.pose()
        scene, config = scene_json(self.world, True), self.config.to_dict()
        recording = await self._recorder.start(scene, config, self.robot_kind)
        s = self.settings
        agent, state = await self._agents.build(self.model, s.belief, s.solver, self._rng, evidence)
        new = Episode(recording, agent, state, pose, human, status="running" if carried else "paused")
        old, self._episode = self._episode, new
        if old is not None:
            await self._recorder.finish(old.recording)
        await self._publish(*events)

    def _live(self) -> Episode:
        if self.episode.status == "done":
            raise SessionError("the episode has ended with FIND: reset to start a new one")
        return self.episode

    def _halt(self) -> None:
        self._running.clear()
        if self._episode is not None and self._episode.status == "running":
            self._episode.status = "paused"

    def _background(self, error: str) -> None:
        task = asyncio.create_task(self._fail(error))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _fail(self, error: str) -> None:
        self._halt()
        self.episode.error = error
        try:
            await self._publish()
        except Exception:  # the recording itself failed: the log is all that is left
            _LOG.exception("publishing %r failed", error)

    async def _control(self, name: str, payload: dict[str, Any] | None = None) -> None:
        await self._publish(Event("control", {"control": name, **(payload or {})}))

    async def _publish(self, *events: Event) -> None:
        """The frame of the episode now, committed with `events` (and, at FIND, the end of the
        recording), then handed to every listener."""
        ep, world = self.episode, self.world
        fan = self.model.sensor.fan(pack_pose(world, ep.pose))[0]
        frame = ep.publish(world, fan, self.config.vision, self.settings)
        await self._publisher.publish(ep.recording, ep.step, frame, events, ep.status == "done")
