"""POST /api/robot/{command} answers what the robot did with a manual move (issue 17, case 6):
done or blocked, whether it moved, and why; a refused one is 409 with the robot's reason.
The server with the simulated robot, as tests/server builds it."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "server"))
from server_support import AUTH, app_for, frame


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    with TestClient(app_for(tmp_path)) as c:
        yield c


def test_a_manual_move_answers_what_the_robot_did(client):
    answer = client.post("/api/robot/forward", headers=AUTH).json()
    assert answer["outcome"] == {"action": "FORWARD", "outcome": "done", "moved": True, "reason": ""}
    assert answer["step"] == frame(client)["step"] == 1


def test_a_move_the_map_blocks_says_blocked_and_counts_no_step(client):
    client.post("/api/robot/turn_right", headers=AUTH)  # facing the kitchen's edge (-y)
    step = frame(client)["step"]
    answer = client.post("/api/robot/forward", headers=AUTH).json()
    assert answer["outcome"]["outcome"] == "blocked" and not answer["outcome"]["moved"]
    assert answer["step"] == step


def test_look_and_stand_answer_without_an_outcome(client):
    assert client.post("/api/robot/look", headers=AUTH).json()["outcome"] is None
    assert client.post("/api/robot/stand", headers=AUTH).json()["outcome"] is None


def test_a_move_while_the_robot_is_stopped_is_409_with_the_reason(client):
    client.post("/api/robot/stop", headers=AUTH)
    refused = client.post("/api/robot/forward", headers=AUTH)
    assert refused.status_code == 409 and "stopped by the operator" in refused.json()["detail"]
    assert frame(client)["step"] == 0
