"""Pointing from camera frames: MediaPipe pose landmarks -> the pointing arm -> the gesture cone (Eq. 6).

Pipeline (`point_from_frame`):
1. `PoseEstimator.detect`: MediaPipe Tasks PoseLandmarker (IMAGE mode) gives 33 landmarks in
   pixels and in metres ("world landmarks": hip-centred, camera-aligned axes, body-sized).
2. `choose_pointing_arm`: the extended arm is the one whose wrist lies farther from the torso's
   axis, relative to the arm's length, averaged over the image and the world landmarks.
3. `lift_skeleton`: the metric skeleton is placed in the camera frame. With a depth image, each
   landmark with valid depth is back-projected. Otherwise the world landmarks are translated so
   that they project onto the pixel landmarks (a least-squares PnP with the rotation known, as the
   world landmarks are camera-aligned); the floor plane then fixes the remaining error of body
   scale: with a camera pose the floor is the map's z = 0 and the skeleton is scaled so that its
   soles stand on it; without one, the floor is the plane through the soles (heels and toes),
   normal to the body's feet-to-shoulders axis (a standing person).
4. The four single vectors (eye-, nose-, shoulder-, elbow-to-wrist; the eye on the pointing arm's
   side) and the cone of Eq. 6 come from `legs_core.observation.gesture.gesture_cone`; the cone's
   axis meets the floor where the person points; with a camera pose the cone is also given in the
   map frame, which is the observation the POMDP consumes (`gesture_loglik`).
A frame with no person, or no arm distinctly extended, gives `NoGesture` with the reason.
"""

from __future__ import annotations

import atexit
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..config import GestureConfig
from ..observation.gesture import (
    REPRESENTATIONS,
    GestureCone,
    angle_between,
    gesture_cone,
    gesture_loglik,
    single_vector_cone,
    unit,
)
from .camera import CameraPose, Intrinsics, Plane
from .settings import shipped_pose_model

DEFAULT_GESTURE = GestureConfig()
LANDMARK_NAMES = (
    "nose",
    "left_eye_inner",
    "left_eye",
    "left_eye_outer",
    "right_eye_inner",
    "right_eye",
    "right_eye_outer",
    "left_ear",
    "right_ear",
    "mouth_left",
    "mouth_right",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_pinky",
    "right_pinky",
    "left_index",
    "right_index",
    "left_thumb",
    "right_thumb",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_heel",
    "right_heel",
    "left_foot_index",
    "right_foot_index",
)  # MediaPipe's 33 pose landmarks, in index order
NOSE = 0
ARMS = {  # side -> (shoulder, elbow, wrist, eye) MediaPipe landmark indices
    "left": (11, 13, 15, 2),
    "right": (12, 14, 16, 5),
}
HIPS = (23, 24)
SHOULDERS = (11, 12)
SOLES = (29, 30, 31, 32)  # heels and foot tips: on the floor while the person stands
SOLE_HEIGHT_M = 0.025  # those landmarks sit on the foot, about 2-3 cm above the floor
BODY_EDGES = (
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
    (11, 23),
    (12, 24),
    (23, 24),
    (23, 25),
    (25, 27),
    (27, 29),
    (29, 31),
    (27, 31),
    (24, 26),
    (26, 28),
    (28, 30),
    (30, 32),
    (28, 32),
    (0, 2),
    (0, 5),
    (2, 7),
    (5, 8),
    (9, 10),
)


class PoseError(ValueError):
    """A frame, depth image or model file that pose estimation cannot use."""


@dataclass(frozen=True)
class PointingSettings:
    """Thresholds of the pointing-arm choice; extension is wrist-to-torso-axis distance / arm length."""

    min_visibility: float = 0.5  # shoulder, elbow and wrist must be at least this visible
    min_extension: float = 0.5  # below this on both arms the hands rest by the body: no pointing
    extension_scale: float = 0.1  # extension margin between the arms that gives confidence 0.73
    min_confidence: float = 0.6  # both arms extended alike: ambiguous, no pointing
    depth_window: int = 5  # pixels: median depth over this square around a landmark


