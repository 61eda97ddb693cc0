"""Boston Dynamics Spot over the official SDK (bosdyn-client 5.2.0).

connect() (spot_link): authenticate, time sync, lease, estop, and anchor the robot's odometry to
the map. It never powers the motors on: the robot waits, PAUSED, until the operator's Stand
(`stand()`) or Run (`resume()`). Primitives are trajectory commands to the target cell's centre
and heading (one cell along the body's x axis, or a 90-degree turn, snapped to the grid so that
odometry drift does not add up), expressed in the odom (or vision) frame and re-sent every
`resend_period` seconds with an end time `command_horizon` (about 1 s) ahead in the robot's
clock: if we go quiet, the robot stops by itself within a second. A robot left off a cell
centre by an interrupted move is driven back to it as a step of its own (`recenter()`).

The watchdog also recovers the connection: a rejected token is renewed with a fresh login; if
the robot restarted (our lease is from an older epoch), the link is brought up again (login,
time sync, lease, estop; motors off) and the robot stays PAUSED with the news. What cannot be
recovered is reported with the operator's fix.

Every call here blocks on the network, each RPC for at most `rpc_timeout`: callers on an event
loop run them in worker threads. Settings come from the environment (`SpotSettings.from_env()`).
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import grpc
from bosdyn.api import basic_command_pb2, image_pb2, robot_command_pb2, robot_state_pb2
from bosdyn.client.frame_helpers import BODY_FRAME_NAME, get_a_tform_b, get_se2_a_tform_b
from bosdyn.client.image import ImageClient, build_image_request
from bosdyn.client.robot_command import RobotCommandBuilder, RobotCommandClient

from legs_core.domain import Action, transition
from legs_core.world import Pose, World

from .base import (
    CameraFrame,
    CloseReport,
    LookResult,
    MapPose,
    Outcome,
    PrimitiveResult,
    RobotDisconnected,
    RobotError,
)
from .geometry import SE2, map_pose_of, snap_to_grid, wrap_angle
from .safety import HardwareStatus, PrimitiveFault, SafetySettings, SupervisedRobot
from .spot_errors import TokenRejected, owner_name, sdk_errors
from .spot_images import decode_image, intrinsics_of
from .spot_link import SpotLink

_LOG = logging.getLogger(__name__)
_Feedback = basic_command_pb2.RobotCommandFeedbackStatus
_Trajectory = basic_command_pb2.SE2TrajectoryCommand.Feedback
_MOTORS_ON = robot_state_pb2.PowerState.STATE_ON
WAITING_FOR_OPERATOR = "waiting for the operator: the motors stay off until Stand or Run"
_MOVED_METRES, _MOVED_RADIANS = 0.02, math.radians(2.0)


@dataclass(frozen=True)
class SpotSettings:
    """How to reach and drive one Spot. Use `from_env()`; nothing here is a secret in code."""

    host: str
    username: str
    password: str = field(repr=False)
    port: int | None = None  # None: the SDK's default, 443
    ca_path: str | None = None  # a PEM file or glob; None: the robot root CA shipped in bosdyn-client
    client_name: str = "legs"
    pose_frame: str = "odom"  # "odom" or "vision"
    camera_sources: tuple[str, ...] = ("frontleft_fisheye_image", "frontright_fisheye_image")
    image_quality: int = 75
    command_horizon: float = 1.0  # seconds ahead of now (robot clock) that a motion command ends
    resend_period: float = 0.4
    poll_period: float = 0.05
    rpc_timeout: float = 1.5  # the deadline of every RPC
    time_sync_timeout: float = 5.0
    power_timeout: float = 20.0  # to power on, or to sit and power off (close() caps it, below)
    stand_timeout: float = 10.0
    close_timeout: float = 5.0  # all of close()'s robot commands together
    recovery_period: float = 2.0  # between attempts to log in again / bring a restarted robot up
    primitive_timeout: float = 20.0
    goal_tolerance: float = 0.15  # metres from the target cell's centre that count as arrived
    yaw_tolerance_deg: float = 10.0
    register_estop: bool = True  # LEGS's own estop endpoint, when no other estop checks in
    estop_timeout: float = 9.0
    safety: SafetySettings = field(default_factory=lambda: SafetySettings(watchdog_period=0.2))

    def __post_init__(self) -> None:
        if not 0 < self.command_horizon <= 2.0:
            raise RobotError(
                f"Spot settings: command_horizon must be in (0, 2] seconds, not {self.command_horizon:g}"
            )
        if not 0 < self.resend_period < self.command_horizon:
            raise RobotError(
                f"Spot settings: resend_period must be in (0, command_horizon), not {self.resend_period:g}"
            )
        if self.pose_frame not in ("odom", "vision"):
            raise RobotError(f"Spot settings: pose_frame must be 'odom' or 'vision', not {self.pose_frame!r}")
        if not 0 < self.rpc_timeout <= self.close_timeout:
            raise RobotError(
                f"Spot settings: rpc_timeout must be in (0, close_timeout], not {self.rpc_timeout:g}"
            )

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: object) -> SpotSettings:
        """SPOT_HOST, SPOT_USERNAME, SPOT_PASSWORD (required), SPOT_PORT, SPOT_CA (optional)."""
        env = os.environ if env is None else env
        missing = [name for name in ("SPOT_HOST", "SPOT_USERNAME", "SPOT_PASSWORD") if not env.get(name)]
        if missing:
            raise RobotError(f"Spot settings: set the environment variable(s) {', '.join(missing)}")
        port = env.get("SPOT_PORT")
        if port is not None and not port.isdigit():
            raise RobotError(f"Spot settings: SPOT_PORT must be a port number, got {port!r}")
        settings = cls(
            env["SPOT_HOST"],
            env["SPOT_USERNAME"],
            env["SPOT_PASSWORD"],
            int(port) if port else None,
            env.get("SPOT_CA") or None,
        )
        return replace(settings, **overrides)  # type: ignore[arg-type]


def trajectory_outcome(feedback: robot_command_pb2.RobotCommandFeedbackResponse) -> str | None:
    """'done', None while still going, 'resend' when the end time lapsed, else a failure reason.

    STATUS_STOPPED means the robot stopped at the end of the trajectory or because it believes it
    cannot get there; final_goal_status tells which (UNKNOWN on older robots: the caller checks the
    pose against the goal as well).
    """
    mobility = feedback.feedback.synchronized_feedback.mobility_command_feedback
    trajectory = mobility.se2_trajectory_feedback
    stopped = (
        trajectory.status == _Trajectory.STATUS_STOPPED
        and trajectory.body_movement_status != _Trajectory.BODY_STATUS_MOVING
    )
    if stopped:
        blocked = trajectory.final_goal_status == _Trajectory.FINAL_GOAL_STATUS_BLOCKED
        return "path blocked" if blocked else "done"
    if mobility.status == _Feedback.STATUS_PROCESSING:
        return None
    if mobility.status == _Feedback.STATUS_COMMAND_TIMED_OUT:
        return "resend"
    return f"command ended: {_Feedback.Status.Name(mobility.status)}"


def _moved(a: SE2, b: SE2) -> bool:
    return math.hypot(a.x - b.x, a.y - b.y) > _MOVED_METRES or abs(wrap_angle(a.yaw - b.yaw)) > _MOVED_RADIANS


def _estopped(state: robot_state_pb2.RobotState) -> bool:
    return any(e.state == robot_state_pb2.EStopState.STATE_ESTOPPED for e in state.estop_states)


class SpotRobot(SupervisedRobot):
    """A Spot on the LEGS grid. `anchor` is the map pose the robot stands at when connecting."""

    def __init__(self, world: World, settings: SpotSettings, anchor: MapPose | None = None) -> None:
        super().__init__(settings.safety)
        self.settings = settings
        self._world = world
        self._start_pose = anchor or map_pose_of(world, world.robot)
        self._map_T_odom = SE2()
        self._link: SpotLink | None = None
        self._link_lock = threading.Lock()  # guards swapping the link (connect, recovery, close)
        self._recovering = threading.Lock()  # one recovery at a time (watchdog or resume())
        self._last_state: robot_state_pb2.RobotState | None = None
        self._last_state_at: float | None = None
        self._last_body: SE2 | None = None  # odom_T_body in the last state
        self._connected = False
        self._next_check = 0.0  # monotonic time of the next lease / recovery check
        self._auto_recover = True  # False after a failure only the operator can fix
        self._recovery_fault: str | None = None

    # --- connect / close -------------------------------------------------------------------
    def connect(self) -> None:
        """Log in, sync time, take the lease, then the estop, and anchor the pose; no power.

        Nothing changes on the robot before the lease is ours; on failure what was done is
        undone and the error (naming the cause and the fix) is raised.
        """
        self._check_not_connected()
        link = SpotLink(self.settings)
        link.open()
        try:
            with self._link_lock:
                self._link = link
            self.set_anchor(self._start_pose)
        except BaseException:
            with self._link_lock:
                self._link = None
            link.abandon(return_lease=True, deregister_estop=True)
            raise
        self._connected, self._auto_recover, self._recovery_fault = True, True, None
        _LOG.info("connected to Spot at %s; estop: %s", self.settings.host, link.estop_note)
        self._start_supervision(WAITING_FOR_OPERATOR)  # nothing moves before the operator's Run

    def close(self) -> CloseReport:
        """Stop, sit and power off, deregister our estop endpoint, return the lease; bounded by
        `close_timeout` (plus about an RPC timeout). Reports what it could not do. Idempotent."""
        self._stop_supervision(join_timeout=min(0.5, self.settings.rpc_timeout))
        with self._link_lock:
            link, self._link = self._link, None
        if link is None:
            return CloseReport()
        state = self._last_state
        motors_may_be_on = state is None or state.power_state.motor_power_state == _MOTORS_ON
        report = CloseReport(tuple(link.shut_down(self.settings.close_timeout, motors_may_be_on)))
        self._connected, self._last_state, self._last_state_at = False, None, None
        if not report.ok:
            self._last_error = f"close: {report}"
            _LOG.warning("Spot close: %s", report)
        return report

    # --- the Robot interface ---------------------------------------------------------------
    def set_anchor(self, map_pose: MapPose) -> None:
        """Declare that the robot stands at `map_pose` now: aligns odometry to the map."""
        self._map_T_odom = SE2(map_pose.x, map_pose.y, map_pose.yaw) * self._odom_T_body().inverse()

    def pose(self) -> MapPose:
        return self._snap(self._odom_T_body())

    def look(self) -> LookResult:
        requests = [
            build_image_request(name, quality_percent=self.settings.image_quality)
            for name in self.settings.camera_sources
        ]
        with sdk_errors("get images"):
            responses = (
                self._linked().client(ImageClient).get_image(requests, timeout=self.settings.rpc_timeout * 2)
            )
            frames = tuple(self._frame(r) for r in responses)
        return LookResult(frames)

    def power_on(self) -> None:
        """Power the motors on (the operator asked): takes a free lease again, checks the estop."""
        link = self._ready_link("power on")
        link.ensure_lease()
        link.ensure_estop()
        link.power_on(self._fresh_state())

    def stand(self) -> None:
        """Power on if needed and stand (the operator asked). Does not leave PAUSED."""
        self.power_on()
        self._linked().stand()

    def sit(self) -> None:
        self.stop()
        self._linked().sit()

    # --- SupervisedRobot hooks -------------------------------------------------------------
    def _run_primitive(self, action: Action | None, cancel: threading.Event) -> PrimitiveResult:
        start = self._odom_T_body()
        here = self._snap(start)
        if action is not None and not action.is_move:  # LOOK and FIND do not move the body
            return PrimitiveResult(action, True, "", here)
        if not self._off_centre(start, here.grid):
            if action is None:
                return PrimitiveResult(None, True, "already on a cell centre", here)
            return self._move(action, here, cancel, start)
        centred = self._drive(None, here.grid, cancel, start)  # back to the nearest cell centre
        if action is None:
            return centred
        if not centred.ok:
            return replace(centred, action=action, reason=f"re-centring first failed: {centred.reason}")
        result = self._move(action, centred.pose or here, cancel, start)
        reason = f"re-centred first ({centred.reason})" + (f"; {result.reason}" if result.reason else "")
        return replace(result, reason=reason, recentred=True, moved=True)

    def _move(self, action: Action, here: MapPose, cancel: threading.Event, start: SE2) -> PrimitiveResult:
        """One cell along the body's x axis or a quarter turn, from the centre of `here`."""
        target = transition(self._world, here.grid, action)
        if target == here.grid:  # the map blocks it: nothing is sent
            return PrimitiveResult(action, True, "blocked", here, Outcome.BLOCKED)
        return self._drive(action, target, cancel, start)

    def _send_stop(self) -> None:
        link = self._link
        if link is not None:
            link.send_stop()

    def _check_faults(self) -> str | None:
        if self._link is None:
            return self._recover("not connected to the robot")
        try:
            state = self._fresh_state()
        except TokenRejected as exc:
            self._connected = False
            return self._recover(str(exc))
        except RobotError as exc:
            self._connected = False
            return str(exc)
        if not self._connected:
            self._reconnected()
        return self._state_fault(state)

    def _clear_faults(self) -> None:
        """resume(): bring the robot back (after a restart too), take a free lease again, check
        the estop, power on and stand."""
        if self._link is None:
            self._next_check, self._auto_recover = 0.0, True
            fault = self._recover("not connected to the robot")
            if self._link is None:
                raise RobotDisconnected(f"cannot resume: {fault}")
        if not self._connected:
            raise RobotDisconnected("cannot resume: the robot does not answer")
        self._wait_for_channels(timeout=2 * self.settings.rpc_timeout)
        self.stand()

    def _hardware_status(self) -> HardwareStatus:
        state, link = self._last_state, self._link
        if not self._connected or state is None or link is None:
            return HardwareStatus(False, False, False, False, None, self._last_state_at)
        battery = state.battery_states[0].charge_percentage.value if state.battery_states else None
        powered = state.power_state.motor_power_state == _MOTORS_ON
        return HardwareStatus(
            True, link.owns_lease(), _estopped(state), powered, battery, self._last_state_at
        )

    # --- driving ---------------------------------------------------------------------------
    def _goal_in_odom(self, target: Pose) -> SE2:
        """The centre and heading of a grid pose, in the odom (or vision) frame."""
        goal = map_pose_of(self._world, target)
        return self._map_T_odom.inverse() * SE2(goal.x, goal.y, goal.yaw)

    def _off_by(self, odom_T_body: SE2, goal: SE2) -> tuple[float, float] | None:
        """(metres, degrees) the body is from `goal`, or None when within the tolerances."""
        metres = math.hypot(odom_T_body.x - goal.x, odom_T_body.y - goal.y)
        degrees = math.degrees(abs(wrap_angle(odom_T_body.yaw - goal.yaw)))
        within = metres <= self.settings.goal_tolerance and degrees <= self.settings.yaw_tolerance_deg
        return None if within else (metres, degrees)

    def _off_centre(self, odom_T_body: SE2, cell: Pose) -> bool:
        """Whether the body is further from its cell's centre and grid heading than the tolerances."""
        return self._off_by(odom_T_body, self._goal_in_odom(cell)) is not None

    def _drive(
        self, action: Action | None, target: Pose, cancel: threading.Event, start: SE2
    ) -> PrimitiveResult:
        """Re-send a trajectory to the `target` grid pose until the robot stops there; succeed
        only if it stands at the goal within the tolerances. `action` None: a re-centring.

        Raises PrimitiveFault (saying whether the body moved) when the robot fails to answer."""
        goal = self._goal_in_odom(target)
        sent = [False]
        try:
            ok, outcome, reason = self._follow(action, goal, cancel, sent)
        except RobotError as exc:
            result = self._result(action, False, str(exc), Outcome.INTERRUPTED, start, sent[0])
            raise PrimitiveFault(str(exc), result) from exc
        result = self._result(action, ok, reason, outcome, start, sent[0])
        off = self._off_by(self._last_body, goal) if ok and self._last_body is not None else None
        if off is not None:  # the robot says it stopped, short of the goal (older robots)
            return replace(
                result,
                ok=False,
                outcome=Outcome.INTERRUPTED,
                reason=f"stopped {off[0]:.2f} m and {off[1]:.0f} deg from the goal",
            )
        if action is None and ok:
            gone = math.hypot(goal.x - start.x, goal.y - start.y)
            return replace(result, reason=f"re-centred: drove {gone:.2f} m to the cell centre")
        return result

    def _follow(
        self, action: Action | None, goal: SE2, cancel: threading.Event, sent: list[bool]
    ) -> tuple[bool, Outcome, str]:
        s, client = self.settings, self._linked().client(RobotCommandClient)
        what = action.name.lower() if action is not None else "re-centre"
        command = RobotCommandBuilder.synchro_se2_trajectory_point_command(
            goal.x, goal.y, goal.yaw, frame_name=s.pose_frame
        )
        deadline, next_send, command_id = time.monotonic() + s.primitive_timeout, 0.0, None
        while not cancel.is_set():
            now = time.monotonic()
            if now > deadline:
                self._send_stop()
                return False, Outcome.INTERRUPTED, f"timed out after {s.primitive_timeout:g} s"
            if now >= next_send:
                with sdk_errors(f"{what} command"):
                    command_id = client.robot_command(
                        command, end_time_secs=time.time() + s.command_horizon, timeout=s.rpc_timeout
                    )
                sent[0], next_send = True, now + s.resend_period
            with sdk_errors(f"{what} feedback"):
                outcome = trajectory_outcome(client.robot_command_feedback(command_id, timeout=s.rpc_timeout))
            if outcome == "done":
                return True, Outcome.DONE, ""
            if outcome == "resend":
                next_send = 0.0
            elif outcome is not None:
                self._send_stop()
                return False, Outcome.BLOCKED if outcome == "path blocked" else Outcome.INTERRUPTED, outcome
            cancel.wait(s.poll_period)
        return False, Outcome.INTERRUPTED, "stopped"

    def _result(
        self, action: Action | None, ok: bool, reason: str, outcome: Outcome, start: SE2, sent: bool
    ) -> PrimitiveResult:
        """The result with where the body is now; `moved` from the pose, else from whether a
        command reached the robot (when the robot does not answer)."""
        try:
            body = self._odom_T_body()
        except RobotError:
            return PrimitiveResult(action, ok, reason, None, outcome, moved=sent, needs_recentre=sent)
        here = self._snap(body)
        return PrimitiveResult(
            action,
            ok,
            reason,
            here,
            outcome,
            moved=_moved(start, body),
            needs_recentre=self._off_centre(body, here.grid),
        )

    # --- state, faults and recovery --------------------------------------------------------
    def _linked(self) -> SpotLink:
        link = self._link
        if link is None:
            raise RobotDisconnected(self._recovery_fault or "not connected to a Spot")
        return link

    def _ready_link(self, what: str) -> SpotLink:
        if self._link is None or not self._connected:
            raise RobotDisconnected(
                f"cannot {what}: the robot does not answer"
                + (f" ({self._recovery_fault})" if self._recovery_fault else "")
            )
        return self._link

    def _fresh_state(self) -> robot_state_pb2.RobotState:
        state = self._linked().robot_state()
        self._last_body = self._body_of(state)
        self._last_state, self._last_state_at = state, time.time()
        return state

    def _body_of(self, state: robot_state_pb2.RobotState) -> SE2:
        snapshot = state.kinematic_state.transforms_snapshot
        se2 = get_se2_a_tform_b(snapshot, self.settings.pose_frame, BODY_FRAME_NAME)
        if se2 is None:
            raise RobotError(f"robot state has no transform from {self.settings.pose_frame!r} to body")
        return SE2(se2.x, se2.y, se2.angle)

    def _odom_T_body(self) -> SE2:
        self._fresh_state()
        assert self._last_body is not None
        return self._last_body

    def _snap(self, odom_T_body: SE2) -> MapPose:
        body = self._map_T_odom * odom_T_body
        return snap_to_grid(self._world, body.x, body.y, body.yaw)

    def _state_fault(self, state: robot_state_pb2.RobotState) -> str | None:
        if _estopped(state):
            names = [
                e.name for e in state.estop_states if e.state == robot_state_pb2.EStopState.STATE_ESTOPPED
            ]
            return f"estop tripped ({', '.join(names)}): release it, then press Resume"
        if not self._linked().owns_lease():
            return self._lease_fault()
        if state.power_state.motor_power_state != _MOTORS_ON:
            return "motors powered off: press Stand or Run to power them on"
        return None

    def _lease_fault(self) -> str:
        """Our lease is gone: a restart (a new lease epoch) is recovered; else say who holds it."""
        fault = self._recovery_fault or "lease lost: another client took the robot"
        if time.monotonic() < self._next_check:
            return fault
        self._next_check = time.monotonic() + self.settings.recovery_period
        link = self._linked()
        try:
            if link.robot_restarted():
                with self._recovery_turn() as mine:
                    return self._rebuild() if mine else fault
            owner = link.lease_owner()
        except RobotError as exc:
            return f"lease lost ({exc})"
        if owner is not None and not owner.client_name:
            self._recovery_fault = (
                "lease lost: nobody holds it now (ours timed out): press Resume to take it again"
            )
        else:
            holder = owner_name(owner) if owner is not None else "another client"
            self._recovery_fault = (
                f"lease lost: {holder} holds the robot's lease; release it there, then press Resume"
            )
        return self._recovery_fault

    def _recover(self, why: str) -> str | None:
        """Log in again after a rejected token; rebuild the link if the robot restarted. Returns
        the fault that remains (None once the token is renewed and nothing else changed)."""
        if self._closing.is_set() or not self._auto_recover or time.monotonic() < self._next_check:
            return self._recovery_fault or why
        self._next_check = time.monotonic() + self.settings.recovery_period
        with self._recovery_turn() as mine:
            if not mine:  # the watchdog and resume() both try: one at a time
                return self._recovery_fault or why
            link = self._link
            try:
                if link is not None:
                    link.authenticate()
                    if not (link.robot_restarted() or link.estop_lost()):
                        self._recovery_fault = None
                        _LOG.info("Spot token renewed with a fresh login")
                        return None
                return self._rebuild()
            except RobotError as exc:  # retried while the robot does not answer; else the operator's fix
                self._auto_recover = isinstance(exc, RobotDisconnected)
                self._recovery_fault = f"{why}; logging in again failed: {exc}"
                self._explain_pause(self._recovery_fault)
                return self._recovery_fault

    @contextmanager
    def _recovery_turn(self) -> Iterator[bool]:
        """Whether this thread may recover the link now (no other thread is at it)."""
        mine = self._recovering.acquire(blocking=False)
        try:
            yield mine
        finally:
            if mine:
                self._recovering.release()

    def _rebuild(self, why: str = "the robot restarted") -> str:
        """Bring a fresh link up to a restarted robot (login, time sync, lease, estop; motors
        stay off), re-anchored where the robot stood. Returns the news for the operator."""
        old_map_pose = self._map_T_odom * self._last_body if self._last_body is not None else None
        with self._link_lock:
            old, self._link = self._link, None
        if old is not None:
            old.abandon(return_lease=False, deregister_estop=False, wait=0.0)
        self._connected = False
        link = SpotLink(self.settings)
        try:
            link.open()
            state = link.robot_state()
            body = self._body_of(state)
        except RobotError as exc:
            link.abandon(return_lease=True, deregister_estop=True)
            self._auto_recover = isinstance(exc, RobotDisconnected)
            self._recovery_fault = f"{why}; bringing it up again failed: {exc}"
            self._explain_pause(self._recovery_fault)
            return self._recovery_fault
        with self._link_lock:
            closing = self._closing.is_set()
            if not closing:
                self._link = link
        if closing:
            link.abandon(return_lease=True, deregister_estop=True)
            return why
        if old_map_pose is not None:  # odometry started again: the body stands where it stood
            self._map_T_odom = old_map_pose * body.inverse()
        self._last_state, self._last_state_at, self._last_body = state, time.time(), body
        self._connected, self._recovery_fault = True, None
        news = (
            f"{why}: LEGS logged in again and holds the lease (estop: {link.estop_note}); "
            "the motors are off: press Run to power on and stand"
        )
        _LOG.warning("Spot: %s", news)
        self._explain_pause(news)
        return news

    def _reconnected(self) -> None:
        """The robot answers again: restart time sync (its thread ends on errors). Stay PAUSED."""
        _LOG.info("Spot answers again; staying paused until the operator resumes")
        self._connected = True
        self._linked().robot.start_time_sync()

    def _wait_for_channels(self, timeout: float) -> None:
        """Wait until every service channel is connected again (each reconnects on its own)."""
        for authority, channel in list(self._linked().robot.channels_by_authority.items()):
            try:
                grpc.channel_ready_future(channel).result(timeout=timeout)
            except grpc.FutureTimeoutError as exc:
                raise RobotDisconnected(f"cannot resume: {authority} does not answer") from exc

    def _frame(self, response: image_pb2.ImageResponse) -> CameraFrame:
        shot = response.shot
        odom_T_camera = get_a_tform_b(
            shot.transforms_snapshot, self.settings.pose_frame, shot.frame_name_image_sensor
        )
        if odom_T_camera is None:
            raise RobotError(f"camera {response.source.name!r}: no transform to {self.settings.pose_frame!r}")
        converter = self._linked().robot.time_sync.endpoint.get_robot_time_converter()
        return CameraFrame(
            response.source.name,
            decode_image(shot.image),
            intrinsics_of(response.source),
            self._map_T_odom.matrix() @ odom_T_camera.to_matrix(),
            converter.local_seconds_from_robot_timestamp(shot.acquisition_time),
        )
