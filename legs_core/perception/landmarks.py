"""MediaPipe's 33 pose landmarks: names, the indices pointing uses, and the Skeleton that holds them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
)  # in index order
NOSE = 0
EYES = (2, 5)
ARMS = {  # side -> (shoulder, elbow, wrist, eye) MediaPipe landmark indices
    "left": (11, 13, 15, 2),
    "right": (12, 14, 16, 5),
}
HIPS = (23, 24)
SHOULDERS = (11, 12)
SOLES = (29, 30, 31, 32)  # heels and foot tips: on the floor while the person stands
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


@dataclass(frozen=True)
class Skeleton:
    """One person's 33 MediaPipe pose landmarks."""

    pixels: np.ndarray  # (33, 2) image positions in pixels
    visibility: np.ndarray  # (33,) in [0, 1]
    world: np.ndarray  # (33, 3) metres, origin between the hips, camera-aligned axes
    image_size: tuple[int, int]  # (width, height)
