"""Images in and out, and the annotated views: the pointing figure (paper Fig. 3) and Set-of-Marks."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..observation.gesture import unit
from .camera import Intrinsics
from .pose import BODY_EDGES, CandidateScores, NoGesture, Pointing

COLOURS = {  # RGB
    "eye": (230, 60, 60),
    "nose": (200, 80, 220),
    "shoulder": (255, 150, 30),
    "elbow": (240, 220, 40),
    "cone": (40, 200, 90),
    "skeleton": (90, 200, 255),
    "mark": (255, 255, 255),
}
RAY_LENGTH_M = 2.5  # how far a ray that never meets the floor is drawn


class ImageError(ValueError):
    """An image file that cannot be read or written."""


def read_rgb(path: str | Path) -> np.ndarray:
    """An image file as an RGB uint8 array (H, W, 3)."""
    import cv2

    if not Path(path).is_file():
        raise ImageError(f"{path}: no such image file")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ImageError(f"{path}: cannot read an image (missing, or not PNG/JPEG/BMP/TIFF)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def write_rgb(path: str | Path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise ImageError(f"{path}: cannot write the image (folder missing, or unknown extension)")


def encode_png(rgb: np.ndarray) -> bytes:
    import cv2

    ok, data = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ImageError("cannot encode the frame as PNG")
    return data.tobytes()


def draw_pointing(
    rgb: np.ndarray,
    result: Pointing | NoGesture,
    intrinsics: Intrinsics,
    candidates: CandidateScores | None = None,
) -> np.ndarray:
    """Skeleton, the four single vectors and the cone over the frame, candidates with their P."""
    import cv2

    out = rgb.copy()
    skeleton = result.skeleton
    if skeleton is not None:
        _draw_skeleton(out, skeleton.pixels)
    if isinstance(result, NoGesture):
        cv2.putText(
            out, f"no gesture: {result.reason}", (12, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 60, 60), 2
        )
        return out
    _draw_cone(out, result, intrinsics)
    for name, vector in result.vectors.items():
        _draw_ray(out, result, intrinsics, vector, COLOURS[name], 2)
    _draw_ray(out, result, intrinsics, result.cone.axis, COLOURS["cone"], 3)
    if candidates is not None:
        for (u, v), p in zip(candidates.pixels, candidates.probability, strict=True):
            centre = (round(u), round(v))
            cv2.circle(out, centre, 12, (255, 255, 255), 2)
            cv2.putText(
                out,
                f"{p:.2f}",
                (centre[0] + 14, centre[1] + 5),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.55,
                (255, 255, 255),
                2,
            )
    _draw_legend(out, result)
    return out


def draw_marks(
    rgb: np.ndarray,
    boxes: Sequence[tuple[int, int, int, int]],
    highlight: int | None = None,
    captions: Sequence[str] | None = None,
) -> np.ndarray:
    """Set-of-Marks: each box outlined and numbered 1..N at its centre; `highlight` (a number) in
    green; `captions` (e.g. each mark's kappa) written small above the boxes, in their colour."""
    import cv2

    out = rgb.copy()
    for number, (x0, y0, x1, y1) in enumerate(boxes, start=1):
        colour = COLOURS["cone"] if number == highlight else (255, 230, 0)
        cv2.rectangle(out, (x0, y0), (x1, y1), colour, 2)
        label = str(number)
        (w, h), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.6, 2)
        cx, cy = (x0 + x1) // 2, (y0 + y1) // 2
        cv2.rectangle(
            out, (cx - w // 2 - 3, cy - h // 2 - 4), (cx + w // 2 + 3, cy + h // 2 + 4), (0, 0, 0), -1
        )
        cv2.putText(out, label, (cx - w // 2, cy + h // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.6, COLOURS["mark"], 2)
        if captions is not None:
            corner = (x0, max(y0 - 5, 10))  # below the frame's top edge when the box touches it
            cv2.putText(out, captions[number - 1], corner, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 3)
            cv2.putText(out, captions[number - 1], corner, cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1)
    return out


def _draw_skeleton(out: np.ndarray, pixels: np.ndarray) -> None:
    import cv2

    for a, b in BODY_EDGES:
        cv2.line(out, _px(pixels[a]), _px(pixels[b]), COLOURS["skeleton"], 2)
    for p in pixels:
        cv2.circle(out, _px(p), 3, (255, 255, 255), -1)


def _ray_end(result: Pointing, direction: np.ndarray) -> np.ndarray:
    """Where a ray from the wrist meets the floor, or RAY_LENGTH_M along it."""
    hit = result.floor.intersect(result.wrist, direction)[0]
    return result.wrist + RAY_LENGTH_M * unit(direction) if np.isnan(hit).any() else hit


def _draw_ray(
    out: np.ndarray, result: Pointing, k: Intrinsics, direction: np.ndarray, colour, width: int
) -> None:
    import cv2

    start, end = k.project(np.stack([result.wrist, _ray_end(result, direction)]))
    if np.isfinite(end).all():
        cv2.arrowedLine(out, _px(start), _px(end), colour, width, tipLength=0.03)


def _draw_cone(out: np.ndarray, result: Pointing, k: Intrinsics) -> None:
    """The cone's surface from the wrist to the floor, shaded: the hull of its projected boundary."""
    import cv2

    axis = result.cone.axis
    e1 = unit(np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0]))
    e2 = np.cross(axis, e1)
    phi = np.linspace(0, 2 * np.pi, 48, endpoint=False)[:, None]
    sigma = result.cone.sigma
    boundary = np.cos(sigma) * axis + np.sin(sigma) * (np.cos(phi) * e1 + np.sin(phi) * e2)
    ends = np.array([_ray_end(result, d) for d in boundary])
    pixels = k.project(np.vstack([result.wrist[None], ends]))
    pixels = pixels[np.isfinite(pixels).all(axis=1)]
    if len(pixels) < 3:
        return
    hull = cv2.convexHull(np.round(pixels).astype(np.int32))
    layer = out.copy()
    cv2.fillPoly(layer, [hull], COLOURS["cone"])
    cv2.addWeighted(layer, 0.3, out, 0.7, 0, dst=out)


def _draw_legend(out: np.ndarray, result: Pointing) -> None:
    import cv2

    lines = [(f"{name}-wrist", COLOURS[name]) for name in result.vectors]
    lines.append(
        (
            f"cone sigma {np.degrees(result.cone.sigma):.1f} deg, {result.arm.side} arm "
            f"({result.arm.confidence:.2f})",
            COLOURS["cone"],
        )
    )
    cv2.rectangle(out, (4, 6), (470, 14 + 24 * len(lines)), (20, 20, 20), -1)
    for i, (text, colour) in enumerate(lines):
        cv2.putText(out, text, (12, 28 + 24 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 2)


def _px(p: np.ndarray) -> tuple[int, int]:
    return round(float(p[0])), round(float(p[1]))
