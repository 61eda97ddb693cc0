"""Bounded in every failure (issue 17, cases 1 and 3): connect, power on and close end within a
few RPC timeouts while the robot stalls, close() reports what it could not do, and close()
deregisters our estop endpoint (one left behind would time out and hold the robot estopped).
The bounds asserted here are loose (half the stall); bench_faults.py prints the figures."""

from __future__ import annotations

import time

import pytest
from fake_spot import wait_for
from spot_support import settings_for

from legs_core.domain import Action
from robot_bridge import BridgeState, RobotDisconnected, RobotError
from robot_bridge.spot import SpotRobot

STALL = 20.0


def test_close_while_the_robot_stalls_returns_and_says_what_it_could_not_do(fake_spot, spot):
    fake_spot.freeze(STALL)
    started = time.monotonic()
    report = spot.close()
    assert time.monotonic() - started < STALL / 2
    assert not report.ok and len(report.problems) == 1
    problem = report.problems[0]
    assert problem.startswith("the robot did not answer") and "could not stop it, power it off" in problem
    assert "estop endpoint 'legs' stops checking in" in problem and "sits and cuts power" in problem
    assert spot.state is BridgeState.DISCONNECTED and not spot.health().connected
    assert "close:" in (spot.health().last_error or "")


def test_connect_while_the_robot_stalls_fails_in_time_and_changes_nothing(fake_spot, test_ca, kitchen):
    fake_spot.freeze(STALL)
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    started = time.monotonic()
    with pytest.raises(RobotDisconnected, match=r"not responding|no answer"):
        robot.connect()
    assert time.monotonic() - started < STALL / 2
    assert not fake_spot.lease_owner.client_name and fake_spot.estop_endpoints() == []


def test_power_on_while_power_stalls_fails_in_time_and_stays_paused(fake_spot, test_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    fake_spot.stall("PowerCommand", STALL)
    started = time.monotonic()
    with pytest.raises(RobotDisconnected, match="power on: robot not responding"):
        robot.resume()
    assert time.monotonic() - started < STALL / 2
    assert robot.state is BridgeState.PAUSED
    robot.close()


def test_close_sits_powers_off_deregisters_our_estop_and_returns_the_lease(fake_spot, spot, tablet):
    assert spot.execute(Action.FORWARD).ok
    report = spot.close()
    assert report.ok, report
    accepted = [c.kind for c in fake_spot.commands if c.accepted]
    assert accepted[-2:] == ["stop", "safe_power_off"]  # safe power off: the robot sits, then cuts power
    assert not fake_spot.motors_on and not fake_spot.lease_owner.client_name
    assert fake_spot.estop_endpoints() == []  # ours is gone, not left to time out
    assert "DeregisterEstopEndpoint" in fake_spot.calls_from("legs")
    # the robot is free for the next client: the tablet sets up its estop, takes the lease, powers on
    tablet.take_estop()
    tablet.take_lease()
    tablet.power_on()
    assert fake_spot.motors_on
    spot.close()  # idempotent


def test_close_with_the_lease_taken_leaves_our_estop_to_cut_power_and_says_so(slow_fake, test_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(slow_fake, test_ca, estop_timeout=1.0))
    robot.connect()
    robot.resume()
    slow_fake.steal_lease("tablet")  # someone drives the robot now, motors on, under our estop
    report = robot.close()
    assert any("could not stop the robot" in p and "tablet" in p for p in report.problems)
    assert any("could not power off" in p for p in report.problems)
    assert any("stays registered" in p and "cuts power within 1 s" in p for p in report.problems)
    assert slow_fake.estop_endpoints() == ["legs"]
    assert wait_for(lambda: not slow_fake.powered(), timeout=3)  # it times out: the estop cuts power


def test_a_close_before_connect_reports_nothing(kitchen, fake_spot, test_ca):
    assert SpotRobot(kitchen, settings_for(fake_spot, test_ca)).close().ok


def test_a_missing_rpc_deadline_is_refused_in_settings(fake_spot, test_ca):
    with pytest.raises(RobotError, match="rpc_timeout"):
        settings_for(fake_spot, test_ca, rpc_timeout=10.0, close_timeout=5.0)
