"""Weighted log-likelihood fusion, paper Eq. 1-2.

log Z(o | s) = w_v log P_v(o_v | s) + w_g log P_g(o_g | s) + w_l log P_l(o_l | s), i.e.
Z(o | s) is proportional to prod_m P_m(o_m | s)^w_m. A modality that did not report this step
contributes nothing, the same as a weight of zero.
"""

from __future__ import annotations

import numpy as np

from ..config import FusionConfig


def fuse(
    cfg: FusionConfig,
    vision: np.ndarray | None = None,
    gesture: np.ndarray | None = None,
    language: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W) fused log-likelihood of Eq. 1 from per-modality log-likelihood maps."""
    terms = [(cfg.w_v, vision), (cfg.w_g, gesture), (cfg.w_l, language)]
    present = [(w, m) for w, m in terms if m is not None]
    if not present:
        raise ValueError("fusion needs at least one modality's log-likelihood")
    fused = np.zeros_like(present[0][1], dtype=float)
    for weight, loglik in present:
        if weight != 0.0:
            fused += weight * loglik
    return fused
