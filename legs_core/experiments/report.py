"""Statistics, tables and the results folder of an experiment.

Each run writes results/<name>-<timestamp>/: report.md (the table laid out like the paper's, mean
and 95% confidence half-width, the paper's numbers beside ours), trials.csv and trials.json (every
trial), config.json, and PNG figures.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

Z95 = 1.96


@dataclass(frozen=True)
class Estimate:
    mean: float
    half_width: float  # of the 95% confidence interval (normal approximation)
    n: int

    def __str__(self) -> str:
        return (
            f"{self.mean:.3f} ± {self.half_width:.3f}"
            if self.mean < 10
            else f"{self.mean:.1f} ± {self.half_width:.1f}"
        )


def estimate(values: Sequence[float]) -> Estimate:
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return Estimate(math.nan, math.nan, 0)
    half = Z95 * x.std(ddof=1) / math.sqrt(x.size) if x.size > 1 else math.nan
    return Estimate(float(x.mean()), float(half), int(x.size))


def paired_difference(
    rows: Sequence[dict[str, Any]], key: str, a: str, b: str, pair_by: Sequence[str], value: str = "success"
) -> Estimate:
    """value(b) - value(a) over the pairs of rows that share `pair_by` and differ in `key` (one
    scene and one simulated human under two conditions, say): a paired comparison, far tighter
    than two independent means when the pairs share their luck."""
    pairs: dict[tuple[Any, ...], dict[str, float]] = {}
    for row in rows:
        if row[key] in (a, b):
            pairs.setdefault(tuple(row[k] for k in pair_by), {})[row[key]] = float(row[value])
    return estimate([p[b] - p[a] for p in pairs.values() if a in p and b in p])


def group_rows(
    rows: Sequence[dict[str, Any]], keys: Sequence[str]
) -> dict[tuple[str, ...], list[dict[str, Any]]]:
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(str(row[k]) for k in keys), []).append(row)
    return groups


def markdown_table(header: Sequence[str], body: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def results_dir(root: Path, name: str) -> Path:
    out = root / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
    suffix = 1
    while out.exists():
        out = root / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}-{suffix}"
        suffix += 1
    out.mkdir(parents=True)
    return out


def write_results(out: Path, report: str, rows: Sequence[dict[str, Any]], config: dict[str, Any]) -> None:
    (out / "report.md").write_text(report)
    (out / "trials.json").write_text(json.dumps(list(rows), indent=1))
    (out / "config.json").write_text(json.dumps(config, indent=2))
    flat = [{k: v for k, v in row.items() if not isinstance(v, list | dict)} for row in rows]
    if flat:
        with (out / "trials.csv").open("w", newline="") as f:
            fields = list(dict.fromkeys(k for row in flat for k in row))  # rows of several kinds
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(flat)


def pyplot() -> Any:
    """matplotlib's pyplot on the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
