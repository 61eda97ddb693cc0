"""Pointing from camera frames: MediaPipe pose landmarks -> the pointing arm in 3D -> the gesture cone.

Pipeline (`point_from_frame`):
1. `PoseEstimator.detect`: MediaPipe Tasks PoseLandmarker (IMAGE mode) gives 33 landmarks in
   pixels and in metres ("world landmarks": hip-centred, camera-aligned axes, body-sized).
2. `choose_pointing_arm`: the extended arm is the one whose wrist lies, in the image, farther from
   where the wrist of that arm hanging straight down would be (its length from the stature, the
   vertical from the floor), over that hanging arm's image length. Measured against the hanging
   arm's own projection, an arm reaching toward the camera counts as extended although it looks
   short, and the camera's tilt does not make a hanging arm look raised.
3. `legs_core.perception.lift.lift_skeleton`: the skeleton in metres in the camera frame; the
   pointing arm's depth comes from its foreshortening against its length from body proportions
   (Taylor 2000), or from an aligned metric depth image.
4. The four single vectors (eye-, nose-, shoulder-, elbow-to-wrist; the eye on the pointing arm's
   side) and the cone of Eq. 6 (`legs_core.observation.gesture.gesture_cone`); its opening within
   the plane that one camera cannot resolve (through the camera centre, the wrist and the axis) is
   widened by the spread of the axis when the arm is rebuilt under the noise model of
   `lift.LiftSettings` (`with_depth_uncertainty`): candidates on one image line from the hand score
   alike unless the arm's foreshortening tells them apart. With a camera pose the cone is also
   given in the map frame, the observation the POMDP consumes (`gesture_loglik`).
A frame with no person, or no arm distinctly extended, gives `NoGesture` with the reason.
"""

from __future__ import annotations

import atexit
import os
import re
import sys
import tempfile
import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..config import GestureConfig
from ..observation.gesture import (
    CONE_VECTORS,
    REPRESENTATIONS,
    GestureCone,
    angle_between,
    gesture_cone,
    gesture_loglik,
    single_vector_cone,
    split_angles,
    unit,
    with_depth_uncertainty,
)
from .camera import CameraPose, Intrinsics, Plane
from .landmarks import ARMS, NOSE, Skeleton
from .lift import (
    FOREARM_RATIO,
    UPPER_ARM_RATIO,
    LiftSettings,
    body_points,
    lift_skeleton,
    perturbed_arms,
    stature,
)
from .settings import shipped_pose_model

DEFAULT_GESTURE = GestureConfig()
NATIVE_NOISE = re.compile(r"^(INFO: |WARNING: |[IW]\d{4} )")  # LiteRT/TFLite and absl INFO, WARNING
_FD2_LOCK = threading.Lock()


class PoseError(ValueError):
    """A frame, depth image or model file that pose estimation cannot use."""


@dataclass(frozen=True)
class PointingSettings:
    """The pointing-arm choice (extension: `arm_extension`) and the lift's noise model."""

    min_visibility: float = 0.5  # shoulder, elbow and wrist must be at least this visible
    min_extension: float = 0.3  # below this on both arms the hands hang by the body: no pointing
    extension_scale: float = 0.1  # extension margin between the arms that gives confidence 0.73
    min_confidence: float = 0.6  # both arms extended alike: ambiguous, no pointing
    pointed_within: float = 2.0  # a candidate is pointed at within this many sigmas of the cone
    lift: LiftSettings = field(default_factory=LiftSettings)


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
    cone: GestureCone  # Eq. 6 with its depth plane, camera frame
    floor: Plane  # the floor, camera frame
    floor_hit: np.ndarray | None  # where the cone's axis meets the floor, camera frame
    lift: str  # how the arm got its depth: "foreshortening", "depth", "depth+foreshortening"
    stature_m: float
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
    """Candidates on the floor (pixels) scored against a pointing gesture."""

    pixels: np.ndarray  # (N, 2)
    floor_points: np.ndarray  # (N, 3) camera frame; NaN where the pixel's ray misses the floor
    angles_deg: Mapping[str, np.ndarray]  # representation or "cone" -> (N,) 3D angle off its axis
    across_deg: np.ndarray  # (N,) the cone's angle split: across its depth plane...
    along_deg: np.ndarray  # (N,) ...and within it (the depth one camera frame hardly measures)
    image_angle_deg: np.ndarray  # (N,) in the image, between the drawn axis and the wrist->pixel line
    sigmas: np.ndarray  # (N,) sqrt(-2 log P_g): how many of the cone's sigmas off its axis
    likelihood: np.ndarray  # (N,) P_g under the cone
    probability: np.ndarray  # (N,) likelihood normalised over the candidates (uniform prior)

    def pointed(self, within: float) -> tuple[int | None, float]:
        """The best candidate if it lies within `within` sigmas of the cone (else None), and its
        margin: log P_g(best) - log P_g(second best); inf with one candidate."""
        order = np.argsort(-self.likelihood)
        best = int(order[0])
        if not self.sigmas[best] <= within:
            return None, 0.0
        if len(order) == 1:
            return best, float("inf")
        second = float(self.likelihood[order[1]])
        margin = np.log(self.likelihood[best]) - (np.log(second) if second > 0 else -np.inf)
        return best, float(margin)


