"""SpotRobot against the fake Spot, through the real bosdyn-client SDK, over TLS."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest
from bosdyn.api import image_pb2
from fake_spot import BODY_T_CAMERA, CAMERA, _encode, wait_for
from spot_support import (
    accepted_motion_after,
    assert_motion_stopped,
    fake_owner_is_us,
    moving_forward,
    settings_for,
)

from legs_core.domain import Action, transition
from legs_core.perception.camera import CameraPose, Intrinsics
from legs_core.perception.grounding import mark_cells
from legs_core.perception.regions import propose_regions
from legs_core.world import Pose
from robot_bridge import BridgeState, EstopTripped, LeaseLost, RobotError, SafetySettings
from robot_bridge.geometry import SE2
from robot_bridge.sim import render_scene
from robot_bridge.spot import SpotRobot, SpotSettings
from robot_bridge.spot_images import decode_image


def test_run_after_connect_powers_on_and_stands(fake_spot, spot):
    health = spot.health()
    assert health.state is BridgeState.READY
    assert (health.connected, health.has_lease, health.estopped, health.powered) == (True, True, False, True)
    assert health.battery == pytest.approx(87.5)
    assert health.checked_at is not None and abs(health.checked_at - time.time()) < 1.0
    for call in ("GetAuthToken", "TimeSyncUpdate", "SetEstopConfig", "RegisterEstopEndpoint", "EstopCheckIn",
                 "AcquireLease", "PowerCommand", "RobotCommand"):  # fmt: skip
        assert call in fake_spot.calls
    assert fake_spot.lease_owner.client_name.startswith("legs")
    assert fake_spot.motors_on and fake_spot.standing and not fake_spot.estopped()
    assert any(c.kind == "stand" and c.accepted for c in fake_spot.commands)
    assert spot.pose().grid == Pose(0, 0, 0)


def test_each_primitive_moves_the_fake_by_one_cell_or_a_quarter_turn(fake_spot, spot, kitchen):
    grid = kitchen.robot
    for action in (Action.FORWARD, Action.TURN_LEFT, Action.FORWARD, Action.TURN_RIGHT, Action.BACKWARD):
        before = fake_spot.pose()
        result = spot.execute(action)
        after = fake_spot.pose()
        grid = transition(kitchen, grid, action)
        assert result.ok, result.reason
        assert result.pose is not None and result.pose.grid == grid
        moved = math.hypot(after.x - before.x, after.y - before.y)
        turned = math.atan2(math.sin(after.yaw - before.yaw), math.cos(after.yaw - before.yaw))
        if action in (Action.FORWARD, Action.BACKWARD):
            assert moved == pytest.approx(kitchen.cell_size, abs=0.01)
            assert turned == pytest.approx(0, abs=0.01)
            heading = math.atan2(after.y - before.y, after.x - before.x)
            expected = before.yaw if action == Action.FORWARD else before.yaw + math.pi
            assert math.cos(heading - expected) == pytest.approx(1.0, abs=1e-3)
        else:
            quarter = math.pi / 2 if action == Action.TURN_LEFT else -math.pi / 2
            assert moved == pytest.approx(0, abs=0.01) and turned == pytest.approx(quarter, abs=0.01)
    assert spot.pose().grid == grid


def test_motion_commands_end_within_a_second_in_the_robot_clock(fake_spot, spot):
    """The fake's clock runs an hour ahead: unconverted end times would all be expired."""
    assert spot.execute(Action.FORWARD).ok
    commands = fake_spot.motion_commands()
    assert commands and all(c.accepted for c in commands)
    assert all(0.0 < c.end_time - c.received <= 1.05 for c in commands)
    assert all(c.frame == "odom" for c in commands)


def test_the_vision_frame_works_too(fake_spot, test_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca, pose_frame="vision"))
    robot.connect()
    robot.resume()
    before = fake_spot.pose()
    assert robot.execute(Action.FORWARD).ok
    after = fake_spot.pose()
    assert math.hypot(after.x - before.x, after.y - before.y) == pytest.approx(kitchen.cell_size, abs=0.01)
    assert {c.frame for c in fake_spot.motion_commands()} == {"vision"}
    robot.close()


