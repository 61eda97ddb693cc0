"""One connection to one Spot process: the SDK robot, our lease and our estop, all bounded.

`open()` brings the connection up in an order that changes nothing on the robot until the
lease is ours: authenticate, read the directory, sync time, acquire the lease (a lease held by
someone else fails here, with the holder's name), and only then the estop (see spot_estop). It
never powers the motors on. If a step fails, what was done is undone (our estop endpoint
deregistered, the lease returned) and the error raised: the robot is left as it was found.

`shut_down(budget)` is Boston Dynamics' order for a client that leaves: stop, safe power off
(the robot sits, then cuts power), stop the estop check-ins and deregister our endpoint (only
with the motors off: otherwise the endpoint stays and, no longer checked in, makes the robot
settle and cut power), return the lease. Every RPC has a deadline within `budget`; once the
robot does not answer, the remaining RPCs are skipped, and each thing not done is reported with
what follows from it.

Every SDK call here carries `timeout=` (the SDK's own default is 30 s, and `Robot.power_on/off`
pass None, which waits forever). SDK threads that cannot be given a deadline (time sync, token
refresh) are stopped on a daemon thread that close() does not wait for.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeAlias, TypeVar

from bosdyn.api import basic_command_pb2, lease_pb2, mobility_command_pb2, robot_command_pb2, robot_state_pb2
from bosdyn.client import create_standard_sdk
from bosdyn.client.common import BaseClient
from bosdyn.client.directory import DirectoryClient
from bosdyn.client.estop import EstopClient
from bosdyn.client.lease import Error as LeaseWalletError
from bosdyn.client.lease import LeaseClient, LeaseKeepAlive, LeaseState
from bosdyn.client.robot import Robot as SdkRobot
from bosdyn.client.robot_command import RobotCommandBuilder, RobotCommandClient
from bosdyn.client.robot_state import RobotStateClient
from bosdyn.client.time_sync import TimeSyncError

from .base import CertificateError, EstopTripped, LeaseLost, RobotDisconnected, RobotError
from .spot_errors import Unsupported, diagnose_link, lease_held_message, sdk_errors
from .spot_estop import EstopView, OwnEstop, read_estop

if TYPE_CHECKING:
    from .spot import SpotSettings

_LOG = logging.getLogger(__name__)
_Client = TypeVar("_Client", bound=BaseClient)
_BACKOFF_OPTIONS = [
    ("grpc.initial_reconnect_backoff_ms", 250),
    ("grpc.min_reconnect_backoff_ms", 250),
    ("grpc.max_reconnect_backoff_ms", 1000),
]
_BOOTSTRAP_AUTHORITIES = ("auth.spot.robot", "api.spot.robot", "id.spot.robot")
_DEFAULT_PORT = 443
_MOTORS_ON = robot_state_pb2.PowerState.STATE_ON
_Status = basic_command_pb2.RobotCommandFeedbackStatus
_MobilityFeedback: TypeAlias = mobility_command_pb2.MobilityCommand.Feedback
_Reached: TypeAlias = Callable[[_MobilityFeedback], bool]


def _standing(feedback: _MobilityFeedback) -> bool:
    return feedback.stand_feedback.status == basic_command_pb2.StandCommand.Feedback.STATUS_IS_STANDING


def _sitting(feedback: _MobilityFeedback) -> bool:
    return feedback.sit_feedback.status == basic_command_pb2.SitCommand.Feedback.STATUS_IS_SITTING


class _LeaseKeepAlive(LeaseKeepAlive):
    """The SDK's LeaseKeepAlive, with a deadline on each RetainLease (it sends none: 30 s)."""

    def __init__(self, lease_client: LeaseClient, rpc_timeout: float, rpc_interval: float) -> None:
        self._rpc_timeout = rpc_timeout  # before super().__init__, which starts the thread
        super().__init__(lease_client, rpc_interval_seconds=rpc_interval)

    def _check_in(self) -> object:
        lease = self._lease_wallet.get_lease(self._resource)
        return self._lease_client.retain_lease(lease, timeout=self._rpc_timeout) if lease else None


def in_background(name: str, work: Callable[[], object], wait: float) -> bool:
    """Run `work` on a daemon thread; True if it finished within `wait` seconds."""
    thread = threading.Thread(target=work, name=name, daemon=True)
    thread.start()
    thread.join(timeout=max(0.0, wait))
    return not thread.is_alive()


