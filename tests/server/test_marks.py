"""Set-of-Marks grounding of the robot's camera frames on POST /api/instruction (paper Eq. 5).

The robot here is the simulator in the full kitchen (its three red cups rendered in its camera
frames), while the session's map may list no objects, as a Spot's map does: then the marks are
the only language evidence. The chat grounder talks to a local OpenAI-compatible server.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from server_support import AUTH, PERCEPTION, frame, make_settings

from legs_core.world import Pose, World, load_scene
from robot_bridge import Robot, SimRobot
from server.app import ServerSettings, create_app
from server.grounding import ground_instruction
from server.scene_view import camera_panel

KITCHEN = load_scene("kitchen").with_robot(Pose(3, 0, 0))  # the floor cup ahead, the other two out of view
MAP_ONLY = dataclasses.replace(KITCHEN, objects=(), target=None)
CUP_FLOOR = KITCHEN.cell_index(*KITCHEN.object("cup_floor").cell)
RED_CUPS = {KITCHEN.cell_index(*o.cell) for o in KITCHEN.objects if o.category == "cup"}


def robot_in_the_kitchen(world: World) -> Robot:
    """The simulated robot in the real kitchen, wherever the session's map puts it."""
    return SimRobot(KITCHEN.with_robot(world.robot))


def settings_for(tmp_path: Path, world: World, vlm_base_url: str | None = None) -> ServerSettings:
    return dataclasses.replace(
        make_settings(tmp_path),
        world=world,
        robot_factory=robot_in_the_kitchen,
        perception=dataclasses.replace(PERCEPTION, vlm_base_url=vlm_base_url, vlm_timeout_s=5.0),
    )


def instruct(client: TestClient) -> dict:
    response = client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    assert response.status_code == 200
    return response.json()


def recorded_instruction(client: TestClient) -> dict:
    events = client.get(f"/api/recordings/{frame(client)['recording']}").json()["events"]
    return next(e["payload"] for e in events if e["kind"] == "input" and e["payload"].get("text"))


def test_on_a_map_without_objects_the_marks_raise_the_belief_on_the_red_cup(tmp_path: Path) -> None:
    with TestClient(create_app(settings_for(tmp_path, MAP_ONLY))) as client:
        uniform = frame(client)["max_belief"]
        body = instruct(client)
        assert body["kappa"] == {}  # nothing listed to compare descriptions with
        marks = body["marks"]
        assert marks["grounder"] == "offline" and marks["error"] is None
        assert max(marks["marks"], key=lambda m: m["kappa"])["cell"] == CUP_FLOOR
        after = frame(client)
        assert after["max_cell"] == CUP_FLOOR and after["max_belief"] > 1.2 * uniform  # Eq. 5
        assert after["marks"] == marks  # the viewers get the marks too
        assert recorded_instruction(client)["marks"] == marks


def test_a_configured_vlm_scores_the_marks(tmp_path: Path, vlm_server) -> None:
    vlm_server.reply = (200, json.dumps({"scores": [{"mark": 1, "score": 0.95}]}))
    with TestClient(create_app(settings_for(tmp_path, MAP_ONLY, vlm_server.base_url))) as client:
        marks = instruct(client)["marks"]
        assert marks["grounder"] == "chat" and marks["error"] is None
        first, *others = marks["marks"]
        assert first["mark"] == 1 and first["kappa"] == 0.95 and first["cell"] >= 0
        assert others and all(m["kappa"] == 0.0 for m in others)  # marks it left out
        assert frame(client)["max_cell"] == first["cell"]
    (request,) = vlm_server.requests
    user = next(m for m in request["body"]["messages"] if m["role"] == "user")
    assert "the red cup" in user["content"][0]["text"]
    assert user["content"][1]["image_url"]["url"].startswith("data:image/png;base64,")


@pytest.mark.parametrize(("reachable", "message"), [(True, "HTTP 500"), (False, "cannot reach")])
def test_a_failing_vlm_leaves_the_objects_kappa_and_says_why(
    tmp_path: Path, vlm_server, reachable: bool, message: str
) -> None:
    vlm_server.reply = (500, "")
    url = vlm_server.base_url if reachable else "http://127.0.0.1:9/v1"
    with TestClient(create_app(settings_for(tmp_path, KITCHEN, url))) as client:
        body = instruct(client)
        assert body["kappa"]["cup_floor"] == body["kappa"]["cup_window"] == 1.0
        marks = body["marks"]
        assert marks["grounder"] == "chat" and marks["marks"] == [] and message in marks["error"]
        client.post("/api/robot/look", headers=AUTH)  # the objects' kappa applies as they are seen
        after = frame(client)
        assert after["instruction"] == "the red cup" and "language" in after["layers"]
        assert after["max_cell"] in RED_CUPS
        assert message in recorded_instruction(client)["marks"]["error"]


def test_the_camera_panel_shows_the_marks_with_their_kappa_the_best_in_green() -> None:
    from legs_core.perception.draw import COLOURS, draw_marks

    look = robot_in_the_kitchen(MAP_ONLY).look()
    grounding = ground_instruction(MAP_ONLY, "the red cup", look, False, PERCEPTION)
    best = max(grounding.marks, key=lambda m: m.kappa)
    panel = camera_panel(look, grounding)
    ys, xs = np.nonzero((panel == COLOURS["cone"]).all(axis=2))
    x0, y0, x1, y1 = best.box
    assert len(xs) and x0 - 1 <= xs.min() and xs.max() <= x1 + 40  # its outline, its caption beside it
    assert y0 - 16 <= ys.min() and ys.max() <= y1 + 1
    numbered = draw_marks(look.frames[0].image, [m.box for m in grounding.marks], best.number)
    assert (panel != numbered).any()  # captioned with kappa
    other_look = dataclasses.replace(look)  # marks grounded on another look: its detections instead
    detections = draw_marks(look.frames[0].image, [d.bbox for d in look.detections])
    assert (camera_panel(other_look, grounding) == detections).all()
