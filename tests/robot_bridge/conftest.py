"""Fixtures for the robot bridge tests: a throwaway CA (openssl) and a running fake Spot."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from fake_spot import FakeSpot

from legs_core.world import load_scene
from robot_bridge.geometry import SE2, map_pose_of


@dataclass(frozen=True)
class ThrowawayCA:
    ca_path: Path
    cert_pem: bytes
    key_pem: bytes


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


@pytest.fixture(scope="session")
def test_ca(tmp_path_factory: pytest.TempPathFactory) -> ThrowawayCA:
    """A CA made for this test run and a server certificate valid for *.spot.robot, by openssl."""
    d = tmp_path_factory.mktemp("spot-ca")
    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    _openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
             "-subj", "/CN=LEGS throwaway test CA", "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign", cwd=d)
    _openssl("req", *ec, "-keyout", "server.key", "-out", "server.csr", "-subj", "/CN=api.spot.robot", cwd=d)
    (d / "ext.cnf").write_text("subjectAltName=DNS:*.spot.robot,DNS:spot.robot\nbasicConstraints=CA:FALSE\n"
                               "keyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth\n")
    _openssl("x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
             "-out", "server.pem", "-days", "2", "-extfile", "ext.cnf", cwd=d)
    return ThrowawayCA(d / "ca.pem", (d / "server.pem").read_bytes(), (d / "server.key").read_bytes())


@pytest.fixture
def kitchen():
    return load_scene("kitchen")


@pytest.fixture
def fake_spot(test_ca: ThrowawayCA, kitchen) -> Iterator[FakeSpot]:
    """A running fake Spot whose clock is an hour ahead of ours, in the kitchen scene."""
    start = map_pose_of(kitchen, kitchen.robot)
    fake = FakeSpot(test_ca.cert_pem, test_ca.key_pem, clock_offset=3600.0, scene=kitchen,
                    scene_pose=SE2(start.x, start.y, start.yaw))
    fake.start()
    yield fake
    fake.stop()
