"""A MediaPipe skeleton in metres in the camera frame, with the pointing arm's depth from its
foreshortening (one RGB frame), or from an aligned metric depth image.

MediaPipe's world landmarks are metric and camera-aligned but their depth is the weakest axis
(docs/architecture.md, perception): an arm reaching toward the camera comes out nearly parallel to
the image plane, which flattens the pointing ray. So the body is placed from the world landmarks
(`anchor_world_landmarks`), and the pointing arm is rebuilt from its pixels:

1. Body scale. The floor is the map's z = 0 when the camera pose is known (the skeleton is scaled
   about the camera centre until its soles stand on it), else the plane through the soles normal to
   the feet-to-shoulders axis. The stature is the eyes' height over that floor / 0.936 (eye height,
   Drillis & Contini 1966, in Winter, *Biomechanics and Motor Control of Human Movement*, 2009,
   Fig. 4.1); the arm's segments follow from it: upper arm 0.160 H and forearm 0.153 H between
   joint centres (de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
   J. Biomech. 29(9), 1996, Table 1, the mean of its female and male rows). The hanging arms of
   ../shared/data/pointing, made vertical with the floor's normal, measure 0.159-0.167 H and
   0.145-0.150 H between MediaPipe's landmarks, so its shoulder, elbow and wrist are joint centres.
2. Foreshortening (Taylor, "Reconstruction of articulated objects from point correspondences in a
   single uncalibrated image", CVIU 80(3), 2000, here under full perspective): the elbow lies on
   its pixel's ray at the upper arm's length from the shoulder, the wrist on its ray at the
   forearm's length from the elbow. Each is a quadratic with two roots, toward and away from the
   camera; the root taken is the one whose segment points more along the body's forward direction
   plus MediaPipe's own (weak) segment direction: people point in front of themselves. A segment
   that looks longer than its length lies in the image plane (the nearest point on the ray).
3. With a depth image, every landmark with a valid reading is back-projected from it instead.

`perturbed_arms` redoes step 2 with the segment lengths and the landmark pixels perturbed (or the
depth readings, given a depth image); the spread of the pointing axis over those copies within
the plane that the camera cannot resolve (through the camera centre, the wrist and the axis) is
the cone's depth opening (`legs_core.perception.pose.depth_sigma`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..observation.gesture import unit
from .camera import Intrinsics, Plane
from .landmarks import ARMS, EYES, HIPS, SHOULDERS, SOLES, Skeleton

SOLE_HEIGHT_M = 0.025  # MediaPipe's heel and foot-tip landmarks sit about 2-3 cm above the floor
EYE_HEIGHT_RATIO = 0.936  # eye height / stature (Drillis & Contini 1966)
UPPER_ARM_RATIO = 0.160  # shoulder-elbow joint centres / stature (de Leva 1996)
FOREARM_RATIO = 0.153  # elbow-wrist joint centres / stature (de Leva 1996)


@dataclass(frozen=True)
class LiftSettings:
    """Noise model of `perturbed_arms` and the depth-image lookup."""

    length_sd: float = 0.07  # segment length, relative: its ratio to stature (5%) and the stature (5%)
    pixel_sd: float = 0.02  # landmark pixel noise, as a fraction of the shoulder-hip distance
    depth_sd: float = 0.02  # relative SD of a depth reading (stereo depth at a few metres)
    samples: int = 48
    depth_window: int = 5  # pixels: median depth over this square around a landmark
    seed: int = 0


@dataclass(frozen=True)
class Lifted:
    """The skeleton in the camera frame (metres), its floor, and how the pointing arm got depth."""

    points: np.ndarray  # (33, 3)
    floor: Plane
    method: str  # "foreshortening", "depth" or "world landmarks" (no arm rebuilt)
    stature_m: float
    forward: np.ndarray  # (3,) unit: the body's facing direction, along the floor


def anchor_world_landmarks(skeleton: Skeleton, intrinsics: Intrinsics) -> np.ndarray:
    """(33, 3) camera-frame skeleton: world landmarks plus the translation t that best projects them
    onto the pixel landmarks. With u' = (u - cx) / fx, the projection u'(Z + t_z) = X + t_x is
    linear in t, so t solves a visibility-weighted least-squares problem. Each landmark then keeps
    its depth but moves onto its pixel's ray, so that the cone's apex projects onto the wrist."""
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


def body_points(
    skeleton: Skeleton, intrinsics: Intrinsics, floor: Plane | None = None
) -> tuple[np.ndarray, Plane]:
    """Step 1: the anchored skeleton and its floor (scaled onto `floor` when it is given)."""
    points = anchor_world_landmarks(skeleton, intrinsics)
    if floor is not None:
        sole = points[list(SOLES)].mean(axis=0)
        scale = (SOLE_HEIGHT_M - floor.offset) / float(floor.normal @ sole)
        if 0.25 < scale < 4.0:  # otherwise the feet are not on this floor (cut off, or a bad pose)
            points = points * scale
        return points, floor
    sole = points[list(SOLES)].mean(axis=0)
    up = unit(points[list(SHOULDERS)].mean(axis=0) - sole)
    return points, Plane.through(sole - SOLE_HEIGHT_M * up, up)


def stature(points: np.ndarray, floor: Plane) -> float:
    """The person's height from their eyes' height over the floor (a standing person)."""
    return float(floor.height(points[list(EYES)]).mean()) / EYE_HEIGHT_RATIO


def body_forward(points: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The direction the body faces, along the floor: (left - right shoulders and hips) x up."""
    across = (points[11] - points[12]) + (points[23] - points[24])
    forward = np.cross(across, up)
    forward -= (forward @ up) * up
    return unit(forward)


