"""The simulated robot, the default: it moves on the legs_core grid with legs_core's transition.

`look()` renders synthetic camera frames of the scene (a pinhole view of a checkered floor, the
obstacles as grey boxes and the objects as coloured balls), with the camera's intrinsics and pose,
and reports the objects it drew as detections, so that the perception path runs without hardware.
"""

from __future__ import annotations

import math
import threading
import time
import zlib
from dataclasses import dataclass, field, replace

import numpy as np

from legs_core.domain import Action, transition
from legs_core.world import World

from .base import CameraFrame, CloseReport, Detection, LookResult, MapPose, Outcome, PrimitiveResult
from .geometry import map_pose_of, optical_camera_pose
from .safety import HardwareStatus, SafetySettings, SupervisedRobot, refused

COLOURS: dict[str, tuple[int, int, int]] = {
    "red": (210, 35, 35),
    "green": (40, 170, 60),
    "blue": (40, 80, 210),
    "yellow": (235, 210, 40),
    "orange": (240, 140, 30),
    "purple": (140, 60, 170),
    "pink": (240, 130, 180),
    "brown": (120, 80, 40),
    "white": (245, 245, 245),
    "black": (25, 25, 25),
    "grey": (128, 128, 128),
    "gray": (128, 128, 128),
}
_SKY = np.array([170, 190, 215], dtype=float)
_OBSTACLE = np.array([95, 95, 105], dtype=float)
_FLOOR = (np.array([205, 200, 190], dtype=float), np.array([175, 170, 160], dtype=float))


@dataclass(frozen=True)
class PinholeCamera:
    """An ideal pinhole camera; `fov_deg` is the horizontal field of view."""

    width: int = 320
    height: int = 240
    fov_deg: float = 90.0

    @property
    def intrinsics(self) -> np.ndarray:
        f = (self.width / 2) / math.tan(math.radians(self.fov_deg) / 2)
        return np.array([[f, 0.0, self.width / 2], [0.0, f, self.height / 2], [0.0, 0.0, 1.0]])


def object_colour(obj_attributes: dict[str, str], object_id: str) -> tuple[int, int, int]:
    """The colour an object is drawn in: its 'color'/'colour' attribute, else one derived from its id."""
    name = (obj_attributes.get("color") or obj_attributes.get("colour") or "").lower()
    if name in COLOURS:
        return COLOURS[name]
    code = zlib.crc32(object_id.encode())
    return (64 + code % 160, 64 + (code >> 8) % 160, 64 + (code >> 16) % 160)