@contextmanager
def quiet_native_logs() -> Iterator[None]:
    """Keep MediaPipe's native INFO and WARNING lines (LiteRT, TFLite, absl: about 50 a run) off the
    terminal. They are written to file descriptor 2 whatever GLOG_minloglevel or
    TF_CPP_MIN_LOG_LEVEL say, so fd 2 is caught while MediaPipe runs and every other line
    (errors, and whatever another thread wrote meanwhile) is passed on afterwards."""
    with _FD2_LOCK, tempfile.TemporaryFile() as sink:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines = sink.read().decode(errors="replace").splitlines(keepends=True)
            kept = "".join(line for line in lines if not NATIVE_NOISE.match(line))
            if kept:
                os.write(2, kept.encode())


class PoseEstimator:
    """MediaPipe Tasks PoseLandmarker in IMAGE mode; one per model file per process (`pose_estimator`)."""

    def __init__(self, model_path: Path) -> None:
        if not model_path.is_file():
            raise PoseError(
                f"pose model {model_path}: no such file; expected a MediaPipe PoseLandmarker .task"
            )
        self._landmarker = None
        with quiet_native_logs():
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
        if self._landmarker is None:
            raise PoseError("the pose estimator is closed")
        with self._lock, quiet_native_logs():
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
            with quiet_native_logs():
                self._landmarker.close()
            self._landmarker = None


def pose_estimator(model_path: Path | None = None) -> PoseEstimator:
    """The process's PoseEstimator for a .task file (default: the one shipped in the package)."""
    return _pose_estimator(Path(model_path or shipped_pose_model()).resolve())


@lru_cache(maxsize=4)
def _pose_estimator(model_path: Path) -> PoseEstimator:
    return PoseEstimator(model_path)


def arm_extension(
    skeleton: Skeleton, points: np.ndarray, floor: Plane, intrinsics: Intrinsics, side: str
) -> float:
    """Image distance from the wrist to where it would be were the arm hanging straight down (its
    length from the stature), over the hanging arm's image length: about 0 for a hanging arm, about
    sin(elevation) for an arm raised in the image plane, large for one reaching toward the camera."""
    shoulder, _, wrist, _ = ARMS[side]
    length = (UPPER_ARM_RATIO + FOREARM_RATIO) * stature(points, floor)
    hanging = points[shoulder] - length * floor.normal
    top, bottom = intrinsics.project(np.stack([points[shoulder], hanging]))
    span = float(np.linalg.norm(bottom - top))
    if not np.isfinite(span) or span < 1e-6:
        return 0.0
    return float(np.linalg.norm(skeleton.pixels[wrist] - bottom)) / span


def choose_pointing_arm(
    skeleton: Skeleton,
    intrinsics: Intrinsics,
    floor: Plane | None = None,
    settings: PointingSettings = PointingSettings(),
) -> ArmChoice | NoGesture:
    """The extended arm, with confidence sigmoid(margin / scale) over the other arm's extension."""
    visible = [
        side
        for side, idx in ARMS.items()
        if skeleton.visibility[list(idx[:3])].min() >= settings.min_visibility
    ]
    if not visible:
        return NoGesture("no arm visible enough (shoulder, elbow and wrist)", skeleton)
    points, body_floor = body_points(skeleton, intrinsics, floor)
    extension = {side: arm_extension(skeleton, points, body_floor, intrinsics, side) for side in ARMS}
    best = max(visible, key=lambda side: extension[side])
    other = [side for side in visible if side != best]
    margin = extension[best] - extension[other[0]] if other else extension[best]
    confidence = float(1.0 / (1.0 + np.exp(-margin / settings.extension_scale)))
    if extension[best] < settings.min_extension:
        return NoGesture(
            f"no arm extended (extension {extension[best]:.2f} < {settings.min_extension})", skeleton
        )
    if confidence < settings.min_confidence:
        return NoGesture(f"both arms extended alike (confidence {confidence:.2f}): ambiguous", skeleton)
    return ArmChoice(best, confidence, extension)


