"""The fitted weights of the offline grounder's kappa (`kappa` module docstring) and their fit.

`calibration.yaml` (package data) holds three logistic models and where their data came from:
- `kind`: multinomial, region features (kappa.FEATURES, standardised) -> P(kind);
- `noun_phrase`: [log P(kind), log P(colour words), log lookalike] -> q, a mark fits the noun phrase;
- `referent`: [logit q, log P(relations), cosine, text] -> kappa, a mark is what the words mean.
`grounding_data.fit` fits the three in turn with scikit-learn on labelled frames (`fit_kind`,
`fit_binary`), and `legs eval grounding --fit OUT.yaml` writes the file.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .kappa import MarkEvidence, _sigmoid

if TYPE_CHECKING:
    from .embeddings import Embedder
    from .grounding_data import FrameMarks

SHIPPED = "calibration.yaml"
KIND_CLASSES = ("object", "door", "window", "furniture", "background")
SHOW_THRESHOLD = 0.5  # marks with kappa at least this are drawn as matches (`Grounding.shown`)


class CalibrationError(ValueError):
    """A calibration file that is missing or does not hold the expected models."""


@dataclass(frozen=True)
class Calibration:
    kind_mean: np.ndarray  # (F,)
    kind_scale: np.ndarray  # (F,)
    kind_coef: np.ndarray  # (K, F)
    kind_intercept: np.ndarray  # (K,)
    noun_phrase_coef: np.ndarray  # (3,)
    noun_phrase_intercept: float
    referent_coef: np.ndarray  # (4,)
    referent_intercept: float
    provenance: dict[str, Any] = field(default_factory=dict, compare=False)

    def kind_probabilities(self, features: np.ndarray) -> np.ndarray:
        """(N, len(KIND_CLASSES)) P(kind | region) from `kappa.region_features`."""
        z = ((features - self.kind_mean) / self.kind_scale) @ self.kind_coef.T + self.kind_intercept
        z -= z.max(axis=1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)

    def noun_phrase(self, inputs: np.ndarray) -> np.ndarray:
        """(N,) q: P(mark fits the noun phrase) from `OfflineGrounder.noun_phrase_inputs`."""
        return _sigmoid(inputs.reshape(-1, 3) @ self.noun_phrase_coef + self.noun_phrase_intercept)

    def referent(self, evidence: MarkEvidence, q: np.ndarray) -> np.ndarray:
        """(N,) kappa: P(mark is what the words refer to)."""
        return _sigmoid(referent_inputs(evidence, q) @ self.referent_coef + self.referent_intercept)

    def to_dict(self) -> dict[str, Any]:
        def floats(a: np.ndarray | float) -> Any:
            return np.round(np.asarray(a, dtype=float), 6).tolist()

        return {
            "provenance": self.provenance,
            "kind": {
                "classes": list(KIND_CLASSES),
                "mean": floats(self.kind_mean),
                "scale": floats(self.kind_scale),
                "coef": floats(self.kind_coef),
                "intercept": floats(self.kind_intercept),
            },
            "noun_phrase": {
                "coef": floats(self.noun_phrase_coef),
                "intercept": floats(self.noun_phrase_intercept),
            },
            "referent": {"coef": floats(self.referent_coef), "intercept": floats(self.referent_intercept)},
        }

    def save(self, path: str | Path) -> None:
        import yaml

        header = "# Fitted by `legs eval grounding --fit`; see legs_core/perception/calibration.py.\n"
        Path(path).write_text(header + yaml.safe_dump(self.to_dict(), sort_keys=False, width=110))


def referent_inputs(evidence: MarkEvidence, q: np.ndarray) -> np.ndarray:
    """(N, 4) the referent model's inputs."""
    from .kappa import logit

    return np.stack([logit(q), evidence.log_relations, evidence.cosine, evidence.text], axis=1)


