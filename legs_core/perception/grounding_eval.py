"""Set-of-Marks grounding on YouRefIt-format data: the paper's Table 2 (section 4.2).

Per frame, the phrase is grounded among the frame's marks and the best mark is the answer:
- detection accuracy: some mark overlaps the target box (recall of the proposals);
- IoU@25%: the answer's box has IoU >= 0.25 with the target box;
- grounding accuracy: the answer overlaps the target box.
"Overlaps" means the intersection covers at least half of the smaller of the two boxes, so a
mask-tight mark inside a loose annotated box counts (the paper's SAM2 masks were smaller than the
boxes). Metrics are given per language condition (none, spatial, attribute, spatial+attribute)
and over all frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .dataset import ReferenceSample
from .grounding import Grounder, ground
from .regions import box_iou

IOU_THRESHOLD = 0.25
OVERLAP_THRESHOLD = 0.5


@dataclass(frozen=True)
class GroundingRow:
    condition: str
    n: int
    detection_accuracy: float
    iou25: float
    grounding_accuracy: float


def overlaps(a: Sequence[float], b: Sequence[float]) -> bool:
    """Intersection of at least OVERLAP_THRESHOLD of the smaller box."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    smaller = min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))
    return smaller > 0 and ix * iy >= OVERLAP_THRESHOLD * smaller


def evaluate_grounding(
    samples: Sequence[ReferenceSample], grounder: Grounder | None = None, ocr: bool = True
) -> tuple[GroundingRow, ...]:
    """Table 2's metrics per condition, then 'all'."""
    from .draw import read_rgb

    outcomes: list[tuple[str, bool, bool, bool]] = []
    for sample in samples:
        result = ground(read_rgb(sample.image), sample.phrase, grounder, ocr=ocr)
        detected = any(overlaps(r.box, sample.bbox) for r in result.regions)
        best = result.regions[result.best].box if result.best is not None else None
        outcomes.append(
            (
                sample.condition,
                detected,
                best is not None and box_iou(best, sample.bbox) >= IOU_THRESHOLD,
                best is not None and overlaps(best, sample.bbox),
            )
        )
    conditions = sorted({o[0] for o in outcomes})
    rows = [_row(c, [o for o in outcomes if o[0] == c]) for c in conditions]
    return (*rows, _row("all", outcomes))


def _row(condition: str, outcomes: Sequence[tuple[str, bool, bool, bool]]) -> GroundingRow:
    values = np.array([o[1:] for o in outcomes], dtype=float).reshape(-1, 3)
    means = values.mean(axis=0) if len(values) else np.full(3, np.nan)
    return GroundingRow(condition, len(outcomes), float(means[0]), float(means[1]), float(means[2]))


def format_table(rows: Sequence[GroundingRow]) -> str:
    lines = [f"{'Condition':20s} {'n':>5s} {'det. Acc':>9s} {'IoU@25%':>8s} {'Grounding Acc':>14s}"]
    lines += [
        f"{r.condition:20s} {r.n:5d} {r.detection_accuracy:9.3f} {r.iou25:8.3f} {r.grounding_accuracy:14.3f}"
        for r in rows
    ]
    return "\n".join(lines)
