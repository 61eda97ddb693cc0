"""Robots for LEGS: one Robot interface, the simulated robot (default) and Spot over bosdyn-client.

`robot_bridge.spot` imports the Boston Dynamics SDK; import it only when a Spot is wanted.
"""

from .base import (
    BridgeState,
    CameraFrame,
    CertificateError,
    CloseReport,
    CredentialsError,
    Detection,
    EstopTripped,
    LeaseLost,
    LookResult,
    MapPose,
    Outcome,
    PrimitiveResult,
    Robot,
    RobotDisconnected,
    RobotError,
    RobotHealth,
)
from .safety import SafetySettings
from .sim import SimRobot, SimSettings

__all__ = [
    "BridgeState",
    "CameraFrame",
    "CertificateError",
    "CloseReport",
    "CredentialsError",
    "Detection",
    "EstopTripped",
    "LeaseLost",
    "LookResult",
    "MapPose",
    "Outcome",
    "PrimitiveResult",
    "Robot",
    "RobotDisconnected",
    "RobotError",
    "RobotHealth",
    "SafetySettings",
    "SimRobot",
    "SimSettings",
]
