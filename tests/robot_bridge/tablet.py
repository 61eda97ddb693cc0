"""A second client of the fake Spot, as the robot's tablet is, through the real SDK.

It logs in, and on request takes the lease, sets up an estop endpoint of its own (the SDK's
force_simple_setup and EstopKeepAlive, as the tablet and estop_nogui do) and powers the motors.
"""

from __future__ import annotations

from pathlib import Path

from bosdyn.client import create_standard_sdk
from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive
from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
from fake_spot import FakeSpot

NAME = "tablet"


class Tablet:
    def __init__(self, fake: FakeSpot, ca_path: Path) -> None:
        self.sdk = create_standard_sdk(NAME, cert_resource_glob=str(ca_path))
        self.robot = self.sdk.create_robot("127.0.0.1")
        self.robot.update_secure_channel_port(fake.port)
        self.robot.authenticate(fake.username, fake.password, timeout=5)
        self.robot.time_sync.wait_for_sync(timeout_sec=5)
        self.lease: LeaseKeepAlive | None = None
        self.estop: EstopKeepAlive | None = None

    def take_estop(self, timeout: float = 9.0) -> None:
        endpoint = EstopEndpoint(self.robot.ensure_client(EstopClient.default_service_name), NAME, timeout)
        endpoint.force_simple_setup()
        self.estop = EstopKeepAlive(endpoint, rpc_timeout_seconds=2.0)

    def take_lease(self) -> None:
        client = self.robot.ensure_client(LeaseClient.default_service_name)
        self.lease = LeaseKeepAlive(client, must_acquire=True, return_at_exit=True, rpc_interval_seconds=0.5)

    def power_on(self) -> None:
        self.robot.power_on(timeout_sec=5, update_frequency=10, timeout=2)

    def power_off(self) -> None:
        self.robot.power_off(cut_immediately=False, timeout_sec=5, update_frequency=10, timeout=2)

    def release_lease(self) -> None:
        if self.lease is not None:
            self.lease.shutdown()
            self.lease = None

    def close(self) -> None:
        self.release_lease()
        if self.estop is not None:
            self.estop.shutdown()
            self.estop = None
        self.sdk.clear_robots()
