"""Referring-expression datasets in YouRefIt's format: an image, the target's box, the phrase.

Two layouts are read (`load_samples`):
- YouRefIt_ERU's index: `DIR/*.pth` (a torch-saved list of (image file, _, bbox [x, y, w, h],
  phrase, attribute)) with the images in `DIR/images/`;
- the same fields as JSON: `DIR/annotations.json` = {"samples": [{"image": "images/a.jpg",
  "bbox": [x, y, w, h], "phrase": "...", "condition": "spatial", "landmarks": {...}}]}, where
  `condition` is the language condition of Table 2 (none, spatial, attribute, spatial+attribute)
  and the optional `landmarks` ({"pixels": 33x[u, v], "visibility": 33 numbers, "world": 33x[x, y,
  z] metres}) stand in for pose estimation (the synthetic fixture in tests/perception uses them);
  the optional `intrinsics` ({fx, fy, cx, cy, width, height}) and `target_cam` ([x, y, z] metres,
  camera frame) let the 3D cone be scored in 3D as well as in the image.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .pose import Skeleton


class DatasetError(ValueError):
    """A dataset folder or annotation that does not follow the expected layout."""


@dataclass(frozen=True)
class ReferenceSample:
    image: Path
    bbox: tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels
    phrase: str
    condition: str
    skeleton: Skeleton | None = None  # landmarks shipped with the sample; None: detect them
    intrinsics: dict[str, float] | None = None  # the camera's, when known
    target_cam: np.ndarray | None = None  # (3,) the target in the camera frame, metres, when known


def load_samples(root: str | Path) -> list[ReferenceSample]:
    root = Path(root)
    if (root / "annotations.json").is_file():
        return _load_json(root)
    indexes = sorted(root.glob("*.pth"))
    if indexes:
        return [s for index in indexes for s in _load_pth(root, index)]
    raise DatasetError(f"{root}: no annotations.json and no YouRefIt *.pth index")


def _load_json(root: Path) -> list[ReferenceSample]:
    path = root / "annotations.json"
    try:
        data = json.loads(path.read_text())
        return [_sample(root, entry, f"{path}: samples.{i}") for i, entry in enumerate(data["samples"])]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise DatasetError(
            f"{path}: expected {{'samples': [{{image, bbox, phrase, ...}}]}} ({exc})"
        ) from None


def _load_pth(root: Path, index: Path) -> list[ReferenceSample]:
    try:
        import torch
    except ImportError:
        raise DatasetError(
            f"{index}: reading a YouRefIt .pth index needs torch (pip install torch==2.13.0)"
        ) from None
    try:
        rows = torch.load(index, weights_only=True)
    except Exception as exc:  # torch.load's unpickling errors have no common base class
        raise DatasetError(f"{index}: cannot read the index ({exc})") from None
    samples = []
    for i, row in enumerate(rows):
        image, _, bbox, phrase, attribute = row
        entry = {
            "image": f"images/{image}",
            "bbox": list(bbox),
            "phrase": phrase,
            "condition": attribute if isinstance(attribute, str) else "unknown",
        }
        samples.append(_sample(root, entry, f"{index}: row {i}"))
    return samples


def _sample(root: Path, entry: dict[str, Any], where: str) -> ReferenceSample:
    try:
        x, y, w, h = (float(v) for v in entry["bbox"])
    except (KeyError, TypeError, ValueError):
        raise DatasetError(f"{where}: bbox must be [x, y, w, h] in pixels") from None
    if w <= 0 or h <= 0:
        raise DatasetError(f"{where}: bbox width and height must be positive, got {w}, {h}")
    landmarks = entry.get("landmarks")
    return ReferenceSample(
        root / entry["image"],
        (x, y, x + w, y + h),
        str(entry.get("phrase", "")),
        str(entry.get("condition", "unknown")),
        _skeleton(landmarks, where) if landmarks else None,
        entry.get("intrinsics"),
        None if entry.get("target_cam") is None else np.asarray(entry["target_cam"], dtype=float).reshape(3),
    )


def _skeleton(landmarks: dict[str, Any], where: str) -> Skeleton:
    pixels = np.asarray(landmarks.get("pixels"), dtype=float)
    if pixels.shape != (33, 2):
        raise DatasetError(f"{where}: landmarks.pixels must be 33 [u, v] pairs")
    visibility = np.asarray(landmarks.get("visibility", np.ones(33)), dtype=float)
    world = np.asarray(landmarks.get("world", np.full((33, 3), np.nan)), dtype=float)  # NaN: not given
    if world.shape != (33, 3):
        raise DatasetError(f"{where}: landmarks.world must be 33 [x, y, z] triples in metres")
    return Skeleton(pixels, visibility, world, tuple(landmarks.get("image_size", (0, 0))))