class SpotLink:
    """The SDK objects for one robot process; every method may block for about an RPC timeout."""

    def __init__(self, settings: SpotSettings) -> None:
        self.settings = s = settings
        ca = f"SPOT_CA={s.ca_path}" if s.ca_path else "the Boston Dynamics root CA shipped with bosdyn-client"
        self._ca_source = ca
        try:
            self.sdk = create_standard_sdk(s.client_name, cert_resource_glob=s.ca_path)
        except OSError as exc:
            raise CertificateError(
                f"SPOT_CA={s.ca_path}: no certificate file matches ({exc}): set SPOT_CA "
                "to the PEM file of the robot's CA"
            ) from exc
        self.robot: SdkRobot = self.sdk.create_robot(s.host)
        if s.port is not None:
            self.robot.update_secure_channel_port(s.port)
        self.estop: OwnEstop | None = None
        self.estop_note = "no estop set up yet"
        self.lease_epoch: str | None = None  # of the lease we acquired: a new one means a restart
        self._lease_keepalive: _LeaseKeepAlive | None = None

    # --- bring-up --------------------------------------------------------------------------
    def open(self) -> None:
        """Authenticate, sync time, take the lease, then the estop; undo all of it on failure."""
        try:
            self.authenticate()
            self._read_directory()
            self._sync_time()
            self.acquire_lease()
            self.ensure_estop()
        except BaseException:
            self.abandon(return_lease=True, deregister_estop=True)
            raise

    def authenticate(self) -> None:
        """Log in with the settings' username and password (again, after a rejected token)."""
        s = self.settings
        for authority in _BOOTSTRAP_AUTHORITIES:
            self.robot.ensure_secure_channel(authority, options=list(_BACKOFF_OPTIONS))
        try:
            with sdk_errors("connect"):
                self.robot.authenticate(s.username, s.password, timeout=s.rpc_timeout * 2)
        except RobotDisconnected as exc:
            raise self._diagnose() or exc from exc

    def _diagnose(self) -> RobotError | None:
        s = self.settings
        cause = diagnose_link(
            s.host,
            s.port or _DEFAULT_PORT,
            self.sdk.cert,
            self._ca_source,
            "auth.spot.robot",
            s.rpc_timeout * 2,
        )
        return None if cause is None else type(cause)(f"connect: {cause}")

    def _read_directory(self) -> None:
        with sdk_errors("read the robot's directory"):
            services = self.client(DirectoryClient).list(timeout=self.settings.rpc_timeout)
        self.robot.sync_with_services_list(services)

    def _sync_time(self) -> None:
        wait = self.settings.time_sync_timeout
        with sdk_errors("time sync"):
            try:
                self.robot.time_sync.wait_for_sync(timeout_sec=wait)
            except TimeSyncError as exc:
                raise RobotDisconnected(
                    f"time sync: not established within {wait:g} s "
                    f"({type(exc).__name__}): is the robot's clock service up?"
                ) from exc

    def acquire_lease(self) -> None:
        """Acquire the body lease (never take it from another client) and keep it alive."""
        s = self.settings
        with sdk_errors("take the lease"):
            lease = self.client(LeaseClient).acquire(timeout=s.rpc_timeout)
        self.lease_epoch = lease.lease_proto.epoch
        if self._lease_keepalive is None:
            self._lease_keepalive = _LeaseKeepAlive(self.client(LeaseClient), s.rpc_timeout, rpc_interval=1.0)

    def ensure_estop(self) -> None:
        """Keep an estop another client holds; else have our own registered (when settings allow)."""
        s = self.settings
        view = self.estop_view()
        if self.estop is not None and (view.live_others or not view.own_registered):
            self.estop.stop_checking_in()  # replaced by someone else's, or gone with a robot restart
            self.estop = None
        if view.live_others:
            self.estop_note = f"the estop of {', '.join(view.live_others)} (left as it was)"
        elif self.estop is None and s.register_estop:
            self.estop = OwnEstop(self.client(EstopClient), s.client_name, s.estop_timeout, s.rpc_timeout)
            self.estop_note = f"LEGS's own estop endpoint {s.client_name!r}"
        elif self.estop is None:
            self.estop_note = "none (register_estop=False, and no other estop checks in)"

    # --- state and power -------------------------------------------------------------------
    def client(self, client_type: type[_Client]) -> _Client:
        name = getattr(client_type, "default_service_name")  # noqa: B009 (the SDK's class attribute)
        return self.robot.ensure_client(name, options=list(_BACKOFF_OPTIONS))

    def robot_state(self) -> robot_state_pb2.RobotState:
        with sdk_errors("robot state"):
            return self.client(RobotStateClient).get_robot_state(timeout=self.settings.rpc_timeout)

    def estop_view(self) -> EstopView:
        own = self.estop.unique_id if self.estop is not None else None
        return read_estop(self.client(EstopClient), own, self.settings.rpc_timeout)

    def owns_lease(self) -> bool:
        """What our lease wallet says (the robot corrects it with every lease use result)."""
        try:
            return self.robot.lease_wallet.get_lease_state().lease_status is LeaseState.Status.SELF_OWNER
        except LeaseWalletError:
            return False

    def _body_lease(self) -> lease_pb2.LeaseResource | None:
        """The robot's body lease resource, or None where the robot does not list its leases."""
        try:
            with sdk_errors("list leases"):
                resources = self.client(LeaseClient).list_leases(timeout=self.settings.rpc_timeout)
        except Unsupported:
            return None
        return next((r for r in resources if r.resource == "body"), lease_pb2.LeaseResource(resource="body"))

    def lease_owner(self) -> lease_pb2.LeaseOwner | None:
        """Who holds the body lease on the robot now (empty: nobody; None: the robot does not say)."""
        body = self._body_lease()
        return body.lease_owner if body is not None else None

    def robot_restarted(self) -> bool:
        """Whether this is a new robot process: its body lease is of another epoch than ours (or,
        where the robot does not list the lease's epoch, ours is no longer accepted)."""
        body = self._body_lease()
        if body is not None and body.lease.epoch and self.lease_epoch:
            return body.lease.epoch != self.lease_epoch
        return not self.lease_still_valid()

    def estop_lost(self) -> bool:
        """Whether the robot no longer knows the estop endpoint we registered (a new process)."""
        return self.estop is not None and not self.estop_view().own_registered

    def lease_still_valid(self) -> bool:
        """Ask the robot whether our lease is still the active one (a retain with a deadline)."""
        try:
            lease = self.robot.lease_wallet.get_lease()
            with sdk_errors("retain lease"):
                self.client(LeaseClient).retain_lease(lease, timeout=self.settings.rpc_timeout)
        except (LeaseWalletError, LeaseLost):  # not in our wallet, or the robot refused it
            return False
        return True

    def ensure_lease(self) -> None:
        """Acquire the lease again if we lost it and nobody holds it; else LeaseLost naming the holder."""
        if self.owns_lease() and self.lease_still_valid():
            return
        owner = self.lease_owner()
        if owner is not None and owner.client_name:
            raise LeaseLost(f"cannot resume: {lease_held_message(owner)}")
        self.acquire_lease()  # a lease someone holds after all is refused here, naming them

    def power_on(self, state: robot_state_pb2.RobotState) -> None:
        """Power the motors on (we need the lease and a released estop). Bounded."""
        s = self.settings
        if state.power_state.motor_power_state == _MOTORS_ON:
            return
        view = self.estop_view()
        if view.stopped or any(e.state == e.STATE_ESTOPPED for e in state.estop_states):
            raise EstopTripped(
                f"cannot power on: the estop holds the motors off ({view.holder_text(state)}); "
                "release it, then try again"
            )
        with sdk_errors("power on"):
            self.robot.power_on(timeout_sec=s.power_timeout, update_frequency=10, timeout=s.rpc_timeout)

    def stand(self) -> None:
        self._posture("stand", RobotCommandBuilder.synchro_stand_command(), _standing)

    def sit(self) -> None:
        self._posture("sit", RobotCommandBuilder.synchro_sit_command(), _sitting)

    def _posture(self, what: str, command: robot_command_pb2.RobotCommand, reached: _Reached) -> None:
        """Send a stand or sit and follow its feedback until `reached`, every RPC with a deadline
        (the SDK's blocking_stand/blocking_sit give one RPC the whole timeout)."""
        s, client = self.settings, self.client(RobotCommandClient)
        deadline = time.monotonic() + s.stand_timeout
        with sdk_errors(what):
            command_id = client.robot_command(command, timeout=s.rpc_timeout)
            while time.monotonic() < deadline:
                response = client.robot_command_feedback(command_id, timeout=s.rpc_timeout)
                mobility = response.feedback.synchronized_feedback.mobility_command_feedback
                if mobility.status != _Status.STATUS_PROCESSING:
                    raise RobotError(
                        f"{what}: the robot ended the command ({_Status.Status.Name(mobility.status)})"
                    )
                if reached(mobility):
                    return
                time.sleep(0.1)
        raise RobotDisconnected(f"{what}: not done within {s.stand_timeout:g} s")

    def send_stop(self, timeout: float | None = None) -> None:
        with sdk_errors("stop"):
            self.client(RobotCommandClient).robot_command(
                RobotCommandBuilder.stop_command(), timeout=timeout or self.settings.rpc_timeout
            )

    # --- shutdown --------------------------------------------------------------------------
    def shut_down(self, budget: float, motors_may_be_on: bool) -> list[str]:
        """Stop, safe power off, deregister our estop, return the lease; what could not be done."""
        deadline, rpc = time.monotonic() + budget, self.settings.rpc_timeout

        def left(cap: float) -> float:
            return max(0.05, min(cap, deadline - time.monotonic()))

        problems: list[str] = []
        powered_off = not motors_may_be_on
        try:
            try:
                self.send_stop(left(rpc))
            except LeaseLost as exc:
                problems.append(f"could not stop the robot: {exc}")
            if not powered_off:
                powered_off = self._safe_power_off(left(self.settings.power_timeout), left(rpc), problems)
        except RobotDisconnected as exc:
            problems.append(
                f"the robot did not answer ({exc}): could not stop it, power it off, "
                f"deregister an estop endpoint or return the lease; {self._quiet_consequence()}"
            )
            self.abandon(return_lease=False, deregister_estop=False, wait=left(rpc))
            return problems
        problems += self._release_estop(powered_off, left(rpc))
        problems += self._return_lease(left(rpc))
        self.abandon(return_lease=False, deregister_estop=False, wait=left(rpc))
        return problems

    def _safe_power_off(self, timeout_sec: float, rpc_timeout: float, problems: list[str]) -> bool:
        """Sit, then cut power (the SDK's safe power off); True once the motors are off.

        Raises RobotDisconnected when the robot does not answer; other failures become problems."""
        try:
            with sdk_errors("power off"):
                self.robot.power_off(
                    cut_immediately=False, timeout_sec=timeout_sec, update_frequency=10, timeout=rpc_timeout
                )
            return True
        except RobotDisconnected:
            raise
        except RobotError as exc:
            problems.append(f"could not power off: {exc}")
            return False

    def _release_estop(self, powered_off: bool, timeout: float) -> list[str]:
        own, self.estop = self.estop, None
        if own is None:
            return []
        if not powered_off:
            own.stop_checking_in()
            return [
                f"our estop endpoint {self.settings.client_name!r} stays registered (the robot refuses "
                f"to deregister it with the motors on): it no longer checks in, so the robot sits and "
                f"cuts power within {self.settings.estop_timeout:g} s; set the estop up again (tablet) "
                "before the next use"
            ]
        try:
            own.deregister(timeout)
        except RobotError as exc:
            return [
                f"could not deregister our estop endpoint ({exc}): the robot stays estopped until "
                "someone sets the estop up again (tablet)"
            ]
        return []

    def _return_lease(self, timeout: float) -> list[str]:
        keepalive, self._lease_keepalive = self._lease_keepalive, None
        if keepalive is not None and not in_background("lease-keepalive-stop", keepalive.shutdown, timeout):
            _LOG.warning("the lease keep-alive is still finishing an RPC; it ends by itself")
        if not self.owns_lease():
            return []
        try:
            with sdk_errors("return the lease"):
                self.client(LeaseClient).return_lease(self.robot.lease_wallet.get_lease(), timeout=timeout)
        except RobotError as exc:
            return [f"could not return the lease ({exc}): it expires on the robot by itself"]
        return []

    def _quiet_consequence(self) -> str:
        if self.estop is not None:
            return (
                f"our estop endpoint {self.settings.client_name!r} stops checking in, so the robot sits "
                f"and cuts power within {self.settings.estop_timeout:g} s; set the estop up again "
                "(tablet) before the next use"
            )
        return (
            "our lease stops being kept alive, so the robot takes its comms-loss action (it stops, "
            "sits and powers off) when the lease times out"
        )

    def abandon(self, return_lease: bool, deregister_estop: bool, wait: float | None = None) -> None:
        """Drop the connection without more robot commands: stop the keep-alives (deregistering
        our estop endpoint and returning the lease if asked: after a failed connect) and the
        SDK's threads. Waits at most about `wait` s (default: one RPC timeout), then leaves the
        rest to a daemon thread."""
        wait = self.settings.rpc_timeout if wait is None else wait
        own, keepalive = self.estop, self._lease_keepalive
        self.estop = self._lease_keepalive = None
        robot, sdk = self.robot, self.sdk

        def stop_all() -> None:
            if own is not None and deregister_estop:
                try:
                    own.deregister(self.settings.rpc_timeout)
                except RobotError as exc:
                    _LOG.info("estop endpoint left registered: %s", exc)
            elif own is not None:
                own.stop_checking_in()
            if keepalive is not None:
                keepalive.shutdown()
            if return_lease and self.owns_lease():
                try:
                    self.client(LeaseClient).return_lease(
                        robot.lease_wallet.get_lease(), timeout=self.settings.rpc_timeout
                    )
                except Exception as exc:  # best effort: an unreturned lease expires by itself
                    _LOG.info("lease not returned: %s", exc)
            sdk.clear_robots()  # stops time sync and token refresh (their RPCs have no deadline)

        if not in_background("spot-link-shutdown", stop_all, wait):
            _LOG.info("Spot link shutdown goes on in the background (an RPC without a deadline)")