def test_a_blocked_move_sends_no_motion(fake_spot, spot):
    assert spot.execute(Action.TURN_RIGHT).ok  # now facing -y, the map's edge
    sent = len(fake_spot.motion_commands())
    result = spot.execute(Action.FORWARD)
    assert result.ok and result.reason == "blocked"
    assert len(fake_spot.motion_commands()) == sent


def test_look_decodes_images_with_intrinsics_and_the_camera_pose_in_the_map(fake_spot, spot, kitchen):
    assert spot.execute(Action.FORWARD).ok
    look = spot.look()
    assert [f.source for f in look.frames] == ["frontleft_fisheye_image", "frontright_fisheye_image"]
    frame = look.frames[0]
    assert frame.image.shape == (CAMERA.height, CAMERA.width, 3) and frame.image.dtype == np.uint8
    np.testing.assert_allclose(frame.intrinsics, CAMERA.intrinsics)
    body = fake_spot.map_T_odom * fake_spot.pose()
    expected = body.matrix()
    expected[2, 3] = 0.5
    np.testing.assert_allclose(frame.map_T_camera, expected @ BODY_T_CAMERA, atol=1e-6)
    assert abs(frame.timestamp - time.time()) < 2.0  # converted back from the robot's clock
    # what perception gets lines up with the scene: re-render it from the reported pose and K
    rendered, _ = render_scene(kitchen, CAMERA, frame.map_T_camera)
    assert np.abs(rendered.astype(int) - frame.image.astype(int)).mean() < 6.0


def test_a_frame_handed_to_perception_puts_the_red_cup_in_its_map_cell(fake_spot, spot, kitchen):
    """legs_core.perception's region proposals + floor projection, fed with a frame from the SDK."""
    frame = spot.look().frames[0]
    k, (height, width) = frame.intrinsics, frame.image.shape[:2]
    intrinsics = Intrinsics(k[0, 0], k[1, 1], k[0, 2], k[1, 2], width, height)
    regions = propose_regions(frame.image)
    cells = mark_cells(
        regions, intrinsics, CameraPose.from_matrix(frame.map_T_camera), kitchen.cell_size, kitchen.shape
    )
    red = [
        int(cell)
        for region, cell in zip(regions, cells, strict=True)
        if region.mean_rgb[0] > 2 * max(region.mean_rgb[1:])
    ]
    assert red == [kitchen.cell_index(*kitchen.object("cup_floor").cell)]


@pytest.mark.parametrize(
    "pixel_format", [image_pb2.Image.PIXEL_FORMAT_RGB_U8, image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U8]
)
def test_raw_images_decode(pixel_format):
    rgb = np.random.default_rng(0).integers(0, 255, (6, 8, 3), dtype=np.uint8)
    image = image_pb2.Image()
    request = image_pb2.ImageRequest(image_format=image_pb2.Image.FORMAT_RAW, pixel_format=pixel_format)
    _encode(rgb, request, image)
    decoded = decode_image(image)
    assert decoded.shape == (6, 8, 3)
    if pixel_format == image_pb2.Image.PIXEL_FORMAT_RGB_U8:
        np.testing.assert_array_equal(decoded, rgb)
    else:
        assert (decoded[..., 0] == decoded[..., 2]).all()


def test_stop_goes_ahead_of_queued_commands(slow_fake, spot):
    futures = [spot.submit(a) for a in (Action.FORWARD, Action.TURN_LEFT, Action.FORWARD)]
    assert wait_for(lambda: slow_fake.motion is not None)
    stop_time = slow_fake.robot_time()
    spot.stop()
    results = [f.result(timeout=5) for f in futures]
    assert [r.ok for r in results] == [False, False, False]
    assert all("stop" in r.reason for r in results)
    assert any(c.kind == "stop" and c.accepted and c.received >= stop_time for c in slow_fake.commands)
    assert len({c.goal for c in slow_fake.motion_commands()}) == 1  # the queued ones never reached it
    assert not accepted_motion_after(slow_fake, stop_time + 0.01)
    assert slow_fake.motion is None and spot.state is BridgeState.PAUSED
    spot.resume()
    assert spot.state is BridgeState.READY