@dataclass(frozen=True)
class Skeleton:
    """One person's 33 MediaPipe pose landmarks."""

    pixels: np.ndarray  # (33, 2) image positions in pixels
    visibility: np.ndarray  # (33,) in [0, 1]
    world: np.ndarray  # (33, 3) metres, origin between the hips, camera-aligned axes
    image_size: tuple[int, int]  # (width, height)


@dataclass(frozen=True)
class ArmChoice:
    side: str  # "left" or "right": the person's own side
    confidence: float  # in [0.5, 1]: 0.5 when both arms are extended alike
    extension: Mapping[str, float]  # per side


@dataclass(frozen=True)
class Pointing:
    """A pointing gesture: the four vectors and the cone in the camera frame, and in the map if posed."""

    skeleton: Skeleton
    arm: ArmChoice
    points_cam: np.ndarray  # (33, 3) landmarks in the camera frame, metres
    vectors: Mapping[str, np.ndarray]  # representation -> unit vector ending at the wrist, camera frame
    cone: GestureCone  # Eq. 6, camera frame
    floor: Plane  # the floor, camera frame
    floor_hit: np.ndarray | None  # where the cone's axis meets the floor, camera frame
    lift: str  # "depth" or "floor-plane": how the skeleton was placed in metres
    cone_map: GestureCone | None = None  # the observation o_g in the map frame, given a camera pose
    floor_hit_map: np.ndarray | None = None

    @property
    def wrist(self) -> np.ndarray:
        return self.cone.apex


@dataclass(frozen=True)
class NoGesture:
    """No pointing in this frame, and why (no person, arm not visible, no arm extended)."""

    reason: str
    skeleton: Skeleton | None = None


@dataclass(frozen=True)
class CandidateScores:
    """Candidates on the floor (pixels) scored against a pointing gesture, Eq. 6."""

    pixels: np.ndarray  # (N, 2)
    floor_points: np.ndarray  # (N, 3) camera frame; NaN where the pixel's ray misses the floor
    angles_deg: Mapping[str, np.ndarray]  # representation or "cone" -> (N,) angle off its axis
    likelihood: np.ndarray  # (N,) P_g of Eq. 6 under the cone
    probability: np.ndarray  # (N,) likelihood normalised over the candidates (uniform prior)


class PoseEstimator:
    """MediaPipe Tasks PoseLandmarker in IMAGE mode; one per model file per process (`pose_estimator`)."""

    def __init__(self, model_path: Path) -> None:
        if not model_path.is_file():
            raise PoseError(
                f"pose model {model_path}: no such file; expected a MediaPipe PoseLandmarker .task"
            )
        from mediapipe.tasks.python import BaseOptions, vision

        options = vision.PoseLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(model_path)),
            running_mode=vision.RunningMode.IMAGE,
            num_poses=1,
        )
        try:
            self._landmarker = vision.PoseLandmarker.create_from_options(options)
        except (RuntimeError, ValueError) as exc:
            raise PoseError(f"pose model {model_path}: MediaPipe cannot load it ({exc})") from None
        self._lock = threading.Lock()  # the landmarker is not safe to call from two threads at once
        # Close explicitly (mediapipe 1.2.3 prints a TypeError from __del__ otherwise), and before
        # interpreter exit shuts down the thread pool that mediapipe's close() runs on: callbacks
        # registered this way run, newest first, ahead of concurrent.futures' own shutdown.
        getattr(threading, "_register_atexit", atexit.register)(self.close)

    def detect(self, rgb: np.ndarray) -> Skeleton | None:
        """The most prominent person's landmarks in an RGB uint8 frame (H, W, 3), or None."""
        import mediapipe as mp

        frame = _check_rgb(rgb)
        with self._lock:
            result = self._landmarker.detect(mp.Image(image_format=mp.ImageFormat.SRGB, data=frame))
        if not result.pose_landmarks:
            return None
        height, width = frame.shape[:2]
        marks = result.pose_landmarks[0]
        return Skeleton(
            pixels=np.array([[m.x * width, m.y * height] for m in marks]),
            visibility=np.array([m.visibility if m.visibility is not None else 1.0 for m in marks]),
            world=np.array([[m.x, m.y, m.z] for m in result.pose_world_landmarks[0]]),
            image_size=(width, height),
        )

    def close(self) -> None:
        if self._landmarker is not None:
            self._landmarker.close()
            self._landmarker = None


