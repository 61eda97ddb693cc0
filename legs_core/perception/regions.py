"""Region proposals and their descriptions, the first half of Set-of-Marks grounding.

Offline default (`propose_regions`): the frame, shrunk to at most 320 pixels a side, is clustered
by colour (`quantise_colours`: k-means in CIE Lab over the distinct colours) and cut into the
connected components of each colour cluster. Components that touch and whose colours differ by
shading alone (`same_shade`) are joined, so that a shaded object, which k-means cuts into bands
from its lit to its shadowed side, is one region whose box stands on the object's foot. Each
joined group that is neither tiny nor background-sized is a region, coloured by its most chromatic
pixels (the lit side) and ranked by how much it stands out from a ring around it times how fully
it fills its box (objects are compact, wall and floor fragments are not). SAM2 (`Sam2Proposer`)
replaces this when the `sam2` package and weights are given.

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

SEED_PIXELS = 0.0005  # a colour bin seeds a cluster only with this fraction of the pixels (not noise)
WORK_SIDE = 320  # pixels: the long side proposals are computed at
OCR_SIDE = 640  # pixels: the long side OCR's text detector works at
# two colour clusters are shades of one colour (`same_shade`) within these
SHADE_HUE_DEG = 15.0  # CIE Lab hue angle apart, degrees
SHADE_SATURATION_RATIO = 1.4  # the larger C* / (L* + 16) over the smaller
SHADE_MIN_SATURATION = 0.25  # below this a colour counts as grey (the sky's blue-grey is 0.16)


class RegionError(ValueError):
    """A proposer that cannot run (missing package or weights)."""


@dataclass(frozen=True)
class Region:
    """A candidate object: its box in pixels (x0, y0, x1, y1), area in pixels, and its colour
    (the offline proposer's: the mean of its most chromatic pixels; SAM2's: the mask's mean)."""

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
    min_area: float = 0.0003,
    max_area: float = 0.25,
) -> list[Region]:
    """Colour-cluster components joined across shading (module docstring); areas are fractions of
    the frame (min_area 0.0003 keeps a 20x30-pixel cup of a 1280x720 frame)."""
    import cv2

    height, width = rgb.shape[:2]
    scale = min(1.0, WORK_SIDE / max(height, width))
    small = cv2.resize(
        rgb, (max(1, round(width * scale)), max(1, round(height * scale))), interpolation=cv2.INTER_AREA
    )
    small = cv2.GaussianBlur(small, (3, 3), 0)
    lab = cv2.cvtColor(small, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float32)
    labels, centres = quantise_colours(lab, clusters)
    components, cluster_of = _components(labels.reshape(small.shape[:2]), clusters)
    groups = _join_shades(components, cluster_of, centres)
    sizes = np.bincount(groups[groups >= 0])
    kept = np.flatnonzero((sizes >= min_area * labels.size) & (sizes <= max_area * labels.size))
    regions = [_group_region(small, lab, groups == g, scale) for g in kept]
    regions.sort(key=lambda r: -r.score)
    return _suppress(regions)[:max_regions]


