"""Build tests/perception/data/gesture_synthetic: a tiny labelled YouRefIt-format gesture set.

Ten frames of a synthetic person (perception_synthetic) pointing at one of four cups on the floor,
landmarks shipped in the annotations with 1.5 px of noise (and their world landmarks, the camera's
intrinsics and the cup in the camera frame, for the 3D cone), target boxes projected from the cups;
two frames with no person (no landmarks: the evaluation runs MediaPipe on them and finds nobody).
Frames are drawn at 640 x 360 as stick figures. Run: .venv/bin/python tests/perception/make_gesture_fixture.py
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
from perception_synthetic import CAMERA, CUPS, INTRINSICS, person_landmarks, skeleton_of

from legs_core.perception.landmarks import BODY_EDGES

OUT = Path(__file__).parent / "data" / "gesture_synthetic"
SCALE = 0.5  # frames at half the synthetic camera's 1280 x 720
CONDITIONS = ("none", "attribute", "spatial", "spatial+attribute")
CUP_SIZE = np.array([0.10, 0.10, 0.12])  # metres: width, depth, height
INTRINSICS_HALF = {
    "fx": INTRINSICS.fx * SCALE,
    "fy": INTRINSICS.fy * SCALE,
    "cx": INTRINSICS.cx * SCALE,
    "cy": INTRINSICS.cy * SCALE,
    "width": 640,
    "height": 360,
}


def cup_box(centre: np.ndarray) -> list[float]:
    """[x, y, w, h] in fixture pixels of a cup standing at `centre` on the floor."""
    corners = (
        np.array([[dx, dy, dz] for dx in (-0.5, 0.5) for dy in (-0.5, 0.5) for dz in (0.0, 1.0)]) * CUP_SIZE
    )
    px = INTRINSICS.project(CAMERA.to_camera(centre + corners)) * SCALE
    x0, y0 = px.min(axis=0)
    x1, y1 = px.max(axis=0)
    return [round(float(x0), 1), round(float(y0), 1), round(float(x1 - x0), 1), round(float(y1 - y0), 1)]


def render(pixels: np.ndarray | None, boxes: list[list[float]]) -> np.ndarray:
    frame = np.full((360, 640, 3), (205, 200, 190), np.uint8)
    frame[170:] = (120, 110, 95)
    for x, y, w, h in boxes:
        cv2.rectangle(frame, (int(x), int(y)), (int(x + w), int(y + h)), (40, 60, 200), -1)
    if pixels is not None:
        for a, b in BODY_EDGES:
            cv2.line(
                frame,
                tuple(np.round(pixels[a]).astype(int)),
                tuple(np.round(pixels[b]).astype(int)),
                (30, 30, 30),
                3,
            )
    return frame


def main() -> None:
    rng = np.random.default_rng(5)
    (OUT / "images").mkdir(parents=True, exist_ok=True)
    boxes = [cup_box(c) for c in CUPS]
    samples = []
    for i in range(10):
        target = int(rng.integers(len(CUPS)))
        feet = np.array([rng.uniform(2.0, 3.0), rng.uniform(3.0, 3.5)])
        arm = "right" if CUPS[target, 0] < feet[0] else "left"  # the arm on the target's side
        skeleton = skeleton_of(person_landmarks(feet, CUPS[target], arm))
        pixels = skeleton.pixels * SCALE + rng.normal(0.0, 1.5, skeleton.pixels.shape)
        name = f"images/point_{i:02d}.png"
        cv2.imwrite(str(OUT / name), render(pixels, boxes)[:, :, ::-1])
        samples.append(
            {
                "image": name,
                "bbox": boxes[target],
                "phrase": "that cup",
                "condition": CONDITIONS[i % 4],
                "landmarks": {
                    "pixels": np.round(pixels, 2).tolist(),
                    "visibility": [1.0] * 33,
                    "world": np.round(skeleton.world, 4).tolist(),
                    "image_size": [640, 360],
                },
                "intrinsics": INTRINSICS_HALF,
                "target_cam": np.round(CAMERA.to_camera(CUPS[target]), 4).tolist(),
            }
        )
    for i in range(2):
        name = f"images/empty_{i:02d}.png"
        cv2.imwrite(str(OUT / name), render(None, boxes)[:, :, ::-1])
        samples.append({"image": name, "bbox": boxes[i], "phrase": "that cup", "condition": "none"})
    (OUT / "annotations.json").write_text(json.dumps({"samples": samples}, indent=1))


if __name__ == "__main__":
    main()
