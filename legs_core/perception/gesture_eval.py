"""Gesture grounding on YouRefIt-format data: the paper's Table 1 (section 4.1).

Evaluation is in the image plane, as YouRefIt gives 2D boxes: each representation's vector runs
between pixel landmarks, its cone has the wrist as apex; a single vector's cone has the fixed
opening of `GestureConfig.single_vector_opening_deg` (15 degrees), the gesture cone's opening is
its sigma_g of Eq. 6. Metrics, over frames where a person was detected:
- Coverage@25%: the share of frames whose cone covers more than 25% of the target box's area
  (the box sampled on a 24 x 24 grid of points, a point covered when within the opening);
- angular error: degrees between the cone's axis and the ray from the wrist to the box centre.
Each is reported as mean +- the half-width of a 95% normal confidence interval (1.96 SE).

Beside these image-plane rows, the 3D cone of `legs_core.perception.pose` (the arm's depth from its
foreshortening) is scored where a sample's skeleton has world landmarks (MediaPipe's, or shipped):
- "Gesture Cone (3D)" in the image: its axis and its one-sigma boundary projected into the image
  (opening: the largest image angle of that boundary from the axis), with the same two metrics;
- in 3D, for samples that give their target's position in the camera frame: the angle between
  the axis and the wrist-to-target ray, and the share of targets within the cone's sigma (Eq. 6
  split across and within its depth plane).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import GestureConfig
from ..observation.gesture import (
    GestureCone,
    angle_between,
    gesture_cone,
    gesture_loglik,
    single_vector_cone,
    unit,
)
from .camera import Intrinsics
from .dataset import ReferenceSample
from .draw import cone_boundary
from .landmarks import ARMS, HIPS, SHOULDERS
from .pose import (
    DEFAULT_GESTURE,
    Pointing,
    Skeleton,
    image_ray,
    pointing_from_skeleton,
    pointing_vectors,
    pose_estimator,
)

COVERAGE_THRESHOLD = 0.25
GRID = 24
ROW_NAMES = {
    "eye": "Eye-to-Wrist",
    "nose": "Nose-to-Wrist",
    "shoulder": "Shoulder-to-Wrist",
    "elbow": "Elbow-to-Wrist",
    "cone": "Gesture Cone",
    "cone_3d": "Gesture Cone (3D)",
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
class Spatial:
    """The 3D cone scored against targets given in 3D."""

    n: int
    angular_error_deg: Estimate
    inside_sigma: Estimate  # share of targets within one sigma of the cone


@dataclass(frozen=True)
class GestureEvaluation:
    n_samples: int
    n_detected: int
    rows: tuple[GestureRow, ...]
    spatial: Spatial | None = None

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


def projected_cone(pointing: Pointing, intrinsics: Intrinsics) -> GestureCone:
    """The 3D cone as the image shows it: apex at the wrist's pixel, the axis's image direction,
    opening the largest image angle of its one-sigma boundary from that direction."""
    start, direction = image_ray(pointing, intrinsics)
    ends = intrinsics.project(pointing.wrist + 0.2 * cone_boundary(pointing.cone))
    ends = ends[np.isfinite(ends).all(axis=1)]
    opening = float(angle_between(ends - start, direction[None, :]).max()) if len(ends) else 0.0
    return GestureCone(np.append(start, 0.0), np.append(direction, 0.0), opening, 0.0)


def sample_intrinsics(sample: ReferenceSample, skeleton: Skeleton) -> Intrinsics:
    """The sample's intrinsics, else a guess for its image size."""
    if sample.intrinsics is not None:
        return Intrinsics.from_dict(sample.intrinsics, source=str(sample.image))
    width, height = skeleton.image_size
    if not width or not height:
        from .draw import read_rgb

        height, width = read_rgb(sample.image).shape[:2]
    return Intrinsics.guess(int(width), int(height))


def pointing_3d(sample: ReferenceSample, skeleton: Skeleton) -> tuple[Pointing, Intrinsics] | None:
    """The 3D pointing of a skeleton with world landmarks, or None (none given, or no arm extended)."""
    if not np.isfinite(skeleton.world).all():
        return None
    k = sample_intrinsics(sample, skeleton)
    result = pointing_from_skeleton(skeleton, k)
    return (result, k) if isinstance(result, Pointing) else None


def sample_skeleton(sample: ReferenceSample, model_path: Path | None = None) -> Skeleton | None:
    """The sample's shipped landmarks, else MediaPipe's on its image."""
    if sample.skeleton is not None:
        return sample.skeleton
    from .draw import read_rgb

    return pose_estimator(model_path).detect(read_rgb(sample.image))


def evaluate_gesture(
    samples: Sequence[ReferenceSample], cfg: GestureConfig = DEFAULT_GESTURE, model_path: Path | None = None
) -> GestureEvaluation:
    """Table 1's columns per representation, the 3D cone's image-plane and 3D scores, and the
    person-detection rate."""
    coverage: dict[str, list[float]] = {name: [] for name in ROW_NAMES}
    errors: dict[str, list[float]] = {name: [] for name in ROW_NAMES}
    errors_3d: list[float] = []
    inside_3d: list[float] = []
    detected = 0
    for sample in samples:
        skeleton = sample_skeleton(sample, model_path)
        if skeleton is None:
            continue
        detected += 1
        cones = image_plane_cones(skeleton, cfg)
        lifted = pointing_3d(sample, skeleton)
        if lifted is not None:
            pointing, k = lifted
            cones["cone_3d"] = projected_cone(pointing, k)
            if sample.target_cam is not None:
                errors_3d.append(
                    float(np.degrees(angle_between(sample.target_cam - pointing.wrist, pointing.cone.axis)))
                )
                loglik = float(gesture_loglik(pointing.cone, sample.target_cam[None], (1, 1))[0, 0])
                inside_3d.append(float(loglik >= -0.5))
        for name, cone in cones.items():
            coverage[name].append(float(box_coverage(cone, sample.bbox) > COVERAGE_THRESHOLD))
            errors[name].append(angular_error_deg(cone, sample.bbox))
    rows = tuple(
        GestureRow(name, Estimate.of(coverage[name]), Estimate.of(errors[name])) for name in ROW_NAMES
    )
    spatial = Spatial(len(errors_3d), Estimate.of(errors_3d), Estimate.of(inside_3d)) if errors_3d else None
    return GestureEvaluation(len(samples), detected, rows, spatial)


def format_table(evaluation: GestureEvaluation) -> str:
    lines = [f"{'Representation':20s} {'Coverage@25%':>16s} {'Angular error (deg)':>20s}   (image plane)"]
    for row in evaluation.rows:
        c, e = row.coverage, row.angular_error_deg
        lines.append(
            f"{ROW_NAMES[row.representation]:20s} {c.mean:8.3f} +- {c.ci95:5.3f}"
            f" {e.mean:11.1f} +- {e.ci95:4.1f}"
        )
    if evaluation.spatial is not None:
        sp = evaluation.spatial
        lines.append(
            f"Gesture Cone (3D) in 3D, {sp.n} targets: angular error {sp.angular_error_deg.mean:.1f} +- "
            f"{sp.angular_error_deg.ci95:.1f} deg, within sigma {sp.inside_sigma.mean:.3f} +- "
            f"{sp.inside_sigma.ci95:.3f}"
        )
    lines.append(
        f"person detected in {evaluation.n_detected}/{evaluation.n_samples} frames "
        f"({evaluation.detection_rate:.1%})"
    )
    return "\n".join(lines)
