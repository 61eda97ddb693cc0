"""Gesture grounding on YouRefIt-format data: the paper's Table 1 (section 4.1).

Evaluation is in the image plane, as YouRefIt gives 2D boxes: each representation's vector runs
between pixel landmarks, its cone has the wrist as apex; a single vector's cone has the fixed
opening of `GestureConfig.single_vector_opening_deg` (15 degrees), the gesture cone's opening is
its sigma_g of Eq. 6. Metrics, over frames where a person was detected:
- Coverage@25%: the share of frames whose cone covers more than 25% of the target box's area
  (the box sampled on a 24 x 24 grid of points, a point covered when within the opening);
- angular error: degrees between the cone's axis and the ray from the wrist to the box centre.
Each is reported as mean +- the half-width of a 95% normal confidence interval (1.96 SE).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import GestureConfig
from ..observation.gesture import GestureCone, angle_between, gesture_cone, single_vector_cone, unit
from .dataset import ReferenceSample
from .landmarks import ARMS, HIPS, SHOULDERS
from .pose import DEFAULT_GESTURE, Skeleton, pointing_vectors, pose_estimator

COVERAGE_THRESHOLD = 0.25
GRID = 24
ROW_NAMES = {
    "eye": "Eye-to-Wrist",
    "nose": "Nose-to-Wrist",
    "shoulder": "Shoulder-to-Wrist",
    "elbow": "Elbow-to-Wrist",
    "cone": "Gesture Cone",
}


@dataclass(frozen=True)
class Estimate:
    mean: float
    ci95: float  # half-width

    @classmethod
    def of(cls, values: Sequence[float]) -> Estimate:
        v = np.asarray(values, dtype=float)
        if v.size == 0:
            return cls(float("nan"), float("nan"))
        half = 1.96 * v.std(ddof=1) / np.sqrt(v.size) if v.size > 1 else float("nan")
        return cls(float(v.mean()), float(half))


@dataclass(frozen=True)
class GestureRow:
    representation: str
    coverage: Estimate  # Coverage@25%
    angular_error_deg: Estimate


@dataclass(frozen=True)
class GestureEvaluation:
    n_samples: int
    n_detected: int
    rows: tuple[GestureRow, ...]

    @property
    def detection_rate(self) -> float:
        return self.n_detected / self.n_samples if self.n_samples else float("nan")


def image_extension(skeleton: Skeleton, side: str) -> float:
    """How far the wrist stands off the torso's axis in the image, over the arm's image length."""
    shoulder, elbow, wrist, _ = ARMS[side]
    points = skeleton.pixels
    top = points[list(SHOULDERS)].mean(axis=0)
    axis = unit(points[list(HIPS)].mean(axis=0) - top)
    offset = points[wrist] - top
    distance = np.linalg.norm(offset - (offset @ axis) * axis)
    length = np.linalg.norm(points[elbow] - points[shoulder]) + np.linalg.norm(points[wrist] - points[elbow])
    return float(distance / max(float(length), 1e-9))


def image_plane_cones(skeleton: Skeleton, cfg: GestureConfig) -> dict[str, GestureCone]:
    """The four single-vector cones and the gesture cone between pixel landmarks (z = 0)."""
    side = max(ARMS, key=lambda s: image_extension(skeleton, s))  # a pointing frame: the more extended arm
    points = np.column_stack([skeleton.pixels, np.zeros(len(skeleton.pixels))])
    vectors = pointing_vectors(points, side)
    wrist = points[ARMS[side][2]]
    cones = {name: single_vector_cone(wrist, v, cfg) for name, v in vectors.items()}
    return {**cones, "cone": gesture_cone(wrist, vectors, cfg)}


def box_coverage(cone: GestureCone, bbox: Sequence[float]) -> float:
    """Share of the box (grid-sampled) within the cone's opening, in the image plane."""
    x0, y0, x1, y1 = bbox
    gx, gy = np.meshgrid(np.linspace(x0, x1, GRID), np.linspace(y0, y1, GRID))
    points = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    return float(np.mean(angle_between(points - cone.apex, cone.axis[None, :]) <= cone.sigma))


def angular_error_deg(cone: GestureCone, bbox: Sequence[float]) -> float:
    centre = np.array([(bbox[0] + bbox[2]) / 2, (bbox[1] + bbox[3]) / 2, 0.0])
    return float(np.degrees(angle_between(centre - cone.apex, cone.axis)))


def sample_skeleton(sample: ReferenceSample, model_path: Path | None = None) -> Skeleton | None:
    """The sample's shipped landmarks, else MediaPipe's on its image."""
    if sample.skeleton is not None:
        return sample.skeleton
    from .draw import read_rgb

    return pose_estimator(model_path).detect(read_rgb(sample.image))


def evaluate_gesture(
    samples: Sequence[ReferenceSample], cfg: GestureConfig = DEFAULT_GESTURE, model_path: Path | None = None
) -> GestureEvaluation:
    """Table 1's columns per representation, and the person-detection rate."""
    coverage: dict[str, list[float]] = {name: [] for name in ROW_NAMES}
    errors: dict[str, list[float]] = {name: [] for name in ROW_NAMES}
    detected = 0
    for sample in samples:
        skeleton = sample_skeleton(sample, model_path)
        if skeleton is None:
            continue
        detected += 1
        for name, cone in image_plane_cones(skeleton, cfg).items():
            coverage[name].append(float(box_coverage(cone, sample.bbox) > COVERAGE_THRESHOLD))
            errors[name].append(angular_error_deg(cone, sample.bbox))
    rows = tuple(
        GestureRow(name, Estimate.of(coverage[name]), Estimate.of(errors[name])) for name in ROW_NAMES
    )
    return GestureEvaluation(len(samples), detected, rows)


def format_table(evaluation: GestureEvaluation) -> str:
    lines = [f"{'Representation':20s} {'Coverage@25%':>16s} {'Angular error (deg)':>20s}"]
    for row in evaluation.rows:
        c, e = row.coverage, row.angular_error_deg
        lines.append(
            f"{ROW_NAMES[row.representation]:20s} {c.mean:8.3f} +- {c.ci95:5.3f}"
            f" {e.mean:11.1f} +- {e.ci95:4.1f}"
        )
    lines.append(
        f"person detected in {evaluation.n_detected}/{evaluation.n_samples} frames "
        f"({evaluation.detection_rate:.1%})"
    )
    return "\n".join(lines)