def quantise_colours(
    lab: np.ndarray, clusters: int, bin_size: int = 4, iterations: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """(N,) cluster of each of N Lab pixels and the (clusters, 3) centres, by weighted k-means over
    the frame's distinct colours rather than its pixels. Colours are binned (`bin_size` Lab units
    a side); a bin of n pixels weighs 1 + log2(n), and bins with fewer than SEED_PIXELS of the
    pixels (noise, blurred edges) seed nothing. Seeds are chosen farthest-first (each the bin
    farthest from the seeds so far), so a small vivid object, whose colour lies far from the
    floor's and the walls', always gets a cluster; k-means over pixels, seeded at random,
    spends its clusters on the floor and walls and may leave it none (it then melts into a floor
    cluster). Deterministic."""
    binned = (lab // bin_size).astype(np.int64)
    keys = (binned[:, 0] * 256 + binned[:, 1]) * 256 + binned[:, 2]
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    means = np.zeros((len(counts), 3))
    np.add.at(means, inverse, lab)
    means /= counts[:, None]
    weights = 1.0 + np.log2(counts)
    candidates = np.flatnonzero(counts >= min(max(3.0, SEED_PIXELS * len(lab)), counts.max()))
    seeds = [int(np.argmax(counts))]
    nearest = ((means - means[seeds[0]]) ** 2).sum(axis=1)
    for _ in range(min(clusters, len(candidates)) - 1):
        seeds.append(int(candidates[np.argmax(nearest[candidates])]))
        nearest = np.minimum(nearest, ((means - means[seeds[-1]]) ** 2).sum(axis=1))
    centres = means[seeds]
    for _ in range(iterations):
        label = np.argmin(((means[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
        mass = np.bincount(label, weights, len(centres))
        moved = np.stack([np.bincount(label, weights * means[:, d], len(centres)) for d in range(3)], axis=1)
        centres = np.where(mass[:, None] > 0, moved / np.maximum(mass, 1e-9)[:, None], centres)
    label = np.argmin(((means[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
    return label[inverse], centres.astype(np.float32)


def _components(labels: np.ndarray, clusters: int) -> tuple[np.ndarray, np.ndarray]:
    """Connected components of each colour cluster after a 3x3 opening (which drops specks and
    one-pixel seams): an (H, W) component index, -1 where opening removed the pixel, and the
    cluster of each component."""
    import cv2

    kernel = np.ones((3, 3), np.uint8)
    components = np.full(labels.shape, -1, np.int32)
    cluster_of: list[int] = []
    for k in range(clusters):
        mask = cv2.morphologyEx((labels == k).astype(np.uint8), cv2.MORPH_OPEN, kernel)
        count, comp = cv2.connectedComponents(mask, connectivity=8)
        inside = comp > 0
        components[inside] = comp[inside] - 1 + len(cluster_of)
        cluster_of += [k] * (count - 1)
    return components, np.array(cluster_of, dtype=int)


def _join_shades(components: np.ndarray, cluster_of: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(H, W) group index: touching components whose clusters are shades of one colour join one
    group, so the lit and the shadowed side of an object give one region (union-find)."""
    pairs = _touching(components)
    pairs = pairs[same_shade(centres)[cluster_of[pairs[:, 0]], cluster_of[pairs[:, 1]]]]
    parent = np.arange(len(cluster_of))
    for a, b in pairs.tolist():
        parent[_root(parent, a)] = _root(parent, b)
    roots = np.array([_root(parent, i) for i in range(len(parent))], dtype=np.int32)
    return np.where(components >= 0, roots[np.maximum(components, 0)], -1)


def _root(parent: np.ndarray, i: int) -> int:
    """The representative of `i`'s set in the union-find forest `parent` (halving its path)."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = int(parent[i])
    return i


def _touching(components: np.ndarray, reach: int = 3) -> np.ndarray:
    """(M, 2) distinct pairs of components with pixels at most `reach` apart along a row or a
    column (bridging the seams that the opening removed)."""
    found = [np.zeros((0, 2), np.int32)]
    for d in range(1, reach + 1):
        for a, b in ((components[:, :-d], components[:, d:]), (components[:-d], components[d:])):
            keep = (a >= 0) & (b >= 0) & (a != b)
            found.append(np.stack([a[keep], b[keep]], axis=1))
    return np.unique(np.sort(np.concatenate(found), axis=1), axis=0)


def same_shade(lab8: np.ndarray) -> np.ndarray:
    """(K, K) bool: which of K OpenCV 8-bit Lab colours differ by shading alone.

    Less light on a surface scales its linear RGB, which keeps its CIE Lab hue and its
    saturation C* / (L* + 16) (C* and L* + 16 both scale with the cube root of the light), so
    shades agree on both. Colours too grey to have a hue (floors, walls, sky) are never joined."""
    lightness, a, b = lab8[:, 0] / 2.55, lab8[:, 1] - 128.0, lab8[:, 2] - 128.0
    saturation = np.hypot(a, b) / (lightness + 16.0)
    hue = np.arctan2(b, a)
    hue_gap = np.abs(np.angle(np.exp(1j * np.subtract.outer(hue, hue))))
    log_saturation = np.log(np.maximum(saturation, 1e-6))
    chromatic = saturation >= SHADE_MIN_SATURATION
    return (
        np.logical_and.outer(chromatic, chromatic)
        & (hue_gap <= np.radians(SHADE_HUE_DEG))
        & (np.abs(np.subtract.outer(log_saturation, log_saturation)) <= np.log(SHADE_SATURATION_RATIO))
    )


def _group_region(small: np.ndarray, lab: np.ndarray, mask: np.ndarray, scale: float) -> Region:
    """A group as a Region in full-frame pixels, scored by its Lab contrast with a 4-pixel ring
    times how fully it fills its box, coloured by its most chromatic part (`_dominant_rgb`)."""
    import cv2

    lab_image = lab.reshape(*mask.shape, 3)
    ys, xs = np.nonzero(mask)
    x, y, w, h = int(xs.min()), int(ys.min()), int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1
    pad = 4
    y0, y1, x0, x1 = max(y - pad, 0), y + h + pad, max(x - pad, 0), x + w + pad
    crop = mask[y0:y1, x0:x1]
    ring = (
        cv2.dilate(crop.astype(np.uint8), np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)).astype(bool) & ~crop
    )
    inside = lab_image[ys, xs]
    contrast = (
        float(np.linalg.norm(lab_image[y0:y1, x0:x1][ring].mean(axis=0) - inside.mean(axis=0)))
        if ring.any()
        else 0.0
    )
    fill = len(xs) / float(w * h)  # compact objects fill their box; fragments of walls and floors do not
    box = (int(x / scale), int(y / scale), int(np.ceil((x + w) / scale)), int(np.ceil((y + h) / scale)))
    return Region(
        box, float(len(xs) / scale**2), _dominant_rgb(small[ys, xs], inside), float(contrast * fill)
    )


def _dominant_rgb(rgb: np.ndarray, lab8: np.ndarray) -> tuple[float, float, float]:
    """Mean RGB of a region's most chromatic quarter of pixels: the lit side of a shaded object
    shows its colour, its shadow only a darker one, and blurred edges none."""
    chroma = np.hypot(lab8[:, 1] - 128.0, lab8[:, 2] - 128.0)
    mean = rgb[chroma >= np.quantile(chroma, 0.75)].mean(axis=0)
    return float(mean[0]), float(mean[1]), float(mean[2])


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
    if v < 0.55 and (15 <= hue < 40 or ((hue < 15 or hue >= 345) and s < 0.6)):
        return "brown"  # a dark orange, or a greyish dark red; a deep dark red is still red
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
