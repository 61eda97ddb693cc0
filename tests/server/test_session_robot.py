"""The session counts what the robot did (issue 17, case 6), with the simulated robot: a manual
command the robot refuses is answered with why and is no step; a move the map blocks moves
nothing and is no step; each says what happened in the frame and the recording."""

from __future__ import annotations

from server_support import AUTH, frame


def _events(client, recording: int) -> list[dict]:
    return client.get(f"/api/recordings/{recording}", headers=AUTH).json()["events"]


def test_a_manual_command_while_paused_is_refused_with_the_reason_and_is_no_step(client):
    assert client.post("/api/robot/forward", headers=AUTH).status_code == 200
    assert client.post("/api/robot/stop", headers=AUTH).status_code == 200
    before = frame(client)
    response = client.post("/api/robot/turn_left", headers=AUTH)
    assert response.status_code == 409
    assert response.json()["detail"] == "TURN_LEFT refused: paused: stopped by the operator"
    after = frame(client)
    assert after["step"] == before["step"] == 1 and after["pose"] == before["pose"]
    assert after["outcome"] == {
        "action": "TURN_LEFT",
        "outcome": "refused",
        "moved": False,
        "reason": "paused: stopped by the operator",
    }
    assert after["error"] == response.json()["detail"]
    events = [e for e in _events(client, after["recording"]) if e["kind"] != "frame"]
    assert [e["payload"]["action"] for e in events if e["kind"] == "action"] == ["FORWARD"]
    assert events[-1]["kind"] == "control" and events[-1]["payload"]["control"] == "refused"
    assert client.get("/api/recordings", headers=AUTH).json()[0]["steps"] == 1


def test_a_move_the_map_blocks_moves_nothing_and_is_no_step(client):
    response = client.post("/api/robot/backward", headers=AUTH)  # off the map's edge from (0, 0)
    assert response.status_code == 200  # the model's no-op: nothing to refuse
    f = frame(client)
    assert f["step"] == 0 and f["pose"] == [0, 0, 0] and f["error"] is None
    assert f["outcome"] == {"action": "BACKWARD", "outcome": "blocked", "moved": False, "reason": "blocked"}
    assert client.post("/api/robot/forward", headers=AUTH).status_code == 200
    f = frame(client)
    assert f["step"] == 1 and f["action"] == "FORWARD" and f["outcome"]["outcome"] == "done"


def test_a_look_counts_the_objects_of_the_category_the_words_name(client):
    client.post("/api/robot/look", headers=AUTH)
    unprompted = frame(client)["detections"]
    assert len(unprompted) >= 2 and all(d["sought"] for d in unprompted)  # before words: any object
    client.post("/api/session/control", json={"action": "reset"}, headers=AUTH)
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    client.post("/api/robot/look", headers=AUTH)
    seen = frame(client)["detections"]
    assert {d["object_id"] for d in seen} == {d["object_id"] for d in unprompted}
    assert (
        {d["object_id"] for d in seen if d["sought"]}
        == {d["object_id"] for d in seen if d["object_id"].startswith("cup")}
        != set()
    )
    events = client.get(f"/api/recordings/{frame(client)['recording']}", headers=AUTH).json()["events"]
    looked = next(e["payload"] for e in events if e["kind"] == "observation")
    cup_cells = {10 * d["cell"][1] + d["cell"][0] for d in seen if d["sought"]}
    assert set(looked["detected_cells"]) == cup_cells