def test_a_dropped_connection_stops_motion_pauses_and_reconnects(slow_fake, spot):
    thread, result = moving_forward(spot, slow_fake)
    slow_fake.drop()
    drop_time = slow_fake.robot_time()
    thread.join(timeout=10)
    assert result and not result[0].ok
    assert wait_for(lambda: spot.state is BridgeState.PAUSED)
    assert wait_for(lambda: not spot.health().connected)
    assert "not responding" in (spot.health().pause_reason or "")
    assert_motion_stopped(slow_fake)
    slow_fake.restore()
    assert wait_for(lambda: spot.health().connected, timeout=10)
    assert spot.state is BridgeState.PAUSED  # reconnecting never resumes motion by itself
    assert not accepted_motion_after(slow_fake, drop_time)
    spot.resume()
    slow_fake.speed, slow_fake.turn_rate = 2.0, 4.0
    assert spot.execute(Action.TURN_LEFT).ok


def test_a_stolen_lease_stops_motion_and_pauses(slow_fake, spot):
    thread, result = moving_forward(spot, slow_fake)
    slow_fake.steal_lease()
    theft = slow_fake.robot_time()
    thread.join(timeout=10)
    assert result and not result[0].ok
    assert wait_for(lambda: spot.state is BridgeState.PAUSED)
    assert "lease" in (spot.health().pause_reason or "") and not spot.health().has_lease
    assert_motion_stopped(slow_fake)
    assert not accepted_motion_after(slow_fake, theft)
    with pytest.raises(LeaseLost):
        spot.resume()  # the thief still holds it: we do not take it back behind their back
    assert spot.state is BridgeState.PAUSED
    slow_fake.give_back_lease()
    spot.resume()  # acquires a fresh lease, and the keep-alive goes on with it
    assert spot.state is BridgeState.READY and spot.health().has_lease
    assert fake_owner_is_us(slow_fake)
    slow_fake.speed, slow_fake.turn_rate = 2.0, 4.0
    assert spot.execute(Action.TURN_LEFT).ok
    retains = slow_fake.calls.count("RetainLease")
    assert wait_for(lambda: slow_fake.calls.count("RetainLease") > retains, timeout=3)
    assert spot.state is BridgeState.READY


def test_an_estop_trip_stops_motion_and_pauses(slow_fake, spot):
    thread, result = moving_forward(spot, slow_fake)
    slow_fake.trip_estop()
    trip = slow_fake.robot_time()
    thread.join(timeout=10)
    assert result and not result[0].ok
    assert wait_for(lambda: spot.state is BridgeState.PAUSED)
    assert spot.health().estopped and "estop" in (spot.health().pause_reason or "")
    assert_motion_stopped(slow_fake, horizon=0.0)
    assert not accepted_motion_after(slow_fake, trip) and not slow_fake.motors_on
    with pytest.raises(EstopTripped):
        spot.resume()
    slow_fake.release_estop()
    spot.resume()  # powers on and stands again
    assert spot.state is BridgeState.READY and slow_fake.motors_on and slow_fake.standing


def test_a_stalled_feedback_reply_stops_motion_and_pauses(slow_fake, spot):
    slow_fake.stall("RobotCommandFeedback", 3.0)
    thread, result = moving_forward(spot, slow_fake)
    thread.join(timeout=10)
    assert result and not result[0].ok and "not responding" in result[0].reason
    assert spot.state is BridgeState.PAUSED
    stops = [c for c in slow_fake.commands if c.kind == "stop" and c.accepted]
    assert stops and slow_fake.motion is None
    assert not accepted_motion_after(slow_fake, stops[-1].received)


