"""SDK exceptions as the bridge's errors, each naming the cause and what the operator can do.

`sdk_errors(what)` turns bosdyn-client exceptions into RobotDisconnected, LeaseLost, EstopTripped,
CredentialsError or RobotError. `diagnose_link()` finds out why the robot cannot be reached at
all: gRPC reports a failed TLS handshake only as "UnableToConnectToRobotError", so it opens the
TCP connection and the TLS handshake itself (Python's ssl, with the CA the SDK was given) and
says whether nothing listens, nothing answers, or the certificate is the problem.
"""

from __future__ import annotations

import socket
import ssl
from collections.abc import Iterator
from contextlib import contextmanager

from bosdyn.api import lease_pb2
from bosdyn.client.auth import InvalidLoginError, TemporarilyLockedOutError
from bosdyn.client.estop import MotorsOnError
from bosdyn.client.exceptions import Error as SdkError
from bosdyn.client.exceptions import (
    LeaseUseError,
    ResponseError,
    RpcError,
    TimedOutError,
    UnableToConnectToRobotError,
    UnauthenticatedError,
    UnimplementedError,
)
from bosdyn.client.lease import Error as LeaseWalletError
from bosdyn.client.lease import ResourceAlreadyClaimedError
from bosdyn.client.power import EstoppedError
from bosdyn.client.robot_command import NotPoweredOnError

from .base import CertificateError, CredentialsError, EstopTripped, LeaseLost, RobotDisconnected, RobotError

CREDENTIALS_FIX = "check SPOT_USERNAME and SPOT_PASSWORD (a user of the robot's admin console)"
MOTORS_OFF_FIX = "press Stand or Run to power the robot on"


class TokenRejected(RobotDisconnected):
    """The robot no longer accepts our user token: it restarted, or the token expired."""


class Unsupported(RobotError):
    """The robot does not implement a call (an older robot, or one without the service)."""


def owner_name(owner: lease_pb2.LeaseOwner) -> str:
    """'client (user)' for a lease owner, or 'another client' when the robot does not say."""
    name = owner.client_name or "another client"
    return f"{name} (user {owner.user_name})" if owner.user_name else name


def lease_held_message(owner: lease_pb2.LeaseOwner) -> str:
    return (
        f"the robot's lease is held by {owner_name(owner)}: release it there (on the tablet: "
        "'Release control'), then try again"
    )


# SDK error -> (bridge error, message after "<what>: "), the first match wins
_PLAIN: tuple[tuple[type[SdkError], type[RobotError], str], ...] = (
    (NotPoweredOnError, RobotError, f"the motors are off: {MOTORS_OFF_FIX}"),
    (EstoppedError, EstopTripped, "an estop holds the motors off: release it, then try again"),
    (
        MotorsOnError,
        RobotError,
        "the robot refuses this while its motors are on (sit and power it off first)",
    ),
    (
        UnauthenticatedError,
        TokenRejected,
        "the robot rejected our token (it restarted, or the token expired)",
    ),
    (UnimplementedError, Unsupported, "the robot does not implement this call (UnimplementedError)"),
    (TimedOutError, RobotDisconnected, "robot not responding (no answer in time)"),
    (UnableToConnectToRobotError, RobotDisconnected, "robot not responding (cannot connect)"),
)


def translate(what: str, exc: SdkError | LeaseWalletError) -> RobotError:
    """The bridge's error for an SDK exception, naming the cause and the fix."""
    if isinstance(exc, ResourceAlreadyClaimedError):
        return LeaseLost(f"{what}: {lease_held_message(exc.response.lease_owner)}")
    if isinstance(exc, LeaseUseError):
        holder = owner_name(exc.lease_use_result.owner)
        return LeaseLost(
            f"{what}: lease lost ({holder} holds the robot now); release it there, then press Resume"
        )
    if isinstance(exc, LeaseWalletError):
        return LeaseLost(f"{what}: we do not hold the robot's lease ({type(exc).__name__})")
    if isinstance(exc, (InvalidLoginError, TemporarilyLockedOutError)):
        return CredentialsError(
            f"{what}: the robot refused the login ({type(exc).__name__}): {CREDENTIALS_FIX}"
        )
    for sdk_type, bridge_type, message in _PLAIN:
        if isinstance(exc, sdk_type):
            return bridge_type(f"{what}: {message}")
    if isinstance(exc, RpcError):
        return RobotDisconnected(f"{what}: robot not responding ({type(exc).__name__})")
    detail = exc.error_message if isinstance(exc, ResponseError) else str(exc)
    return RobotError(f"{what}: {type(exc).__name__}: {detail}")


@contextmanager
def sdk_errors(what: str) -> Iterator[None]:
    """Turn SDK exceptions raised inside into the bridge's errors (`translate`)."""
    try:
        yield
    except (SdkError, LeaseWalletError) as exc:  # the lease module's errors have a base of their own
        raise translate(what, exc) from exc


def diagnose_link(
    host: str, port: int, ca_pem: bytes, ca_source: str, authority: str, timeout: float
) -> RobotError | None:
    """Why `host:port` cannot be reached over the SDK's TLS, or None if TCP and TLS both work.

    `ca_pem` is the CA the SDK verifies the robot with, `ca_source` where it came from (for the
    message), `authority` the name the certificate must be valid for (e.g. 'api.spot.robot').
    """
    address = f"{host}:{port}"
    try:
        context = ssl.create_default_context(cadata=ca_pem.decode("ascii", "replace"))
    except (ssl.SSLError, ValueError) as exc:
        return CertificateError(
            f"{ca_source} is not a PEM CA certificate ({exc}): set SPOT_CA to the robot's CA certificate file"
        )
    context.set_alpn_protocols(["h2"])  # gRPC's protocol; servers may refuse a handshake without it
    try:
        with (
            socket.create_connection((host, port), timeout=timeout) as raw,
            context.wrap_socket(raw, server_hostname=authority),
        ):
            return None
    except ssl.SSLCertVerificationError as exc:
        return CertificateError(
            f"the robot at {address} presented a TLS certificate that {ca_source} does not verify "
            f"({exc.verify_message}): set SPOT_CA to the CA certificate that signed the robot's "
            "certificate (or unset it to use the Boston Dynamics root shipped with bosdyn-client)"
        )
    except ConnectionRefusedError:
        return RobotDisconnected(
            f"nothing listens at {address} (connection refused): check SPOT_HOST and "
            "SPOT_PORT, and that the robot is on"
        )
    except TimeoutError:
        return RobotDisconnected(
            f"no answer from {address} within {timeout:g} s: check SPOT_HOST, the "
            "network, and that the robot is on"
        )
    except ssl.SSLError as exc:
        return CertificateError(
            f"the TLS handshake with {address} failed ({exc.reason or exc}): is "
            "SPOT_PORT the robot's API port (443), and SPOT_CA its CA?"
        )
    except OSError as exc:
        return RobotDisconnected(
            f"cannot reach {address} ({exc.strerror or exc}): check SPOT_HOST, SPOT_PORT and the network"
        )