def place_on_ray(
    origin: np.ndarray, ray: np.ndarray, length: np.ndarray | float, prefer: np.ndarray
) -> np.ndarray:
    """Points on the unit `ray` through the camera centre at `length` from `origin` (Taylor 2000):
    |t ray - origin| = length, the root whose segment from `origin` points more along `prefer`.
    Broadcasts over leading axes of `origin` and `length`; a segment that cannot reach its length's
    depth (it looks longer than it is) lies in the image plane through `origin`."""
    b = np.sum(origin * ray, axis=-1)
    disc = b**2 - np.sum(origin**2, axis=-1) + np.asarray(length) ** 2
    root = np.sqrt(np.clip(disc, 0.0, None))
    near = (b - root)[..., None] * ray
    far = (b + root)[..., None] * ray
    near_score = np.sum(unit(near - origin) * prefer, axis=-1)
    far_score = np.sum(unit(far - origin) * prefer, axis=-1)
    return np.where((near_score >= far_score)[..., None], near, far)


def rebuild_arm(
    points: np.ndarray,
    skeleton: Skeleton,
    rays: np.ndarray,
    side: str,
    lengths: tuple[np.ndarray | float, np.ndarray | float],
    forward: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2: elbow and wrist of the arm on `side` from the shoulder, the segment lengths and the
    landmarks' pixel rays (rays (..., 33, 3) to allow perturbed copies). Returns (elbow, wrist)."""
    shoulder, elbow, wrist, _ = ARMS[side]
    upper, fore = lengths
    world = skeleton.world
    prefer_upper = forward + unit(world[elbow] - world[shoulder])
    elbow_at = place_on_ray(points[shoulder], rays[..., elbow, :], upper, prefer_upper)
    prefer_fore = forward + unit(world[wrist] - world[elbow])
    wrist_at = place_on_ray(elbow_at, rays[..., wrist, :], fore, prefer_fore)
    return elbow_at, wrist_at


def lift_skeleton(
    skeleton: Skeleton,
    intrinsics: Intrinsics,
    side: str | None,
    floor: Plane | None = None,
    depth: np.ndarray | None = None,
    settings: LiftSettings = LiftSettings(),
) -> Lifted:
    """Steps 1-3 for the arm on `side` (None: only the body, as MediaPipe placed it)."""
    points, floor = body_points(skeleton, intrinsics, floor)
    height = stature(points, floor)
    forward = body_forward(points, floor.normal)
    method = "world landmarks"
    if depth is not None:
        measured = landmark_depths(skeleton, depth, settings.depth_window)
        valid = np.isfinite(measured)
        points[valid] = intrinsics.backproject(skeleton.pixels[valid], measured[valid])
        method = "depth"
        if side is not None and not valid[list(ARMS[side][:3])].all():
            method = "depth+foreshortening"
    if side is not None and method != "depth":
        lengths = (UPPER_ARM_RATIO * height, FOREARM_RATIO * height)
        elbow, wrist = rebuild_arm(points, skeleton, intrinsics.rays(skeleton.pixels), side, lengths, forward)
        points[ARMS[side][1]], points[ARMS[side][2]] = elbow, wrist
        method = "foreshortening" if depth is None else method
    return Lifted(points, floor, method, height, forward)


def perturbed_arms(
    lifted: Lifted,
    skeleton: Skeleton,
    intrinsics: Intrinsics,
    side: str,
    depth: np.ndarray | None,
    settings: LiftSettings,
) -> np.ndarray:
    """(samples, 33, 3) copies of the lifted skeleton with the arm rebuilt under the noise model:
    segment lengths and landmark pixels perturbed (foreshortening), or depth readings (depth)."""
    rng = np.random.default_rng(settings.seed)
    n = settings.samples
    scale = np.linalg.norm(
        skeleton.pixels[list(SHOULDERS)].mean(axis=0) - skeleton.pixels[list(HIPS)].mean(axis=0)
    )
    pixels = skeleton.pixels + rng.normal(0.0, settings.pixel_sd * scale, (n, *skeleton.pixels.shape))
    rays = intrinsics.rays(pixels.reshape(-1, 2)).reshape(n, -1, 3)
    copies = np.repeat(lifted.points[None], n, axis=0)
    shoulder, elbow, wrist, eye = ARMS[side]
    if lifted.method == "depth":
        for index in (shoulder, elbow, wrist, eye):
            z = lifted.points[index, 2] * (1.0 + rng.normal(0.0, settings.depth_sd, n))
            copies[:, index] = rays[:, index] * (z / rays[:, index, 2])[:, None]
        return copies
    upper, fore = (
        ratio * lifted.stature_m * (1.0 + rng.normal(0.0, settings.length_sd, n))
        for ratio in (UPPER_ARM_RATIO, FOREARM_RATIO)
    )
    lengths: tuple[np.ndarray | float, np.ndarray | float] = (upper, fore)
    elbow_at, wrist_at = rebuild_arm(lifted.points, skeleton, rays, side, lengths, lifted.forward)
    copies[:, elbow], copies[:, wrist] = elbow_at, wrist_at
    return copies


def landmark_depths(skeleton: Skeleton, depth: np.ndarray, window: int) -> np.ndarray:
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
