"""What a person expects of instructions (issue 16, item 6): a new one replaces the last, an
explicit add keeps both; after FIND the frame says what was found."""

from __future__ import annotations

import numpy as np
import pytest
from server_support import AUTH, frame

from server.stream import dequantise


def _instruct(client, text: str, mode: str | None = None) -> dict:
    """POST /api/instruction, or, for `mode`, the session's own verb through the running app."""
    if mode is None:
        assert client.post("/api/instruction", json={"text": text}, headers=AUTH).status_code == 200
    else:
        session = client.app.state.session
        client.portal.call(lambda: session.instruct(text, mode=mode))
    return frame(client)


def _belief(f: dict) -> np.ndarray:
    return dequantise(f["belief"], f["belief_peak"])


def _look(client) -> dict:
    """A LOOK from the start, facing +x: the robot sees the floor cup (7, 2) and the book (1, 1)."""
    assert client.post("/api/robot/look", headers=AUTH).status_code == 200
    return frame(client)


def test_the_same_instruction_five_times_counts_once(client):
    _look(client)
    once = _instruct(client, "the red cup")
    for _ in range(4):
        again = _instruct(client, "the red cup")
    assert again["instructions"] == ["the red cup"] and again["instruction"] == "the red cup"
    assert again["max_belief"] == pytest.approx(once["max_belief"], rel=1e-9)
    assert again["entropy"] == pytest.approx(once["entropy"], rel=1e-9)


def test_a_new_instruction_replaces_the_last_and_add_keeps_both(client):
    _look(client)
    book = _instruct(client, "the book")  # words after the LOOK score what it saw
    client.post("/api/session/control", json={"action": "reset"}, headers=AUTH)
    _look(client)
    cup = _instruct(client, "the red cup")
    assert _belief(cup)[27] == _belief(cup).max() > _belief(cup)[11]
    replaced = _instruct(client, "the book")  # the cup's words no longer count
    assert replaced["instructions"] == ["the book"]
    assert np.allclose(_belief(replaced), _belief(book), atol=2 / 255)
    both = _instruct(client, "the red cup", mode="add")  # grounded together: both objects match
    assert both["instructions"] == ["the book", "the red cup"]
    assert both["instruction"] == "the book; the red cup"
    assert _belief(both)[27] > _belief(replaced)[27] and _belief(both)[11] > _belief(cup)[11]
    with pytest.raises(ValueError, match="mode"):
        _instruct(client, "the bottle", mode="stack")


def test_after_find_the_frame_says_what_was_found_and_right_or_wrong_only_when_revealed(client):
    _instruct(client, "the red cup")
    assert client.post("/api/robot/find", headers=AUTH).status_code == 200
    found = frame(client)
    assert found["status"] == "done" and found["action"] == "FIND"
    assert set(found["found"]) == {"cell", "object_id", "label", "success"}
    assert found["found"]["success"] is None  # the target is hidden: no verdict for visitors
    client.patch("/api/session/settings", json={"reveal_target": True}, headers=AUTH)
    revealed = frame(client)["found"]
    assert revealed["success"] in (True, False) and revealed["cell"] == found["found"]["cell"]
    assert client.post("/api/session/control", json={"action": "start"}, headers=AUTH).status_code == 409
