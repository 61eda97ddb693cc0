"""Turning operator input into observations with the engine's models (no formulas live here).

- Language: kappa per scene object from `legs_core.perception.embeddings.similarity`, with the
  MiniLM sentence embeddings when they are installed; otherwise, or when the operator turns the
  embeddings off, its lexical word-overlap backend, reported as the "lexical fallback". And, as
  on the paper's robot, Set-of-Marks grounding of the robot's camera frames
  (`legs_core.perception.grounding`): regions -> numbered marks -> kappa per mark (the chat VLM
  when LEGS_VLM_BASE_URL is set, else the offline grounder: a calibrated probability that the
  mark is what the words mean; its models load once per process) -> the map cell under each
  mark's foot. The scene objects' kappa reaches the belief when a LOOK detects them (`server/steps.py`); cells
  under marks take the best mark's. Eq. 5 is `legs_core.observation.language_loglik`.
- A pointing ray drawn on the map becomes a gesture cone through `gesture_cone` (Eq. 6) with all
  vectors along the drawn direction, so its opening is the configured minimum.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from legs_core.config import LegsConfig
from legs_core.observation import (
    GestureCone,
    cell_points,
    gesture_cone,
    gesture_loglik,
)
from legs_core.perception import embeddings
from legs_core.perception.grounding import Grounder, ground_frame, make_grounder
from legs_core.perception.settings import PerceptionSettings
from legs_core.world import World
from robot_bridge import CameraFrame, LookResult

_LOG = logging.getLogger(__name__)

WRIST_HEIGHT_M = 1.3  # an adult's pointing hand, when the operator draws a ray on the map


@dataclass(frozen=True)
class Mark:
    """A Set-of-Marks region of one camera frame: its number as drawn (1..N), its box in pixels,
    the map cell under its foot (flat index, -1 off the map) and its kappa for the instruction."""

    source: str
    number: int
    box: tuple[int, int, int, int]
    cell: int
    kappa: float

    def to_json(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "mark": self.number,
            "box": list(self.box),
            "cell": self.cell,
            "kappa": round(self.kappa, 4),
        }


@dataclass(frozen=True)
class InstructionGrounding:
    """kappa per object id and which grounder produced it; with the Set-of-Marks marks of the
    camera frames of `look`, their grounder and, when that grounding failed, why."""

    kappa: dict[str, float]
    grounder: str
    marks: tuple[Mark, ...] = ()
    mark_grounder: str | None = None  # None: no camera frame to ground on
    mark_error: str | None = None
    look: LookResult | None = field(default=None, repr=False, compare=False)

    def to_json(self) -> dict[str, Any]:
        """What the API answers and the recording keeps (with the instruction's text)."""
        return {"kappa": self.kappa, "grounder": self.grounder, "marks": self.marks_json()}

    def marks_json(self) -> dict[str, Any] | None:
        """The marks as the API, the recording and the viewers get them; None without a frame."""
        if self.mark_grounder is None:
            return None
        return {
            "grounder": self.mark_grounder,
            "error": self.mark_error,
            "marks": [m.to_json() for m in self.marks],
        }


def embedder(use_embeddings: bool) -> embeddings.Embedder:
    """The sentence-embedding model (loaded once; blocking) or the lexical fallback."""
    return embeddings.default_embedder() if use_embeddings else embeddings.LexicalEmbedder()


def ground_utterance(world: World, utterance: str, use_embeddings: bool) -> InstructionGrounding:
    """kappa of each scene object for `utterance`; blocking (the embedding model may load)."""
    model = embedder(use_embeddings)
    scores = embeddings.similarity(utterance, [o.description for o in world.objects], model)
    name = "lexical fallback (word overlap)" if isinstance(model, embeddings.LexicalEmbedder) else model.name
    return InstructionGrounding({o.id: float(k) for o, k in zip(world.objects, scores, strict=True)}, name)


def ground_instruction(
    world: World,
    utterance: str,
    look: LookResult | None,
    use_embeddings: bool,
    perception: PerceptionSettings,
) -> InstructionGrounding:
    """kappa per scene object and per mark of each of the look's camera frames; blocking.

    A Set-of-Marks failure (the chat VLM unreachable, OpenCV missing) keeps the objects' kappa
    and says what went wrong in `mark_error`: the instruction is never lost to it."""
    described = ground_utterance(world, utterance, use_embeddings)
    if look is None or not look.frames:
        return described
    grounder = make_grounder("auto", perception, embedder(use_embeddings))
    try:
        marks = tuple(
            m for frame in look.frames for m in frame_marks(world, frame, utterance, grounder, perception.ocr)
        )
    except Exception as exc:  # the marks add evidence; without them the instruction still stands
        _LOG.warning("Set-of-Marks grounding failed: %s", exc)
        return replace(described, mark_grounder=grounder.name, mark_error=str(exc), look=look)
    return replace(described, marks=marks, mark_grounder=grounder.name, look=look)


def frame_marks(
    world: World, frame: CameraFrame, utterance: str, grounder: Grounder, ocr: bool
) -> list[Mark]:
    """The numbered marks of one camera frame, each scored against `utterance` and placed on the
    map cell under its foot through the frame's intrinsics and camera pose (floor plane z = 0)."""
    result, cells = ground_frame(
        frame.image,
        utterance,
        grounder,
        frame.intrinsics,
        frame.map_T_camera,
        world.cell_size,
        world.shape,
        ocr,
    )
    return [
        Mark(frame.source, number, region.box, int(cell), float(k))
        for number, (region, cell, k) in enumerate(zip(result.regions, cells, result.kappa, strict=True), 1)
    ]


def drawn_ray_cone(
    world: World,
    origin: tuple[float, float],
    direction: tuple[float, float],
    cfg: LegsConfig,
    wrist_height: float = WRIST_HEIGHT_M,
) -> GestureCone:
    """The cone of a person at `origin` (metres) pointing along `direction` on the map.

    The ray aims at the point `origin + direction` at the height of what stands in that cell
    (an object's top, else the floor), as a person points at a thing rather than at the horizon.
    """
    start = np.array([origin[0], origin[1], wrist_height])
    end_xy = np.array(origin) + np.array(direction)
    cx, cy = int(end_xy[0] // world.cell_size), int(end_xy[1] // world.cell_size)
    height = world.height_map()[cy, cx] if world.in_bounds(cx, cy) else 0.0
    axis = np.array([end_xy[0], end_xy[1], height]) - start
    vectors = {"eye": axis, "shoulder": axis, "elbow": axis}
    return gesture_cone(start, vectors, cfg.gesture)


def gesture_layer(world: World, cone: GestureCone) -> np.ndarray:
    """(H, W) log P_g of Eq. 6 for the cone."""
    return gesture_loglik(cone, cell_points(world), world.shape)