def pointing_vectors(points: np.ndarray, side: str) -> dict[str, np.ndarray]:
    """The four single vectors of section 4.1, each from its landmark to the wrist (unit, same
    frame); `points` (..., 33, D) gives (..., D) vectors."""
    shoulder, elbow, wrist, eye = ARMS[side]
    origins = {"eye": eye, "nose": NOSE, "shoulder": shoulder, "elbow": elbow}
    return {name: unit(points[..., wrist, :] - points[..., origins[name], :]) for name in REPRESENTATIONS}


def depth_sigma(cone: GestureCone, copies: np.ndarray, side: str) -> float:
    """RMS angle (radians) within the cone's depth plane between its axis and the axes of the
    perturbed skeletons `copies` (samples, 33, 3): the depth one frame leaves open."""
    plane = with_depth_uncertainty(cone, np.zeros(3), 0.0)
    if plane.depth_normal is None:
        return 0.0
    vectors = pointing_vectors(copies, side)
    axes = unit(np.mean([vectors[name] for name in CONE_VECTORS], axis=0))
    _, along = split_angles(plane, cone.apex + axes)
    return float(np.sqrt(np.mean(along**2)))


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
    floor = camera_pose.floor() if camera_pose is not None else None
    arm = choose_pointing_arm(skeleton, intrinsics, floor, settings)
    if isinstance(arm, NoGesture):
        return arm
    lifted = lift_skeleton(skeleton, intrinsics, arm.side, floor, depth, settings.lift)
    points = lifted.points
    vectors = pointing_vectors(points, arm.side)
    wrist = points[ARMS[arm.side][2]]
    cone = gesture_cone(wrist, vectors, cfg)
    copies = perturbed_arms(lifted, skeleton, intrinsics, arm.side, depth, settings.lift)
    cone = with_depth_uncertainty(cone, np.zeros(3), depth_sigma(cone, copies, arm.side))
    hit = lifted.floor.intersect(wrist, cone.axis)[0]
    floor_hit = None if np.isnan(hit).any() else hit
    cone_map = hit_map = None
    if camera_pose is not None:
        cone_map = cone_to_map(cone, camera_pose)
        hit_map = None if floor_hit is None else camera_pose.to_map(floor_hit)
    return Pointing(
        skeleton,
        arm,
        points,
        vectors,
        cone,
        lifted.floor,
        floor_hit,
        lifted.method,
        lifted.stature_m,
        cone_map,
        hit_map,
    )


def cone_to_map(cone: GestureCone, camera_pose: CameraPose) -> GestureCone:
    """A camera-frame cone in the map frame (its apex moved, its axis and depth plane rotated)."""
    normal = None if cone.depth_normal is None else camera_pose.directions_to_map(cone.depth_normal)
    return GestureCone(
        camera_pose.to_map(cone.apex),
        camera_pose.directions_to_map(cone.axis),
        cone.sigma,
        cone.spread,
        cone.sigma_depth,
        normal,
    )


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
    and P_g (`gesture_loglik`) scores that point under the cone."""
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
    if pointing.cone.depth_normal is not None:
        across, along = (np.degrees(a) for a in split_angles(pointing.cone, points))
    else:
        across, along = angles["cone"], np.zeros(len(uv))
    return CandidateScores(
        uv,
        points,
        angles,
        across,
        along,
        image_angles_deg(pointing, uv, intrinsics),
        np.sqrt(np.where(np.isnan(loglik), np.inf, -2.0 * loglik)),
        likelihood,
        probability,
    )


def image_ray(pointing: Pointing, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """The cone's axis as the image shows it: the wrist's pixel and a unit 2D direction."""
    start, ahead = intrinsics.project(np.stack([pointing.wrist, pointing.wrist + 0.1 * pointing.cone.axis]))
    return start, unit(ahead - start)


def image_angles_deg(pointing: Pointing, pixels: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """(N,) degrees in the image between the axis's image ray and the lines wrist -> pixels."""
    start, direction = image_ray(pointing, intrinsics)
    return np.degrees(angle_between(np.atleast_2d(pixels) - start, direction[None, :]))


def _check_rgb(rgb: np.ndarray) -> np.ndarray:
    frame = np.asarray(rgb)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise PoseError(f"expected an RGB uint8 frame (H, W, 3), got {frame.dtype} {frame.shape}")
    return np.ascontiguousarray(frame)
