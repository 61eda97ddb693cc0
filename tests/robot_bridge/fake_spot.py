"""A fake Spot: a gRPC server on 127.0.0.1 that speaks the Spot API, for tests.

It implements the services a LEGS session touches (auth, directory, robot id, time sync, lease,
estop, power, robot command, robot state, image) on bosdyn-api's servicer classes, over TLS, with
its clock `clock_offset` seconds ahead of ours, a planar pose model driven by trajectory commands
that honours their end times, synthetic camera images and fault hooks: `drop()`/`restore()` the
connection, `steal_lease()`, `trip_estop()`, `stall(method, seconds)`, `freeze(seconds)` (every
call stalls), `block_path()`, `restart()` (a new robot process on the same address: new token,
lease epoch and clock, estop configuration and motors reset), `expire_token()`.
Other clients (a tablet, in the tests) talk to it through the real SDK like LEGS does.

Everything the fake receives is recorded in `commands` so tests can assert what reached the robot.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from concurrent import futures
from dataclasses import dataclass
from typing import TypeAlias, TypeVar

import cv2
import grpc
import numpy as np
from bosdyn.api import (
    auth_pb2,
    auth_service_pb2_grpc,
    basic_command_pb2,
    directory_pb2,
    directory_service_pb2_grpc,
    estop_pb2,
    estop_service_pb2_grpc,
    geometry_pb2,
    header_pb2,
    image_pb2,
    image_service_pb2_grpc,
    lease_pb2,
    lease_service_pb2_grpc,
    power_pb2,
    power_service_pb2_grpc,
    robot_command_pb2,
    robot_command_service_pb2_grpc,
    robot_id_pb2,
    robot_id_service_pb2_grpc,
    robot_state_pb2,
    robot_state_service_pb2_grpc,
    time_sync_pb2,
    time_sync_service_pb2_grpc,
)
from bosdyn.client.lease import Lease, test_active_lease
from bosdyn.client.math_helpers import SE3Pose
from bosdyn.util import nsec_to_timestamp, set_timestamp_from_nsec, timestamp_to_nsec
from fake_estop import EstopSystem
from google.protobuf import wrappers_pb2
from google.protobuf.message import Message

from legs_core.world import World
from robot_bridge.geometry import SE2, optical_camera_pose
from robot_bridge.sim import PinholeCamera, render_scene

SERVICES = {  # name: (type, servicer base, add function)
    "auth": ("bosdyn.api.AuthService", auth_service_pb2_grpc.add_AuthServiceServicer_to_server),
    "directory": (
        "bosdyn.api.DirectoryService",
        directory_service_pb2_grpc.add_DirectoryServiceServicer_to_server,
    ),
    "robot-id": ("bosdyn.api.RobotIdService", robot_id_service_pb2_grpc.add_RobotIdServiceServicer_to_server),
    "time-sync": (
        "bosdyn.api.TimeSyncService",
        time_sync_service_pb2_grpc.add_TimeSyncServiceServicer_to_server,
    ),
    "lease": ("bosdyn.api.LeaseService", lease_service_pb2_grpc.add_LeaseServiceServicer_to_server),
    "estop": ("bosdyn.api.EstopService", estop_service_pb2_grpc.add_EstopServiceServicer_to_server),
    "power": ("bosdyn.api.PowerService", power_service_pb2_grpc.add_PowerServiceServicer_to_server),
    "robot-command": (
        "bosdyn.api.RobotCommandService",
        robot_command_service_pb2_grpc.add_RobotCommandServiceServicer_to_server,
    ),
    "robot-state": (
        "bosdyn.api.RobotStateService",
        robot_state_service_pb2_grpc.add_RobotStateServiceServicer_to_server,
    ),
    "image": ("bosdyn.api.ImageService", image_service_pb2_grpc.add_ImageServiceServicer_to_server),
}
UNAUTHENTICATED_METHODS = {"GetAuthToken", "GetRobotId"}
CAMERA_SOURCES = ("frontleft_fisheye_image", "frontright_fisheye_image")
CAMERA = PinholeCamera(width=320, height=240, fov_deg=100.0)
# the camera frame relative to the body, OpenCV optical axes, 15 degrees down
BODY_T_CAMERA = optical_camera_pose(0.4, 0.0, 0.1, 0.0, math.radians(15))
_Response = TypeVar("_Response", bound=Message)
_Handler: TypeAlias = grpc.RpcMethodHandler | None
BODY_HEIGHT = 0.5  # the body frame above the floor (and odom's origin)


@dataclass
class Command:
    """One RobotCommand as the fake saw it. Times are in the fake robot's clock."""

    id: int
    kind: str  # trajectory, stop, stand, sit, safe_power_off
    client: str
    received: float
    accepted: bool
    status: str
    end_time: float | None = None
    goal: SE2 | None = None
    frame: str = ""