def render_scene(
    world: World, camera: PinholeCamera, map_T_camera: np.ndarray, obstacle_height: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Ray-cast the scene: an RGB uint8 image and an (H, W) array of object indices (-1 = none)."""
    origin, rays = _camera_rays(camera, map_T_camera)
    depth = np.full(rays.shape[0], np.inf)
    colour = np.tile(_SKY, (rays.shape[0], 1))
    _draw_floor(world, origin, rays, depth, colour)
    _draw_obstacles(world, origin, rays, depth, colour, obstacle_height)
    ids = _draw_objects(world, origin, rays, depth, colour)
    shape = (camera.height, camera.width)
    return np.clip(colour, 0, 255).astype(np.uint8).reshape(*shape, 3), ids.reshape(shape)


def detections_from_ids(world: World, ids: np.ndarray, source: str, min_pixels: int = 12) -> list[Detection]:
    """One detection per object with at least `min_pixels` visible pixels, boxed tightly."""
    out = []
    for index, obj in enumerate(world.objects):
        ys, xs = np.nonzero(ids == index)
        if len(xs) >= min_pixels:
            bbox = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
            out.append(Detection(source, obj.description, bbox, 1.0, obj.id))
    return out


def object_radius(world: World) -> float:
    return min(0.3 * world.cell_size, 0.25)


def _camera_rays(camera: PinholeCamera, map_T_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    k = camera.intrinsics
    u, v = np.meshgrid(np.arange(camera.width) + 0.5, np.arange(camera.height) + 0.5)
    cam = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], axis=-1)
    rays = cam.reshape(-1, 3) @ map_T_camera[:3, :3].T
    return map_T_camera[:3, 3], rays / np.linalg.norm(rays, axis=1, keepdims=True)


def _draw_floor(
    world: World, origin: np.ndarray, rays: np.ndarray, depth: np.ndarray, colour: np.ndarray
) -> None:
    down = rays[:, 2] < -1e-9
    t = np.where(down, -origin[2] / np.where(down, rays[:, 2], -1.0), np.inf)
    hit = origin[None, :2] + np.where(down, t, 0.0)[:, None] * rays[:, :2]
    cx = np.floor(hit[:, 0] / world.cell_size).astype(np.int64)
    cy = np.floor(hit[:, 1] / world.cell_size).astype(np.int64)
    inside = down & (cx >= 0) & (cx < world.width) & (cy >= 0) & (cy < world.height)
    checker = ((cx + cy) % 2 == 0)[:, None]
    colour[inside] = np.where(checker, _FLOOR[0], _FLOOR[1])[inside]
    depth[inside] = t[inside]


def _draw_obstacles(
    world: World,
    origin: np.ndarray,
    rays: np.ndarray,
    depth: np.ndarray,
    colour: np.ndarray,
    height: float,
    chunk: int = 16,
) -> None:
    ys, xs = np.nonzero(world.obstacles)
    lo = np.stack([xs * world.cell_size, ys * world.cell_size, np.zeros(len(xs))], axis=1)
    hi = lo + np.array([world.cell_size, world.cell_size, height])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / rays
        for start in range(0, len(xs), chunk):  # slab test, boxes x rays, a few boxes at a time
            t0 = (lo[start : start + chunk, None, :] - origin) * inv[None]
            t1 = (hi[start : start + chunk, None, :] - origin) * inv[None]
            t_near = np.nanmax(np.minimum(t0, t1), axis=2)
            t_far = np.nanmin(np.maximum(t0, t1), axis=2)
            t_hit = np.where((t_far >= t_near) & (t_far > 0), np.maximum(t_near, 0), np.inf).min(axis=0)
            closer = t_hit < depth
            colour[closer] = _OBSTACLE / (1.0 + 0.08 * t_hit[closer, None])
            depth[closer] = t_hit[closer]


def _draw_objects(
    world: World, origin: np.ndarray, rays: np.ndarray, depth: np.ndarray, colour: np.ndarray
) -> np.ndarray:
    ids = np.full(rays.shape[0], -1, dtype=np.int64)
    radius = object_radius(world)
    light = np.array([0.3, 0.2, 0.93])
    for index, obj in enumerate(world.objects):
        centre = np.array(
            [
                (obj.cell[0] + 0.5) * world.cell_size,
                (obj.cell[1] + 0.5) * world.cell_size,
                max(obj.height, radius),
            ]
        )
        offset = origin - centre
        b = rays @ offset
        disc = b * b - (offset @ offset - radius * radius)
        t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        hit = (t > 0) & (t < depth)
        normals = (origin + t[hit, None] * rays[hit] - centre) / radius
        shade = 0.55 + 0.45 * np.clip(normals @ light, 0, 1)
        colour[hit] = np.array(object_colour(dict(obj.attributes), obj.id), dtype=float) * shade[:, None]
        depth[hit] = t[hit]
        ids[hit] = index
    return ids


@dataclass(frozen=True)
class SimSettings:
    """The simulated robot. `step_seconds` makes each move take that long (0: instantaneous)."""

    render: bool = True
    camera: PinholeCamera = field(default_factory=PinholeCamera)
    camera_height: float = 0.6
    camera_pitch_deg: float = 15.0
    step_seconds: float = 0.0
    safety: SafetySettings = field(default_factory=SafetySettings)


class SimRobot(SupervisedRobot):
    """A robot on the grid of `world`, moved by legs_core.domain.transition."""

    source = "sim_front"

    def __init__(self, world: World, settings: SimSettings | None = None) -> None:
        self.settings = settings or SimSettings()
        super().__init__(self.settings.safety)
        self._world = world
        self._grid_pose = world.robot
        self._connected = False
        self._standing = False
        self._pose_lock = threading.Lock()

    @property
    def world(self) -> World:
        """The world with the robot where it is now."""
        return self._world.with_robot(self._grid_pose)

    def connect(self) -> None:
        self._check_not_connected()
        self._connected = self._standing = True
        self._start_supervision()

    def close(self) -> CloseReport:
        self._stop_supervision()
        self._connected = self._standing = False
        return CloseReport()

    def pose(self) -> MapPose:
        return map_pose_of(self._world, self._grid_pose)

    def look(self) -> LookResult:
        if not self.settings.render:
            return LookResult(())
        pose = self.pose()
        cam = self.settings.camera
        map_T_camera = optical_camera_pose(
            pose.x,
            pose.y,
            self.settings.camera_height,
            pose.yaw,
            math.radians(self.settings.camera_pitch_deg),
        )
        image, ids = render_scene(self._world, cam, map_T_camera)
        frame = CameraFrame(self.source, image, cam.intrinsics, map_T_camera, time.time())
        return LookResult((frame,), tuple(detections_from_ids(self._world, ids, self.source)))

    def power_on(self) -> None:
        """The simulated motors are always on."""

    def stand(self) -> None:
        self._standing = True

    def sit(self) -> None:
        self.stop()
        self._standing = False

    def _run_primitive(self, action: Action | None, cancel: threading.Event) -> PrimitiveResult:
        """Moves are atomic: a stopped move has not happened; the robot is always on a centre."""
        if action is None:
            return PrimitiveResult(None, True, "already on a cell centre", self.pose())
        if not self._standing:
            return replace(refused(action, "robot is sitting: stand it up first"), pose=self.pose())
        if action.is_move and self.settings.step_seconds > 0 and cancel.wait(self.settings.step_seconds):
            return PrimitiveResult(action, False, "stopped", self.pose(), Outcome.INTERRUPTED)
        with self._pose_lock:
            before = self._grid_pose
            self._grid_pose = transition(self._world, before, action)
        if action.is_move and self._grid_pose == before:
            return PrimitiveResult(action, True, "blocked", self.pose(), Outcome.BLOCKED)
        return PrimitiveResult(action, True, "", self.pose(), moved=self._grid_pose != before)

    def _send_stop(self) -> None:
        """Moves are atomic here: a cancelled move has not happened, so there is nothing to stop."""

    def _check_faults(self) -> str | None:
        return None

    def _clear_faults(self) -> None:
        self._standing = True

    def _hardware_status(self) -> HardwareStatus:
        return HardwareStatus(self._connected, self._connected, False, self._connected)
