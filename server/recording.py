"""Recording sessions to SQLite (WAL) as they happen, and reading them back.

One recording per episode of a session. Each input (instruction, gesture, speech, control),
action, observation and published frame is one row, committed before the loop moves on, so a
crash loses at most the step in flight. Frames are stored as the JSON the viewers received: they
carry the per-step belief summary (entropy, max belief, target belief) and the quantised belief.
All access goes through one thread, the only one that touches the connection.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS recordings (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    started REAL NOT NULL,
    scene TEXT NOT NULL,
    config TEXT NOT NULL,
    robot TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    recording INTEGER NOT NULL REFERENCES recordings(id),
    step INTEGER NOT NULL,
    t REAL NOT NULL,
    kind TEXT NOT NULL,
    payload TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS events_by_recording ON events(recording, id);
"""
KINDS = ("input", "control", "action", "observation", "frame")


class RecordingNotFound(KeyError):
    """No recording with that id."""


class Recorder:
    """A SQLite store of recordings; thread-safe (one connection behind a lock)."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def start(self, scene: dict[str, Any], config: dict[str, Any], robot: str) -> int:
        """A new recording; returns its id."""
        with self._lock:
            cur = self._db.execute(
                "INSERT INTO recordings (started, scene, config, robot) VALUES (?, ?, ?, ?)",
                (time.time(), json.dumps(scene), json.dumps(config), robot),
            )
            return int(cur.lastrowid or 0)

    def append(self, recording: int, step: int, kind: str, payload: dict[str, Any] | str) -> None:
        """One event, committed at once."""
        if kind not in KINDS:
            raise ValueError(f"unknown event kind {kind!r}; expected one of {KINDS}")
        text = payload if isinstance(payload, str) else json.dumps(payload, separators=(",", ":"))
        with self._lock:
            self._db.execute(
                "INSERT INTO events (recording, step, t, kind, payload) VALUES (?, ?, ?, ?, ?)",
                (recording, step, time.time(), kind, text),
            )

    def list(self) -> list[dict[str, Any]]:
        """Every recording, newest first, with its number of steps."""
        with self._lock:
            rows = self._db.execute(
                "SELECT r.id, r.started, r.scene, r.robot, "
                "(SELECT COUNT(*) FROM events e WHERE e.recording = r.id AND e.kind = 'action') "
                "FROM recordings r ORDER BY r.id DESC"
            ).fetchall()
        return [
            {"id": i, "started": s, "scene": json.loads(sc).get("name", "scene"), "robot": rb, "steps": n}
            for i, s, sc, rb, n in rows
        ]

    def export(self, recording: int) -> dict[str, Any]:
        """The whole recording as one JSON-ready dict: metadata and events in order."""
        with self._lock:
            meta = self._db.execute(
                "SELECT id, started, scene, config, robot FROM recordings WHERE id = ?", (recording,)
            ).fetchone()
            if meta is None:
                raise RecordingNotFound(recording)
            rows = self._db.execute(
                "SELECT step, t, kind, payload FROM events WHERE recording = ? ORDER BY id", (recording,)
            ).fetchall()
        return {
            "id": meta[0],
            "started": meta[1],
            "scene": json.loads(meta[2]),
            "config": json.loads(meta[3]),
            "robot": meta[4],
            "events": [{"step": s, "t": t, "kind": k, "payload": json.loads(p)} for s, t, k, p in rows],
        }