@dataclass
class _Motion:
    command: Command
    goal_odom: SE2
    at_goal: bool = False


class FakeSpot:
    """The fake robot. `start()` binds 127.0.0.1 on a free port; TLS cert/key as PEM bytes."""

    def __init__(
        self,
        cert_pem: bytes,
        key_pem: bytes,
        *,
        clock_offset: float = 3600.0,
        username: str = "operator",
        password: str = "s3cret",
        scene: World | None = None,
        scene_pose: SE2 | None = None,
        speed: float = 2.0,
        turn_rate: float = 4.0,
    ) -> None:
        self.cert_pem, self.key_pem = cert_pem, key_pem
        self.clock_offset = clock_offset
        self.username, self.password = username, password
        self.scene = scene
        self.odom_T_vision = SE2(3.0, -2.0, 0.7)  # a vision frame that differs from odom
        self.speed, self.turn_rate = speed, turn_rate
        self.restarts = 0
        self.token = "fake-token-1"
        self.port = 0
        self.commands: list[Command] = []
        self.calls: list[str] = []
        self.client_calls: list[tuple[str, str]] = []  # (client name, method)
        self.max_horizon = 0.0  # the largest end_time - receive time seen, robot clock
        self.lock = threading.RLock()
        self.odom_T_body = SE2(10.0, 5.0, 0.3)
        # where odometry lies in the scene's map: the body starts at `scene_pose` in the map
        self.map_T_odom = (scene_pose or SE2()) * self.odom_T_body.inverse()
        self.motors_on = False
        self.standing = False
        self.motion: _Motion | None = None
        self.path_blocked = self.report_blocked = False
        self.lease: Lease | None = None
        self.lease_owner = lease_pb2.LeaseOwner()
        self.lease_epoch = "fake-epoch-0"
        self.lease_sequence = 0
        self.estop = EstopSystem(self.robot_time)
        self._stalls: dict[str, list[float]] = {}
        self._frozen_until = 0.0
        self.unimplemented: set[str] = set()  # methods this robot does not offer (UNIMPLEMENTED)
        self.token_rejection = grpc.StatusCode.UNAUTHENTICATED  # CANCELLED: an HTTP 401 from a proxy
        self._thaw = threading.Event()  # set when the server stops: stalled calls end at once
        self._last_advance = self.robot_time()
        self._server: grpc.Server | None = None
        self._command_ids = 0

    # --- lifecycle and fault hooks ---------------------------------------------------------
    def start(self) -> int:
        server = grpc.server(futures.ThreadPoolExecutor(max_workers=32), interceptors=[_Gate(self)])
        servicer = _Servicer(self)
        for _type, add in SERVICES.values():
            add(servicer, server)
        creds = grpc.ssl_server_credentials([(self.key_pem, self.cert_pem)])
        self.port = server.add_secure_port(f"127.0.0.1:{self.port}", creds)
        self._thaw.clear()
        server.start()
        self._server = server
        return self.port

    def stop(self) -> None:
        self._thaw.set()
        if self._server is not None:
            self._server.stop(grace=None)
            self._server = None

    def drop(self) -> None:
        """The network goes away: close the server and every connection to it."""
        self.stop()

    def restore(self) -> None:
        """The network comes back on the same port."""
        self.start()

    def stall(self, method: str, seconds: float, count: int = 1) -> None:
        """Hold the next `count` calls of `method` (e.g. 'RobotCommand') for `seconds` each."""
        with self.lock:
            self._stalls.setdefault(method, []).extend([seconds] * count)

    def freeze(self, seconds: float) -> None:
        """The robot stops answering: every call that arrives in the next `seconds` is held until
        then (and carried out after, as a late request would be)."""
        with self.lock:
            self._frozen_until = time.monotonic() + seconds

    def restart(self, *, password: str | None = None) -> None:
        """A new robot process on the same address: the old token is rejected, the lease has a
        new epoch and no owner, the estop configuration is empty, the motors are off, and the
        clock and odometry start again (the body stays where it stood)."""
        self.stop()
        with self.lock:
            self.restarts += 1
            self.token = f"fake-token-restart-{self.restarts}"
            self.password = password or self.password
            self.lease_epoch, self.lease_sequence = f"fake-epoch-{self.restarts}", 0
            self.lease = Lease(lease_pb2.Lease(resource="body", epoch=self.lease_epoch, sequence=[0]))
            self.lease_owner = lease_pb2.LeaseOwner()
            self.estop = EstopSystem(self.robot_time)
            self.motors_on = self.standing = False
            self.motion, self.path_blocked = None, False
            map_T_body = self.map_T_odom * self.odom_T_body
            self.odom_T_body = SE2()  # odometry starts again where the body stands
            self.map_T_odom = map_T_body
        self.start()

    def expire_token(self) -> None:
        """The robot stops accepting the token it handed out (the lease and estop stay as they are)."""
        with self.lock:
            self.token = f"{self.token}-renewed"

    def steal_lease(self, client_name: str = "tablet") -> None:
        """Another client takes the body lease (as TakeLease would)."""
        with self.lock:
            self._new_lease(lease_pb2.LeaseOwner(client_name=client_name, user_name="someone-else"))

    def block_path(self, report_blocked: bool = True) -> None:
        """Something steps in the way: the robot stops where it is and says so in its feedback
        (`report_blocked=False`: final_goal_status left unset, as older robots do)."""
        with self.lock:
            self.advance()
            self.path_blocked, self.report_blocked = True, report_blocked

    def give_back_lease(self) -> None:
        """The other client returns the lease it took: the body lease is free to acquire again."""
        with self.lock:
            self.lease_owner = lease_pb2.LeaseOwner()

    def trip_estop(self) -> None:
        """Someone hits the (hardware) estop: the motors are cut at once."""
        with self.lock:
            self.estop.external_trip = True
            self.advance()

    def release_estop(self) -> None:
        with self.lock:
            self.estop.external_trip = False

    def estop_endpoints(self) -> list[str]:
        """The names of the endpoints registered in the robot's estop configuration now."""
        with self.lock:
            return self.estop.registered_names()

    # --- the model -------------------------------------------------------------------------
    def robot_time(self) -> float:
        return time.time() + self.clock_offset

    def robot_nsec(self) -> int:
        return int(self.robot_time() * 1e9)

    def estopped(self) -> bool:
        return self.estop.stopped()

    def advance(self) -> None:
        """Move the body toward the active goal at bounded speeds, never past its end time."""
        with self.lock:
            now = self.robot_time()
            if self.estopped():
                self.motors_on = self.standing = False
            motion = self.motion
            moving = motion is not None and not (motion.at_goal or self.path_blocked)
            if motion is not None and moving and self.motors_on and self.standing:
                until = min(now, motion.command.end_time or now)
                self._step(motion, max(0.0, until - self._last_advance))
            if not self.motors_on:
                self.motion = None
            self._last_advance = now

    def _step(self, motion: _Motion, dt: float) -> None:
        pose, goal = self.odom_T_body, motion.goal_odom
        dx, dy = goal.x - pose.x, goal.y - pose.y
        dist = math.hypot(dx, dy)
        dyaw = math.atan2(math.sin(goal.yaw - pose.yaw), math.cos(goal.yaw - pose.yaw))
        frac = min(1.0, self.speed * dt / dist) if dist > 1e-9 else 1.0
        turn = math.copysign(min(abs(dyaw), self.turn_rate * dt), dyaw)
        self.odom_T_body = SE2(pose.x + frac * dx, pose.y + frac * dy, pose.yaw + turn)
        motion.at_goal = frac >= 1.0 and abs(turn) >= abs(dyaw)

    def powered(self) -> bool:
        """Whether the motors are on now (an estop that timed out has cut them)."""
        with self.lock:
            self.advance()
            return self.motors_on

    def pose(self) -> SE2:
        """odom_T_body now."""
        with self.lock:
            self.advance()
            return self.odom_T_body

    def motion_commands(self, client: str | None = None) -> list[Command]:
        return [c for c in self.commands if c.kind == "trajectory" and (client is None or c.client == client)]

    def _new_lease(self, owner: lease_pb2.LeaseOwner) -> lease_pb2.Lease:
        self.lease_sequence += 1
        proto = lease_pb2.Lease(
            resource="body",
            epoch=self.lease_epoch,
            sequence=[self.lease_sequence],
            client_names=[owner.client_name],
        )
        self.lease, self.lease_owner = Lease(proto), owner
        return proto

    def check_lease(self, lease: lease_pb2.Lease) -> lease_pb2.LeaseUseResult:
        result, _ = test_active_lease(lease, self.lease)
        result.owner.CopyFrom(self.lease_owner)
        return result

    def calls_from(self, client: str) -> list[str]:
        """The methods a client (by the prefix of its SDK client name, e.g. 'legs') called, in order."""
        return [method for name, method in self.client_calls if name.startswith(client)]

    def gate(self, method: str, request: Message, context: grpc.ServicerContext) -> None:
        """Runs before every call: records it, checks the token and applies stalls."""
        self.calls.append(method)
        header = getattr(request, "header", None)
        self.client_calls.append((header.client_name if header else "", method))
        if method in self.unimplemented:
            context.abort(grpc.StatusCode.UNIMPLEMENTED, f"{method} is not implemented")
        if method not in UNAUTHENTICATED_METHODS:
            metadata = dict(context.invocation_metadata())
            if metadata.get("authorization") != f"Bearer {self.token}":
                context.abort(self.token_rejection, "401 missing or wrong user token")
        with self.lock:
            delays = self._stalls.get(method)
            delay = max(delays.pop(0) if delays else 0.0, self._frozen_until - time.monotonic())
        if delay > 0:
            self._thaw.wait(delay)


