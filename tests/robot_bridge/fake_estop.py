"""The fake Spot's software estop: a configuration of endpoint slots that clients register in.

Modelled on bosdyn/api/estop.proto and the Spot SDK's E-Stop concept page: a client sets a
configuration (the endpoints it expects, each with a timeout), endpoints register into its slots
and then check in with the complement of the last challenge. The robot is estopped while no
endpoint is registered, while any registered endpoint asserts a stop level other than NONE, or
when one has not checked in within its timeout. The configuration cannot be replaced, and an
endpoint cannot be deregistered, while the motors are on (STATUS_MOTORS_ON, as the 5.x API says).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from bosdyn.api import estop_pb2
from bosdyn.client.estop import response_from_challenge
from google.protobuf.duration_pb2 import Duration

_Set = estop_pb2.SetEstopConfigResponse
_Register = estop_pb2.RegisterEstopEndpointResponse
_Deregister = estop_pb2.DeregisterEstopEndpointResponse
_CheckIn = estop_pb2.EstopCheckInResponse


@dataclass
class Slot:
    """One endpoint of the active configuration, and whoever registered in it."""

    endpoint: estop_pb2.EstopEndpoint
    registered: bool = False
    level: int = estop_pb2.ESTOP_LEVEL_CUT
    challenge: int | None = None
    last_valid: float = -math.inf  # robot time of the last valid check-in

    @property
    def timeout(self) -> float:
        return self.endpoint.timeout.ToTimedelta().total_seconds()


class EstopSystem:
    """The estop service's state. `clock()` is the robot's time in seconds."""

    def __init__(self, clock: Callable[[], float]) -> None:
        self.clock = clock
        self.config_id = 1
        self.slots: list[Slot] = []
        self.external_trip = False
        self._ids = itertools.count(1)

    # --- what tests look at ----------------------------------------------------------------
    def registered_names(self) -> list[str]:
        return [s.endpoint.name for s in self.slots if s.registered]

    def live_names(self) -> list[str]:
        """Registered endpoints that checked in within their timeout."""
        now = self.clock()
        return [s.endpoint.name for s in self.slots if s.registered and now - s.last_valid <= s.timeout]

    def stopped(self) -> bool:
        if self.external_trip:
            return True
        registered = [s for s in self.slots if s.registered]
        if not registered:
            return True
        now = self.clock()
        return any(
            s.level != estop_pb2.ESTOP_LEVEL_NONE or now - s.last_valid > s.timeout for s in registered
        )

    # --- the service -----------------------------------------------------------------------
    def config(self) -> estop_pb2.EstopConfig:
        return estop_pb2.EstopConfig(
            endpoints=[s.endpoint for s in self.slots], unique_id=str(self.config_id)
        )

    def set_config(self, request: estop_pb2.SetEstopConfigRequest, motors_on: bool) -> int:
        if motors_on:
            return _Set.STATUS_MOTORS_ON
        if request.target_config_id != str(self.config_id):
            return _Set.STATUS_INVALID_ID
        self.config_id += 1
        self.slots = [
            Slot(
                estop_pb2.EstopEndpoint(
                    role=ep.role, name=ep.name, timeout=ep.timeout, unique_id=f"endpoint-{next(self._ids)}"
                )
            )
            for ep in request.config.endpoints
        ]
        return _Set.STATUS_SUCCESS

    def register(self, request: estop_pb2.RegisterEstopEndpointRequest) -> tuple[int, Slot | None]:
        if request.target_config_id != str(self.config_id):
            return _Register.STATUS_CONFIG_MISMATCH, None
        target = request.target_endpoint
        candidates = [
            s
            for s in self.slots
            if s.endpoint.role == target.role
            and (s.endpoint.unique_id == target.unique_id if target.unique_id else not s.registered)
        ]
        if not candidates:
            return _Register.STATUS_ENDPOINT_MISMATCH, None
        slot, new = candidates[0], request.new_endpoint
        slot.endpoint.name = new.name
        slot.endpoint.timeout.CopyFrom(new.timeout if new.HasField("timeout") else Duration(seconds=1))
        slot.registered, slot.level, slot.challenge, slot.last_valid = (
            True,
            estop_pb2.ESTOP_LEVEL_CUT,
            None,
            -math.inf,
        )
        return _Register.STATUS_SUCCESS, slot

    def deregister(self, request: estop_pb2.DeregisterEstopEndpointRequest, motors_on: bool) -> int:
        if request.target_config_id != str(self.config_id):
            return _Deregister.STATUS_CONFIG_MISMATCH
        if motors_on:
            return _Deregister.STATUS_MOTORS_ON
        slot = self._registered(request.target_endpoint.unique_id)
        if slot is None:
            return _Deregister.STATUS_ENDPOINT_MISMATCH
        slot.registered = False
        return _Deregister.STATUS_SUCCESS

    def check_in(self, request: estop_pb2.EstopCheckInRequest) -> tuple[int, int]:
        """The check-in's status and the next challenge (0 for an unknown endpoint)."""
        slot = self._registered(request.endpoint.unique_id)
        if slot is None:
            return _CheckIn.STATUS_ENDPOINT_UNKNOWN, 0
        valid = (
            slot.challenge is not None
            and request.challenge == slot.challenge
            and request.response == response_from_challenge(slot.challenge)
        )
        if valid:
            slot.level, slot.last_valid = request.stop_level, self.clock()
        slot.challenge = int.from_bytes(np.random.default_rng().bytes(8), "little")
        return (_CheckIn.STATUS_OK if valid else _CheckIn.STATUS_INCORRECT_CHALLENGE_RESPONSE), slot.challenge

    def status(self) -> estop_pb2.EstopSystemStatus:
        now, status = self.clock(), estop_pb2.EstopSystemStatus()
        for slot in self.slots:
            if slot.registered:
                entry = status.endpoints.add(stop_level=slot.level)
                entry.endpoint.CopyFrom(slot.endpoint)
                since = min(now - slot.last_valid, 1e6)
                entry.time_since_valid_response.FromNanoseconds(int(since * 1e9))
        status.stop_level = estop_pb2.ESTOP_LEVEL_CUT if self.stopped() else estop_pb2.ESTOP_LEVEL_NONE
        return status

    def _registered(self, unique_id: str) -> Slot | None:
        return next((s for s in self.slots if s.registered and s.endpoint.unique_id == unique_id), None)
