"""Region proposals and their descriptions, the first half of Set-of-Marks grounding.

Offline default (`propose_regions`): the frame, shrunk to at most 320 pixels a side, is clustered
by colour (k-means in CIE Lab); each connected component of one colour cluster that is neither
tiny nor background-sized is a region, ranked by how much its colour stands out from a ring
around it times how fully it fills its box (objects are compact, wall and floor fragments
are not). SAM2 (`Sam2Proposer`) replaces this when the `sam2` package and weights are given.

`describe_regions` turns each region into the words an instruction uses: a colour name, a size,
its place in the image and among the other regions, and any text OCR reads inside it.
"""

from __future__ import annotations

import colorsys
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

WORK_SIDE = 320  # pixels: the long side proposals are computed at
OCR_SIDE = 640  # pixels: the long side OCR's text detector works at


class RegionError(ValueError):
    """A proposer that cannot run (missing package or weights)."""


@dataclass(frozen=True)
class Region:
    """A candidate object: its box in pixels (x0, y0, x1, y1), area in pixels, mean colour."""

    box: tuple[int, int, int, int]
    area: float
    mean_rgb: tuple[float, float, float]
    score: float = 0.0  # proposal confidence: colour contrast, or SAM2's predicted IoU
    text: str = ""  # OCR text inside it, filled in by `attach_text`

    @property
    def centre(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.box
        return (x0 + x1) / 2, (y0 + y1) / 2

    @property
    def foot(self) -> tuple[float, float]:
        """The middle of the box's bottom edge: where an object on the floor touches it."""
        x0, _, x1, y1 = self.box
        return (x0 + x1) / 2, float(y1)


def propose_regions(
    rgb: np.ndarray,
    max_regions: int = 20,
    clusters: int = 16,
    min_area: float = 0.0005,
    max_area: float = 0.25,
) -> list[Region]:
    """Colour-cluster components (module docstring); areas are fractions of the frame."""
    import cv2

    height, width = rgb.shape[:2]
    scale = min(1.0, WORK_SIDE / max(height, width))
    small = cv2.resize(
        rgb, (max(1, round(width * scale)), max(1, round(height * scale))), interpolation=cv2.INTER_AREA
    )
    small = cv2.GaussianBlur(small, (3, 3), 0)
    lab = cv2.cvtColor(small, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 8, 1.0)
    cv2.setRNGSeed(0)
    _, labels, centres = cv2.kmeans(lab, clusters, None, criteria, 1, cv2.KMEANS_PP_CENTERS)  # type: ignore[call-overload]
    labels = labels.reshape(small.shape[:2])
    n_pixels = labels.size
    kernel = np.ones((3, 3), np.uint8)
    regions = []
    for k in range(clusters):
        mask = cv2.morphologyEx((labels == k).astype(np.uint8), cv2.MORPH_OPEN, kernel)
        count, comp, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        for i in range(1, count):
            x, y, w, h, area = stats[i]
            if not min_area * n_pixels <= area <= max_area * n_pixels:
                continue
            regions.append(_component_region(small, lab, comp == i, (x, y, w, h), area, scale, centres[k]))
    regions.sort(key=lambda r: -r.score)
    return _suppress(regions)[:max_regions]


def _component_region(
    small: np.ndarray,
    lab: np.ndarray,
    mask: np.ndarray,
    xywh: tuple[int, int, int, int],
    area: float,
    scale: float,
    centre: np.ndarray,
) -> Region:
    """A component as a Region in full-frame pixels, scored by Lab contrast with its 4-pixel ring."""
    import cv2

    x, y, w, h = (int(v) for v in xywh)
    pad = 4
    y0, y1, x0, x1 = max(y - pad, 0), y + h + pad, max(x - pad, 0), x + w + pad
    crop = mask[y0:y1, x0:x1].astype(np.uint8)
    ring = cv2.dilate(crop, np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)).astype(bool) & ~crop.astype(bool)
    lab_crop = lab.reshape(*mask.shape, 3)[y0:y1, x0:x1]
    contrast = float(np.linalg.norm(lab_crop[ring].mean(axis=0) - centre)) if ring.any() else 0.0
    fill = area / float(w * h)  # compact objects fill their box; fragments of walls and floors do not
    mean_rgb = small[mask].mean(axis=0)
    box = (int(x / scale), int(y / scale), int(np.ceil((x + w) / scale)), int(np.ceil((y + h) / scale)))
    return Region(
        box,
        float(area / scale**2),
        (float(mean_rgb[0]), float(mean_rgb[1]), float(mean_rgb[2])),
        float(contrast * fill),
    )


def _suppress(regions: Sequence[Region], max_iou: float = 0.6) -> list[Region]:
    """Greedy non-maximum suppression by box IoU, best-scored first."""
    kept: list[Region] = []
    for region in regions:
        if all(box_iou(region.box, k.box) <= max_iou for k in kept):
            kept.append(region)
    return kept


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


