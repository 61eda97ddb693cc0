"""Speech and image gestures through legs_core.perception, run in the perception worker pool.

The heavy models (Whisper, MediaPipe) load on first use inside the pool's threads. When the
perception extra is not installed the endpoints answer 503 "perception not installed".
"""

from __future__ import annotations

import importlib
import io
import json
import tempfile
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from legs_core.config import GestureConfig
from legs_core.observation import GestureCone
from legs_core.perception.landmarks import SOLES
from legs_core.world import World


class PerceptionUnavailable(RuntimeError):
    """A perception module or the model it needs is not installed."""


class NotAGesture(ValueError):
    """The image was read, but shows no usable pointing gesture (the message says why)."""


def _module(name: str) -> ModuleType:
    try:
        return importlib.import_module(f"legs_core.perception.{name}")
    except ImportError as exc:
        raise PerceptionUnavailable(
            f"perception not installed: legs_core.perception.{name} ({exc})"
        ) from None


def decode_image(data: bytes) -> np.ndarray:
    """RGB uint8 (H, W, 3) from PNG/JPEG/WebP bytes; ValueError if they are not an image."""
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError as exc:
        raise PerceptionUnavailable(f"perception not installed: image decoding ({exc})") from None

    try:
        with Image.open(io.BytesIO(data)) as image:
            return np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError) as exc:
        raise ValueError(f"file: not a decodable image ({exc})") from None


def transcribe(audio: bytes, suffix: str, world: World) -> str:
    """The words in an audio clip (blocking), biased towards the words of the scene's objects."""
    speech = _module("speech")
    with tempfile.NamedTemporaryFile(suffix=suffix) as clip:
        clip.write(audio)
        clip.flush()
        try:
            recognizer = speech.speech_recognizer()
            transcript = recognizer.transcribe(clip.name, hotwords=speech.scene_hotwords(world))
        except ImportError as exc:
            raise PerceptionUnavailable(f"perception not installed: speech model ({exc})") from None
        except speech.SpeechError as exc:
            raise ValueError(f"file: {str(exc).replace(clip.name, 'the recording')}") from None
    text: str = transcript.text
    return text


WRIST_HEIGHT_M = (0.5, 2.3)  # a standing or sitting adult's pointing hand above the floor
STATURE_M = (1.0, 2.2)  # eyes over the floor / 0.936: a person standing on the map's floor


@dataclass(frozen=True)
class GestureReading:
    """A pointing gesture read from an image and found plausible, in the map frame."""

    cone: GestureCone
    camera: str  # whose camera pose placed it: "robot camera" or "operator"
    wrist_height_m: float
    floor_hit: np.ndarray  # (3,) where the cone's axis meets the floor
    feet: np.ndarray  # (3,) between the person's feet
    stature_m: float
    lift: str  # how the arm got its depth (legs_core.perception.lift)

    def to_json(self) -> dict[str, Any]:
        return {
            "camera": self.camera,
            "wrist_height_m": round(self.wrist_height_m, 3),
            "floor_hit": [round(float(v), 3) for v in self.floor_hit],
            "feet": [round(float(v), 3) for v in self.feet],
            "stature_m": round(self.stature_m, 3),
            "lift": self.lift,
        }


def parse_camera_pose(text: str) -> np.ndarray:
    """map_T_camera from the operator's JSON: {"matrix": 4x4 (or 16 numbers)}, or a level camera
    {"position": [x, y, z], "yaw_deg": heading of the optical axis (0 = +x, 90 = +y), "pitch_deg":
    how far it looks down}. ValueError naming what was expected."""
    camera = _module("camera")
    try:
        data = json.loads(text)
        if "matrix" in data:
            return np.asarray(camera.CameraPose.from_matrix(np.reshape(data["matrix"], (4, 4))).matrix)
        position = np.asarray(data["position"], dtype=float).reshape(3)
        yaw, pitch = np.radians(float(data["yaw_deg"])), np.radians(float(data["pitch_deg"]))
    except (json.JSONDecodeError, TypeError, ValueError, KeyError):
        raise ValueError(
            'camera_pose: expected JSON {"matrix": 4x4 map_T_camera} or {"position": [x, y, z], '
            '"yaw_deg": ..., "pitch_deg": ...} in metres and degrees'
        ) from None
    if not -89.0 <= np.degrees(pitch) <= 89.0 or position[2] <= 0:
        raise ValueError("camera_pose: the camera must stand above the floor (z > 0), pitch within +-89 deg")
    look = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)])
    return np.asarray(camera.CameraPose.looking_at(position, position + look).matrix)


