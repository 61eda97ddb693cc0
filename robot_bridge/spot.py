"""Boston Dynamics Spot over the official SDK (bosdyn-client 5.2.0).

connect(): authenticate, time sync, estop endpoint + keep-alive, lease + keep-alive, power on,
stand, and anchor the robot's odometry to the map. Primitives are trajectory commands to the
target cell's centre and heading (one cell along the body's x axis, or a 90-degree turn, snapped
to the grid so that odometry drift does not add up), expressed in the odom (or vision) frame and
re-sent every `resend_period` seconds with an end time `command_horizon` (about 1 s) ahead in the
robot's clock: if we go quiet, the robot stops by itself within a second.

Every call here blocks on the network: callers on an event loop run them in worker threads.
Credentials come from SpotSettings, filled from the environment by `SpotSettings.from_env()`.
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
from typing import TypeVar

import cv2
import grpc
import numpy as np
from bosdyn.api import basic_command_pb2, image_pb2, robot_command_pb2, robot_state_pb2
from bosdyn.client import create_standard_sdk
from bosdyn.client.common import BaseClient
from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive
from bosdyn.client.exceptions import Error as SdkError
from bosdyn.client.exceptions import LeaseUseError, RpcError
from bosdyn.client.frame_helpers import BODY_FRAME_NAME, get_a_tform_b, get_se2_a_tform_b
from bosdyn.client.image import ImageClient, build_image_request
from bosdyn.client.lease import Error as LeaseWalletError
from bosdyn.client.lease import LeaseClient, LeaseKeepAlive, LeaseState, ResourceAlreadyClaimedError
from bosdyn.client.robot import Robot as SdkRobot
from bosdyn.client.robot_command import (
    NotPoweredOnError,
    RobotCommandBuilder,
    RobotCommandClient,
    blocking_sit,
    blocking_stand,
)
from bosdyn.client.robot_state import RobotStateClient
from bosdyn.client.sdk import Sdk

from legs_core.domain import Action, transition
from legs_core.world import World

from .base import (
    CameraFrame,
    EstopTripped,
    LeaseLost,
    LookResult,
    MapPose,
    PrimitiveResult,
    RobotDisconnected,
    RobotError,
)
from .geometry import SE2, map_pose_of, snap_to_grid, wrap_angle
from .safety import HardwareStatus, SafetySettings, SupervisedRobot

_LOG = logging.getLogger(__name__)
_Client = TypeVar("_Client", bound=BaseClient)
_BACKOFF_OPTIONS = [("grpc.initial_reconnect_backoff_ms", 250), ("grpc.min_reconnect_backoff_ms", 250),
                    ("grpc.max_reconnect_backoff_ms", 1000)]
_BOOTSTRAP_AUTHORITIES = ("auth.spot.robot", "api.spot.robot", "id.spot.robot")
_Feedback = basic_command_pb2.RobotCommandFeedbackStatus
_Trajectory = basic_command_pb2.SE2TrajectoryCommand.Feedback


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
    rpc_timeout: float = 1.5
    primitive_timeout: float = 20.0
    goal_tolerance: float = 0.15  # metres from the target cell's centre that count as arrived
    yaw_tolerance_deg: float = 10.0
    register_estop: bool = True
    estop_timeout: float = 9.0
    safety: SafetySettings = field(default_factory=lambda: SafetySettings(watchdog_period=0.2))

    def __post_init__(self) -> None:
        if not 0 < self.command_horizon <= 2.0:
            raise RobotError("Spot settings: command_horizon must be in (0, 2] seconds, "
                             f"not {self.command_horizon:g}")
        if not 0 < self.resend_period < self.command_horizon:
            raise RobotError("Spot settings: resend_period must be in (0, command_horizon), "
                             f"not {self.resend_period:g}")
        if self.pose_frame not in ("odom", "vision"):
            raise RobotError(f"Spot settings: pose_frame must be 'odom' or 'vision', not {self.pose_frame!r}")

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
        settings = cls(env["SPOT_HOST"], env["SPOT_USERNAME"], env["SPOT_PASSWORD"],
                       int(port) if port else None, env.get("SPOT_CA") or None)
        return replace(settings, **overrides)  # type: ignore[arg-type]


@contextmanager
def sdk_errors(what: str) -> Iterator[None]:
    """Turn SDK exceptions into the bridge's: RobotDisconnected, LeaseLost, RobotError."""
    try:
        yield
    except (LeaseUseError, LeaseWalletError) as exc:
        raise LeaseLost(f"{what}: lease lost ({type(exc).__name__})") from exc
    except NotPoweredOnError as exc:
        raise RobotError(f"{what}: the motors are off") from exc
    except RpcError as exc:
        raise RobotDisconnected(f"{what}: robot not responding ({type(exc).__name__})") from exc
    except SdkError as exc:
        raise RobotError(f"{what}: {type(exc).__name__}: {exc}") from exc