def pose_estimator(model_path: Path | None = None) -> PoseEstimator:
    """The process's PoseEstimator for a .task file (default: the one shipped in the package)."""
    return _pose_estimator(Path(model_path or shipped_pose_model()).resolve())


@lru_cache(maxsize=4)
def _pose_estimator(model_path: Path) -> PoseEstimator:
    return PoseEstimator(model_path)


def arm_extension(skeleton: Skeleton, side: str) -> float:
    """How far the wrist stands off the torso's axis, over the arm's length (image and world, averaged)."""
    shoulder, elbow, wrist, _ = ARMS[side]
    values = []
    for points in (skeleton.pixels, skeleton.world):
        top = points[list(SHOULDERS)].mean(axis=0)
        bottom = points[list(HIPS)].mean(axis=0)
        axis = unit(bottom - top)
        offset = points[wrist] - top
        distance = np.linalg.norm(offset - (offset @ axis) * axis)
        upper = float(np.linalg.norm(points[elbow] - points[shoulder]))
        length = upper + float(np.linalg.norm(points[wrist] - points[elbow]))
        values.append(float(distance) / max(length, 1e-9))
    return float(np.mean(values))


def choose_pointing_arm(
    skeleton: Skeleton, settings: PointingSettings = PointingSettings()
) -> ArmChoice | NoGesture:
    """The extended arm, with confidence sigmoid(margin / scale) over the other arm's extension."""
    visible = [
        side
        for side, idx in ARMS.items()
        if skeleton.visibility[list(idx[:3])].min() >= settings.min_visibility
    ]
    if not visible:
        return NoGesture("no arm visible enough (shoulder, elbow and wrist)", skeleton)
    extension = {side: arm_extension(skeleton, side) for side in ARMS}
    best = max(visible, key=lambda side: extension[side])
    other = [side for side in visible if side != best]
    margin = extension[best] - extension[other[0]] if other else extension[best]
    confidence = float(1.0 / (1.0 + np.exp(-margin / settings.extension_scale)))
    choice = ArmChoice(best, confidence, extension)
    if extension[best] < settings.min_extension:
        return NoGesture(
            f"no arm extended (extension {extension[best]:.2f} < {settings.min_extension})", skeleton
        )
    if confidence < settings.min_confidence:
        return NoGesture(f"both arms extended alike (confidence {confidence:.2f}): ambiguous", skeleton)
    return choice


def anchor_world_landmarks(skeleton: Skeleton, intrinsics: Intrinsics) -> np.ndarray:
    """(33, 3) camera-frame skeleton: world landmarks plus the translation t that best projects them
    onto the pixel landmarks. With u' = (u - cx) / fx, the projection u'(Z + t_z) = X + t_x is
    linear in t, so t solves a visibility-weighted least-squares problem. Each landmark then keeps
    its depth but moves onto its pixel's ray: image positions are more accurate than the model's
    metric x, y, and the apex of the cone must project onto the wrist seen in the frame."""
    uv = (skeleton.pixels - [intrinsics.cx, intrinsics.cy]) / [intrinsics.fx, intrinsics.fy]
    w = np.sqrt(np.clip(skeleton.visibility, 0.05, 1.0))
    rows_x = np.stack([np.ones_like(w), np.zeros_like(w), -uv[:, 0]], axis=1)
    rows_y = np.stack([np.zeros_like(w), np.ones_like(w), -uv[:, 1]], axis=1)
    a = np.concatenate([rows_x, rows_y]) * np.concatenate([w, w])[:, None]
    b = np.concatenate(
        [
            uv[:, 0] * skeleton.world[:, 2] - skeleton.world[:, 0],
            uv[:, 1] * skeleton.world[:, 2] - skeleton.world[:, 1],
        ]
    ) * np.concatenate([w, w])
    t = np.linalg.lstsq(a, b, rcond=None)[0]
    return intrinsics.backproject(skeleton.pixels, skeleton.world[:, 2] + t[2])


