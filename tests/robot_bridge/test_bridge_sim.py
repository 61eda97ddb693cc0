"""SimRobot: grid moves, rendered frames and detections, STOP, the heartbeat watchdog."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fake_spot import wait_for

from legs_core.domain import Action, transition
from legs_core.world import Pose, load_scene
from robot_bridge import BridgeState, Outcome, Robot, RobotError, SafetySettings, SimRobot, SimSettings


@pytest.fixture
def sim(kitchen):
    robot = SimRobot(kitchen)
    robot.connect()
    yield robot
    robot.close()


def test_sim_is_a_robot_and_reports_health(sim):
    assert isinstance(sim, Robot)
    health = sim.health()
    assert health.state is BridgeState.READY
    assert (health.connected, health.has_lease, health.estopped, health.powered) == (True, True, False, True)


def test_moves_follow_the_domain_transition(sim, kitchen):
    pose = kitchen.robot
    for action in (Action.FORWARD, Action.TURN_LEFT, Action.FORWARD, Action.TURN_RIGHT, Action.BACKWARD):
        result = sim.execute(action)
        pose = transition(kitchen, pose, action)
        assert result.ok and result.pose is not None and result.pose.grid == pose
    assert sim.pose().grid == pose
    assert sim.pose().x == pytest.approx((pose.x + 0.5) * kitchen.cell_size)


def test_a_move_into_the_wall_is_blocked(kitchen):
    robot = SimRobot(kitchen.with_robot(Pose(0, 0, 3)))  # facing -y, off the map
    robot.connect()
    result = robot.execute(Action.FORWARD)
    assert result.ok and result.reason == "blocked" and robot.pose().grid == Pose(0, 0, 3)
    assert result.outcome is Outcome.BLOCKED and not result.moved
    robot.close()


def test_results_say_what_the_sim_robot_did(sim):
    moved = sim.execute(Action.FORWARD)
    assert (moved.outcome, moved.moved, moved.needs_recentre) == (Outcome.DONE, True, False)
    looked = sim.execute(Action.LOOK)
    assert looked.outcome is Outcome.DONE and not looked.moved
    centred = sim.recenter()  # moves are atomic here: always on a centre
    assert centred.ok and centred.action is None and not centred.moved
    sim.stop()
    refused = sim.execute(Action.FORWARD)
    assert (refused.outcome, refused.ok, refused.moved) == (Outcome.REFUSED, False, False)
    assert refused.reason == "paused: stopped by the operator"
    assert sim.close().ok


def test_look_renders_a_frame_whose_detections_project_into_their_boxes(kitchen):
    robot = SimRobot(kitchen.with_robot(Pose(5, 8, 0)))  # the window cup at (8, 8) is ahead
    robot.connect()
    look = robot.look()
    robot.close()
    (frame,) = look.frames
    assert frame.image.shape == (240, 320, 3) and frame.image.dtype == np.uint8
    assert frame.intrinsics[0, 0] == pytest.approx(160.0) and frame.intrinsics[0, 2] == pytest.approx(160.0)
    assert "cup_window" in {d.object_id for d in look.detections}
    for det in look.detections:
        obj = kitchen.object(det.object_id)
        radius = min(0.3 * kitchen.cell_size, 0.25)
        x, y = (np.array(obj.cell) + 0.5) * kitchen.cell_size
        centre = np.array([x, y, max(obj.height, radius), 1.0])
        cam = np.linalg.inv(frame.map_T_camera) @ centre
        u, v, _ = frame.intrinsics @ (cam[:3] / cam[2])
        x0, y0, x1, y1 = det.bbox
        if 2 < u < 318 and 2 < v < 238:  # centre inside the image: it must be inside the box
            assert x0 <= u <= x1 and y0 <= v <= y1
        assert det.label == obj.description
    red = frame.image[..., 0].astype(int) - frame.image[..., 1].astype(int)
    assert (red > 100).sum() > 50  # the red cup is really drawn


def test_look_without_rendering_gives_no_frames(kitchen):
    robot = SimRobot(kitchen, SimSettings(render=False))
    robot.connect()
    assert robot.look().frames == ()
    robot.close()


def test_stop_goes_ahead_of_queued_commands_and_pauses(kitchen):
    robot = SimRobot(kitchen, SimSettings(step_seconds=1.0))
    robot.connect()
    states = []
    robot.add_listener(lambda state, reason: states.append((state, reason)))
    futures = [robot.submit(a) for a in (Action.FORWARD, Action.TURN_LEFT, Action.FORWARD)]
    time.sleep(0.1)
    started = time.monotonic()
    robot.stop()
    results = [f.result(timeout=2) for f in futures]
    assert time.monotonic() - started < 0.6  # nobody waited for the running 1 s move to finish
    assert [r.ok for r in results] == [False, False, False]
    assert results[0].reason == "stopped" and "stopped by the operator" in results[1].reason
    assert [r.outcome for r in results] == [Outcome.INTERRUPTED, Outcome.REFUSED, Outcome.REFUSED]
    assert robot.pose().grid == kitchen.robot
    assert robot.state is BridgeState.PAUSED and states[-1] == (BridgeState.PAUSED, "stopped by the operator")
    assert not robot.execute(Action.FORWARD).ok  # paused: nothing moves until the operator resumes
    robot.resume()
    assert robot.state is BridgeState.READY and robot.execute(Action.TURN_LEFT).ok
    robot.close()
    assert robot.state is BridgeState.DISCONNECTED


def test_a_lost_operator_heartbeat_pauses(kitchen):
    robot = SimRobot(kitchen, SimSettings(safety=SafetySettings(heartbeat_timeout=0.5, watchdog_period=0.05)))
    robot.connect()
    for _ in range(5):
        robot.heartbeat()
        time.sleep(0.1)
    assert robot.state is BridgeState.READY
    assert wait_for(lambda: robot.state is BridgeState.PAUSED, timeout=2)
    assert "heartbeat" in (robot.health().pause_reason or "")
    robot.resume()
    assert robot.state is BridgeState.READY
    robot.close()


def test_connecting_twice_is_refused(sim):
    with pytest.raises(RobotError, match="already connected"):
        sim.connect()


def test_resume_before_connect_is_refused(kitchen):
    with pytest.raises(RobotError, match="not connected"):
        SimRobot(kitchen).resume()
    assert not SimRobot(load_scene("office")).execute(Action.FORWARD).ok