def decode_image(image: image_pb2.Image) -> np.ndarray:
    """An SDK Image (JPEG, or RAW grey/RGB/RGBA 8-bit) as an RGB uint8 array (H, W, 3)."""
    if image.format == image_pb2.Image.FORMAT_JPEG:
        decoded = cv2.imdecode(np.frombuffer(image.data, dtype=np.uint8), cv2.IMREAD_COLOR)
        if decoded is None:
            raise RobotError(f"camera image ({image.cols}x{image.rows}) is not a decodable JPEG")
        return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
    channels = {image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U8: 1, image_pb2.Image.PIXEL_FORMAT_RGB_U8: 3,
                image_pb2.Image.PIXEL_FORMAT_RGBA_U8: 4}.get(image.pixel_format)
    if image.format != image_pb2.Image.FORMAT_RAW or channels is None:
        raise RobotError(f"unsupported camera image (format {image.format}, pixels {image.pixel_format})")
    pixels = np.frombuffer(image.data, dtype=np.uint8).reshape(image.rows, image.cols, channels)
    return np.repeat(pixels, 3, axis=2) if channels == 1 else pixels[:, :, :3].copy()


def intrinsics_of(source: image_pb2.ImageSource) -> np.ndarray:
    """The 3x3 pinhole matrix K of an image source."""
    if not source.HasField("pinhole"):
        raise RobotError(f"camera source {source.name!r} reports no pinhole intrinsics")
    k = source.pinhole.intrinsics
    return np.array([[k.focal_length.x, k.skew.x, k.principal_point.x],
                     [0.0, k.focal_length.y, k.principal_point.y], [0.0, 0.0, 1.0]])


def trajectory_outcome(feedback: robot_command_pb2.RobotCommandFeedbackResponse) -> str | None:
    """'done', None while still going, 'resend' when the end time lapsed, else a failure reason.

    STATUS_STOPPED means the robot stopped at the end of the trajectory or because it believes it
    cannot get there; final_goal_status tells which (UNKNOWN on older robots: the caller checks the
    pose against the goal as well).
    """
    mobility = feedback.feedback.synchronized_feedback.mobility_command_feedback
    trajectory = mobility.se2_trajectory_feedback
    stopped = (trajectory.status == _Trajectory.STATUS_STOPPED
               and trajectory.body_movement_status != _Trajectory.BODY_STATUS_MOVING)
    if stopped:
        blocked = trajectory.final_goal_status == _Trajectory.FINAL_GOAL_STATUS_BLOCKED
        return "path blocked" if blocked else "done"
    if mobility.status == _Feedback.STATUS_PROCESSING:
        return None
    if mobility.status == _Feedback.STATUS_COMMAND_TIMED_OUT:
        return "resend"
    return f"command ended: {_Feedback.Status.Name(mobility.status)}"