class Sam2Proposer:
    """SAM2 automatic masks as regions; needs the `sam2` package, a model config and a checkpoint."""

    def __init__(self, config: str, checkpoint: Path) -> None:
        if not checkpoint.is_file():
            raise RegionError(f"SAM2 checkpoint {checkpoint}: no such file")
        try:
            from sam2.automatic_mask_generator import SAM2AutomaticMaskGenerator
            from sam2.build_sam import build_sam2
        except ImportError:
            raise RegionError(
                "SAM2 is not installed (pip install sam2); the offline proposer needs nothing"
            ) from None
        self._generator = SAM2AutomaticMaskGenerator(build_sam2(config, str(checkpoint), device="cpu"))
        self._lock = threading.Lock()

    def __call__(self, rgb: np.ndarray, max_regions: int = 20) -> list[Region]:
        with self._lock:
            masks = self._generator.generate(rgb)
        regions = []
        for m in sorted(masks, key=lambda m: -m["predicted_iou"])[:max_regions]:
            x, y, w, h = (int(v) for v in m["bbox"])
            colour = rgb[m["segmentation"]].mean(axis=0)
            regions.append(
                Region(
                    (x, y, x + w, y + h),
                    float(m["area"]),
                    (float(colour[0]), float(colour[1]), float(colour[2])),
                    float(m["predicted_iou"]),
                )
            )
        return regions


@lru_cache(maxsize=1)
def _ocr_engine():
    from rapidocr_onnxruntime import RapidOCR

    # The frame is shrunk here, so the detector must not resize it again (limit "min", tiny side);
    # one thread, as onnxruntime's pool spin-waits after each run and starves the embedding model.
    return RapidOCR(
        det_limit_side_len=32,
        det_limit_type="min",
        use_cls=False,
        intra_op_num_threads=1,
        inter_op_num_threads=1,
    )


def read_text(rgb: np.ndarray) -> list[tuple[tuple[int, int, int, int], str]]:
    """Text in the frame by rapidocr (its own ONNX models, offline), read at OCR_SIDE: (box, text) pairs."""
    import cv2

    scale = min(1.0, OCR_SIDE / max(rgb.shape[:2]))
    small = cv2.resize(rgb, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale < 1 else rgb
    result, _ = _ocr_engine()(np.ascontiguousarray(small[:, :, ::-1]))  # rapidocr expects BGR
    lines = []
    for points, text, _score in result or []:
        p = np.asarray(points) / scale
        lines.append(((int(p[:, 0].min()), int(p[:, 1].min()), int(p[:, 0].max()), int(p[:, 1].max())), text))
    return lines


def attach_text(
    regions: Sequence[Region], lines: Sequence[tuple[tuple[int, int, int, int], str]], max_regions: int = 20
) -> list[Region]:
    """Each text line joins the smallest region holding its centre; lines in no region become regions."""
    texts: list[list[str]] = [[] for _ in regions]
    extra = []
    for box, text in lines:
        cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
        holders = [
            i for i, r in enumerate(regions) if r.box[0] <= cx <= r.box[2] and r.box[1] <= cy <= r.box[3]
        ]
        if holders:
            texts[min(holders, key=lambda i: regions[i].area)].append(text)
        else:
            extra.append(
                Region(box, float((box[2] - box[0]) * (box[3] - box[1])), (255.0, 255.0, 255.0), 0.0, text)
            )
    merged = [
        Region(r.box, r.area, r.mean_rgb, r.score, " ".join(t)) for r, t in zip(regions, texts, strict=True)
    ]
    return (merged + extra)[: max(max_regions, len(merged))]


def colour_name(rgb: Sequence[float]) -> str:
    """A basic colour term for a mean RGB colour (HSV bins)."""
    h, s, v = colorsys.rgb_to_hsv(*(c / 255.0 for c in rgb))
    hue = h * 360
    if v < 0.2:
        return "black"
    if s < 0.2:
        return "white" if v > 0.8 else "gray"
    if (hue < 40 or hue >= 345) and v < 0.55:
        return "brown"
    bins = (
        (15, "red"),
        (40, "orange"),
        (70, "yellow"),
        (165, "green"),
        (195, "cyan"),
        (255, "blue"),
        (290, "purple"),
        (345, "pink"),
        (360, "red"),
    )
    return next(name for upper, name in bins if hue < upper)


def describe_regions(regions: Sequence[Region], image_size: tuple[int, int]) -> list[str]:
    """One phrase per region: colour, size, place in the image and among the others, text."""
    width, height = image_size
    xs = [r.centre[0] for r in regions]
    areas = [r.area for r in regions]
    phrases = []
    for i, r in enumerate(regions):
        parts = [f"{colour_name(r.mean_rgb)} object", _size_word(r.area / (width * height))]
        parts.append(f"at the {_place(r.centre, width, height)} of the image")
        if len(regions) > 1:
            parts += [
                w
                for w, cond in (
                    ("the leftmost one", xs[i] == min(xs)),
                    ("the rightmost one", xs[i] == max(xs)),
                    ("the largest one", areas[i] == max(areas)),
                    ("the smallest one", areas[i] == min(areas)),
                )
                if cond
            ]
        if r.text:
            parts.append(f'with the text "{r.text}"')
        phrases.append(", ".join(parts))
    return phrases


def _size_word(fraction: float) -> str:
    return (
        "tiny"
        if fraction < 0.005
        else "small"
        if fraction < 0.02
        else "medium-sized"
        if fraction < 0.08
        else "large"
    )


def _place(centre: tuple[float, float], width: int, height: int) -> str:
    col = ("left", "centre", "right")[min(int(3 * centre[0] / width), 2)]
    row = ("top", "middle", "bottom")[min(int(3 * centre[1] / height), 2)]
    if row == "middle":
        return "centre" if col == "centre" else f"middle {col}"
    return row if col == "centre" else f"{row} {col}"
