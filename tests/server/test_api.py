"""Every endpoint of the API through FastAPI's TestClient: what it does, its errors and its auth."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from server_support import AUTH, TOKEN, frame

from server.stream import dequantise

MUTATING = [
    ("post", "/api/session/control", {"action": "start"}),
    ("patch", "/api/session/settings", {"solver": "greedy"}),
    ("post", "/api/instruction", {"text": "the red cup"}),
    ("post", "/api/gesture/ray", {"origin": [0.5, 4.5], "direction": [3.0, 0.0]}),
    ("post", "/api/robot/forward", None),
    ("post", "/api/robot/stop", None),
    ("post", "/api/robot/heartbeat", None),
    ("post", "/api/scene/builtin", {"name": "office"}),
]


def belief(f: dict) -> np.ndarray:
    return dequantise(f["belief"], f["belief_peak"]).reshape(f["shape"])


@pytest.mark.parametrize(("method", "path", "body"), MUTATING)
@pytest.mark.parametrize("headers", [{}, {"Authorization": "Bearer wrong"}, {"Authorization": "Basic x"}])
def test_mutating_endpoints_refuse_without_the_token_and_change_nothing(client, method, path, body, headers):
    before = client.get("/api/session").json()
    response = client.request(method, path, json=body, headers=headers)
    assert response.status_code == 401
    assert response.headers["www-authenticate"] == "Bearer"
    after = client.get("/api/session").json()
    assert after["frame"]["belief"] == before["frame"]["belief"]
    assert after["frame"]["pose"] == before["frame"]["pose"]
    assert after["settings"] == before["settings"] and after["scene"] == before["scene"]


@pytest.mark.parametrize("path", ["/api/speech", "/api/gesture/image", "/api/scene"])
def test_uploads_refuse_without_the_token(client, path):
    files = {"file": ("x.png", b"\x89PNG", "image/png")}
    assert client.post(path, files=files).status_code == 401


def test_login_cookie_with_its_csrf_header_lets_the_console_operate(client):
    assert client.get("/api/auth").json() == {"operator": False, "csrf": None, "token_refused": False}
    assert client.post("/api/login", json={"token": "nope"}).status_code == 401
    assert "legs_operator" not in client.cookies
    response = client.post("/api/login", json={"token": TOKEN})
    assert response.status_code == 200 and response.json()["operator"] is True
    csrf = response.json()["csrf"]
    cookie = response.headers["set-cookie"].lower()
    assert "samesite=strict" in cookie and "httponly" in cookie
    assert client.get("/api/auth").json() == {"operator": True, "csrf": csrf, "token_refused": False}
    assert client.post("/api/robot/heartbeat", headers={"X-CSRF-Token": csrf}).status_code == 200
    client.post("/api/logout", headers={"X-CSRF-Token": csrf})
    client.cookies.clear()
    assert client.post("/api/robot/heartbeat", headers={"X-CSRF-Token": csrf}).status_code == 401


def test_healthz_and_pages(client):
    assert client.get("/healthz").json() == {
        "status": "ok",
        "session": "paused",
        "viewers": 0,
        "loop_steps": 0,
        "step_ms": None,
    }
    for page, marker in [("/", "operator console"), ("/watch", "LEGS · live"), ("/replay/1", "replay")]:
        response = client.get(page)
        assert response.status_code == 200 and marker in response.text
    assert client.get("/static/console.js").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    for path in [
        "/api/instruction",
        "/api/speech",
        "/api/gesture/ray",
        "/api/gesture/image",
        "/api/session/control",
        "/api/session/settings",
        "/api/robot/{command}",
        "/api/scene",
        "/api/recordings/{recording_id}",
    ]:
        assert path in paths
    assert client.get("/api/view").json() == {"viser_port": None}
    docs = client.get("/docs")
    assert docs.status_code == 200 and "/docs-assets/swagger-ui-bundle.js" in docs.text
    assert "cdn" not in docs.text.lower()
    assert client.get("/docs-assets/swagger-ui-bundle.js").status_code == 200


def test_session_state_hides_the_target_until_revealed(client):
    state = client.get("/api/session").json()
    assert "target" not in state["scene"]
    assert state["frame"]["target"] is None and state["frame"]["target_belief"] is None
    assert state["robot"] == {"kind": "sim", "state": "ready", "battery": None, "last_error": None}
    client.patch("/api/session/settings", json={"reveal_target": True}, headers=AUTH)
    state = client.get("/api/session").json()
    assert state["scene"]["target"] == "cup_window" and state["frame"]["target"] == "cup_window"
    assert 0 < state["frame"]["target_belief"] < 1


def test_the_words_reach_the_belief_at_the_red_cup_the_robot_detects(client):
    response = client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    assert response.status_code == 200
    body = response.json()
    assert body["grounder"].startswith("lexical fallback")
    assert body["kappa"]["cup_window"] == body["kappa"]["cup_table"] == body["kappa"]["cup_floor"] == 1.0
    assert body["kappa"]["bottle"] < 0.5
    words = belief(frame(client))
    # nothing from the hidden object map: the cup by the window and the bottle, both unseen, are alike
    assert words[8, 8] == pytest.approx(words[7, 6], rel=0.01)
    client.post("/api/robot/look", headers=AUTH)  # sees the floor cup (7, 2) and the book (1, 1)
    f = frame(client)
    language = dequantise(f["layers"]["language"], 1.0).reshape(f["shape"])
    assert language[2, 7] == language.max() > language[1, 1]  # Eq. 5 at detection: kappa 1.0 vs 0.0
    assert language[8, 8] == pytest.approx(language[7, 6])  # still unseen: no words there yet
    assert belief(f)[2, 7] == belief(f).max() and f["instruction"] == "the red cup"


@pytest.mark.parametrize(
    ("body", "field"), [({}, "text"), ({"text": ""}, "text"), ({"txt": "cup"}, "text"), ({"text": 5}, "text")]
)
def test_malformed_instruction_is_422_naming_the_field(client, body, field):
    response = client.post("/api/instruction", json=body, headers=AUTH)
    assert response.status_code == 422
    assert response.json()["detail"].startswith(field)


def test_drawn_ray_adds_a_gesture_cone_towards_the_window_cup(client):
    # person at the left edge pointing right along row 8, at the cup by the window (8, 8)
    response = client.post(
        "/api/gesture/ray", json={"origin": [0.25, 4.25], "direction": [4.0, 0.0]}, headers=AUTH
    )
    assert response.status_code == 200
    cone = response.json()
    minimum = client.get("/api/session").json()["config"]["gesture"]["sigma_min_deg"]
    assert cone["apex"] == [0.25, 4.25, 1.3] and cone["sigma_deg"] == pytest.approx(minimum)  # one direction
    p = belief(frame(client))
    assert p[8, 8] > p[2, 7] and p[8, 8] > p[5, 2]
    f = frame(client)
    assert f["cone"]["axis"][0] > 0.9 and "gesture" in f["layers"]


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"origin": [1, 1], "direction": [0, 0]}, "direction"),
        ({"origin": [1], "direction": [1, 0]}, "origin"),
        ({"origin": [1, 1], "direction": [1, 0], "wrist_height": -1}, "wrist_height"),
    ],
)
def test_malformed_ray_is_422_naming_the_field(client, body, field):
    response = client.post("/api/gesture/ray", json=body, headers=AUTH)
    assert response.status_code == 422 and response.json()["detail"].startswith(field)


def test_control_start_pause_step_reset(client):
    assert client.post("/api/session/control", json={"action": "step"}, headers=AUTH).json()["step"] == 1
    assert (
        client.post("/api/session/control", json={"action": "start"}, headers=AUTH).json()["status"]
        == "running"
    )
    assert client.post("/api/session/control", json={"action": "step"}, headers=AUTH).status_code == 409
    deadline = time.time() + 20  # the loop steps on its own (slowly on a loaded machine)
    while frame(client)["step"] < 2 and frame(client)["status"] == "running":
        assert time.time() < deadline, "the loop took no step by itself"
        time.sleep(0.05)
    paused = client.post("/api/session/control", json={"action": "pause"}, headers=AUTH).json()
    assert paused["status"] in ("paused", "done") and paused["step"] > 1
    recording = frame(client)["recording"]
    reset = client.post("/api/session/control", json={"action": "reset"}, headers=AUTH).json()
    assert reset == {"ok": True, "status": "paused", "step": 0}
    assert frame(client)["recording"] == recording + 1 and frame(client)["pose"] == [0, 0, 0]
    bad = client.post("/api/session/control", json={"action": "jump"}, headers=AUTH)
    assert bad.status_code == 422 and bad.json()["detail"].startswith("action")


def test_search_runs_to_find(client):
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    deadline = time.time() + 90  # PO-UCT usually finds in a few steps; leave room on a loaded machine
    while frame(client)["status"] != "done" and time.time() < deadline:
        time.sleep(0.1)
    f = frame(client)
    assert f["status"] == "done" and f["action"] == "FIND" and f["found"]["cell"] >= 0
    assert f["plan"]["simulations"] > 0
    assert client.post("/api/session/control", json={"action": "start"}, headers=AUTH).status_code == 409


def test_settings_change_live_and_weights_rebuild_the_belief(client):
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    client.post("/api/robot/look", headers=AUTH)  # the words reach the belief at the cup it sees
    informed = frame(client)["entropy"]
    response = client.patch(
        "/api/session/settings",
        json={
            "weights": {"w_l": 0.0},
            "solver": "heuristic",
            "planner": {"num_sims": 300},
            "layer": "language",
        },
        headers=AUTH,
    )
    assert response.status_code == 200
    body = response.json()
    assert body["config"]["fusion"]["w_l"] == 0.0 and body["config"]["planner"]["num_sims"] == 300
    assert body["settings"]["solver"] == "heuristic" and body["settings"]["layer"] == "language"
    f = frame(client)
    assert f["solver"] == "heuristic" and f["layer"] == "language"
    assert abs(f["entropy"] - informed) > 0.01  # the language evidence no longer counts
    client.post("/api/session/control", json={"action": "reset"}, headers=AUTH)
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    client.post("/api/robot/look", headers=AUTH)  # the same search with w_l = 0 from the start
    assert frame(client)["entropy"] == pytest.approx(f["entropy"], abs=1e-6)
    client.patch("/api/session/settings", json={"weights": {"w_l": 1.0}}, headers=AUTH)
    assert frame(client)["entropy"] == pytest.approx(informed, abs=1e-6)


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"solver": "astar"}, "solver"),
        ({"weights": {"w_v": -1}}, "weights.w_v"),
        ({"planner": {"num_sims": 0}}, "planner.num_sims"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_settings_are_422_naming_the_field(client, body, field):
    response = client.patch("/api/session/settings", json=body, headers=AUTH)
    assert response.status_code == 422 and response.json()["detail"].startswith(field)


def test_robot_commands(client):
    assert client.post("/api/robot/forward", headers=AUTH).status_code == 200
    assert frame(client)["pose"] == [1, 0, 0] and frame(client)["action"] == "FORWARD"
    client.post("/api/robot/turn_left", headers=AUTH)
    assert frame(client)["pose"] == [1, 0, 1]
    client.post("/api/robot/backward", headers=AUTH)
    client.post("/api/robot/turn_right", headers=AUTH)
    assert frame(client)["pose"] == [1, 0, 0]
    before = frame(client)["entropy"]
    client.post("/api/robot/look", headers=AUTH)
    f = frame(client)
    assert f["action"] == "LOOK" and f["entropy"] != before and "vision" in f["layers"]
    assert client.post("/api/robot/sit", headers=AUTH).status_code == 200
    assert client.post("/api/robot/stand", headers=AUTH).status_code == 200
    assert client.post("/api/robot/fly", headers=AUTH).status_code == 422
    client.post("/api/robot/find", headers=AUTH)
    assert frame(client)["status"] == "done" and frame(client)["found"] is not None
    assert client.post("/api/robot/forward", headers=AUTH).status_code == 409


def test_stop_halts_the_loop_and_the_robot_and_start_resumes(client):
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    response = client.post("/api/robot/stop", headers=AUTH)
    assert response.status_code == 200 and response.json()["status"] == "paused"
    assert client.get("/api/session").json()["robot"]["state"] == "paused"
    step = frame(client)["step"]
    time.sleep(0.2)
    assert frame(client)["step"] == step
    assert (
        client.post("/api/session/control", json={"action": "start"}, headers=AUTH).json()["status"]
        == "running"
    )
    assert client.get("/api/session").json()["robot"]["state"] == "ready"
    client.post("/api/session/control", json={"action": "pause"}, headers=AUTH)


def _scene_yaml(**changes: object) -> bytes:
    data = {
        "name": "tiny",
        "size": [4, 3],
        "cell_size": 0.5,
        "obstacles": [[1, 1]],
        "objects": [{"id": "mug", "cell": [3, 2], "category": "mug", "attributes": {"color": "blue"}}],
        "robot": {"x": 0, "y": 0, "heading": 0},
        "target": "mug",
        **changes,
    }
    return yaml.safe_dump(data).encode()


def test_scene_upload_starts_a_new_episode_on_it(client):
    files = {"file": ("tiny.yaml", _scene_yaml(), "application/x-yaml")}
    response = client.post("/api/scene", files=files, headers=AUTH)
    assert response.status_code == 200 and response.json()["name"] == "tiny"
    assert "target" not in response.json()
    assert frame(client)["shape"] == [3, 4]
    client.post("/api/robot/forward", headers=AUTH)
    assert frame(client)["pose"] == [1, 0, 0]
    as_json = {
        "file": ("t.json", json.dumps(yaml.safe_load(_scene_yaml(name="json"))).encode(), "application/json")
    }
    assert client.post("/api/scene", files=as_json, headers=AUTH).json()["name"] == "json"
    assert "office" in client.get("/api/scenes").json()
    assert client.post("/api/scene/builtin", json={"name": "office"}, headers=AUTH).json()["name"] == "office"


def test_scene_upload_errors(client):
    bad = {
        "file": (
            "bad.yaml",
            _scene_yaml(objects=[{"id": "m", "cell": [9, 9], "category": "mug"}]),
            "text/yaml",
        )
    }
    response = client.post("/api/scene", files=bad, headers=AUTH)
    assert response.status_code == 422 and "objects.0.cell" in response.json()["detail"]
    broken = {"file": ("b.yaml", b"size: [4, 3\nrobot: {", "text/yaml")}
    assert client.post("/api/scene", files=broken, headers=AUTH).status_code == 422
    wrong_type = {"file": ("scene.txt", b"size: [2, 2]", "text/plain")}
    response = client.post("/api/scene", files=wrong_type, headers=AUTH)
    assert response.status_code == 415 and ".yaml" in response.json()["detail"]
    big = {"file": ("big.yaml", b"#" * (1024 * 1024 + 10), "text/yaml")}
    assert client.post("/api/scene", files=big, headers=AUTH).status_code == 413
    unknown = client.post("/api/scene/builtin", json={"name": "moon"}, headers=AUTH)
    assert unknown.status_code == 422 and unknown.json()["detail"].startswith("name")
    assert frame(client)["shape"] == [10, 10]  # nothing changed


def test_request_bodies_over_the_limit_are_refused_before_parsing(client):
    files = {"file": ("huge.webm", b"0" * (17 * 1024 * 1024), "audio/webm")}
    assert client.post("/api/speech", files=files, headers=AUTH).status_code == 413


def test_speech_upload_limits_and_availability(client):
    wrong = {"file": ("a.txt", b"hello", "text/plain")}
    response = client.post("/api/speech", files=wrong, headers=AUTH)
    assert response.status_code == 415 and "audio/webm" in response.json()["detail"]
    big = {"file": ("a.webm", b"0" * (10 * 1024 * 1024 + 1), "audio/webm")}
    assert client.post("/api/speech", files=big, headers=AUTH).status_code == 413
    empty = {"file": ("a.webm", b"", "audio/webm")}
    assert client.post("/api/speech", files=empty, headers=AUTH).status_code == 422
    garbage = client.post("/api/speech", files={"file": ("a.webm", b"RIFF0000", "audio/webm")}, headers=AUTH)
    if garbage.status_code == 503:
        assert "perception not installed" in garbage.json()["detail"]
    else:
        assert garbage.status_code == 422 and garbage.json()["detail"].startswith("file: the recording")
        assert "/tmp" not in garbage.json()["detail"]


@pytest.mark.skipif(
    shutil.which("espeak-ng") is None or shutil.which("sox") is None,
    reason="needs espeak-ng and sox (apt-get install espeak-ng sox)",
)
def test_spoken_instruction_is_transcribed_and_grounded(client, tmp_path):
    pytest.importorskip("faster_whisper")
    raw, clip = tmp_path / "raw.wav", tmp_path / "clip.wav"
    subprocess.run(["espeak-ng", "-s", "130", "-w", str(raw), "find the red cup"], check=True)
    subprocess.run(["sox", str(raw), "-r", "16000", "-c", "1", str(clip)], check=True)
    before = frame(client)["entropy"]
    response = client.post(
        "/api/speech", files={"file": ("clip.wav", clip.read_bytes(), "audio/wav")}, headers=AUTH
    )
    assert response.status_code == 200, response.text
    body = response.json()
    assert "red cup" in body["transcript"].lower()
    assert body["kappa"]["cup_window"] > body["kappa"]["bottle"]
    assert frame(client)["entropy"] < before
    recorded = client.get(f"/api/recordings/{frame(client)['recording']}").json()["events"]
    assert any(e["payload"].get("modality") == "speech" for e in recorded if e["kind"] == "input")


def _png(rgb: np.ndarray) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(rgb).save(out, format="PNG")
    return out.getvalue()


def test_gesture_image_limits_and_a_frame_with_no_person(client):
    wrong = {"file": ("a.gif", b"GIF89a", "image/gif")}
    assert client.post("/api/gesture/image", files=wrong, headers=AUTH).status_code == 415
    big = {"file": ("a.png", b"0" * (8 * 1024 * 1024 + 1), "image/png")}
    assert client.post("/api/gesture/image", files=big, headers=AUTH).status_code == 413
    garbage = client.post(
        "/api/gesture/image", files={"file": ("a.png", b"not a png", "image/png")}, headers=AUTH
    )
    assert garbage.status_code == 422 and garbage.json()["detail"].startswith("file")
    empty_room = {"file": ("room.png", _png(np.full((240, 320, 3), 200, dtype=np.uint8)), "image/png")}
    response = client.post("/api/gesture/image", files=empty_room, headers=AUTH)
    assert response.status_code in (422, 503)
    if response.status_code == 422:
        assert "no pointing gesture" in response.json()["detail"]
    else:
        assert "perception not installed" in response.json()["detail"]
    assert frame(client)["cone"] is None


def test_recordings_list_export_and_download(client):
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    client.post("/api/robot/look", headers=AUTH)
    listing = client.get("/api/recordings").json()
    assert listing[0]["steps"] == 1 and listing[0]["scene"] == "kitchen"
    rec = client.get(f"/api/recordings/{listing[0]['id']}", headers=AUTH).json()
    kinds = [e["kind"] for e in rec["events"]]
    assert {"input", "action", "observation", "frame"} <= set(kinds)
    assert rec["scene"]["target"] == "cup_window" and rec["config"]["fusion"]["w_l"] == 1.0
    assert "target" not in client.get(f"/api/recordings/{listing[0]['id']}").json()["scene"]  # visitors
    text_input = next(e for e in rec["events"] if e["kind"] == "input")
    assert text_input["payload"]["text"] == "the red cup"
    download = client.get(f"/api/recordings/{listing[0]['id']}?download=true")
    assert "attachment" in download.headers["content-disposition"]
    assert client.get("/api/recordings/999").status_code == 404
    assert client.get("/api/recordings/abc").status_code == 422


POINTING = sorted((Path(__file__).resolve().parents[3] / "shared" / "data" / "pointing").glob("*_color.png"))


@pytest.mark.skipif(not POINTING, reason="real pointing frames not found in ../shared/data/pointing")
def test_a_photo_of_a_person_pointing_becomes_a_gesture_cone(client):
    pytest.importorskip("mediapipe")
    before = frame(client)["entropy"]
    files = {"file": (POINTING[0].name, POINTING[0].read_bytes(), "image/png")}
    pose = '{"position": [2.5, 0.05, 2.3], "yaw_deg": 90, "pitch_deg": 25}'  # the photo's camera
    response = client.post("/api/gesture/image", files=files, data={"camera_pose": pose}, headers=AUTH)
    assert response.status_code == 200, response.text
    cone = response.json()
    assert cone["axis"][2] < 0  # pointing down, at the floor in front of the camera
    after = frame(client)
    assert after["cone"]["axis"] == cone["axis"] and "gesture" in after["layers"]
    assert after["entropy"] < before


def test_stop_answers_at_once_while_the_planner_thinks_and_its_plan_is_dropped(client):
    budget = {"planner": {"time_budget_s": 2.0}}
    assert client.patch("/api/session/settings", json=budget, headers=AUTH).status_code == 200
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    time.sleep(0.4)  # the planner is inside its 2 s budget now
    started = time.perf_counter()
    response = client.post("/api/robot/stop", headers=AUTH)
    assert response.status_code == 200 and time.perf_counter() - started < 0.5
    time.sleep(2.5)  # the plan in flight finishes and is dropped
    f = frame(client)
    assert f["step"] == 0 and f["status"] == "paused" and f["pose"] == [0, 0, 0]


def test_continuous_mode_searches_again_with_the_same_instruction(client):
    client.patch("/api/session/settings", json={"continuous": True, "pause_after_find_s": 0.0}, headers=AUTH)
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    first = frame(client)["recording"]
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    deadline = time.time() + 90
    while frame(client)["recording"] == first:
        assert time.time() < deadline, "no second episode"
        time.sleep(0.1)
    f = frame(client)
    client.post("/api/session/control", json={"action": "pause"}, headers=AUTH)
    assert f["instruction"] == "the red cup" and "language" in f["layers"]
    events = client.get(f"/api/recordings/{f['recording']}").json()["events"]
    assert any(e["payload"].get("modality") == "carried over" for e in events if e["kind"] == "input")
