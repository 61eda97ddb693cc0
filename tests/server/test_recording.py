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


def test_a_step_is_committed_whole_or_not_at_all(tmp_path):
    recorder = Recorder(tmp_path / "r.sqlite")
    rec = recorder.start({"name": "kitchen"}, {}, "sim")
    with pytest.raises(ValueError, match="unknown event kind"):
        recorder.commit(rec, 1, [Event("action", {"action": "LOOK"}), Event("gossip", {})])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="Out of range float"):
        recorder.commit(
            rec, 1, [Event("action", {"action": "LOOK"}), Event("frame", {"entropy": float("nan")})]
        )
    assert recorder.export(rec)["events"] == []  # neither half of either step
    recorder.commit(rec, 1, [Event("action", {"action": "FIND"}), Event("frame", '{"step":1}')], done=True)
    assert recorder.export(rec)["status"] == "done" and len(recorder.export(rec)["events"]) == 2
    recorder.finish(rec)  # already ended: stays as it was
    assert recorder.export(rec)["status"] == "done"
    recorder.close()


def test_recordings_left_running_are_marked_interrupted_when_the_store_is_next_opened(tmp_path):
    path = tmp_path / "r.sqlite"
    first = Recorder(path)
    done, cut = (first.start({"name": n}, {}, "sim") for n in ("kitchen", "office"))
    first.commit(done, 1, [Event("frame", "{}")], done=True)
    first.commit(cut, 3, [Event("frame", "{}")])
    first.close()  # as a killed server leaves it: `cut` still running
    again = Recorder(path)
    assert again.interrupted == (cut,)
    statuses = {r["id"]: r["status"] for r in again.list()}
    assert statuses == {done: "done", cut: "interrupted"}
    exported = again.export(cut)
    assert exported["ended"] == exported["events"][-1]["t"]  # it ended at its last event
    again.close()


def test_a_store_from_before_statuses_gets_them(tmp_path):
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.executescript(
        "CREATE TABLE recordings (id INTEGER PRIMARY KEY AUTOINCREMENT, started REAL NOT NULL, "
        "scene TEXT NOT NULL, config TEXT NOT NULL, robot TEXT NOT NULL);"
        "INSERT INTO recordings (started, scene, config, robot) "
        "VALUES (1.0, '{\"name\": \"kitchen\"}', '{}', 'sim');"
    )
    db.commit()
    db.close()
    recorder = Recorder(path)  # no promise of completeness was made for it: interrupted
    assert recorder.interrupted == (1,) and recorder.list()[0]["status"] == "interrupted"
    recorder.close()
