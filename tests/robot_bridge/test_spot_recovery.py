"""Token expiry and robot restarts (issue 17, case 4): recovered (a fresh login; after a restart
the lease and the estop again, motors off, PAUSED with the news) or reported with the operator's
fix; health() never shows what is no longer true. Through the real SDK, against the fake Spot."""

from __future__ import annotations

import math
import time

import grpc
import pytest
from fake_spot import wait_for
from spot_support import fake_owner_is_us, settings_for

from legs_core.domain import Action
from robot_bridge import BridgeState
from robot_bridge.spot import SpotRobot


def _paused_with(robot, words: str, timeout: float = 10.0) -> bool:
    def paused() -> bool:
        return robot.state is BridgeState.PAUSED and words in (robot.health().pause_reason or "")

    return wait_for(paused, timeout=timeout)


def test_a_restarted_robot_is_brought_up_again_without_power_and_says_so(fake_spot, spot, kitchen):
    assert spot.execute(Action.FORWARD).ok
    before = spot.pose()
    fake_spot.restart()
    assert _paused_with(spot, "the robot restarted")
    reason = spot.health().pause_reason or ""
    assert "holds the lease" in reason and "press Run" in reason
    health = spot.health()
    assert (health.connected, health.has_lease, health.powered) == (True, True, False)
    assert health.checked_at is not None and time.time() - health.checked_at < 1.0
    assert fake_owner_is_us(fake_spot) and fake_spot.estop_endpoints() == ["legs"]
    assert not fake_spot.motors_on and spot.pose().grid == before.grid  # re-anchored where it stood
    spot.resume()  # Run: powers on and stands
    assert fake_spot.motors_on and fake_spot.standing
    start = fake_spot.pose()
    result = spot.execute(Action.FORWARD)
    after = fake_spot.pose()
    assert result.ok and result.pose is not None and result.pose.grid.x == before.grid.x + 1
    assert math.hypot(after.x - start.x, after.y - start.y) == pytest.approx(kitchen.cell_size, abs=0.01)


def test_a_restart_is_recovered_where_leases_are_not_listed_and_tokens_fail_with_http_401(fake_spot, spot):
    """Other robots (and proxies) differ: no ListLeases, a rejected token as CANCELLED '401'."""
    fake_spot.unimplemented.add("ListLeases")
    fake_spot.token_rejection = grpc.StatusCode.CANCELLED
    fake_spot.restart()
    assert _paused_with(spot, "the robot restarted")
    assert spot.health().has_lease and fake_owner_is_us(fake_spot) and fake_spot.estop_endpoints() == ["legs"]
    spot.resume()
    assert spot.execute(Action.TURN_LEFT).ok


def test_health_is_not_stale_while_the_restarted_robot_is_down(fake_spot, spot):
    fake_spot.drop()  # the robot goes down ...
    assert wait_for(lambda: not spot.health().connected)
    health = spot.health()
    assert (health.has_lease, health.powered) == (False, False)  # no longer claimed
    fake_spot.restart()  # ... and comes back as a new process
    assert _paused_with(spot, "the robot restarted")
    assert spot.health().connected and spot.health().has_lease


def test_after_a_restart_a_lease_someone_else_took_is_named_and_resume_takes_it_once_free(fake_spot, spot):
    fake_spot.restart()
    fake_spot.steal_lease("tablet")  # the tablet was quicker
    assert _paused_with(spot, "held by tablet")
    assert "release it there" in (spot.health().pause_reason or "")
    assert not spot.health().has_lease and fake_spot.lease_owner.client_name == "tablet"
    fake_spot.give_back_lease()
    spot.resume()
    assert spot.state is BridgeState.READY and fake_owner_is_us(fake_spot) and fake_spot.motors_on


def test_a_restart_that_refuses_our_password_says_to_check_the_credentials(fake_spot, test_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca, recovery_period=0.3))
    robot.connect()
    fake_spot.restart(password="changed-on-the-robot")
    assert _paused_with(robot, "SPOT_PASSWORD")
    logins = fake_spot.calls_from("legs").count("GetAuthToken")
    time.sleep(1.0)  # several recovery periods: no retry, the operator must fix it
    assert fake_spot.calls_from("legs").count("GetAuthToken") == logins
    assert not robot.health().connected and not robot.health().has_lease
    robot.close()


def test_an_expired_token_is_renewed_without_stopping(fake_spot, spot):
    logins = fake_spot.calls_from("legs").count("GetAuthToken")
    fake_spot.expire_token()
    assert wait_for(lambda: fake_spot.calls_from("legs").count("GetAuthToken") > logins)
    time.sleep(0.5)
    assert spot.state is BridgeState.READY and spot.health().connected and spot.health().has_lease
    assert spot.execute(Action.TURN_LEFT).ok
