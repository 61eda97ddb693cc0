"""Bring-up order (issue 17, cases 2 and 7): nothing on the robot changes before the lease is
ours, a failed connect leaves the robot as it was, and the motors power on only when the
operator asks (Stand or Run). Through the real SDK, against the fake Spot and a tablet client."""

from __future__ import annotations

import time

import pytest
from fake_spot import wait_for
from spot_support import fake_owner_is_us, settings_for

from legs_core.domain import Action
from robot_bridge import BridgeState, LeaseLost, Outcome, RobotDisconnected
from robot_bridge.spot import WAITING_FOR_OPERATOR, SpotRobot

ESTOP_CHANGES = ("SetEstopConfig", "RegisterEstopEndpoint", "DeregisterEstopEndpoint")


@pytest.fixture
def connected(fake_spot, test_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    yield robot
    robot.close()


def test_connect_takes_the_lease_before_the_estop_and_never_powers_on(fake_spot, connected):
    calls = fake_spot.calls_from("legs")
    assert calls.index("AcquireLease") < min(calls.index(c) for c in ESTOP_CHANGES if c in calls)
    assert "PowerCommand" not in calls and not fake_spot.commands  # no power on, no stand
    assert not fake_spot.motors_on and fake_owner_is_us(fake_spot)
    assert fake_spot.estop_endpoints() == ["legs"]  # nobody else's estop checked in: ours
    health = connected.health()
    assert health.state is BridgeState.PAUSED and health.pause_reason == WAITING_FOR_OPERATOR
    assert (health.connected, health.has_lease, health.powered) == (True, True, False)


def test_a_primitive_before_run_is_refused_and_moves_nothing(fake_spot, connected):
    result = connected.execute(Action.FORWARD)
    assert result.outcome is Outcome.REFUSED and not result.ok and not result.moved
    assert result.reason == f"paused: {WAITING_FOR_OPERATOR}"
    assert not fake_spot.motion_commands()


def test_stand_powers_on_and_stands_but_motion_waits_for_run(fake_spot, connected):
    connected.stand()
    assert fake_spot.motors_on and fake_spot.standing
    assert connected.state is BridgeState.PAUSED
    assert connected.execute(Action.TURN_LEFT).outcome is Outcome.REFUSED
    connected.resume()  # Run
    assert connected.state is BridgeState.READY and connected.execute(Action.TURN_LEFT).ok


@pytest.mark.parametrize("motors_on", [False, True])
def test_a_tablet_holding_lease_and_estop_refuses_the_connect_and_keeps_its_estop(
    fake_spot, test_ca, kitchen, tablet, motors_on
):
    tablet.take_estop()
    tablet.take_lease()
    if motors_on:
        tablet.power_on()
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    with pytest.raises(LeaseLost, match="held by tablet") as refused:
        robot.connect()
    assert "MotorsOnError" not in str(refused.value) and "release it there" in str(refused.value)
    ours = fake_spot.calls_from("legs")
    assert "AcquireLease" in ours and not any(c in ours for c in ESTOP_CHANGES) and "PowerCommand" not in ours
    time.sleep(0.5)  # nothing of ours appears later either
    assert fake_spot.estop_endpoints() == ["tablet"] and fake_spot.estop.live_names() == ["tablet"]
    assert fake_spot.lease_owner.client_name.startswith("tablet") and fake_spot.motors_on is motors_on
    assert robot.state is BridgeState.DISCONNECTED and not robot.health().connected


def test_an_estop_another_client_checks_in_is_kept_and_used(fake_spot, test_ca, kitchen, tablet):
    tablet.take_estop()
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    robot.resume()  # powers on under the tablet's estop
    assert fake_spot.motors_on and fake_spot.estop_endpoints() == ["tablet"]
    assert robot.execute(Action.TURN_LEFT).ok
    assert robot.close().ok
    assert fake_spot.estop_endpoints() == ["tablet"] and fake_spot.estop.live_names() == ["tablet"]
    assert not fake_spot.motors_on and not fake_spot.lease_owner.client_name


def test_a_connect_that_fails_after_the_lease_gives_it_back(fake_spot, test_ca, kitchen):
    fake_spot.stall("GetEstopSystemStatus", 5.0)  # the estop step does not answer
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    with pytest.raises(RobotDisconnected, match="estop status: robot not responding"):
        robot.connect()
    assert wait_for(lambda: not fake_spot.lease_owner.client_name, timeout=3)
    assert fake_spot.estop_endpoints() == [] and not fake_spot.motors_on
    assert "SetEstopConfig" not in fake_spot.calls


def test_a_robot_that_reports_no_estop_status_still_gets_our_estop(fake_spot, test_ca, kitchen):
    fake_spot.unimplemented.add("GetEstopSystemStatus")
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    robot.resume()
    assert fake_spot.estop_endpoints() == ["legs"] and fake_spot.motors_on
    assert robot.close().ok and fake_spot.estop_endpoints() == []
