"""LEGS's software estop endpoint on Spot, and who holds the robot's estop.

Spot powers its motors only while every registered estop endpoint checks in at stop level NONE
(bosdyn/api/estop.proto; the SDK's E-Stop concept page). Boston Dynamics expects that estop in
a person's hand, so LEGS never replaces an estop that is in use: when another endpoint (a
tablet's, an estop_nogui's) checks in, LEGS leaves the configuration alone and works under it.
Only when no other endpoint checks in does LEGS set up a configuration of its own endpoint,
kept alive by the SDK's EstopKeepAlive; if LEGS goes quiet, the robot settles and cuts power
after `estop_timeout`. `OwnEstop.release()` stops the check-ins and deregisters the endpoint.

The SDK's EstopEndpoint.force_simple_setup()/register()/deregister() send their RPCs without a
deadline (30 s by default), so the same steps are done here with the client's calls and
`timeout=`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from bosdyn.api import estop_pb2, robot_state_pb2
from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive

from .base import RobotError
from .spot_errors import Unsupported, sdk_errors

_LOG = logging.getLogger(__name__)
_Level = estop_pb2.EstopStopLevel


@dataclass(frozen=True)
class EstopView:
    """The robot's estop as its status says now. Names are endpoint names."""

    stopped: bool
    live_others: tuple[str, ...]  # other endpoints checking in within their timeout
    holders: tuple[str, ...]  # what holds the motors off: endpoints asserting a stop, or gone quiet
    own_registered: bool = False  # our endpoint is registered in the robot's configuration
    details: str = ""

    def holder_text(self, state: robot_state_pb2.RobotState | None = None) -> str:
        """Who holds the motors off, for the operator, including estop buttons from the robot state."""
        hardware = [
            e.name
            for e in (state.estop_states if state else ())
            if e.type == robot_state_pb2.EStopState.TYPE_HARDWARE
            and e.state == robot_state_pb2.EStopState.STATE_ESTOPPED
        ]
        parts = [f"the estop button {name!r}" for name in hardware] + list(self.holders)
        if not parts:
            parts = [
                self.details
                or "no estop endpoint is registered (start the tablet's estop, or let "
                "LEGS register its own with register_estop=True)"
            ]
        return ", ".join(parts)


def read_estop(client: EstopClient, own_id: str | None, timeout: float) -> EstopView:
    """The estop status, with our own endpoint (`own_id`) told apart from the others. A robot
    that does not report it gives a view that knows of no other endpoint (the robot itself then
    refuses to power on while an estop holds it)."""
    try:
        with sdk_errors("estop status"):
            status = client.get_status(timeout=timeout)
    except Unsupported:
        return EstopView(False, (), (), own_id is not None, "the robot does not report its estop status")
    live, holders, own_registered = [], [], False
    for entry in status.endpoints:
        own_registered = own_registered or (own_id is not None and entry.endpoint.unique_id == own_id)
        name = entry.endpoint.name or entry.endpoint.unique_id
        quiet = entry.time_since_valid_response.ToTimedelta() > entry.endpoint.timeout.ToTimedelta()
        if entry.stop_level != _Level.ESTOP_LEVEL_NONE or quiet:
            level = _Level.Name(entry.stop_level).removeprefix("ESTOP_LEVEL_")
            holders.append(f"endpoint {name!r} ({'stopped checking in' if quiet else 'asserts ' + level})")
        if entry.endpoint.unique_id != own_id and not quiet:
            live.append(name)
    stopped = status.stop_level != _Level.ESTOP_LEVEL_NONE
    return EstopView(stopped, tuple(live), tuple(holders), own_registered, status.stop_level_details)


class OwnEstop:
    """Our endpoint, alone in a configuration we set, checked in by EstopKeepAlive."""

    def __init__(self, client: EstopClient, name: str, estop_timeout: float, rpc_timeout: float) -> None:
        """Replace the estop configuration with one of our endpoint and start the check-ins.

        Call it only when no other endpoint checks in (see module docstring); raises RobotError
        (and leaves nothing of ours registered) when a step fails.
        """
        self.client = client
        self.endpoint = EstopEndpoint(client, name, estop_timeout)
        self.config_id: str | None = None
        with sdk_errors("estop setup"):
            active = client.get_config(timeout=rpc_timeout)
            config = estop_pb2.EstopConfig(endpoints=[self.endpoint.to_proto()])
            active = client.set_config(config, active.unique_id, timeout=rpc_timeout)
            self.endpoint.from_proto(active.endpoints[0])
            self.endpoint.from_proto(client.register(active.unique_id, self.endpoint, timeout=rpc_timeout))
            self.config_id = active.unique_id
        try:
            with sdk_errors("estop check-in"):
                self.endpoint.stop(timeout=rpc_timeout)  # the first check-in fetches a challenge
            # check-ins every estop_timeout / 3, each RPC bounded by a third of the timeout too
            self.keepalive: EstopKeepAlive | None = EstopKeepAlive(
                self.endpoint, rpc_timeout_seconds=min(rpc_timeout, estop_timeout / 3)
            )
        except BaseException:
            self.keepalive = None
            try:
                self.deregister(rpc_timeout)
            except RobotError as exc:  # the setup's own error is the one to report
                _LOG.warning("could not deregister the estop endpoint after a failed setup: %s", exc)
            raise

    @property
    def unique_id(self) -> str | None:
        return self.endpoint.unique_id

    def stop_checking_in(self) -> None:
        """End the check-ins (blocks for at most one check-in RPC)."""
        if self.keepalive is not None:
            self.keepalive.shutdown()
            self.keepalive = None

    def deregister(self, timeout: float) -> None:
        """Remove our endpoint from the robot's configuration (the robot refuses while motors are on)."""
        self.stop_checking_in()
        if self.config_id is not None:
            with sdk_errors("estop deregister"):
                self.client.deregister(self.config_id, self.endpoint, timeout=timeout)
            self.config_id = None
