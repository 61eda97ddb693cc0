"""The simulated human who instructs the robot: where they stand, where they point, what they say.

The seven instruction conditions of the paper's Table 4:
- none: no instruction;
- gesture / language / multimodal: pointing at the target, describing it, or both;
- wrong_gesture: pointing at a distractor (no words);
- wrong_language: describing a distractor (no pointing);
- conflicted: pointing at one distractor and describing another (the same one if there is only one).
A distractor is pointed at at random among all other objects; words describe one that looks
different from the target when the scene has one.

Language: an utterance names the category, optionally with the colour and where the object
stands; a synonym may replace the category and speech recognition may garble words (HumanConfig).
kappa per object is the sentence-embedding similarity between the utterance and the object's
description (legs_core.perception.embeddings: MiniLM offline, lexical without torch). The words
also say what the robot's detector looks for (`Instruction.detectable`): the look-alikes of the
object they match best, or every object when nothing was said.

`instruct` draws the distractors, the pointing and the words from three streams spawned from its
generator, so that one seed gives one human across the conditions: the same pointing under gesture
and multimodal, the same words under language and multimodal, the same distractors under the wrong
and conflicted conditions. Comparisons between conditions are then paired (common random numbers)
rather than confounded with luck of the draw.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import LegsConfig
from ..observation import (
    GestureCone,
    cell_points,
    gesture_cone,
    gesture_loglik,
    kappa_map,
    language_loglik,
)
from ..observation.gesture import sample_pointing_vectors
from ..world import SceneObject, World

CONDITIONS = ("none", "gesture", "language", "multimodal", "wrong_gesture", "wrong_language", "conflicted")
SYNONYMS = {
    "cup": ("mug",),
    "bottle": ("flask",),
    "book": ("notebook",),
    "bowl": ("dish",),
    "plant": ("flower pot",),
    "box": ("carton",),
    "can": ("tin",),
    "phone": ("cell phone",),
}
# words speech recognition commonly confuses with them (near-homophones)
CONFUSIONS = {
    "cup": "cap",
    "mug": "muck",
    "red": "read",
    "blue": "blew",
    "bowl": "ball",
    "box": "books",
    "can": "con",
    "book": "brook",
    "green": "grain",
    "white": "wide",
    "table": "cable",
    "floor": "flow",
    "shelf": "self",
    "chair": "share",
    "counter": "counted",
    "plant": "plan",
    "phone": "fun",
}
Similarity = Callable[[str, Sequence[str]], np.ndarray]


@dataclass(frozen=True)
class Instruction:
    """What the human gave: a pointing cone and / or an utterance with its kappa per cell."""

    condition: str
    cone: GestureCone | None = None
    pointed_at: str | None = None
    utterance: str | None = None
    described: str | None = None
    kappa: dict[str, float] | None = None  # per object id

    def detectable(self, world: World) -> list[SceneObject]:
        """What the robot's detector fires on after this instruction (`World.detectable`)."""
        return world.detectable(self.kappa)

    def likelihoods(self, world: World, config: LegsConfig) -> dict[str, np.ndarray]:
        """The instruction's log-likelihood maps by modality: the cone's (Eq. 6), the words' (Eq. 5)."""
        out: dict[str, np.ndarray] = {}
        if self.cone is not None:
            out["gesture"] = gesture_loglik(self.cone, cell_points(world), world.shape)
        if self.kappa is not None:
            by_cell = {world.cell_index(*world.object(oid).cell): k for oid, k in self.kappa.items()}
            out["language"] = language_loglik(
                kappa_map(world.shape, by_cell, config.language), config.language
            )
        return out


def description(obj: SceneObject) -> str:
    """The phrase a grounder scores: colour, category and where it stands."""
    return f"{obj.description} on the {obj.place}"


