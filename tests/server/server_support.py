"""Helpers of the server tests: an app on the default ambiguous kitchen with the simulated robot."""

from __future__ import annotations

import contextlib
import dataclasses
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
from fastapi.testclient import TestClient

from legs_core.perception.settings import PerceptionSettings
from legs_core.world import World, load_scene
from robot_bridge import Robot, SimRobot, SimSettings
from server.app import ServerSettings, create_app
from server.bench_load import free_port, serve_command
from server.session import LoopSettings

TOKEN = "test-operator-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
# none of the developer's LEGS_* settings (a VLM URL would reach out); no OCR, which is slow to load
PERCEPTION = dataclasses.replace(PerceptionSettings.from_env({}), ocr=False)


def sim_robot(world: World) -> Robot:
    return SimRobot(world, SimSettings())


def make_settings(tmp_path: Path, **loop: object) -> ServerSettings:
    return ServerSettings(
        world=load_scene("kitchen"),
        robot_factory=sim_robot,
        robot_kind="sim",
        token=TOKEN,
        database=tmp_path / "recordings.sqlite",
        loop=LoopSettings(**{"step_interval_s": 0.02, "use_embeddings": False, **loop}),  # type: ignore[arg-type]
        warm_embeddings=False,
        perception=PERCEPTION,
    )


def frame(client: TestClient) -> dict:
    return client.get("/api/session").json()["frame"]


def app_for(tmp_path: Path, **loop: object):
    return create_app(make_settings(tmp_path, **loop))


@contextlib.contextmanager
def spawned_serve(tmp_path: Path, token: str, *extra: str) -> Iterator[str]:
    """`legs serve` in a subprocess, as a user starts it (its log in `tmp_path`); yields its base URL
    once /healthz answers."""
    port = free_port()
    cmd = serve_command(port, free_port(), tmp_path / "rec.sqlite", token, *extra)
    log = (tmp_path / "serve.log").open("w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=Path(__file__).parents[2])
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 90
        while True:
            try:
                if httpx.get(base + "/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert proc.poll() is None, (tmp_path / "serve.log").read_text()
            assert time.time() < deadline, "legs serve did not come up"
            time.sleep(0.3)
        yield base
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        log.close()