class SpotRobot(SupervisedRobot):
    """A Spot on the LEGS grid. `anchor` is the map pose the robot stands at when connecting."""

    def __init__(self, world: World, settings: SpotSettings, anchor: MapPose | None = None) -> None:
        super().__init__(settings.safety)
        self.settings = settings
        self._world = world
        self._start_pose = anchor or map_pose_of(world, world.robot)
        self._map_T_odom = SE2()
        self._sdk: Sdk | None = None
        self._robot: SdkRobot | None = None
        self._lease_keepalive: LeaseKeepAlive | None = None
        self._estop_keepalive: EstopKeepAlive | None = None
        self._last_state: robot_state_pb2.RobotState | None = None
        self._connected = False

    # --- connect / close -------------------------------------------------------------------
    def connect(self) -> None:
        """Authenticate, sync time, take estop + lease, power on, stand, anchor the pose.

        On failure everything already started is shut down again and the error is raised.
        """
        self._check_not_connected()
        try:
            self._bring_up()
            self.set_anchor(self._start_pose)
        except BaseException:
            self._teardown()
            raise
        self._start_supervision()

    def close(self) -> None:
        """Stop, sit, power off, return the lease and stop the keep-alives. Best effort, idempotent."""
        self._stop_supervision()
        if self._robot is None:
            return
        for step in (self._send_stop, self._sit_now, self._power_off):
            try:
                step()
            except (RobotError, SdkError) as exc:
                _LOG.warning("shutdown step %s failed: %s", step.__name__, exc)
        self._teardown()

    def _bring_up(self) -> None:
        s = self.settings
        with sdk_errors("connect"):
            self._sdk = create_standard_sdk(s.client_name, cert_resource_glob=s.ca_path)
            self._robot = robot = self._sdk.create_robot(s.host)
            if s.port is not None:
                robot.update_secure_channel_port(s.port)
            for authority in _BOOTSTRAP_AUTHORITIES:
                robot.ensure_secure_channel(authority, options=list(_BACKOFF_OPTIONS))
            robot.authenticate(s.username, s.password, timeout=s.rpc_timeout * 4)
            robot.time_sync.wait_for_sync(timeout_sec=10)
            self._connected = True
            if s.register_estop:
                self._start_estop()
            self._start_lease()
            robot.power_on(timeout_sec=20, update_frequency=10)
            blocking_stand(self._client(RobotCommandClient), timeout_sec=10, update_frequency=10)

    def _teardown(self) -> None:
        """Stop the keep-alives (returning the lease), time sync and token threads; drop the robot."""
        for keepalive in (self._lease_keepalive, self._estop_keepalive):
            if keepalive is not None:
                keepalive.shutdown()
        if self._sdk is not None:
            self._sdk.clear_robots()
        # The channels close when the last reference goes; closing them here would race gRPC's
        # connectivity poller that _wait_for_channels may have started.
        self._sdk, self._robot, self._lease_keepalive, self._estop_keepalive = None, None, None, None
        self._connected, self._last_state = False, None

    def _start_estop(self) -> None:
        endpoint = EstopEndpoint(self._client(EstopClient), self.settings.client_name,
                                 self.settings.estop_timeout)
        endpoint.force_simple_setup()
        self._estop_keepalive = EstopKeepAlive(endpoint, rpc_timeout_seconds=self.settings.rpc_timeout)

    def _start_lease(self) -> None:
        try:
            self._lease_keepalive = LeaseKeepAlive(self._client(LeaseClient), must_acquire=True,
                                                   return_at_exit=True, rpc_interval_seconds=1.0)
        except ResourceAlreadyClaimedError as exc:
            raise LeaseLost("the robot's lease is held by another client (release it on the tablet)") from exc

    # --- the Robot interface ---------------------------------------------------------------
    def set_anchor(self, map_pose: MapPose) -> None:
        """Declare that the robot stands at `map_pose` now: aligns odometry to the map."""
        self._map_T_odom = SE2(map_pose.x, map_pose.y, map_pose.yaw) * self._odom_T_body().inverse()

    def pose(self) -> MapPose:
        return snap_to_grid(self._world, *self._map_pose_xyyaw(self._odom_T_body()))

    def look(self) -> LookResult:
        requests = [build_image_request(name, quality_percent=self.settings.image_quality)
                    for name in self.settings.camera_sources]
        with sdk_errors("get images"):
            responses = self._client(ImageClient).get_image(requests, timeout=self.settings.rpc_timeout * 2)
            frames = tuple(self._frame(r) for r in responses)
        return LookResult(frames)

    def stand(self) -> None:
        with sdk_errors("stand"):
            blocking_stand(self._client(RobotCommandClient), timeout_sec=10, update_frequency=10)

    def sit(self) -> None:
        self.stop()
        self._sit_now()

    # --- SupervisedRobot hooks -------------------------------------------------------------
    def _run_primitive(self, action: Action, cancel: threading.Event) -> PrimitiveResult:
        if not action.is_move:  # LOOK and FIND do not move the body
            return PrimitiveResult(action, True, "", self.pose())
        start = self.pose()
        target = transition(self._world, start.grid, action)
        if target == start.grid:
            return PrimitiveResult(action, True, "blocked", start)
        goal = map_pose_of(self._world, target)
        return self._drive(action, self._map_T_odom.inverse() * SE2(goal.x, goal.y, goal.yaw), cancel)

    def _send_stop(self) -> None:
        if self._robot is not None:
            with sdk_errors("stop"):
                self._client(RobotCommandClient).robot_command(RobotCommandBuilder.stop_command(),
                                                              timeout=self.settings.rpc_timeout)

    def _check_faults(self) -> str | None:
        try:
            with sdk_errors("robot state"):
                state = self._client(RobotStateClient).get_robot_state(timeout=self.settings.rpc_timeout)
        except RobotError as exc:
            self._connected = False
            return str(exc)
        if not self._connected:
            self._reconnected()
        self._last_state = state
        return self._state_fault(state)

    def _clear_faults(self) -> None:
        if not self._connected:
            raise RobotDisconnected("cannot resume: the robot does not answer")
        self._wait_for_channels(timeout=2 * self.settings.rpc_timeout)
        if not self._owns_lease():
            with sdk_errors("reacquire lease"):
                try:
                    self._client(LeaseClient).acquire()
                except ResourceAlreadyClaimedError as exc:
                    raise LeaseLost("cannot resume: another client holds the lease") from exc
        state = self._fresh_state()
        if _estopped(state):
            raise EstopTripped("cannot resume: an estop is engaged; release it first")
        with sdk_errors("power on and stand"):
            if state.power_state.motor_power_state != robot_state_pb2.PowerState.STATE_ON:
                self._sdk_robot().power_on(timeout_sec=20, update_frequency=10)
            blocking_stand(self._client(RobotCommandClient), timeout_sec=10, update_frequency=10)

    def _hardware_status(self) -> HardwareStatus:
        state = self._last_state
        if state is None:
            return HardwareStatus(self._connected, self._owns_lease(), False, False)
        battery = state.battery_states[0].charge_percentage.value if state.battery_states else None
        powered = state.power_state.motor_power_state == robot_state_pb2.PowerState.STATE_ON
        return HardwareStatus(self._connected, self._owns_lease(), _estopped(state), powered, battery)

    # --- internals -------------------------------------------------------------------------
    def _sdk_robot(self) -> SdkRobot:
        if self._robot is None:
            raise RobotDisconnected("not connected to a Spot")
        return self._robot

    def _client(self, client_type: type[_Client]) -> _Client:
        name = getattr(client_type, "default_service_name")  # noqa: B009 (the SDK's class attribute)
        return self._sdk_robot().ensure_client(name, options=list(_BACKOFF_OPTIONS))

    def _drive(self, action: Action, goal_odom: SE2, cancel: threading.Event) -> PrimitiveResult:
        """Re-send a trajectory to `goal_odom` with a short end time until the robot stops there."""
        s, client = self.settings, self._client(RobotCommandClient)
        command = RobotCommandBuilder.synchro_se2_trajectory_point_command(
            goal_odom.x, goal_odom.y, goal_odom.yaw, frame_name=s.pose_frame)
        deadline, next_send, command_id = time.monotonic() + s.primitive_timeout, 0.0, None
        while not cancel.is_set():
            now = time.monotonic()
            if now > deadline:
                self._send_stop()
                reason = f"timed out after {s.primitive_timeout:g} s"
                return PrimitiveResult(action, False, reason, self.pose())
            if now >= next_send:
                with sdk_errors(f"{action.name.lower()} command"):
                    command_id = client.robot_command(command, end_time_secs=time.time() + s.command_horizon,
                                                      timeout=s.rpc_timeout)
                next_send = now + s.resend_period
            with sdk_errors(f"{action.name.lower()} feedback"):
                outcome = trajectory_outcome(client.robot_command_feedback(command_id, timeout=s.rpc_timeout))
            if outcome == "done":
                return self._arrived(action, goal_odom)
            if outcome == "resend":
                next_send = 0.0
            elif outcome is not None:
                self._send_stop()
                return PrimitiveResult(action, False, outcome, self.pose())
            cancel.wait(s.poll_period)
        return PrimitiveResult(action, False, "stopped", self.pose())

    def _arrived(self, action: Action, goal_odom: SE2) -> PrimitiveResult:
        """The robot says it stopped: succeed only if it stands at the goal, within tolerance."""
        body = self._odom_T_body()
        off_by = math.hypot(body.x - goal_odom.x, body.y - goal_odom.y)
        turned_off_by = math.degrees(abs(wrap_angle(body.yaw - goal_odom.yaw)))
        pose = snap_to_grid(self._world, *self._map_pose_xyyaw(body))
        if off_by > self.settings.goal_tolerance or turned_off_by > self.settings.yaw_tolerance_deg:
            reason = f"stopped {off_by:.2f} m and {turned_off_by:.0f} deg from the goal"
            return PrimitiveResult(action, False, reason, pose)
        return PrimitiveResult(action, True, "", pose)

    def _map_pose_xyyaw(self, odom_T_body: SE2) -> tuple[float, float, float]:
        body = self._map_T_odom * odom_T_body
        return body.x, body.y, body.yaw

    def _frame(self, response: image_pb2.ImageResponse) -> CameraFrame:
        shot = response.shot
        odom_T_camera = get_a_tform_b(shot.transforms_snapshot, self.settings.pose_frame,
                                      shot.frame_name_image_sensor)
        if odom_T_camera is None:
            raise RobotError(f"camera {response.source.name!r}: no transform to {self.settings.pose_frame!r}")
        converter = self._sdk_robot().time_sync.endpoint.get_robot_time_converter()
        return CameraFrame(response.source.name, decode_image(shot.image), intrinsics_of(response.source),
                           self._map_T_odom.matrix() @ odom_T_camera.to_matrix(),
                           converter.local_seconds_from_robot_timestamp(shot.acquisition_time))

    def _fresh_state(self) -> robot_state_pb2.RobotState:
        with sdk_errors("robot state"):
            state = self._client(RobotStateClient).get_robot_state(timeout=self.settings.rpc_timeout)
        self._last_state = state
        return state

    def _odom_T_body(self) -> SE2:
        snapshot = self._fresh_state().kinematic_state.transforms_snapshot
        se2 = get_se2_a_tform_b(snapshot, self.settings.pose_frame, BODY_FRAME_NAME)
        if se2 is None:
            raise RobotError(f"robot state has no transform from {self.settings.pose_frame!r} to body")
        return SE2(se2.x, se2.y, se2.angle)

    def _owns_lease(self) -> bool:
        if self._robot is None:
            return False
        try:
            return self._robot.lease_wallet.get_lease_state().lease_status is LeaseState.Status.SELF_OWNER
        except LeaseWalletError:
            return False

    def _state_fault(self, state: robot_state_pb2.RobotState) -> str | None:
        if _estopped(state):
            return "estop tripped"
        if not self._owns_lease():
            return "lease lost: another client took the robot"
        if state.power_state.motor_power_state != robot_state_pb2.PowerState.STATE_ON:
            return "motors powered off"
        return None

    def _reconnected(self) -> None:
        """The robot answers again: restart time sync (its thread ends on errors). Stay PAUSED."""
        _LOG.info("Spot answers again; staying paused until the operator resumes")
        self._connected = True
        self._sdk_robot().start_time_sync()

    def _wait_for_channels(self, timeout: float) -> None:
        """Wait until every service channel is connected again (each reconnects on its own)."""
        for authority, channel in list(self._sdk_robot().channels_by_authority.items()):
            try:
                grpc.channel_ready_future(channel).result(timeout=timeout)
            except grpc.FutureTimeoutError as exc:
                raise RobotDisconnected(f"cannot resume: {authority} does not answer") from exc

    def _sit_now(self) -> None:
        with sdk_errors("sit"):
            blocking_sit(self._client(RobotCommandClient), timeout_sec=10, update_frequency=10)

    def _power_off(self) -> None:
        with sdk_errors("power off"):
            self._sdk_robot().power_off(cut_immediately=False, timeout_sec=20, update_frequency=10)


def _estopped(state: robot_state_pb2.RobotState) -> bool:
    return any(e.state == robot_state_pb2.EStopState.STATE_ESTOPPED for e in state.estop_states)

