"""Fixtures for the robot bridge tests: throwaway CAs (openssl), a running fake Spot, a Spot
connected to it through the real SDK, and a tablet (another SDK client of the same fake)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import TYPE_CHECKING

import pytest
from throwaway_ca import ThrowawayCA, make_ca

from legs_core.world import World, load_scene
from robot_bridge.geometry import SE2, map_pose_of

if TYPE_CHECKING:
    from fake_spot import FakeSpot
    from tablet import Tablet

    from robot_bridge.spot import SpotRobot

# before grpc loads (the test modules import it, this file does not): its INFO lines drown the output
os.environ.setdefault("GRPC_VERBOSITY", "ERROR")


@pytest.fixture(scope="session")
def test_ca(tmp_path_factory: pytest.TempPathFactory) -> ThrowawayCA:
    """The CA the fake Spot's certificate is signed by."""
    return make_ca(tmp_path_factory.mktemp("spot-ca"))


@pytest.fixture(scope="session")
def other_ca(tmp_path_factory: pytest.TempPathFactory) -> ThrowawayCA:
    """A CA that did not sign the fake Spot's certificate (a wrong SPOT_CA)."""
    return make_ca(tmp_path_factory.mktemp("other-ca"))


@pytest.fixture
def kitchen() -> World:
    return load_scene("kitchen")


@pytest.fixture
def fake_spot(test_ca: ThrowawayCA, kitchen: World) -> Iterator[FakeSpot]:
    """A running fake Spot whose clock is an hour ahead of ours, in the kitchen scene."""
    from fake_spot import FakeSpot

    start = map_pose_of(kitchen, kitchen.robot)
    fake = FakeSpot(test_ca.cert_pem, test_ca.key_pem, clock_offset=3600.0, scene=kitchen,
                    scene_pose=SE2(start.x, start.y, start.yaw))  # fmt: skip
    fake.start()
    yield fake
    fake.stop()


@pytest.fixture
def slow_fake(fake_spot: FakeSpot) -> FakeSpot:
    """Slow the fake down so that a fault can land in the middle of a move (0.5 m in 2.5 s)."""
    fake_spot.speed, fake_spot.turn_rate = 0.2, 0.6
    return fake_spot


@pytest.fixture
def spot(fake_spot: FakeSpot, test_ca: ThrowawayCA, kitchen: World) -> Iterator[SpotRobot]:
    """A connected Spot that the operator has started (Run: powered on, standing, READY)."""
    from spot_support import settings_for

    from robot_bridge.spot import SpotRobot

    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    robot.resume()
    yield robot
    robot.close()


@pytest.fixture
def tablet(fake_spot: FakeSpot, test_ca: ThrowawayCA) -> Iterator[Tablet]:
    """Another client of the fake (as Spot's tablet is), logged in through the real SDK."""
    from tablet import Tablet

    client = Tablet(fake_spot, test_ca.ca_path)
    yield client
    client.close()
