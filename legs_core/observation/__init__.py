"""Observation models: one module per modality, each a log-likelihood map over target cells."""

from .fusion import fuse
from .gesture import GestureCone, cell_points, gesture_cone, gesture_loglik
from .language import kappa_map, language_loglik
from .vision import FanSensor, LookalikeMap, VisionObservation, object_probability

__all__ = [
    "FanSensor",
    "GestureCone",
    "LookalikeMap",
    "VisionObservation",
    "cell_points",
    "fuse",
    "gesture_cone",
    "gesture_loglik",
    "kappa_map",
    "language_loglik",
    "object_probability",
]
