"""Map-frame geometry shared by the robots: grid <-> metric poses, SE(2)/SE(3) transforms.

The map frame is the grid world's (see base.py): cell centres at (i + 0.5) * cell_size and
heading h at yaw h * pi / 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from legs_core.world import Pose, World

from .base import MapPose


def wrap_angle(angle: float) -> float:
    """The angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def map_pose_of(world: World, pose: Pose) -> MapPose:
    """The metric pose at the centre of a grid pose's cell, facing its heading."""
    return MapPose(
        pose,
        (pose.x + 0.5) * world.cell_size,
        (pose.y + 0.5) * world.cell_size,
        wrap_angle(pose.heading * math.pi / 2),
    )


def snap_to_grid(world: World, x: float, y: float, yaw: float) -> MapPose:
    """The grid pose a metric pose falls in: its cell and the nearest of the four headings."""
    cell_x = min(max(math.floor(x / world.cell_size), 0), world.width - 1)
    cell_y = min(max(math.floor(y / world.cell_size), 0), world.height - 1)
    heading = round(wrap_angle(yaw) / (math.pi / 2)) % 4
    return MapPose(Pose(cell_x, cell_y, heading), x, y, wrap_angle(yaw))


@dataclass(frozen=True)
class SE2:
    """A planar rigid transform a_T_b: maps coordinates in frame b to frame a."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def __mul__(self, other: SE2) -> SE2:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return SE2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.yaw + other.yaw),
        )

    def inverse(self) -> SE2:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return SE2(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.yaw))

    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform of this planar pose (z unchanged)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        out = np.eye(4)
        out[:2, :2] = [[c, -s], [s, c]]
        out[:2, 3] = [self.x, self.y]
        return out


def optical_camera_pose(x: float, y: float, z: float, yaw: float, pitch_down: float) -> np.ndarray:
    """map_T_camera (4x4, OpenCV optical axes) of a camera at (x, y, z) looking along yaw, tilted down."""
    forward = np.array(
        [math.cos(yaw) * math.cos(pitch_down), math.sin(yaw) * math.cos(pitch_down), -math.sin(pitch_down)]
    )
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(forward, right)
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2], out[:3, 3] = right, down, forward, (x, y, z)
    return out
