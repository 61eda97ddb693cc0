"""Fixtures for the robot bridge tests: throwaway CAs (openssl), a running fake Spot, a Spot
connected to it through the real SDK, and a tablet (another SDK client of the same fake)."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from legs_core.world import World, load_scene
from robot_bridge.geometry import SE2, map_pose_of

if TYPE_CHECKING:
    from fake_spot import FakeSpot
    from tablet import Tablet

    from robot_bridge.spot import SpotRobot

# before grpc loads (the test modules import it, this file does not): its INFO lines drown the output
os.environ.setdefault("GRPC_VERBOSITY", "ERROR")


@dataclass(frozen=True)
class ThrowawayCA:
    ca_path: Path
    cert_pem: bytes
    key_pem: bytes


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def make_ca(d: Path) -> ThrowawayCA:
    """A CA and a server certificate it signs, valid for *.spot.robot (as the SDK checks)."""
    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    ca_ext = ("-addext", "basicConstraints=critical,CA:TRUE",
              "-addext", "keyUsage=critical,keyCertSign,cRLSign")  # fmt: skip
    _openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
             "-subj", f"/CN=LEGS throwaway test CA {d.name}", *ca_ext, cwd=d)  # fmt: skip
    _openssl("req", *ec, "-keyout", "server.key", "-out", "server.csr", "-subj", "/CN=api.spot.robot", cwd=d)
    (d / "ext.cnf").write_text(
        "subjectAltName=DNS:*.spot.robot,DNS:spot.robot\nbasicConstraints=CA:FALSE\n"
        "keyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth\n"
    )
    _openssl("x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
             "-out", "server.pem", "-days", "2", "-extfile", "ext.cnf", cwd=d)  # fmt: skip
    return ThrowawayCA(d / "ca.pem", (d / "server.pem").read_bytes(), (d / "server.key").read_bytes())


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