def parse_intrinsics(text: str, shape: tuple[int, ...]) -> Any:
    """Pinhole intrinsics from the operator's JSON {fx, fy, cx, cy} for an image of `shape`."""
    camera = _module("camera")
    try:
        data = {"width": shape[1], "height": shape[0], **json.loads(text)}
    except (json.JSONDecodeError, TypeError):
        raise ValueError("intrinsics: expected JSON {fx, fy, cx, cy} in pixels") from None
    intrinsics = camera.Intrinsics.from_dict(data, source="intrinsics")
    if (intrinsics.height, intrinsics.width) != tuple(shape[:2]):
        raise ValueError(
            f"intrinsics: for {intrinsics.width}x{intrinsics.height}, the image is {shape[1]}x{shape[0]}"
        )
    return intrinsics


def image_gesture(
    data: bytes,
    map_T_camera: np.ndarray,
    cfg: GestureConfig,
    world: World,
    camera: str = "robot camera",
    intrinsics: str | None = None,
) -> GestureReading:
    """The gesture in the map frame of a person pointing in an image taken by a camera at
    `map_T_camera` (blocking), checked for plausibility before anything uses it. NotAGesture when
    no arm points or the reading is implausible (the message says why); ValueError for bad input."""
    rgb = decode_image(data)
    pose_module, camera_module = _module("pose"), _module("camera")
    k = None if intrinsics is None else parse_intrinsics(intrinsics, rgb.shape)
    camera_pose = camera_module.CameraPose.from_matrix(map_T_camera)
    try:
        result = pose_module.point_from_frame(rgb, k, camera_pose=camera_pose, cfg=cfg)
    except (ImportError, FileNotFoundError) as exc:
        raise PerceptionUnavailable(f"perception not installed: pose model ({exc})") from None
    if isinstance(result, pose_module.NoGesture) or result.cone_map is None:
        raise NotAGesture(
            f"file: no pointing gesture found ({getattr(result, 'reason', 'no map-frame cone')})"
        )
    feet = camera_pose.to_map(result.points_cam[list(SOLES)].mean(axis=0))
    reading = GestureReading(
        result.cone_map,
        camera,
        float(result.floor.height(result.wrist)),
        result.floor_hit_map if result.floor_hit_map is not None else np.full(3, np.nan),
        feet,
        result.stature_m,
        result.lift,
    )
    problems = implausible(reading, result, world)
    if problems:
        raise NotAGesture(
            f"gesture not used: {'; '.join(problems)} (with the {camera}'s pose; set the camera pose "
            "this image was taken from if it is not that camera's)"
        )
    return reading


def implausible(reading: GestureReading, result: Any, world: World) -> list[str]:
    """What makes a reading implausible: the wrist's height, where the ray meets the floor, where
    the person stands and whether their feet are in the frame."""
    problems = []
    low, high = WRIST_HEIGHT_M
    if not low <= reading.wrist_height_m <= high:
        problems.append(
            f"the wrist is {reading.wrist_height_m:.2f} m above the floor (expected {low}-{high} m)"
        )
    low, high = STATURE_M
    if not low <= reading.stature_m <= high:
        problems.append(
            f"the person would be {reading.stature_m:.2f} m tall standing on this floor "
            f"(expected {low}-{high} m)"
        )
    if not np.isfinite(reading.floor_hit).all():
        problems.append("the pointing ray does not meet the floor")
    elif not _inside(world, reading.floor_hit):
        problems.append(f"the ray meets the floor at {_xy(reading.floor_hit)}, outside the map")
    if not _inside(world, reading.feet):
        problems.append(f"the person stands at {_xy(reading.feet)}, outside the map")
    if result.skeleton.visibility[list(SOLES)].mean() < 0.5:
        problems.append("the person's feet are not in the frame")
    return problems


def _inside(world: World, point: np.ndarray) -> bool:
    x, y = float(point[0]), float(point[1])
    return 0.0 <= x <= world.width * world.cell_size and 0.0 <= y <= world.height * world.cell_size


def _xy(point: np.ndarray) -> str:
    return f"({point[0]:.2f}, {point[1]:.2f}) m"
