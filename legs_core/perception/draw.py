"""Images in and out, and the annotated views: the pointing figure (paper Fig. 3) and Set-of-Marks."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..observation.gesture import GestureCone, unit
from .camera import Intrinsics
from .landmarks import BODY_EDGES
from .pose import CandidateScores, NoGesture, Pointing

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
    within: float = 2.0,
) -> np.ndarray:
    """Skeleton, the four single vectors and the cone over the frame down to where they meet the
    floor, candidates with their P (the one pointed at, within `within` sigmas, in green)."""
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
        pointed, _ = candidates.pointed(within)
        for i, ((u, v), p) in enumerate(zip(candidates.pixels, candidates.probability, strict=True)):
            centre = (round(u), round(v))
            cv2.circle(
                out, centre, 12, COLOURS["cone"] if i == pointed else (255, 255, 255), 2 + 2 * (i == pointed)
            )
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


def cone_boundary(cone: GestureCone, n: int = 48) -> np.ndarray:
    """(n, 3) unit directions on the cone's one-sigma boundary: sigma_g across its depth plane,
    sigma_depth within it (a circle of sigma_g without a depth plane)."""
    axis = cone.axis
    across = cone.depth_normal
    if across is None:
        across = unit(np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0]))
    within = np.cross(across, axis)
    sigma_within = cone.sigma if cone.sigma_depth is None else cone.sigma_depth
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)[:, None]
    return unit(
        axis + np.tan(sigma_within) * np.cos(phi) * within + np.tan(cone.sigma) * np.sin(phi) * across
    )


def _draw_cone(out: np.ndarray, result: Pointing, k: Intrinsics) -> None:
    """The cone's one-sigma surface from the wrist to the floor, shaded (the hull of its projected
    boundary), and a ring where its axis meets the floor."""
    import cv2

    ends = np.array([_ray_end(result, d) for d in cone_boundary(result.cone)])
    pixels = k.project(np.vstack([result.wrist[None], ends]))
    pixels = pixels[np.isfinite(pixels).all(axis=1)]
    if len(pixels) >= 3:
        hull = cv2.convexHull(np.round(pixels).astype(np.int32))
        layer = out.copy()
        cv2.fillPoly(layer, [hull], COLOURS["cone"])
        cv2.addWeighted(layer, 0.3, out, 0.7, 0, dst=out)
    if result.floor_hit is not None:
        hit = k.project(result.floor_hit[None])[0]
        if np.isfinite(hit).all():
            cv2.circle(out, _px(hit), 9, COLOURS["cone"], 3)


def _draw_legend(out: np.ndarray, result: Pointing) -> None:
    import cv2

    lines = [(f"{name}-wrist", COLOURS[name]) for name in result.vectors]
    lines.append(
        (
            f"cone sigma {np.degrees(result.cone.sigma):.1f} deg ({_depth_sigma_deg(result.cone)} in depth), "
            f"{result.arm.side} arm",
            COLOURS["cone"],
        )
    )
    cv2.rectangle(out, (4, 6), (560, 14 + 24 * len(lines)), (20, 20, 20), -1)
    for i, (text, colour) in enumerate(lines):
        cv2.putText(out, text, (12, 28 + 24 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 2)


def _depth_sigma_deg(cone: GestureCone) -> str:
    return "-" if cone.sigma_depth is None else f"{np.degrees(cone.sigma_depth):.1f}"


def _px(p: np.ndarray) -> tuple[int, int]:
    return round(float(p[0])), round(float(p[1]))
