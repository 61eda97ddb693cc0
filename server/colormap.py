"""The heatmap colours of the belief and likelihood layers (the console uses the same anchors)."""

from __future__ import annotations

import numpy as np

# dark indigo -> violet -> orange -> pale yellow, perceptually ordered ("magma"-like), 0 -> 1
ANCHORS = np.array(
    [[14, 12, 40], [84, 28, 120], [183, 55, 121], [251, 135, 97], [252, 253, 191]], dtype=float
)
OBSTACLE = np.array([60, 60, 66], dtype=float)


def colourise(values: np.ndarray) -> np.ndarray:
    """RGB uint8 (..., 3) for values in [0, 1], by linear interpolation between the anchors."""
    v = np.clip(np.asarray(values, dtype=float), 0.0, 1.0) * (len(ANCHORS) - 1)
    lo = np.floor(v).astype(int).clip(0, len(ANCHORS) - 2)
    frac = (v - lo)[..., None]
    return np.rint(ANCHORS[lo] * (1 - frac) + ANCHORS[lo + 1] * frac).astype(np.uint8)


def css_gradient() -> str:
    """The anchors as a CSS linear-gradient, for legends."""
    stops = ", ".join(f"rgb({int(r)},{int(g)},{int(b)})" for r, g, b in ANCHORS)
    return f"linear-gradient(to right, {stops})"