class _Gate(grpc.ServerInterceptor):
    """Wraps every unary handler so that FakeSpot.gate runs on the worker thread first."""

    def __init__(self, fake: FakeSpot) -> None:
        self.fake = fake

    def intercept_service(
        self,
        continuation: Callable[[grpc.HandlerCallDetails], _Handler],
        handler_call_details: grpc.HandlerCallDetails,
    ) -> _Handler:
        handler = continuation(handler_call_details)
        if handler is None or handler.unary_unary is None:
            return handler
        method, inner = handler_call_details.method.rsplit("/", 1)[-1], handler.unary_unary

        def behaviour(request: Message, context: grpc.ServicerContext) -> Message:
            self.fake.gate(method, request, context)
            return inner(request, context)

        return grpc.unary_unary_rpc_method_handler(
            behaviour, handler.request_deserializer, handler.response_serializer
        )


class _Servicer(
    auth_service_pb2_grpc.AuthServiceServicer,
    directory_service_pb2_grpc.DirectoryServiceServicer,
    robot_id_service_pb2_grpc.RobotIdServiceServicer,
    time_sync_service_pb2_grpc.TimeSyncServiceServicer,
    lease_service_pb2_grpc.LeaseServiceServicer,
    estop_service_pb2_grpc.EstopServiceServicer,
    power_service_pb2_grpc.PowerServiceServicer,
    robot_command_service_pb2_grpc.RobotCommandServiceServicer,
    robot_state_service_pb2_grpc.RobotStateServiceServicer,
    image_service_pb2_grpc.ImageServiceServicer,
):
    """All ten services in one object; the method names do not collide."""

    def __init__(self, fake: FakeSpot) -> None:
        self.fake = fake

    def _reply(self, request: Message, response: _Response, received_nsec: int | None = None) -> _Response:
        header = response.header
        header.request_header.CopyFrom(request.header)
        set_timestamp_from_nsec(header.request_received_timestamp, received_nsec or self.fake.robot_nsec())
        set_timestamp_from_nsec(header.response_timestamp, self.fake.robot_nsec())
        header.error.code = header_pb2.CommonError.CODE_OK
        return response

    # --- auth, directory, id, time sync ----------------------------------------------------
    def GetAuthToken(
        self, request: auth_pb2.GetAuthTokenRequest, context: grpc.ServicerContext
    ) -> auth_pb2.GetAuthTokenResponse:
        response = auth_pb2.GetAuthTokenResponse(status=auth_pb2.GetAuthTokenResponse.STATUS_INVALID_LOGIN)
        good_login = (request.username, request.password) == (self.fake.username, self.fake.password)
        if good_login or request.token == self.fake.token:
            response.status, response.token = auth_pb2.GetAuthTokenResponse.STATUS_OK, self.fake.token
        return self._reply(request, response)

    def ListServiceEntries(
        self, request: directory_pb2.ListServiceEntriesRequest, context: grpc.ServicerContext
    ) -> directory_pb2.ListServiceEntriesResponse:
        entries = [
            directory_pb2.ServiceEntry(
                name=name, type=kind, authority=f"{name}.spot.robot", user_token_required=name != "robot-id"
            )
            for name, (kind, _add) in SERVICES.items()
        ]
        return self._reply(request, directory_pb2.ListServiceEntriesResponse(service_entries=entries))

    def GetRobotId(
        self, request: robot_id_pb2.RobotIdRequest, context: grpc.ServicerContext
    ) -> robot_id_pb2.RobotIdResponse:
        robot_id = robot_id_pb2.RobotId(serial_number="fake-spot-0001", species="spot", nickname="fake")
        return self._reply(request, robot_id_pb2.RobotIdResponse(robot_id=robot_id))

    def TimeSyncUpdate(
        self, request: time_sync_pb2.TimeSyncUpdateRequest, context: grpc.ServicerContext
    ) -> time_sync_pb2.TimeSyncUpdateResponse:
        received = self.fake.robot_nsec()
        response = time_sync_pb2.TimeSyncUpdateResponse(clock_identifier=f"fake-clock-{self.fake.restarts}")
        state = response.state
        if request.HasField("previous_round_trip"):
            rt = request.previous_round_trip
            client_tx, server_rx = timestamp_to_nsec(rt.client_tx), timestamp_to_nsec(rt.server_rx)
            server_tx, client_rx = timestamp_to_nsec(rt.server_tx), timestamp_to_nsec(rt.client_rx)
            skew = ((server_rx - client_tx) + (server_tx - client_rx)) // 2
            trip = (client_rx - client_tx) - (server_tx - server_rx)
            state.best_estimate.clock_skew.FromNanoseconds(skew)
            state.best_estimate.round_trip_time.FromNanoseconds(max(trip, 0))
            state.status = time_sync_pb2.TimeSyncState.STATUS_OK
        else:
            state.status = time_sync_pb2.TimeSyncState.STATUS_MORE_SAMPLES_NEEDED
        return self._reply(request, response, received)

    # --- lease -----------------------------------------------------------------------------
    def AcquireLease(
        self, request: lease_pb2.AcquireLeaseRequest, context: grpc.ServicerContext
    ) -> lease_pb2.AcquireLeaseResponse:
        fake, response = self.fake, lease_pb2.AcquireLeaseResponse()
        with fake.lock:
            if fake.lease_owner.client_name:
                response.status = lease_pb2.AcquireLeaseResponse.STATUS_RESOURCE_ALREADY_CLAIMED
                response.lease_owner.CopyFrom(fake.lease_owner)
            else:
                owner = lease_pb2.LeaseOwner(client_name=request.header.client_name, user_name=fake.username)
                response.lease.CopyFrom(fake._new_lease(owner))
                response.lease_owner.CopyFrom(owner)
                response.status = lease_pb2.AcquireLeaseResponse.STATUS_OK
        return self._reply(request, response)

    def TakeLease(
        self, request: lease_pb2.TakeLeaseRequest, context: grpc.ServicerContext
    ) -> lease_pb2.TakeLeaseResponse:
        fake, response = self.fake, lease_pb2.TakeLeaseResponse(status=lease_pb2.TakeLeaseResponse.STATUS_OK)
        with fake.lock:
            owner = lease_pb2.LeaseOwner(client_name=request.header.client_name, user_name=fake.username)
            response.lease.CopyFrom(fake._new_lease(owner))
            response.lease_owner.CopyFrom(owner)
        return self._reply(request, response)

    def ReturnLease(
        self, request: lease_pb2.ReturnLeaseRequest, context: grpc.ServicerContext
    ) -> lease_pb2.ReturnLeaseResponse:
        fake, response = self.fake, lease_pb2.ReturnLeaseResponse()
        with fake.lock:
            returned = Lease(request.lease).compare(fake.lease) if fake.lease is not None else None
            if returned in (Lease.CompareResult.SAME, Lease.CompareResult.SUB_LEASE):
                fake.lease_owner = lease_pb2.LeaseOwner()
                response.status = lease_pb2.ReturnLeaseResponse.STATUS_OK
            else:
                response.status = lease_pb2.ReturnLeaseResponse.STATUS_NOT_ACTIVE_LEASE
        return self._reply(request, response)

    def RetainLease(
        self, request: lease_pb2.RetainLeaseRequest, context: grpc.ServicerContext
    ) -> lease_pb2.RetainLeaseResponse:
        with self.fake.lock:
            result = self.fake.check_lease(request.lease)
        return self._reply(request, lease_pb2.RetainLeaseResponse(lease_use_result=result))

    def ListLeases(
        self, request: lease_pb2.ListLeasesRequest, context: grpc.ServicerContext
    ) -> lease_pb2.ListLeasesResponse:
        fake, response = self.fake, lease_pb2.ListLeasesResponse()
        with fake.lock:
            resource = response.resources.add(resource="body", lease_owner=fake.lease_owner)
            if fake.lease is not None:
                resource.lease.CopyFrom(fake.lease.lease_proto)
        return self._reply(request, response)

    # --- estop (the model is fake_estop.EstopSystem) ------------------------------------------
    def GetEstopConfig(
        self, request: estop_pb2.GetEstopConfigRequest, context: grpc.ServicerContext
    ) -> estop_pb2.GetEstopConfigResponse:
        with self.fake.lock:
            config = self.fake.estop.config()
        return self._reply(request, estop_pb2.GetEstopConfigResponse(request=request, active_config=config))

    def SetEstopConfig(
        self, request: estop_pb2.SetEstopConfigRequest, context: grpc.ServicerContext
    ) -> estop_pb2.SetEstopConfigResponse:
        fake, response = self.fake, estop_pb2.SetEstopConfigResponse(request=request)
        with fake.lock:
            fake.advance()
            response.status = fake.estop.set_config(request, fake.motors_on)
            response.active_config.CopyFrom(fake.estop.config())
        return self._reply(request, response)

    def RegisterEstopEndpoint(
        self, request: estop_pb2.RegisterEstopEndpointRequest, context: grpc.ServicerContext
    ) -> estop_pb2.RegisterEstopEndpointResponse:
        fake, response = self.fake, estop_pb2.RegisterEstopEndpointResponse(request=request)
        with fake.lock:
            response.status, slot = fake.estop.register(request)
            if slot is not None:
                response.new_endpoint.CopyFrom(slot.endpoint)
        return self._reply(request, response)

    def DeregisterEstopEndpoint(
        self, request: estop_pb2.DeregisterEstopEndpointRequest, context: grpc.ServicerContext
    ) -> estop_pb2.DeregisterEstopEndpointResponse:
        fake, response = self.fake, estop_pb2.DeregisterEstopEndpointResponse(request=request)
        with fake.lock:
            fake.advance()
            response.status = fake.estop.deregister(request, fake.motors_on)
        return self._reply(request, response)

    def EstopCheckIn(
        self, request: estop_pb2.EstopCheckInRequest, context: grpc.ServicerContext
    ) -> estop_pb2.EstopCheckInResponse:
        fake, response = self.fake, estop_pb2.EstopCheckInResponse(request=request)
        with fake.lock:
            response.status, response.challenge = fake.estop.check_in(request)
        return self._reply(request, response)

    def GetEstopSystemStatus(
        self, request: estop_pb2.GetEstopSystemStatusRequest, context: grpc.ServicerContext
    ) -> estop_pb2.GetEstopSystemStatusResponse:
        with self.fake.lock:
            status = self.fake.estop.status()
        return self._reply(request, estop_pb2.GetEstopSystemStatusResponse(status=status))

    # --- power -----------------------------------------------------------------------------
    def PowerCommand(
        self, request: power_pb2.PowerCommandRequest, context: grpc.ServicerContext
    ) -> power_pb2.PowerCommandResponse:
        fake, response = self.fake, power_pb2.PowerCommandResponse(power_command_id=1)
        with fake.lock:
            fake.advance()
            response.lease_use_result.CopyFrom(fake.check_lease(request.lease))
            if response.lease_use_result.status != lease_pb2.LeaseUseResult.STATUS_OK:
                return self._reply(request, response)
            if request.request == power_pb2.PowerCommandRequest.REQUEST_ON_MOTORS and fake.estopped():
                response.status = power_pb2.STATUS_ESTOPPED
            else:
                fake.motors_on = request.request == power_pb2.PowerCommandRequest.REQUEST_ON_MOTORS
                fake.standing = fake.standing and fake.motors_on
                response.status = power_pb2.STATUS_SUCCESS
        return self._reply(request, response)

    def PowerCommandFeedback(
        self, request: power_pb2.PowerCommandFeedbackRequest, context: grpc.ServicerContext
    ) -> power_pb2.PowerCommandFeedbackResponse:
        return self._reply(request, power_pb2.PowerCommandFeedbackResponse(status=power_pb2.STATUS_SUCCESS))

    # --- robot command ---------------------------------------------------------------------
    def RobotCommand(
        self, request: robot_command_pb2.RobotCommandRequest, context: grpc.ServicerContext
    ) -> robot_command_pb2.RobotCommandResponse:
        fake = self.fake
        with fake.lock:
            fake.advance()
            fake._command_ids += 1
            record = Command(
                fake._command_ids,
                _command_kind(request.command),
                request.header.client_name,
                fake.robot_time(),
                False,
                "",
            )
            response = robot_command_pb2.RobotCommandResponse(robot_command_id=record.id)
            response.lease_use_result.CopyFrom(fake.check_lease(request.lease))
            response.status = self._accept(request.command, record, response.lease_use_result)
            record.status = robot_command_pb2.RobotCommandResponse.Status.Name(response.status)
            record.accepted = response.status == robot_command_pb2.RobotCommandResponse.STATUS_OK
            fake.commands.append(record)
        return self._reply(request, response)

    def _accept(
        self, command: robot_command_pb2.RobotCommand, record: Command, lease_result: lease_pb2.LeaseUseResult
    ) -> int:
        fake, status = self.fake, robot_command_pb2.RobotCommandResponse
        if lease_result.status != lease_pb2.LeaseUseResult.STATUS_OK:
            return status.STATUS_UNKNOWN
        if record.kind == "stop":
            fake.motion = None
            return status.STATUS_OK
        if not fake.motors_on:
            return status.STATUS_NOT_POWERED_ON
        if record.kind == "safe_power_off":
            fake.motion, fake.motors_on, fake.standing = None, False, False
        elif record.kind in ("stand", "sit"):
            fake.motion, fake.standing = None, record.kind == "stand"
        elif record.kind == "trajectory":
            return self._accept_trajectory(command, record)
        else:
            return status.STATUS_UNSUPPORTED
        return status.STATUS_OK

    def _accept_trajectory(self, command: robot_command_pb2.RobotCommand, record: Command) -> int:
        fake, status = self.fake, robot_command_pb2.RobotCommandResponse
        request = command.synchronized_command.mobility_command.se2_trajectory_request
        record.end_time = timestamp_to_nsec(request.end_time) / 1e9
        record.frame = request.se2_frame_name
        if record.end_time < record.received:
            return status.STATUS_EXPIRED
        fake.max_horizon = max(fake.max_horizon, record.end_time - record.received)
        pose = request.trajectory.points[-1].pose
        goal = SE2(pose.position.x, pose.position.y, pose.angle)
        if record.frame == "vision":
            goal = fake.odom_T_vision * goal
        elif record.frame != "odom":
            return status.STATUS_UNKNOWN_FRAME
        record.goal = goal
        fake.motion = _Motion(record, goal)
        return status.STATUS_OK

    def RobotCommandFeedback(
        self, request: robot_command_pb2.RobotCommandFeedbackRequest, context: grpc.ServicerContext
    ) -> robot_command_pb2.RobotCommandFeedbackResponse:
        fake = self.fake
        response = robot_command_pb2.RobotCommandFeedbackResponse()
        with fake.lock:
            fake.advance()
            record = next((c for c in fake.commands if c.id == request.robot_command_id), None)
            if record is not None and record.accepted:
                self._feedback(record, response.feedback)
        return self._reply(request, response)

    def _feedback(self, record: Command, feedback: robot_command_pb2.RobotCommandFeedback) -> None:
        fake, fb_status = self.fake, basic_command_pb2.RobotCommandFeedbackStatus
        if record.kind in ("stop", "safe_power_off"):
            feedback.full_body_feedback.status = fb_status.STATUS_PROCESSING
            return
        mobility = feedback.synchronized_feedback.mobility_command_feedback
        mobility.status = fb_status.STATUS_PROCESSING
        if record.kind == "stand":
            mobility.stand_feedback.status = basic_command_pb2.StandCommand.Feedback.STATUS_IS_STANDING
        elif record.kind == "sit":
            mobility.sit_feedback.status = basic_command_pb2.SitCommand.Feedback.STATUS_IS_SITTING
        else:
            traj, motion = mobility.se2_trajectory_feedback, fake.motion
            current = motion is not None and motion.command is record
            at_goal = motion is not None and current and motion.at_goal
            blocked = motion is not None and current and fake.path_blocked
            stopped = at_goal or blocked
            traj.status = traj.STATUS_STOPPED if stopped else traj.STATUS_IN_PROGRESS
            traj.body_movement_status = traj.BODY_STATUS_SETTLED if stopped else traj.BODY_STATUS_MOVING
            if not (blocked and not fake.report_blocked):
                traj.final_goal_status = (
                    traj.FINAL_GOAL_STATUS_BLOCKED
                    if blocked
                    else traj.FINAL_GOAL_STATUS_ACHIEVABLE
                    if at_goal
                    else traj.FINAL_GOAL_STATUS_IN_PROGRESS
                )
            if not current:
                mobility.status = fb_status.STATUS_COMMAND_OVERRIDDEN
            elif fake.robot_time() > (record.end_time or 0.0) and not stopped:
                mobility.status = fb_status.STATUS_COMMAND_TIMED_OUT

    # --- robot state and images ------------------------------------------------------------
    def GetRobotState(
        self, request: robot_state_pb2.RobotStateRequest, context: grpc.ServicerContext
    ) -> robot_state_pb2.RobotStateResponse:
        fake = self.fake
        with fake.lock:
            fake.advance()
            state = robot_state_pb2.RobotState()
            power = robot_state_pb2.PowerState
            state.power_state.motor_power_state = power.STATE_ON if fake.motors_on else power.STATE_OFF
            charge = wrappers_pb2.DoubleValue(value=87.5)
            state.battery_states.add(identifier="battery", charge_percentage=charge)
            es = robot_state_pb2.EStopState
            for name, kind, tripped in (
                ("hardware_estop", es.TYPE_HARDWARE, fake.estop.external_trip),
                ("software_estop", es.TYPE_SOFTWARE, fake.estopped()),
            ):
                state.estop_states.add(
                    name=name, type=kind, state=es.STATE_ESTOPPED if tripped else es.STATE_NOT_ESTOPPED
                )
            state.kinematic_state.transforms_snapshot.CopyFrom(self._snapshot())
            set_timestamp_from_nsec(state.kinematic_state.acquisition_timestamp, fake.robot_nsec())
        return self._reply(request, robot_state_pb2.RobotStateResponse(robot_state=state))

    def _snapshot(self) -> geometry_pb2.FrameTreeSnapshot:
        """body is the root, as on Spot; odom, vision and the camera hang off it."""
        odom_T_body = self.fake.odom_T_body.matrix()
        odom_T_body[2, 3] = BODY_HEIGHT
        body_T_odom = np.linalg.inv(odom_T_body)
        edges = {
            "body": (np.eye(4), ""),
            "odom": (body_T_odom, "body"),
            "vision": (body_T_odom @ self.fake.odom_T_vision.matrix(), "body"),
            "frontleft_fisheye": (BODY_T_CAMERA, "body"),
        }
        snapshot = geometry_pb2.FrameTreeSnapshot()
        for child, (matrix, parent) in edges.items():
            edge = snapshot.child_to_parent_edge_map[child]
            edge.parent_frame_name = parent
            edge.parent_tform_child.CopyFrom(SE3Pose.from_matrix(matrix).to_proto())
        return snapshot

    def ListImageSources(
        self, request: image_pb2.ListImageSourcesRequest, context: grpc.ServicerContext
    ) -> image_pb2.ListImageSourcesResponse:
        sources = [_image_source(name) for name in CAMERA_SOURCES]
        return self._reply(request, image_pb2.ListImageSourcesResponse(image_sources=sources))

    def GetImage(
        self, request: image_pb2.GetImageRequest, context: grpc.ServicerContext
    ) -> image_pb2.GetImageResponse:
        fake, response = self.fake, image_pb2.GetImageResponse()
        with fake.lock:
            fake.advance()
            snapshot, odom_T_body = self._snapshot(), fake.odom_T_body
            acquired = fake.robot_nsec()
        rgb = self.render(odom_T_body)  # both sources share one camera pose here
        for req in request.image_requests:
            out = response.image_responses.add()
            if req.image_source_name not in CAMERA_SOURCES:
                out.status = image_pb2.ImageResponse.STATUS_UNKNOWN_CAMERA
                continue
            out.source.CopyFrom(_image_source(req.image_source_name))
            out.shot.transforms_snapshot.CopyFrom(snapshot)
            out.shot.frame_name_image_sensor = "frontleft_fisheye"
            out.shot.acquisition_time.CopyFrom(nsec_to_timestamp(acquired))
            _encode(rgb, req, out.shot.image)
            out.status = image_pb2.ImageResponse.STATUS_OK
        return self._reply(request, response)

    def render(self, odom_T_body: SE2) -> np.ndarray:
        """What the camera sees: the scene from the true pose, or a gradient without a scene."""
        if self.fake.scene is None:
            ramp = np.linspace(0, 255, CAMERA.width, dtype=np.uint8)
            return np.stack([np.tile(ramp, (CAMERA.height, 1))] * 3, axis=-1)
        map_T_body = (self.fake.map_T_odom * odom_T_body).matrix()
        map_T_body[2, 3] = BODY_HEIGHT
        return render_scene(self.fake.scene, CAMERA, map_T_body @ BODY_T_CAMERA)[0]


