"""The session with a Spot (issue 17, cases 6 and 7), through the real SDK against the project's
fake Spot (tests/robot_bridge/fake_spot.py): the robot powers on only when the operator asks,
a command it refuses is no step, and the re-centring after an interrupted move is a visible step
of its own."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from server_support import AUTH, frame, make_settings

from legs_core.world import World, load_scene
from robot_bridge.geometry import SE2, map_pose_of
from server.app import create_app

pytest.importorskip("bosdyn.client")
BRIDGE_TESTS = Path(__file__).resolve().parents[1] / "robot_bridge"
sys.path.insert(0, str(BRIDGE_TESTS))
from fake_spot import FakeSpot, wait_for  # noqa: E402
from spot_support import settings_for  # noqa: E402

from robot_bridge.spot import SpotRobot  # noqa: E402


def _make_ca(directory: Path):
    """The bridge tests' throwaway CA (tests/robot_bridge/conftest.py, loaded under another name)."""
    spec = importlib.util.spec_from_file_location("bridge_fixtures", BRIDGE_TESTS / "conftest.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.make_ca(directory)


@pytest.fixture
def fake(tmp_path: Path) -> Iterator[tuple[FakeSpot, object]]:
    kitchen = load_scene("kitchen")
    ca = _make_ca(tmp_path)
    start = map_pose_of(kitchen, kitchen.robot)
    spot = FakeSpot(ca.cert_pem, ca.key_pem, scene=kitchen, scene_pose=SE2(start.x, start.y, start.yaw))
    spot.start()
    yield spot, ca
    spot.stop()


@pytest.fixture
def client(fake, tmp_path: Path) -> Iterator[TestClient]:
    spot, ca = fake

    def make_spot(world: World) -> SpotRobot:
        return SpotRobot(world, settings_for(spot, ca))

    settings = dataclasses.replace(make_settings(tmp_path), robot_factory=make_spot, robot_kind="spot")
    with TestClient(create_app(settings)) as c:
        yield c


def _moved(spot: FakeSpot, start: SE2) -> float:
    return math.hypot(spot.pose().x - start.x, spot.pose().y - start.y)


def test_the_robot_powers_on_only_when_the_operator_asks(fake, client):
    spot, _ = fake
    assert not spot.powered()  # the server started and connected: motors still off
    state = client.get("/api/session").json()["robot"]
    assert state["kind"] == "spot" and state["state"] == "paused"
    response = client.post("/api/robot/forward", headers=AUTH)
    assert response.status_code == 409 and "refused" in response.json()["detail"]
    assert frame(client)["step"] == 0 and not spot.powered()
    assert client.post("/api/robot/stand", headers=AUTH).status_code == 200
    assert spot.powered()
    run = client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    assert run.status_code == 200 and client.get("/api/session").json()["robot"]["state"] == "ready"
    client.post("/api/session/control", json={"action": "pause"}, headers=AUTH)


def _run_then_pause(client: TestClient) -> int:
    """Run (which resumes the robot), pause, and the step count once the step in flight is in."""
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    client.post("/api/session/control", json={"action": "pause"}, headers=AUTH)
    step = frame(client)["step"]
    while wait_for(lambda seen=step: frame(client)["step"] != seen, timeout=3.0):  # moves take seconds loaded
        step = frame(client)["step"]
    return step


def test_after_an_interrupted_move_the_recentring_is_a_step_of_its_own(fake, client):
    spot, _ = fake
    client.post("/api/robot/stand", headers=AUTH)
    start_step = _run_then_pause(client)
    spot.speed, spot.turn_rate = 0.2, 0.6  # 0.5 m in 2.5 s: a STOP lands in the middle
    start, answers = spot.pose(), []
    mover = threading.Thread(target=lambda: answers.append(client.post("/api/robot/forward", headers=AUTH)))
    mover.start()
    assert wait_for(lambda: _moved(spot, start) > 0.15, timeout=10)
    client.post("/api/robot/stop", headers=AUTH)
    mover.join(timeout=15)
    interrupted = frame(client)
    assert answers[0].status_code == 200 and interrupted["outcome"]["outcome"] == "interrupted"
    assert interrupted["outcome"]["moved"] and interrupted["step"] == start_step + 1  # it moved: a step
    spot.speed, spot.turn_rate = 2.0, 4.0
    _run_then_pause(client)  # the loop's next primitive, or the LOOK below, re-centres first
    assert client.post("/api/robot/look", headers=AUTH).status_code == 200
    events = client.get(f"/api/recordings/{interrupted['recording']}", headers=AUTH).json()["events"]
    actions = [(e["step"], e["payload"]["action"]) for e in events if e["kind"] == "action"]
    after = actions[actions.index((interrupted["step"], "FORWARD")) + 1 :]
    assert after[0] == (interrupted["step"] + 1, "RECENTRE")  # before anything else, as its own step
    assert after[1][0] == interrupted["step"] + 2 and "RECENTRE" not in [name for _, name in after[1:]]
