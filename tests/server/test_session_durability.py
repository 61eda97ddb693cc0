"""Nothing a viewer saw is lost (issue 16, item 5): `legs serve` in a subprocess is killed with
SIGKILL right after it publishes a FIND, and mid-search; the recording holds every frame any
viewer received, the FIND included, and a recording cut short is marked interrupted when the
database is next opened (and exports as such)."""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
import websockets

from server.bench_load import free_port, serve_command
from server.recording import Recorder

TOKEN = "durability-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
pytestmark = pytest.mark.slow  # two `legs serve` starts: about 20 s each on a loaded machine


@contextmanager
def served(db: Path, log: Path, *extra: str) -> Iterator[tuple[subprocess.Popen[bytes], int]]:
    port = free_port()
    cmd = serve_command(port, free_port(), db, TOKEN, "--no-3d", *extra)
    with log.open("w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=Path(__file__).parents[2])
        try:
            deadline = time.time() + 120
            while not _up(port):
                assert proc.poll() is None, log.read_text()
                assert time.time() < deadline, "legs serve did not come up"
                time.sleep(0.3)
            yield proc, port
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=20)


def _up(port: int) -> bool:
    try:
        return httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200
    except httpx.HTTPError:
        return False


def _search_and_kill(
    proc: subprocess.Popen[bytes], port: int, kill_after: Callable[[dict], bool]
) -> list[str]:
    """Instruct, Run, and SIGKILL the server as soon as a frame `kill_after` accepts arrives;
    returns the text of every frame received."""

    async def watch() -> list[str]:
        base = f"http://127.0.0.1:{port}"
        async with websockets.connect(f"ws://127.0.0.1:{port}/ws/stream", max_size=None) as ws:
            received = [await ws.recv()]
            async with httpx.AsyncClient(base_url=base, headers=AUTH, timeout=30) as api:
                assert (await api.post("/api/instruction", json={"text": "the red cup"})).status_code == 200
                assert (await api.post("/api/session/control", json={"action": "start"})).status_code == 200
            while not kill_after(json.loads(received[-1])):
                received.append(str(await asyncio.wait_for(ws.recv(), timeout=120)))
            proc.send_signal(signal.SIGKILL)  # no chance to flush or close anything
        return received

    received = asyncio.run(watch())
    proc.wait(timeout=20)
    return received


def _recorded_frames(recorder: Recorder) -> list[dict]:
    frames = []
    for row in recorder.list():
        frames += [e["payload"] for e in recorder.export(row["id"])["events"] if e["kind"] == "frame"]
    return frames


def test_a_kill_right_after_find_loses_no_published_step(tmp_path: Path):
    db = tmp_path / "recordings.sqlite"
    with served(db, tmp_path / "serve.log", "--step-interval", "0.05") as (proc, port):
        received = _search_and_kill(proc, port, lambda f: f["action"] == "FIND")
    find = json.loads(received[-1])
    recorder = Recorder(db)
    try:
        recorded = _recorded_frames(recorder)
        assert all(json.loads(text) in recorded for text in received)  # every frame a viewer saw
        exported = recorder.export(find["recording"])
        assert exported["status"] == "done" and recorder.interrupted == ()  # FIND ended it, on disk
        last = [e for e in exported["events"] if e["kind"] == "frame"][-1]["payload"]
        assert last["action"] == "FIND" and last["status"] == "done" and last["step"] == find["step"]
        actions = [e for e in exported["events"] if e["kind"] == "action"]
        assert actions[-1]["payload"]["action"] == "FIND" and len(actions) == find["step"]
    finally:
        recorder.close()


def test_a_recording_cut_short_is_marked_interrupted_at_the_next_start(tmp_path: Path):
    db = tmp_path / "recordings.sqlite"
    with served(db, tmp_path / "serve.log", "--step-interval", "0.2") as (proc, port):
        received = _search_and_kill(proc, port, lambda f: f["status"] == "running" and f["step"] >= 3)
    cut = json.loads(received[-1])
    recorder = Recorder(db)  # what the next `legs serve` does first
    try:
        assert recorder.interrupted == (cut["recording"],)
        exported = recorder.export(cut["recording"])
        assert exported["status"] == "interrupted" and exported["ended"] is not None
        assert recorder.list()[0]["status"] == "interrupted"
        assert all(json.loads(text) in _recorded_frames(recorder) for text in received)
    finally:
        recorder.close()
    assert Recorder(db).interrupted == ()  # marked once: a later start finds nothing running