@lru_cache(maxsize=4)
def load_calibration(path: str | Path | None = None) -> Calibration:
    """The shipped calibration, or one from `path` (each read once per process)."""
    import yaml

    source = Path(path) if path else Path(str(resources.files("legs_core.perception") / SHIPPED))
    if not source.is_file():
        raise CalibrationError(f"{source}: no such calibration file")
    try:
        data = yaml.safe_load(source.read_text())
        kind = data["kind"]
        if tuple(kind["classes"]) != KIND_CLASSES:
            raise CalibrationError(f"{source}: kind classes {kind['classes']}, expected {list(KIND_CLASSES)}")
        return Calibration(
            np.array(kind["mean"], float),
            np.array(kind["scale"], float),
            np.array(kind["coef"], float),
            np.array(kind["intercept"], float),
            np.array(data["noun_phrase"]["coef"], float),
            float(data["noun_phrase"]["intercept"]),
            np.array(data["referent"]["coef"], float),
            float(data["referent"]["intercept"]),
            dict(data.get("provenance") or {}),
        )
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, CalibrationError):
            raise
        raise CalibrationError(f"{source}: expected kind, noun_phrase and referent models ({exc})") from None


def fit_kind(
    features: np.ndarray, kinds: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Standardisation and a multinomial logistic model (class frequencies kept: its probabilities
    are calibrated ones)."""
    from sklearn.linear_model import LogisticRegression

    mean, scale = features.mean(axis=0), features.std(axis=0) + 1e-6
    model = LogisticRegression(C=1.0, max_iter=2000)
    model.fit((features - mean) / scale, kinds)
    coef = np.zeros((len(KIND_CLASSES), features.shape[1]))
    intercept = np.full(len(KIND_CLASSES), -20.0)  # a class without training rows is never chosen
    coef[model.classes_] = model.coef_ if len(model.classes_) > 2 else np.vstack([-model.coef_, model.coef_])
    intercept[model.classes_] = (
        model.intercept_ if len(model.classes_) > 2 else np.array([-model.intercept_[0], model.intercept_[0]])
    )
    return mean, scale, coef, intercept


def fit_binary(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """A logistic model (weak L2: C = 10) of P(y = 1 | x)."""
    from sklearn.linear_model import LogisticRegression

    model = LogisticRegression(C=10.0, max_iter=2000)
    model.fit(x, y)
    return model.coef_[0].copy(), float(model.intercept_[0])


def fit(marks: Sequence[FrameMarks], embedder: Embedder | None, provenance: dict[str, Any]) -> Calibration:
    """The three models in turn (module docstring) on labelled frames' marks: the kind model on
    every mark's kind, the noun-phrase model on which marks fit each instruction's noun phrase
    (with the kind model's log P(kind)), the referent model on which marks each instruction
    means (with the noun-phrase model's q and its relations)."""
    from .grounding import OfflineGrounder, _FrameCache
    from .kappa import region_features
    from .referring import parse_referring

    rows = [
        (row, kind)
        for m in marks
        for row, kind in zip(region_features(m.rgb, m.regions), m.kind_labels(), strict=True)
        if kind is not None
    ]
    mean, scale, coef, intercept = fit_kind(np.array([r for r, _ in rows]), np.array([k for _, k in rows]))
    stage = Calibration(
        mean,
        scale,
        coef,
        intercept,
        noun_phrase_coef=np.ones(3),
        noun_phrase_intercept=0.0,
        referent_coef=np.array([1.0, 1.0, 0.0, 0.0]),
        referent_intercept=0.0,
    )
    grounder = OfflineGrounder(embedder, stage)
    x, y = [], []
    for m in marks:
        for instruction in m.frame.instructions:
            referring = parse_referring(instruction.text)
            x.append(grounder.noun_phrase_inputs(m.regions, referring, _FrameCache(m.rgb)))
            y.append(m.noun_phrase_labels(instruction))
    np_coef, np_intercept = fit_binary(np.concatenate(x), np.concatenate(y))
    stage = replace(stage, noun_phrase_coef=np_coef, noun_phrase_intercept=np_intercept)
    grounder = OfflineGrounder(embedder, stage)
    x, y = [], []
    for m in marks:
        for instruction in m.frame.instructions:
            evidence, q = grounder.evidence(m.rgb, m.regions, parse_referring(instruction.text))
            x.append(referent_inputs(evidence, q))
            y.append(m.referent_labels(instruction))
    ref_coef, ref_intercept = fit_binary(np.concatenate(x), np.concatenate(y))
    return replace(stage, referent_coef=ref_coef, referent_intercept=ref_intercept, provenance=provenance)