def _command_kind(command: robot_command_pb2.RobotCommand) -> str:
    if command.HasField("full_body_command"):
        return {"stop_request": "stop", "safe_power_off_request": "safe_power_off"}.get(
            command.full_body_command.WhichOneof("command") or "", "other"
        )
    mobility = command.synchronized_command.mobility_command
    return {"se2_trajectory_request": "trajectory", "stand_request": "stand", "sit_request": "sit"}.get(
        mobility.WhichOneof("command") or "", "other"
    )


def _image_source(name: str) -> image_pb2.ImageSource:
    k = CAMERA.intrinsics
    source = image_pb2.ImageSource(
        name=name, cols=CAMERA.width, rows=CAMERA.height, image_type=image_pb2.ImageSource.IMAGE_TYPE_VISUAL
    )
    intrinsics = source.pinhole.intrinsics
    intrinsics.focal_length.x, intrinsics.focal_length.y = k[0, 0], k[1, 1]
    intrinsics.principal_point.x, intrinsics.principal_point.y = k[0, 2], k[1, 2]
    return source


def _encode(rgb: np.ndarray, request: image_pb2.ImageRequest, image: image_pb2.Image) -> None:
    """RAW RGB (or grey) when asked for RAW, else JPEG, as Spot does for visual cameras."""
    image.rows, image.cols = rgb.shape[:2]
    if request.image_format == image_pb2.Image.FORMAT_RAW:
        image.format = image_pb2.Image.FORMAT_RAW
        if request.pixel_format == image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U8:
            image.pixel_format = request.pixel_format
            image.data = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).tobytes()
        else:
            image.pixel_format, image.data = image_pb2.Image.PIXEL_FORMAT_RGB_U8, rgb.tobytes()
        return
    quality = request.quality_percent or 75
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    assert ok, "JPEG encoding failed"
    image.format, image.pixel_format, image.data = (
        image_pb2.Image.FORMAT_JPEG,
        image_pb2.Image.PIXEL_FORMAT_RGB_U8,
        jpeg.tobytes(),
    )


def wait_for(condition: Callable[[], bool], timeout: float = 5.0, period: float = 0.05) -> bool:
    """Poll `condition` until it holds or `timeout` seconds pass; returns whether it held."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(period)
    return condition()
