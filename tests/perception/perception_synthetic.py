"""Synthetic people with known pointing geometry, seen by a known camera (for tests and the fixture).

A person stands upright on the floor (map z = 0) facing the camera and points with one arm: the
wrist lies on the line from the eye to the target at arm's reach (eye-rooted pointing), the
elbow between shoulder and wrist; the other arm hangs. Landmarks are projected by the camera to
give a Skeleton as MediaPipe would: pixels, and world landmarks in camera-aligned axes about the
hips' midpoint.
"""

from __future__ import annotations

import numpy as np

from legs_core.perception.camera import CameraPose, Intrinsics
from legs_core.perception.landmarks import Skeleton
from legs_core.perception.lift import EYE_HEIGHT_RATIO, FOREARM_RATIO, UPPER_ARM_RATIO

INTRINSICS = Intrinsics(900.0, 900.0, 640.0, 360.0, 1280, 720)
CAMERA = CameraPose.looking_at(np.array([2.5, -1.0, 2.2]), np.array([2.5, 3.0, 0.6]))
PERSON_FEET = np.array([2.5, 3.2])
STATURE = 1.68 / EYE_HEIGHT_RATIO  # the synthetic person's eyes are 1.68 m above the floor
UPPER_ARM, FOREARM = UPPER_ARM_RATIO * STATURE, FOREARM_RATIO * STATURE
REACH = 0.995  # shoulder-wrist distance of the pointing arm, over the straight arm's length
CUPS = np.array(
    [[1.4, 1.9, 0.0], [2.1, 1.5, 0.0], [2.9, 1.5, 0.0], [3.6, 1.9, 0.0]]
)  # map frame, on the floor


def person_landmarks(feet: np.ndarray, target: np.ndarray | None, arm: str = "right") -> np.ndarray:
    """(33, 3) map-frame landmarks of a person at `feet` (x, y) facing the camera, pointing at `target`."""
    forward = CAMERA.position[:2] - feet
    forward = np.append(forward / np.linalg.norm(forward), 0.0)
    left = np.cross([0.0, 0.0, 1.0], forward)  # the person's own left, facing `forward`
    base = np.append(feet, 0.0)

    def at(side: float, ahead: float, up: float) -> np.ndarray:
        return base + side * left + ahead * forward + up * np.array([0.0, 0.0, 1.0])

    p = np.zeros((33, 3))
    p[0] = at(0.0, 0.10, 1.62)  # nose
    for i, s in ((1, 0.02), (2, 0.035), (3, 0.05)):
        p[i] = at(s, 0.08, 1.68)  # left eye inner, eye, outer
        p[i + 3] = at(-s, 0.08, 1.68)  # right eye inner, eye, outer
    p[7], p[8] = at(0.08, 0.0, 1.66), at(-0.08, 0.0, 1.66)  # ears
    p[9], p[10] = at(0.025, 0.09, 1.57), at(-0.025, 0.09, 1.57)  # mouth
    p[11], p[12] = at(0.2, 0.0, 1.42), at(-0.2, 0.0, 1.42)  # shoulders
    p[23], p[24] = at(0.12, 0.0, 0.95), at(-0.12, 0.0, 0.95)  # hips
    p[25], p[26] = at(0.12, 0.03, 0.5), at(-0.12, 0.03, 0.5)  # knees
    p[27], p[28] = at(0.12, 0.0, 0.08), at(-0.12, 0.0, 0.08)  # ankles
    p[29], p[30] = at(0.12, -0.05, 0.03), at(-0.12, -0.05, 0.03)  # heels
    p[31], p[32] = at(0.12, 0.15, 0.02), at(-0.12, 0.15, 0.02)  # foot tips
    for side, s in (("left", 1.0), ("right", -1.0)):
        shoulder, elbow, wrist, eye = (11, 13, 15, 2) if side == "left" else (12, 14, 16, 5)
        if side == arm and target is not None:
            ray = (target - p[eye]) / np.linalg.norm(target - p[eye])
            # the wrist where the eye-target line passes at arm's reach from the shoulder, the
            # elbow slightly bent outward; segment lengths in de Leva's proportions (lift.py)
            t = _reach(p[eye], ray, p[shoulder], REACH * (UPPER_ARM + FOREARM))
            p[wrist] = p[eye] + t * ray
            p[elbow] = _elbow(p[shoulder], p[wrist], s * left)
        else:
            p[elbow] = at(s * 0.23, 0.02, 1.13)
            p[wrist] = at(s * 0.24, 0.05, 0.86)
        hand = p[wrist] + 0.06 * (p[wrist] - p[elbow]) / np.linalg.norm(p[wrist] - p[elbow])
        for i in (17, 19, 21) if side == "left" else (18, 20, 22):
            p[i] = hand
    return p


def _elbow(shoulder: np.ndarray, wrist: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """The elbow UPPER_ARM from the shoulder and FOREARM from the wrist, bent toward `outward`."""
    span = wrist - shoulder
    d = float(np.linalg.norm(span))
    along = (UPPER_ARM**2 - FOREARM**2 + d**2) / (2 * d)
    bend = outward - (outward @ span) / d**2 * span
    return shoulder + along * span / d + np.sqrt(UPPER_ARM**2 - along**2) * bend / np.linalg.norm(bend)


def _reach(origin: np.ndarray, ray: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """Largest t with |origin + t ray - centre| = radius."""
    oc = origin - centre
    b = ray @ oc
    return float(-b + np.sqrt(b * b - (oc @ oc - radius**2)))


def skeleton_of(points_map: np.ndarray, camera: CameraPose = CAMERA, k: Intrinsics = INTRINSICS) -> Skeleton:
    """What MediaPipe reports for these landmarks: pixels, and camera-aligned hip-centred metres."""
    cam = camera.to_camera(points_map)
    world = cam - cam[[23, 24]].mean(axis=0)
    return Skeleton(k.project(cam), np.ones(33), world, (k.width, k.height))


def cup_pixels(cups: np.ndarray = CUPS) -> np.ndarray:
    return INTRINSICS.project(CAMERA.to_camera(cups))
