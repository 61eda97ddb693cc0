"""Primitives say what the robot did (issue 17, case 6): moved, blocked, refused or interrupted,
and a re-centring after an interrupted move is a step of its own (or, when the caller skips
it, is said in the next primitive's result). Through the real SDK, against the fake Spot."""

from __future__ import annotations

import math

import pytest
from fake_spot import wait_for
from spot_support import moving_forward

from legs_core.domain import Action
from legs_core.world import Pose
from robot_bridge import BridgeState, Outcome
from robot_bridge.geometry import map_pose_of


def _interrupted_forward(spot, fake):
    """A FORWARD stopped 0.2 m into the 0.5 m cell; the operator presses Run again."""
    start = fake.pose()
    thread, result = moving_forward(spot, fake)
    assert wait_for(lambda: math.hypot(fake.pose().x - start.x, fake.pose().y - start.y) > 0.2)
    spot.stop()
    thread.join(timeout=10)
    spot.resume()
    fake.speed, fake.turn_rate = 2.0, 4.0
    return result[0]


def _map_xy(fake):
    body = fake.map_T_odom * fake.pose()
    return body.x, body.y, body.yaw


def test_a_move_reports_done_and_moved(spot):
    result = spot.execute(Action.FORWARD)
    assert (result.outcome, result.ok, result.moved) == (Outcome.DONE, True, True)
    assert not result.needs_recentre and not result.recentred


def test_a_map_blocked_move_is_blocked_and_moves_nothing(fake_spot, spot):
    assert spot.execute(Action.TURN_RIGHT).ok  # facing the map's edge now
    sent = len(fake_spot.motion_commands())
    result = spot.execute(Action.FORWARD)
    assert (result.outcome, result.ok, result.moved, result.reason) == (
        Outcome.BLOCKED,
        True,
        False,
        "blocked",
    )
    assert len(fake_spot.motion_commands()) == sent


def test_a_robot_blocked_move_says_blocked_and_that_it_moved(slow_fake, spot):
    thread, result = moving_forward(spot, slow_fake)
    slow_fake.block_path()
    thread.join(timeout=10)
    assert result[0].outcome is Outcome.BLOCKED and not result[0].ok and result[0].moved


def test_a_command_after_stop_is_refused_with_the_reason(fake_spot, spot):
    spot.stop()
    sent = len(fake_spot.motion_commands())
    result = spot.execute(Action.FORWARD)
    assert result.outcome is Outcome.REFUSED and not result.moved
    assert result.reason == "paused: stopped by the operator"
    assert len(fake_spot.motion_commands()) == sent


def test_an_interrupted_move_needs_recentring_and_recenter_is_a_step_of_its_own(slow_fake, spot, kitchen):
    interrupted = _interrupted_forward(spot, slow_fake)
    assert interrupted.outcome is Outcome.INTERRUPTED and interrupted.moved and interrupted.needs_recentre
    recentred = spot.recenter()
    assert recentred.action is None and recentred.ok and recentred.moved
    assert recentred.reason.startswith("re-centred: drove ") and recentred.pose is not None
    centre = map_pose_of(kitchen, recentred.pose.grid)
    x, y, _ = _map_xy(slow_fake)
    assert (x, y) == pytest.approx((centre.x, centre.y), abs=0.02)
    turned = spot.execute(Action.TURN_LEFT)  # a turn now turns, it does not also translate
    x2, y2, _ = _map_xy(slow_fake)
    assert turned.ok and not turned.recentred and math.hypot(x2 - x, y2 - y) < 0.02
    assert spot.recenter().reason == "already on a cell centre" and not spot.recenter().moved


def test_a_primitive_after_an_interruption_recentres_first_and_says_so(slow_fake, spot, kitchen):
    interrupted = _interrupted_forward(spot, slow_fake)
    assert interrupted.pose is not None
    result = spot.execute(Action.TURN_LEFT)
    assert result.ok and result.recentred and result.moved
    assert result.reason.startswith("re-centred first (re-centred: drove ")
    assert result.pose is not None and result.pose.grid == Pose(0, 0, 1)
    centre = map_pose_of(kitchen, result.pose.grid)
    assert _map_xy(slow_fake) == pytest.approx((centre.x, centre.y, centre.yaw), abs=0.02)


def test_recenter_while_paused_is_refused(spot):
    spot.stop()
    result = spot.recenter()
    assert result.outcome is Outcome.REFUSED and spot.state is BridgeState.PAUSED
