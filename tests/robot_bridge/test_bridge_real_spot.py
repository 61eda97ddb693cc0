"""Against a real Spot, only when SPOT_HOST is set (with SPOT_USERNAME, SPOT_PASSWORD, and
SPOT_PORT / SPOT_CA where needed). Connecting leaves the motors off; Run (resume) powers on and
stands; the robot takes pictures and close() sits it down, powers off, deregisters the estop
endpoint and returns the lease. It only turns on the spot (left, then right) when
SPOT_ALLOW_MOTION=1. Give it two metres of free space, and keep the tablet's estop at hand.
"""

from __future__ import annotations

import os

import pytest

from legs_core.domain import Action
from legs_core.world import load_scene
from robot_bridge import BridgeState
from robot_bridge.spot import SpotRobot, SpotSettings

pytestmark = pytest.mark.skipif(not os.environ.get("SPOT_HOST"), reason="SPOT_HOST is not set: no real Spot")


def test_a_real_spot_connects_stands_looks_and_sits():
    world = load_scene("kitchen")
    robot = SpotRobot(world, SpotSettings.from_env())
    robot.connect()
    try:
        health = robot.health()
        assert health.state is BridgeState.PAUSED and health.has_lease  # nothing moves before Run
        robot.resume()
        health = robot.health()
        assert health.state is BridgeState.READY and health.has_lease and health.powered
        assert robot.pose().grid == world.robot
        look = robot.look()
        assert look.frames and all(f.image.ndim == 3 and f.image.shape[2] == 3 for f in look.frames)
        if os.environ.get("SPOT_ALLOW_MOTION") == "1":
            heading = robot.pose().grid.heading
            assert robot.execute(Action.TURN_LEFT).ok and robot.pose().grid.heading == (heading + 1) % 4
            assert robot.execute(Action.TURN_RIGHT).ok and robot.pose().grid.heading == heading
    finally:
        report = robot.close()
    assert robot.state is BridgeState.DISCONNECTED and report.ok, report
