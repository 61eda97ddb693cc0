"""The dashboard's image gesture: read, checked for plausibility, placed by the right camera pose;
a rejected gesture changes nothing."""

import json
from pathlib import Path

import pytest
from server_support import AUTH, frame

POINTING = Path(__file__).resolve().parents[3] / "shared" / "data" / "pointing" / "0126_t1_color.png"
# where the camera of ../shared/data/pointing would stand in the 5 m x 5 m kitchen: 2.3 m up at
# its south edge, looking north and 25 degrees down (the tilt the person's body shows in the frames)
PHOTO_POSE = json.dumps({"position": [2.5, 0.05, 2.3], "yaw_deg": 90, "pitch_deg": 25})
needs_photo = pytest.mark.skipif(not POINTING.is_file(), reason=f"no pointing frame at {POINTING}")


def post(client, **form):
    files = {"file": (POINTING.name, POINTING.read_bytes(), "image/png")}
    return client.post("/api/gesture/image", files=files, data=form, headers=AUTH)


@needs_photo
def test_a_photo_placed_by_the_wrong_camera_is_rejected_and_changes_nothing(client):
    pytest.importorskip("mediapipe")
    before = frame(client)
    response = post(client)  # the robot's own camera: 0.6 m up, 15 degrees down
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail.startswith("gesture not used:") and "robot camera" in detail
    assert "set the camera pose" in detail
    after = frame(client)
    assert after["cone"] is None and "gesture" not in after["layers"]
    assert after["entropy"] == before["entropy"]


@needs_photo
def test_a_photo_with_the_operators_camera_pose_becomes_a_gesture_cone(client):
    pytest.importorskip("mediapipe")
    before = frame(client)["entropy"]
    response = post(client, camera_pose=PHOTO_POSE)
    assert response.status_code == 200, response.text
    body = response.json()
    reading = body["reading"]
    assert body["applied"] and reading["camera"] == "operator" and reading["lift"] == "foreshortening"
    assert 0.8 < reading["wrist_height_m"] < 1.3 and 1.4 < reading["stature_m"] < 1.9
    x, y, z = reading["floor_hit"]
    assert 0 <= x <= 2.5 and 0 <= y <= 5.0 and z == pytest.approx(0.0, abs=1e-6)  # to her right
    assert body["axis"][2] < 0 and body["axis"][0] < 0
    after = frame(client)
    assert after["cone"]["axis"] == body["axis"] and "gesture" in after["layers"]
    assert after["entropy"] < before


@needs_photo
def test_apply_false_reads_the_gesture_without_changing_the_belief(client):
    pytest.importorskip("mediapipe")
    response = post(client, camera_pose=PHOTO_POSE, apply="false")
    assert response.status_code == 200, response.text
    assert response.json()["applied"] is False
    assert frame(client)["cone"] is None


@needs_photo
def test_a_person_outside_the_map_is_rejected(client):
    pytest.importorskip("mediapipe")
    far = json.dumps({"position": [2.5, 2.0, 2.3], "yaw_deg": 90, "pitch_deg": 25})
    response = post(client, camera_pose=far)
    assert response.status_code == 422
    assert "outside the map" in response.json()["detail"]
    assert frame(client)["cone"] is None


@pytest.mark.parametrize(
    ("form", "message"),
    [
        ({"camera_pose": "not json"}, "camera_pose: expected JSON"),
        (
            {"camera_pose": json.dumps({"position": [1, 1, -1], "yaw_deg": 0, "pitch_deg": 10})},
            "above the floor",
        ),
        ({"camera_pose": json.dumps({"matrix": [1, 2, 3]})}, "camera_pose: expected JSON"),
        ({"camera_pose": PHOTO_POSE, "intrinsics": json.dumps({"fx": 900})}, "intrinsics: missing"),
    ],
)
@needs_photo
def test_bad_camera_pose_or_intrinsics_are_named(client, form, message):
    pytest.importorskip("mediapipe")
    response = post(client, **form)
    assert response.status_code == 422
    assert message in response.json()["detail"]
    assert frame(client)["cone"] is None