def instruct(
    world: World, condition: str, rng: np.random.Generator, config: LegsConfig, similarity: Similarity
) -> Instruction:
    """Draw the human's instruction under `condition` for the scene's target."""
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")
    assert world.target is not None
    target = world.object(world.target)
    others = [o for o in world.objects if o.id != target.id]
    if condition != "none" and condition.startswith(("wrong", "conflicted")) and not others:
        raise ValueError(f"condition {condition!r} needs a distractor; scene {world.name!r} has none")
    # words that are wrong describe something that looks different, when there is such a thing: a
    # look-alike's description differs from the target's only in where it stands
    different = [o for o in others if (o.category, o.attributes) != (target.category, target.attributes)]
    choice_rng, point_rng, speech_rng = rng.spawn(3)
    order = [others[i] for i in choice_rng.permutation(len(others))]
    wrong_a = order[0] if order else target
    wrong_b = next((o for o in order if o in different and o is not wrong_a), wrong_a)
    point = {"gesture": target, "multimodal": target, "wrong_gesture": wrong_a, "conflicted": wrong_a}.get(
        condition
    )
    wrong_words = next((o for o in order if o in different), wrong_a)
    say = {
        "language": target,
        "multimodal": target,
        "wrong_language": wrong_words,
        "conflicted": wrong_b,
    }.get(condition)
    cone = None if point is None else pointing_cone(world, point, point_rng, config)
    utterance = None if say is None else utter(say, speech_rng, config)
    kappa = None
    if utterance is not None:
        scores = similarity(utterance, [description(o) for o in world.objects])
        kappa = {o.id: float(k) for o, k in zip(world.objects, scores, strict=True)}
    return Instruction(
        condition,
        cone,
        None if point is None else point.id,
        utterance,
        None if say is None else say.id,
        kappa,
    )


def pointing_cone(
    world: World, obj: SceneObject, rng: np.random.Generator, config: LegsConfig
) -> GestureCone:
    """The cone of a person standing a few cells away and pointing at `obj` (Eq. 6)."""
    h = config.human
    cs = world.cell_size
    target = np.array([(obj.cell[0] + 0.5) * cs, (obj.cell[1] + 0.5) * cs, obj.height])
    stand = _standing_cell(world, obj, rng, h.min_distance, h.max_distance)
    body = np.array([(stand[0] + 0.5) * cs, (stand[1] + 0.5) * cs, h.wrist_height])
    toward = target[:2] - body[:2]
    wrist = body + np.append(0.3 * toward / np.linalg.norm(toward), 0.0)  # an arm's length out
    vectors = sample_pointing_vectors(wrist, target, rng, h.aim_error_deg, h.vector_noise_deg)
    return gesture_cone(wrist, vectors, config.gesture)


def utter(obj: SceneObject, rng: np.random.Generator, config: LegsConfig) -> str:
    """What a person says to mean `obj`, after speech recognition."""
    h = config.human
    noun = obj.category
    if obj.category in SYNONYMS and rng.random() < h.synonym_rate:
        noun = str(rng.choice(SYNONYMS[obj.category]))
    style = rng.random()
    color = " ".join(obj.attributes.values())
    if style < h.p_category_only:
        words = f"the {noun}"
    elif style < h.p_category_only + h.p_with_attribute:
        words = f"the {color} {noun}"
    else:
        words = f"the {color} {noun} on the {obj.place}"
    return " ".join(
        CONFUSIONS.get(w, w) if rng.random() < h.asr_error_rate else w for w in f"find {words}".split()
    )


def _standing_cell(
    world: World, obj: SceneObject, rng: np.random.Generator, lo: int, hi: int
) -> tuple[int, int]:
    occupied = {o.cell for o in world.objects} | {(world.robot.x, world.robot.y)}
    candidates = [
        (x, y)
        for y in range(world.height)
        for x in range(world.width)
        if world.is_free(x, y)
        and (x, y) not in occupied
        and lo <= max(abs(x - obj.cell[0]), abs(y - obj.cell[1])) <= hi
    ]
    if not candidates:  # a tiny room: anywhere free but on an object
        candidates = [
            (x, y)
            for y in range(world.height)
            for x in range(world.width)
            if world.is_free(x, y) and (x, y) not in occupied
        ]
    return candidates[int(rng.integers(len(candidates)))]
