"""Errors name the cause and the fix (issue 17, case 5): certificate, credentials, address, lease
holder, estop, motors. Through the real SDK over TLS, against the fake Spot."""

from __future__ import annotations

from dataclasses import replace

import pytest
from fake_spot import FakeSpot, wait_for
from spot_support import settings_for

from legs_core.domain import Action
from robot_bridge import (
    BridgeState,
    CertificateError,
    CredentialsError,
    EstopTripped,
    Outcome,
    RobotDisconnected,
    RobotError,
)
from robot_bridge.spot import SpotRobot


def test_a_wrong_ca_is_reported_as_a_certificate_problem_naming_spot_ca(fake_spot, other_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(fake_spot, other_ca))
    with pytest.raises(CertificateError) as error:
        robot.connect()
    message = str(error.value)
    assert "certificate" in message and f"SPOT_CA={other_ca.ca_path}" in message
    assert "set SPOT_CA to the CA certificate that signed the robot's certificate" in message
    assert not fake_spot.lease_owner.client_name


def test_a_missing_ca_file_is_named(fake_spot, test_ca, kitchen, tmp_path):
    settings = replace(settings_for(fake_spot, test_ca), ca_path=str(tmp_path / "nope.pem"))
    with pytest.raises(CertificateError, match=r"SPOT_CA=.*nope\.pem: no certificate file matches"):
        SpotRobot(kitchen, settings).connect()


def test_a_file_that_is_no_certificate_is_named(fake_spot, test_ca, kitchen, tmp_path):
    bogus = tmp_path / "ca.pem"
    bogus.write_text("not a certificate\n")
    with pytest.raises(CertificateError, match="is not a PEM CA certificate"):
        SpotRobot(kitchen, replace(settings_for(fake_spot, test_ca), ca_path=str(bogus))).connect()


def test_a_wrong_password_names_the_variables_to_check(fake_spot, test_ca, kitchen):
    robot = SpotRobot(kitchen, replace(settings_for(fake_spot, test_ca), password="wrong"))
    with pytest.raises(CredentialsError, match=r"InvalidLoginError.*check SPOT_USERNAME and SPOT_PASSWORD"):
        robot.connect()
    assert not fake_spot.lease_owner.client_name and not fake_spot.motors_on


def test_nothing_listening_names_host_and_port(test_ca, kitchen):
    fake = FakeSpot(test_ca.cert_pem, test_ca.key_pem)
    fake.start()
    fake.stop()  # the port was free a moment ago: nothing listens there now
    with pytest.raises(
        RobotDisconnected, match=r"nothing listens at 127\.0\.0\.1:\d+.*SPOT_HOST and SPOT_PORT"
    ):
        SpotRobot(kitchen, settings_for(fake, test_ca)).connect()


def test_resume_under_someone_elses_estop_names_it(fake_spot, test_ca, kitchen, tablet):
    tablet.take_estop()
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    tablet.estop.settle_then_cut()  # the person with the tablet presses its estop
    with pytest.raises(EstopTripped, match=r"endpoint .tablet. \(asserts SETTLE_THEN_CUT\).*release it"):
        robot.resume()
    assert robot.state is BridgeState.PAUSED and not fake_spot.motors_on
    robot.close()


def test_an_estop_trip_pauses_naming_the_estop_and_what_to_do(fake_spot, spot):
    fake_spot.trip_estop()
    assert wait_for(lambda: spot.state is BridgeState.PAUSED)
    assert (
        spot.health().pause_reason
        == "estop tripped (hardware_estop, software_estop): release it, then press Resume"
    )
    result = spot.execute(Action.FORWARD)
    assert result.outcome is Outcome.REFUSED and result.reason.startswith("paused: estop tripped")


def test_a_command_the_motors_must_be_on_for_says_how_to_power_them(fake_spot, test_ca, kitchen):
    robot = SpotRobot(kitchen, settings_for(fake_spot, test_ca))
    robot.connect()
    with pytest.raises(RobotError, match="sit: the motors are off: press Stand or Run to power the robot on"):
        robot.sit()
    robot.close()