def lift_skeleton(
    skeleton: Skeleton,
    intrinsics: Intrinsics,
    floor: Plane | None = None,
    depth: np.ndarray | None = None,
    window: int = 5,
) -> tuple[np.ndarray, Plane, str]:
    """The skeleton in metres in the camera frame, the floor plane there, and how it was lifted.

    Floor-plane assumption: with `floor` given (from the camera pose), the anchored skeleton is
    scaled about the camera centre (which keeps its projection) until the soles touch the floor;
    without it, the floor is taken through the soles, normal to the feet-to-shoulders axis.
    """
    points = anchor_world_landmarks(skeleton, intrinsics)
    lift = "floor-plane"
    if floor is not None:
        sole = points[list(SOLES)].mean(axis=0)
        scale = (SOLE_HEIGHT_M - floor.offset) / float(floor.normal @ sole)
        if 0.25 < scale < 4.0:  # otherwise the feet are not on this floor (cut off, or a bad pose)
            points = points * scale
    if depth is not None:
        measured = _landmark_depths(skeleton, depth, window)
        valid = np.isfinite(measured)
        points[valid] = intrinsics.backproject(skeleton.pixels[valid], measured[valid])
        lift = "depth"
    if floor is None:
        sole = points[list(SOLES)].mean(axis=0)
        up = unit(points[list(SHOULDERS)].mean(axis=0) - sole)
        floor = Plane.through(sole - SOLE_HEIGHT_M * up, up)
    return points, floor, lift


def pointing_vectors(points: np.ndarray, side: str) -> dict[str, np.ndarray]:
    """The four single vectors of section 4.1, each from its landmark to the wrist (unit, same frame)."""
    shoulder, elbow, wrist, eye = ARMS[side]
    origins = {"eye": eye, "nose": NOSE, "shoulder": shoulder, "elbow": elbow}
    return {name: unit(points[wrist] - points[origins[name]]) for name in REPRESENTATIONS}


def pointing_from_skeleton(
    skeleton: Skeleton,
    intrinsics: Intrinsics,
    *,
    depth: np.ndarray | None = None,
    camera_pose: CameraPose | None = None,
    cfg: GestureConfig = DEFAULT_GESTURE,
    settings: PointingSettings = PointingSettings(),
) -> Pointing | NoGesture:
    """Steps 2-4 of the module docstring for a detected skeleton."""
    arm = choose_pointing_arm(skeleton, settings)
    if isinstance(arm, NoGesture):
        return arm
    floor = camera_pose.floor() if camera_pose is not None else None
    points, floor, lift = lift_skeleton(skeleton, intrinsics, floor, depth, settings.depth_window)
    vectors = pointing_vectors(points, arm.side)
    wrist = points[ARMS[arm.side][2]]
    cone = gesture_cone(wrist, vectors, cfg)
    hit = floor.intersect(wrist, cone.axis)[0]
    floor_hit = None if np.isnan(hit).any() else hit
    cone_map = hit_map = None
    if camera_pose is not None:
        cone_map = GestureCone(
            camera_pose.to_map(wrist), camera_pose.directions_to_map(cone.axis), cone.sigma, cone.spread
        )
        hit_map = None if floor_hit is None else camera_pose.to_map(floor_hit)
    return Pointing(skeleton, arm, points, vectors, cone, floor, floor_hit, lift, cone_map, hit_map)


