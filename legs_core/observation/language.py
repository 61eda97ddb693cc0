"""Language similarity to likelihood, paper Eq. 5.

P_l(o_l | s) = eps_minus + (eps_plus - eps_minus) * kappa(s_o; u),  0 < eps_minus < eps_plus < 1,
where kappa in [0, 1] says how well the object hypothesised at s_o matches the utterance u.
Cells with no candidate object get the configured background kappa.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..config import LanguageConfig


def kappa_map(shape: tuple[int, int], kappa_by_cell: Mapping[int, float], cfg: LanguageConfig) -> np.ndarray:
    """(H, W) kappa: each candidate's score at its cell index, the background kappa elsewhere."""
    kappa = np.full(shape[0] * shape[1], cfg.background_kappa)
    for cell, value in kappa_by_cell.items():
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"kappa for cell {cell} must lie in [0, 1], got {value}")
        kappa[cell] = value
    return kappa.reshape(shape)


def language_loglik(kappa: np.ndarray, cfg: LanguageConfig) -> np.ndarray:
    """log P_l of Eq. 5 for each cell, given its kappa."""
    if not 0.0 < cfg.eps_minus < cfg.eps_plus < 1.0:
        raise ValueError(f"need 0 < eps_minus < eps_plus < 1, got {cfg.eps_minus}, {cfg.eps_plus}")
    return np.log(cfg.eps_minus + (cfg.eps_plus - cfg.eps_minus) * kappa)
