"""Helpers shared by the Spot tests: settings from SPOT_* variables, a move in flight, checks on
what the fake robot did."""

from __future__ import annotations

import math
import threading
import time

import pytest
from fake_spot import FakeSpot, wait_for

from legs_core.domain import Action
from robot_bridge.base import PrimitiveResult
from robot_bridge.spot import SpotRobot, SpotSettings


def settings_for(fake: FakeSpot, ca, **overrides: object) -> SpotSettings:
    """SpotSettings as `legs serve --robot spot` makes them, from SPOT_* variables."""
    env = {"SPOT_HOST": "127.0.0.1", "SPOT_USERNAME": fake.username, "SPOT_PASSWORD": fake.password,
           "SPOT_PORT": str(fake.port), "SPOT_CA": str(ca.ca_path)}  # fmt: skip
    return SpotSettings.from_env(env, **overrides)


def moving_forward(robot: SpotRobot, fake: FakeSpot) -> tuple[threading.Thread, list[PrimitiveResult]]:
    """Start a FORWARD on a thread; return the thread and its result holder once the fake moves."""
    result: list[PrimitiveResult] = []
    thread = threading.Thread(target=lambda: result.append(robot.execute(Action.FORWARD)), daemon=True)
    thread.start()
    assert wait_for(lambda: len(fake.motion_commands()) > 0 and fake.motion is not None)
    time.sleep(0.3)
    return thread, result


def assert_motion_stopped(fake: FakeSpot, horizon: float = 1.0) -> None:
    """Within the command horizon the fake stops moving, stays still, and short of the goal."""
    time.sleep(horizon + 0.2)
    before = fake.pose()
    time.sleep(0.5)
    after = fake.pose()
    assert (after.x, after.y, after.yaw) == pytest.approx((before.x, before.y, before.yaw), abs=1e-9)
    goal = [c for c in fake.motion_commands() if c.accepted][-1].goal
    assert goal is not None and math.hypot(goal.x - after.x, goal.y - after.y) > 0.05


def accepted_motion_after(fake: FakeSpot, robot_time: float) -> list:
    return [c for c in fake.motion_commands() if c.accepted and c.received > robot_time]


def fake_owner_is_us(fake: FakeSpot) -> bool:
    return fake.lease_owner.client_name.startswith("legs")
