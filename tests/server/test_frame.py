"""The frame on the wire (issue 12, item 2): one typed, versioned model feeds the websocket, the
recording and the replay; its JSON schema and the frontend's typedefs are generated from it."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
from frame_support import frame_at
from pydantic import ValidationError
from server_support import AUTH

from server.frame import SCHEMA_VERSION, Frame
from server.frame_schema import SCHEMA_PATH, TYPEDEF_PATH, schema_text, typedef_text


def test_the_schema_and_the_frontend_typedefs_are_what_the_model_gives():
    assert SCHEMA_PATH.read_text(encoding="utf-8") == schema_text(), "run python -m server.frame_schema"
    assert TYPEDEF_PATH.read_text(encoding="utf-8") == typedef_text(), "run python -m server.frame_schema"
    schema = json.loads(schema_text())
    assert set(schema["required"]) == set(Frame.model_fields)  # every field is always sent
    assert all(prop.get("description") for prop in schema["properties"].values())  # documented


def test_every_field_has_its_typedef_property():
    typedefs = typedef_text()
    for name in Frame.model_fields:
        assert f"}} {name} - " in typedefs, name


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node to parse the typedef file")
def test_the_typedef_file_is_valid_javascript():
    subprocess.run(["node", "--check", str(TYPEDEF_PATH)], check=True, capture_output=True, timeout=30)


def test_a_frame_refuses_non_finite_numbers_where_it_is_built():
    frame_at(0)  # the real thing builds
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValidationError, match="entropy"):
            frame_at(0, entropy=bad)
    with pytest.raises(ValidationError, match="schema_version"):
        Frame.model_validate({**frame_at(0).model_dump(), "schema_version": SCHEMA_VERSION + 1})


def test_the_websocket_the_recording_and_the_api_carry_the_same_frames(client):
    with client.websocket_connect("/ws/stream") as ws:
        sent = [ws.receive_text()]
        client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
        client.post("/api/robot/look", headers=AUTH)
        while json.loads(sent[-1])["action"] != "LOOK":
            sent.append(ws.receive_text())
    latest = client.get("/api/session").json()["frame"]
    recording = client.get(f"/api/recordings/{latest['recording']}", headers=AUTH).json()
    recorded = [e["payload"] for e in recording["events"] if e["kind"] == "frame"]
    for text in sent:  # what a viewer got is in the recording, field for field
        assert json.loads(text) in recorded
        assert Frame.model_validate_json(text).schema_version == SCHEMA_VERSION
    assert latest == recorded[-1] == json.loads(sent[-1])
    assert all(Frame.model_validate(f) for f in recorded)  # replay reads them back as frames
