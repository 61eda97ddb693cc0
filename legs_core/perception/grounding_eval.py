"""Set-of-Marks grounding measured: the paper's Table 2 on YouRefIt-format data (section 4.2),
and kappa on labelled frames (`grounding_data`): top-1, separation, calibration.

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
from pathlib import Path

import numpy as np

from .dataset import ReferenceSample
from .grounding import Grounder, ground
from .grounding_data import FrameMarks, Instruction, mark_is, mark_touches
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


# --- kappa on labelled frames (issue 18): accuracy, separation, calibration ------------------------

KAPPA_REFERENT = 0.8  # an unambiguous instruction's referent should reach this
KAPPA_OTHER = 0.3  # and every other mark stay below this
AMBIGUITY_SPREAD = 0.1  # the kappas of the marks an ambiguous instruction fits stay this close


@dataclass(frozen=True)
class KappaOutcome:
    """One instruction grounded on one labelled frame."""

    frame: str
    split: str
    source: str
    text: str
    ambiguous: bool
    top1: bool  # the best mark is a referent
    referent_kappa: float  # the lowest, over the referents, of the best kappa of a mark that is it
    other_kappa: float  # the highest kappa of a mark that is no part of any referent
    spread: float  # max - min over the referents of their best mark's kappa (0 for one referent)
    kappa: np.ndarray
    labels: np.ndarray  # which marks are a referent

    @property
    def gap(self) -> float:
        return self.referent_kappa - self.other_kappa

    @property
    def separated(self) -> bool:
        return self.referent_kappa >= KAPPA_REFERENT and self.other_kappa <= KAPPA_OTHER


def evaluate_kappa(marks: Sequence[FrameMarks], grounder: Grounder) -> list[KappaOutcome]:
    """Every instruction of every frame, scored on the frame's marks."""
    outcomes = []
    for m in marks:
        for instruction in m.frame.instructions:
            kappa = np.asarray(grounder.score(m.rgb, m.regions, instruction.text), dtype=float)
            outcomes.append(_outcome(m, instruction, kappa))
    return outcomes


def _outcome(m: FrameMarks, instruction: Instruction, kappa: np.ndarray) -> KappaOutcome:
    items = [m.frame.items[r] for r in instruction.referents]
    per_referent = [
        max((k for r, k in zip(m.regions, kappa, strict=True) if mark_is(r.box, item)), default=0.0)
        for item in items
    ]
    others = [
        k for r, k in zip(m.regions, kappa, strict=True) if not any(mark_touches(r.box, i) for i in items)
    ]
    labels = m.referent_labels(instruction)
    best = int(np.argmax(kappa)) if len(kappa) else None
    return KappaOutcome(
        m.frame.name,
        m.frame.split,
        m.frame.source,
        instruction.text,
        instruction.ambiguous,
        best is not None and bool(labels[best]),
        float(min(per_referent)),
        float(max(others, default=0.0)),
        float(max(per_referent) - min(per_referent)),
        kappa,
        labels,
    )


@dataclass(frozen=True)
class KappaRow:
    """Summary of outcomes of one group (source, split, ambiguous or not)."""

    group: str
    n: int
    top1: float
    separated: float  # referent >= 0.8 and every other mark <= 0.3
    mean_referent: float
    mean_other: float
    mean_gap: float
    within_spread: float  # ambiguous: the fitting marks' kappas within AMBIGUITY_SPREAD
    ece: float  # expected calibration error over all marks


def summarise_kappa(outcomes: Sequence[KappaOutcome]) -> list[KappaRow]:
    """Rows per source and split, unambiguous and ambiguous apart, then all held-out outcomes."""
    groups: dict[str, list[KappaOutcome]] = {}
    for o in outcomes:
        kind = "ambiguous" if o.ambiguous else "unambiguous"
        groups.setdefault(f"{o.source}/{o.split}/{kind}", []).append(o)
        groups.setdefault(f"{o.source}/all/{kind}", []).append(o)
    return [_kappa_row(name, group) for name, group in sorted(groups.items())]


def _kappa_row(name: str, group: Sequence[KappaOutcome]) -> KappaRow:
    kappa = np.concatenate([o.kappa for o in group])
    labels = np.concatenate([o.labels for o in group])
    return KappaRow(
        name,
        len(group),
        float(np.mean([o.top1 for o in group])),
        float(np.mean([o.separated for o in group])),
        float(np.mean([o.referent_kappa for o in group])),
        float(np.mean([o.other_kappa for o in group])),
        float(np.mean([o.gap for o in group])),
        float(np.mean([o.spread <= AMBIGUITY_SPREAD for o in group])),
        reliability(kappa, labels)[1],
    )


def reliability(kappa: np.ndarray, labels: np.ndarray, bins: int = 10) -> tuple[np.ndarray, float]:
    """(bins, 3) rows of [mean kappa, fraction that are referents, count] per kappa bin, and the
    expected calibration error (count-weighted |mean kappa - fraction|)."""
    edges = np.linspace(0, 1, bins + 1)
    which = np.clip(np.digitize(kappa, edges) - 1, 0, bins - 1)
    table = np.zeros((bins, 3))
    for b in range(bins):
        inside = which == b
        if inside.any():
            table[b] = [kappa[inside].mean(), labels[inside].mean(), inside.sum()]
    ece = float((np.abs(table[:, 0] - table[:, 1]) * table[:, 2]).sum() / max(len(kappa), 1))
    return table, ece


def plot_reliability(outcomes: Sequence[KappaOutcome], path: str | Path, title: str) -> None:
    """A reliability diagram (fraction of referents against kappa, per bin) with the bin counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(5, 6), height_ratios=(3, 1), sharex=True)
    for label, group in _by_source(outcomes).items():
        table, ece = reliability(
            np.concatenate([o.kappa for o in group]), np.concatenate([o.labels for o in group])
        )
        used = table[:, 2] > 0
        top.plot(table[used, 0], table[used, 1], "o-", label=f"{label} (ECE {ece:.3f})")
        bottom.bar(np.linspace(0.05, 0.95, len(table)), table[:, 2], width=0.09, alpha=0.5, label=label)
    top.plot([0, 1], [0, 1], "k--", lw=1, label="calibrated")
    top.set_ylabel("fraction of marks that are the referent")
    top.set_title(title)
    top.legend(fontsize=8)
    bottom.set_yscale("log")
    bottom.set_xlabel("kappa")
    bottom.set_ylabel("marks")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _by_source(outcomes: Sequence[KappaOutcome]) -> dict[str, list[KappaOutcome]]:
    groups: dict[str, list[KappaOutcome]] = {}
    for o in outcomes:
        groups.setdefault(f"{o.source} {o.split}", []).append(o)
    return groups


def format_kappa_table(rows: Sequence[KappaRow]) -> str:
    header = (
        f"{'group':34s} {'n':>4s} {'top-1':>6s} {'sep.':>6s} {'kappa ref':>9s} {'max other':>9s} "
        f"{'gap':>6s} {'spread<=.1':>10s} {'ECE':>6s}"
    )
    lines = [header]
    for r in rows:
        lines.append(
            f"{r.group:34s} {r.n:4d} {r.top1:6.3f} {r.separated:6.3f} {r.mean_referent:9.3f} "
            f"{r.mean_other:9.3f} {r.mean_gap:6.3f} {r.within_spread:10.3f} {r.ece:6.3f}"
        )
    return "\n".join(lines)
