"""Helpers of the server tests: an app on the default ambiguous kitchen with the simulated robot."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from fastapi.testclient import TestClient

from legs_core.perception.settings import PerceptionSettings
from legs_core.world import World, load_scene
from robot_bridge import Robot, SimRobot, SimSettings
from server.app import ServerSettings, create_app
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
