"""The SQLite recorder: WAL, committed as it happens, exported in order."""

from __future__ import annotations

import sqlite3

import pytest

from server.recording import Event, Recorder, RecordingNotFound


def test_events_are_on_disk_as_soon_as_they_are_appended(tmp_path):
    path = tmp_path / "r.sqlite"
    recorder = Recorder(path)
    rec = recorder.start({"name": "kitchen"}, {"fusion": {}}, "sim")
    recorder.commit(rec, 0, [Event("input", {"text": "the red cup"})])
    recorder.commit(rec, 1, [Event("action", {"action": "LOOK"})])
    other = sqlite3.connect(path)  # another process would see the same: nothing waits in memory
    assert other.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert other.execute("SELECT COUNT(*) FROM events").fetchone()[0] == 2
    other.close()
    data = recorder.export(rec)
    assert [e["kind"] for e in data["events"]] == ["input", "action"]
    assert data["events"][0]["payload"] == {"text": "the red cup"}
    assert recorder.list() == [
        {
            "id": rec,
            "started": data["started"],
            "scene": "kitchen",
            "robot": "sim",
            "status": "running",
            "steps": 1,
        }
    ]
    with pytest.raises(RecordingNotFound):
        recorder.export(rec + 1)
    with pytest.raises(ValueError, match="unknown event kind"):
        recorder.commit(rec, 2, [Event("gossip", {})])  # type: ignore[arg-type]
    recorder.close()
