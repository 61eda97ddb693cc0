"""Recording sessions to SQLite (WAL) as they happen, and reading them back.

One recording per episode of a session. Each input (instruction, gesture, speech, control),
action, observation and published frame is one row. The session commits a step's rows (its
events and its frame) in one transaction before it publishes the frame, so a crash loses at most
the step in flight and never a step a viewer saw. WAL with synchronous=NORMAL makes a commit
durable against the process dying (kill -9); only a power cut can take the last commits.

A recording is `running` while its episode is, `done` once the episode ended (FIND, a reset, a
new scene, the server shut down) and `interrupted` when the server died while recording it: a
new Recorder marks every recording still `running` as interrupted (one server per database).
Frames are stored as the JSON the viewers received (`server.frame.Frame`). All access goes
through one connection behind a lock.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sqlite3
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

_LOG = logging.getLogger(__name__)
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
# Added after the first release; a database without them gets them (its recordings: running).
_COLUMNS = {"status": "TEXT NOT NULL DEFAULT 'running'", "ended": "REAL"}
KINDS = ("input", "control", "action", "observation", "frame")
Kind = Literal["input", "control", "action", "observation", "frame"]
Status = Literal["running", "done", "interrupted"]


class Event(NamedTuple):
    """One row of a recording: its kind and its payload (a JSON-ready dict, or JSON text)."""

    kind: Kind
    payload: dict[str, Any] | str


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
        present = {row[1] for row in self._db.execute("PRAGMA table_info(recordings)")}
        for name, declaration in _COLUMNS.items():
            if name not in present:
                self._db.execute(f"ALTER TABLE recordings ADD COLUMN {name} {declaration}")
        self.interrupted = self._mark_interrupted()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def start(self, scene: dict[str, Any], config: dict[str, Any], robot: str) -> int:
        """A new recording, running; returns its id."""
        with self._lock:
            cur = self._db.execute(
                "INSERT INTO recordings (started, scene, config, robot, status) "
                "VALUES (?, ?, ?, ?, 'running')",
                (time.time(), json.dumps(scene), json.dumps(config), robot),
            )
            return int(cur.lastrowid or 0)

    def commit(self, recording: int, step: int, events: Sequence[Event], done: bool = False) -> None:
        """`events` of `step`, in order, in one transaction; `done`: the recording ends with them."""
        now = time.time()
        rows = [(recording, step, now, kind, _text(kind, payload)) for kind, payload in events]
        with self._lock, self._transaction():
            self._db.executemany(
                "INSERT INTO events (recording, step, t, kind, payload) VALUES (?, ?, ?, ?, ?)", rows
            )
            if done:
                self._end(recording, "done", now)

    def finish(self, recording: int) -> None:
        """The recording ends (its episode was replaced or the server shuts down); no-op if it has."""
        with self._lock, self._transaction():
            self._end(recording, "done", time.time())

    def list(self) -> list[dict[str, Any]]:
        """Every recording, newest first, with its number of steps and its status."""
        with self._lock:
            rows = self._db.execute(
                "SELECT r.id, r.started, r.scene, r.robot, r.status, "
                "(SELECT COUNT(*) FROM events e WHERE e.recording = r.id AND e.kind = 'action') "
                "FROM recordings r ORDER BY r.id DESC"
            ).fetchall()
        return [
            {
                "id": i,
                "started": s,
                "scene": json.loads(sc).get("name", "scene"),
                "robot": rb,
                "status": st,
                "steps": n,
            }
            for i, s, sc, rb, st, n in rows
        ]

    def export(self, recording: int) -> dict[str, Any]:
        """The whole recording as one JSON-ready dict: metadata, status and events in order."""
        with self._lock:
            meta = self._db.execute(
                "SELECT id, started, scene, config, robot, status, ended FROM recordings WHERE id = ?",
                (recording,),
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
            "status": meta[5],
            "ended": meta[6],
            "events": [{"step": s, "t": t, "kind": k, "payload": json.loads(p)} for s, t, k, p in rows],
        }

    def _mark_interrupted(self) -> tuple[int, ...]:
        """Recordings left running by a server that died: interrupted, ended at their last event."""
        with self._lock, self._transaction():
            ids = tuple(r[0] for r in self._db.execute("SELECT id FROM recordings WHERE status = 'running'"))
            self._db.execute(
                "UPDATE recordings SET status = 'interrupted', ended = "
                "(SELECT MAX(t) FROM events e WHERE e.recording = recordings.id) WHERE status = 'running'"
            )
        if ids:
            _LOG.warning("recordings %s were cut short (the server stopped while recording)", ids)
        return ids

    def _end(self, recording: int, status: Status, when: float) -> None:
        self._db.execute(
            "UPDATE recordings SET status = ?, ended = ? WHERE id = ? AND status = 'running'",
            (status, when, recording),
        )

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """BEGIN ... COMMIT, or ROLLBACK on an error (the connection is in autocommit mode)."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")


def _text(kind: str, payload: dict[str, Any] | str) -> str:
    if kind not in KINDS:
        raise ValueError(f"unknown event kind {kind!r}; expected one of {KINDS}")
    return (
        payload if isinstance(payload, str) else json.dumps(payload, separators=(",", ":"), allow_nan=False)
    )