def test_a_command_delivered_late_has_expired_and_never_moves(fake_spot, spot):
    """A 2.5 s stall outlives the 1 s end time: when the command arrives, the robot ignores it."""
    fake_spot.stall("RobotCommand", 2.5)
    before = fake_spot.pose()
    result = spot.execute(Action.FORWARD)
    assert not result.ok and spot.state is BridgeState.PAUSED
    assert wait_for(lambda: any(c.status == "STATUS_EXPIRED" for c in fake_spot.commands), timeout=5)
    assert not [c for c in fake_spot.motion_commands() if c.accepted]
    after = fake_spot.pose()
    assert (after.x, after.y) == pytest.approx((before.x, before.y))


def test_a_lost_operator_heartbeat_stops_the_spot(fake_spot, test_ca, kitchen):
    safety = SafetySettings(heartbeat_timeout=0.5, watchdog_period=0.1)
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca, safety=safety))
    robot.connect()
    robot.resume()
    start = fake_spot.robot_time()
    assert wait_for(lambda: robot.state is BridgeState.PAUSED, timeout=3)
    assert "heartbeat" in (robot.health().pause_reason or "")
    # pause() enters PAUSED first, then sends the stop: wait for the stop to arrive
    assert wait_for(lambda: any(c.kind == "stop" and c.received > start for c in fake_spot.commands))
    robot.close()


def test_settings_come_from_the_environment():
    with pytest.raises(RobotError, match="SPOT_HOST, SPOT_USERNAME, SPOT_PASSWORD"):
        SpotSettings.from_env({})
    with pytest.raises(RobotError, match="SPOT_PORT"):
        SpotSettings.from_env(
            {"SPOT_HOST": "h", "SPOT_USERNAME": "u", "SPOT_PASSWORD": "p", "SPOT_PORT": "4x"}
        )
    s = SpotSettings.from_env({"SPOT_HOST": "10.0.0.3", "SPOT_USERNAME": "u", "SPOT_PASSWORD": "hunter2"})
    assert (s.host, s.port, s.ca_path, s.password) == ("10.0.0.3", None, None, "hunter2")
    assert "hunter2" not in repr(s)


def test_anchor_aligns_odometry_to_the_map(fake_spot, spot, kitchen):
    spot.set_anchor(replace(spot.pose(), x=2.25, y=1.75, yaw=math.pi / 2))
    assert spot.pose().grid == Pose(4, 3, 1)


def test_se2_composes_and_inverts():
    a, b = SE2(1.0, 2.0, 0.5), SE2(-0.3, 0.7, 2.0)
    ab = a * b
    np.testing.assert_allclose(ab.matrix(), a.matrix() @ b.matrix(), atol=1e-12)
    identity = a * a.inverse()
    assert (identity.x, identity.y, identity.yaw) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize(
    ("field", "value"), [("command_horizon", 5.0), ("resend_period", 1.0), ("pose_frame", "gps")]
)
def test_unsafe_settings_are_refused(field, value):
    with pytest.raises(RobotError, match=field):
        SpotSettings("h", "u", "p", **{field: value})


def test_a_blocked_path_fails_the_move_without_pausing(slow_fake, spot):
    thread, result = moving_forward(spot, slow_fake)
    slow_fake.block_path()
    thread.join(timeout=10)
    assert result and not result[0].ok and result[0].reason == "path blocked"
    assert spot.state is BridgeState.READY  # not a safety fault: the planner may choose again
    assert any(c.kind == "stop" and c.accepted for c in slow_fake.commands)


def test_a_stop_short_of_the_goal_is_not_success(slow_fake, spot):
    """An older robot reports a plain stop; the pose check against the goal catches it."""
    thread, result = moving_forward(spot, slow_fake)
    slow_fake.block_path(report_blocked=False)
    thread.join(timeout=10)
    assert result and not result[0].ok
    assert result[0].reason.startswith("stopped ") and result[0].reason.endswith("from the goal")
