"""The one Robot interface the session loop drives, its value types and its errors.

Frames. The map frame is the grid world's: x along columns, y along rows, z up, metres; cell
(i, j) has its centre at ((i + 0.5) * cell_size, (j + 0.5) * cell_size) and heading h points at
yaw h * 90 degrees (0 = +x, 1 = +y). A camera pose `map_T_camera` is a 4x4 homogeneous transform
from the camera's optical frame (OpenCV convention: z forward, x right, y down) to the map frame.

Threads. Every method may block (a real robot answers over the network): callers on an event
loop run them in worker threads (`asyncio.to_thread`). `stop()` is safe to call from any thread
at any time, also while `execute()` is running on another thread; it always goes through first.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from legs_core.domain import Action
from legs_core.world import Pose


class RobotError(Exception):
    """Something went wrong talking to or commanding the robot."""


class RobotDisconnected(RobotError):
    """The robot does not answer (network down, service stalled, not connected yet)."""


class LeaseLost(RobotError):
    """Another client holds the robot's lease; we may not command motion."""


class EstopTripped(RobotError):
    """An emergency stop cut (or holds off) the motors."""


class CertificateError(RobotError):
    """The robot's TLS certificate is not signed by the CA we trust (or is not valid for it)."""


class CredentialsError(RobotError):
    """The robot refused the username and password."""


class BridgeState(enum.StrEnum):
    """Where the bridge stands. Motion is only commanded in READY."""

    DISCONNECTED = "disconnected"  # before connect() or after close()
    READY = "ready"
    PAUSED = "paused"  # a fault or the operator stopped it; only resume() leaves this state


@dataclass(frozen=True)
class MapPose:
    """The robot's pose in the map frame: the grid pose and the metric pose it was snapped from."""

    grid: Pose
    x: float
    y: float
    yaw: float  # radians, 0 = +x, counter-clockwise


class Outcome(enum.StrEnum):
    """What the robot did with a primitive (see PrimitiveResult)."""

    DONE = "done"  # carried out: a move reached its goal; LOOK and FIND have nothing to move
    BLOCKED = "blocked"  # the map (nothing sent) or the robot itself (stopped on the way) blocked it
    REFUSED = "refused"  # not attempted: paused, not connected, closed, motors off; nothing moved
    INTERRUPTED = "interrupted"  # started and ended short of its goal (STOP, fault, timeout)


@dataclass(frozen=True)
class PrimitiveResult:
    """How one primitive ended. `ok` is False when it failed, was refused or was stopped.

    A map-blocked move is `ok` (the POMDP's modelled no-op) with outcome BLOCKED and `moved`
    False. `moved` says whether the body's pose changed at all; `needs_recentre` that the robot
    ended away from a cell centre or grid heading (after an interruption), `recentred` that this
    primitive first drove back to the nearest one. `action` is None for `Robot.recenter()`.
    """

    action: Action | None
    ok: bool
    reason: str = ""
    pose: MapPose | None = None
    outcome: Outcome = Outcome.DONE
    moved: bool = False
    needs_recentre: bool = False
    recentred: bool = False


@dataclass(frozen=True)
class CloseReport:
    """What `close()` could not do, each with what follows from it; empty when all went well."""

    problems: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.problems

    def __str__(self) -> str:
        return "; ".join(self.problems) if self.problems else "closed cleanly"


@dataclass(frozen=True, eq=False)
class CameraFrame:
    """One image: RGB uint8 (H, W, 3), pinhole intrinsics K (3x3) and the camera pose in the map."""

    source: str
    image: np.ndarray
    intrinsics: np.ndarray
    map_T_camera: np.ndarray
    timestamp: float  # seconds, local clock


@dataclass(frozen=True)
class Detection:
    """An object the robot itself recognised in a frame (only robots that do so report these)."""

    source: str
    label: str
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 in pixels, exclusive end
    score: float = 1.0
    object_id: str | None = None


@dataclass(frozen=True)
class LookResult:
    frames: tuple[CameraFrame, ...]
    detections: tuple[Detection, ...] = ()


@dataclass(frozen=True)
class RobotHealth:
    """What the dashboard shows about the robot. `battery` is a percentage where the robot tells.

    `has_lease`, `estopped`, `powered` and `battery` come from the robot's last answer, taken at
    `checked_at` (local `time.time()`, None before any); while the robot does not answer,
    `connected`, `has_lease` and `powered` are False (not known, so not claimed).
    """

    state: BridgeState
    connected: bool
    has_lease: bool
    estopped: bool
    powered: bool
    battery: float | None = None
    last_error: str | None = None
    pause_reason: str | None = None
    checked_at: float | None = None


StateListener = Callable[[BridgeState, str | None], None]


@runtime_checkable
class Robot(Protocol):
    """What the session loop needs from a robot, simulated or real."""

    def connect(self) -> None:
        """Bring the robot up without powering it on (a real robot: authenticate, lease, estop).

        A robot whose motors are off is PAUSED afterwards: `resume()` (the operator's Run)
        powers it on and stands it.
        """

    def close(self) -> CloseReport:
        """Stop, sit, power off and release everything, within a bounded time; idempotent."""

    @property
    def state(self) -> BridgeState: ...

    def pose(self) -> MapPose:
        """The robot's pose in the map frame, now."""

    def submit(self, primitive: Action) -> Future[PrimitiveResult]:
        """Queue a primitive; the future resolves when it has finished, failed or was stopped."""

    def execute(self, primitive: Action) -> PrimitiveResult:
        """Run one primitive and return when it is done or failed (`submit(...).result()`)."""

    def recenter(self) -> PrimitiveResult:
        """Drive to the nearest cell centre and grid heading (after an interrupted move)."""

    def look(self) -> LookResult:
        """Camera frames (and the robot's own detections, if any) from where the robot stands."""

    def power_on(self) -> None:
        """Power the motors on (the operator asked); does not leave PAUSED."""

    def stand(self) -> None:
        """Power on if needed and stand (the operator asked); does not leave PAUSED."""

    def sit(self) -> None: ...

    def stop(self) -> None:
        """Stop motion now, ahead of anything queued; cancels queued primitives."""

    def pause(self, reason: str) -> None:
        """Stop and enter PAUSED (e.g. the operator's websocket went away)."""

    def resume(self) -> None:
        """Leave PAUSED once the fault is gone (powering on and standing); only the operator
        should call this."""

    def heartbeat(self) -> None:
        """The operator is still there; without one for too long the robot pauses."""

    def health(self) -> RobotHealth: ...

    def add_listener(self, listener: StateListener) -> None:
        """Call `listener(state, reason)` on every state change (from a bridge thread)."""
