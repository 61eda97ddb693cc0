"""The session's robot: made for a world, connected and closed, every call in a worker thread.

Robot calls block (a real robot answers over the network), so each runs in a worker thread and
the event loop never waits on one. A robot that pauses by itself (STOP, its watchdog, a fault)
says so from a bridge thread; the link hands that to the event loop (`on_pause`).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from legs_core.domain import Action
from legs_core.world import Pose, World
from robot_bridge import BridgeState, CameraFrame, LookResult, PrimitiveResult, Robot, RobotError

from .settings import SessionError

RobotFactory = Callable[[World], Robot]


class RobotLink:
    """One robot at a time, for the session's world; `on_pause(reason)` runs on the event loop."""

    def __init__(self, factory: RobotFactory, kind: str, on_pause: Callable[[str], None]) -> None:
        self.kind = kind
        self._factory, self._on_pause = factory, on_pause
        self._robot: Robot | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._look: LookResult | None = None  # the robot's latest camera frames
        self.needs_recentre = False  # the last primitive left the robot off a cell centre

    @property
    def robot(self) -> Robot:
        if self._robot is None:
            raise SessionError("the robot is not connected")
        return self._robot

    async def connect(self, world: World) -> None:
        """A new robot for `world`, the old one closed first."""
        self._loop = asyncio.get_running_loop()
        await self.close()
        robot = self._factory(world)
        await asyncio.to_thread(robot.connect)
        robot.add_listener(lambda state, reason: self._state_changed(robot, state, reason))
        self._robot = robot

    async def close(self) -> None:
        robot, self._robot, self._look, self.needs_recentre = self._robot, None, None, False
        if robot is not None:
            await asyncio.to_thread(robot.close)

    async def resume(self) -> None:
        """Leave PAUSED (the operator asked for motion); SessionError with the robot's reason if not."""
        robot = self.robot
        if robot.state is BridgeState.PAUSED:
            try:
                await asyncio.to_thread(robot.resume)
            except RobotError as exc:
                raise SessionError(str(exc)) from None

    async def stop(self) -> None:
        await asyncio.to_thread(self.robot.stop)

    async def posture(self, name: str) -> None:
        """stand or sit."""
        robot = self.robot
        await asyncio.to_thread(robot.stand if name == "stand" else robot.sit)

    async def execute(self, action: Action) -> tuple[PrimitiveResult, Pose]:
        """Run a move; how it ended and the grid pose (the nearest cell centre) after it."""
        return await self._primitive(self.robot.execute, action)

    async def recenter(self) -> tuple[PrimitiveResult, Pose]:
        """Drive back to the nearest cell centre and grid heading (after an interrupted move)."""
        return await self._primitive(self.robot.recenter)

    async def _primitive(
        self, run: Callable[..., PrimitiveResult], *args: Action
    ) -> tuple[PrimitiveResult, Pose]:
        result = await asyncio.to_thread(run, *args)
        after = result.pose if result.pose is not None else await asyncio.to_thread(self.robot.pose)
        self.needs_recentre = result.needs_recentre
        return result, after.grid

    async def look(self) -> LookResult:
        """Camera frames (and the robot's own detections) from where the robot stands now."""
        self._look = await asyncio.to_thread(self.robot.look)
        return self._look

    async def latest_look(self) -> LookResult:
        """The robot's latest camera frames; looking now if it has none yet."""
        if self._look is not None and self._look.frames:
            return self._look
        return await self.look()

    async def camera(self) -> CameraFrame:
        """The robot's latest camera frame (looking if it has none yet): its image, intrinsics and
        map_T_camera."""
        look = await self.latest_look()
        if not look.frames:
            raise SessionError("the robot has no camera frame to place the gesture image in the map")
        return look.frames[0]

    async def pose(self) -> Pose:
        return (await asyncio.to_thread(self.robot.pose)).grid

    def heartbeat(self) -> None:
        if self._robot is not None:
            self._robot.heartbeat()

    def health(self) -> dict[str, Any]:
        """What GET /api/session shows of the robot."""
        health = self._robot.health() if self._robot is not None else None
        return {
            "kind": self.kind,
            "state": health.state.value if health else "disconnected",
            "battery": health.battery if health else None,
            "last_error": health.last_error if health else None,
        }

    def _state_changed(self, robot: Robot, state: BridgeState, reason: str | None) -> None:
        """From a bridge thread; a robot already replaced has nothing more to say."""
        if state is BridgeState.PAUSED and robot is self._robot and self._loop is not None:
            self._loop.call_soon_threadsafe(self._on_pause, f"robot paused: {reason}")