def point_from_frame(
    rgb: np.ndarray,
    intrinsics: Intrinsics | None = None,
    *,
    depth: np.ndarray | None = None,
    camera_pose: CameraPose | None = None,
    model_path: Path | None = None,
    cfg: GestureConfig = DEFAULT_GESTURE,
    settings: PointingSettings = PointingSettings(),
) -> Pointing | NoGesture:
    """The pointing gesture in an RGB frame (and optional metric depth, same size), or NoGesture."""
    frame = _check_rgb(rgb)
    height, width = frame.shape[:2]
    intrinsics = intrinsics or Intrinsics.guess(width, height)
    if (intrinsics.width, intrinsics.height) != (width, height):
        raise PoseError(
            f"intrinsics are for {intrinsics.width}x{intrinsics.height}, the frame is {width}x{height}"
        )
    if depth is not None and depth.shape[:2] != (height, width):
        raise PoseError(f"depth is {depth.shape[1]}x{depth.shape[0]}, the frame is {width}x{height}")
    skeleton = pose_estimator(model_path).detect(frame)
    if skeleton is None:
        return NoGesture("no person found")
    return pointing_from_skeleton(
        skeleton, intrinsics, depth=depth, camera_pose=camera_pose, cfg=cfg, settings=settings
    )


def representation_cones(pointing: Pointing, cfg: GestureConfig = DEFAULT_GESTURE) -> dict[str, GestureCone]:
    """Each single vector's fixed-opening cone (Table 1 baselines) and the cone, camera frame."""
    cones = {name: single_vector_cone(pointing.wrist, v, cfg) for name, v in pointing.vectors.items()}
    return {**cones, "cone": pointing.cone}


def score_candidates(
    pointing: Pointing, pixels: np.ndarray, intrinsics: Intrinsics, cfg: GestureConfig = DEFAULT_GESTURE
) -> CandidateScores:
    """Candidates given as pixels of objects standing on the floor: each pixel's ray meets the floor,
    and P_g of Eq. 6 (`gesture_loglik`) scores that point under the cone."""
    uv = np.atleast_2d(np.asarray(pixels, dtype=float))
    points = pointing.floor.intersect(np.zeros(3), intrinsics.rays(uv))
    rays = points - pointing.wrist
    angles = {
        name: np.degrees(angle_between(rays, cone.axis[None, :]))
        for name, cone in representation_cones(pointing, cfg).items()
    }
    loglik = gesture_loglik(pointing.cone, points, (1, len(uv)))[0]
    likelihood = np.where(np.isnan(loglik), 0.0, np.exp(loglik))
    total = likelihood.sum()
    probability = likelihood / total if total > 0 else np.full(len(uv), 1.0 / len(uv))
    return CandidateScores(uv, points, angles, likelihood, probability)


def _check_rgb(rgb: np.ndarray) -> np.ndarray:
    frame = np.asarray(rgb)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise PoseError(f"expected an RGB uint8 frame (H, W, 3), got {frame.dtype} {frame.shape}")
    return np.ascontiguousarray(frame)


def _landmark_depths(skeleton: Skeleton, depth: np.ndarray, window: int) -> np.ndarray:
    """(33,) median valid depth (metres) around each landmark's pixel; NaN where none is valid."""
    d = np.asarray(depth, dtype=float)
    height, width = d.shape[:2]
    half = window // 2
    out = np.full(len(skeleton.pixels), np.nan)
    for i, (u, v) in enumerate(np.round(skeleton.pixels).astype(int)):  # 33 landmarks, not a hot loop
        patch = d[max(v - half, 0) : min(v + half + 1, height), max(u - half, 0) : min(u + half + 1, width)]
        good = patch[np.isfinite(patch) & (patch > 0)]
        if good.size:
            out[i] = np.median(good)
    return out
