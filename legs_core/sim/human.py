"""The simulated human who instructs the robot, calibrated to the paper's Tables 1 and 2.

Every parameter is preregistered in `legs_core/experiments/preregistered.yaml` with its source
(`HumanConfig` holds the same values); docs/architecture.md, "The task", says what the robot knows.

The seven instruction conditions of the paper's Table 4:
- none: no instruction;
- gesture / language / multimodal: pointing at the target, describing it, or both;
- wrong_gesture: pointing at a distractor (no words);
- wrong_language: describing a distractor (no pointing);
- conflicted: pointing at one distractor and describing another (the same one if there is only one).

Pointing (Table 1): the person stands a few cells from the object, wrist at `wrist_height`, and
aims with a Rayleigh-distributed angular error (a 2D deviation of a 3D direction), whose scale
makes the cone axis's mean error Table 1's 14.4 degrees; each skeleton vector adds pose jitter.

Words (Table 2): an utterance is of one of four types, mixed by `utterance_mix`: the category
alone ("the cup"), with its colour ("the red cup"), with a place ("the cup on the table", "the cup
by the window": furniture the object stands on, or a landmark within `near_cells`), or with
both. A place needs a landmark; without one the person says the colour instead. What the
robot's grounder makes of the words is drawn with Table 2's Set-of-Marks accuracy for the type:
- the place part, when right, names the landmark the person meant, else another landmark;
- the attribute part, when right, gives kappa_match to the objects the words fit (all objects of
  the task's category for the category alone: the words cannot tell them apart) and
  kappa_other to the rest; when wrong, kappa_match goes to one object they do not fit.
The robot sees this kappa only for objects it detects (`Instruction.kappa_at`), and the place
only as cells near landmarks of the known map (`Instruction.likelihoods`). Nothing about the
hidden objects reaches it before a LOOK sees them.

`instruct` draws the distractors, the pointing and the words from three streams spawned from its
generator, so one seed gives one human across the conditions (common random numbers).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..config import HumanConfig, LegsConfig
from ..observation import GestureCone, cell_points, gesture_cone, gesture_loglik, language_loglik
from ..observation.gesture import sample_pointing_vectors, unit
from ..world import SceneObject, World

CONDITIONS = ("none", "gesture", "language", "multimodal", "wrong_gesture", "wrong_language", "conflicted")
UTTERANCE_TYPES = ("none", "attribute", "spatial", "both")


@dataclass(frozen=True)
class Place:
    """A place phrase: 'on' a piece of furniture or 'by' a landmark, by the landmark's name."""

    relation: str  # "on" | "by"
    landmark: str

    def words(self) -> str:
        return f"{self.relation} the {self.landmark}"


@dataclass(frozen=True)
class Instruction:
    """What the human gave, and what the robot's grounder makes of the words."""

    condition: str
    cone: GestureCone | None = None
    pointed_at: str | None = None
    utterance: str | None = None
    utterance_type: str | None = None
    described: str | None = None
    place: Place | None = None  # the place the grounder resolved the words to
    kappa: dict[str, float] | None = None  # per object id, revealed when the robot detects it

    def likelihoods(self, known: World, config: LegsConfig) -> dict[str, np.ndarray]:
        """The log-likelihood maps the robot has before it looks, from the known map alone: the
        cone at the floor and furniture tops (Eq. 6) and the place words at the cells they name
        (Eq. 5, kappa_match there and kappa_other elsewhere)."""
        out: dict[str, np.ndarray] = {}
        if self.cone is not None:
            out["gesture"] = gesture_loglik(self.cone, cell_points(known), known.shape)
        if self.place is not None:
            cells = place_cells(known, self.place, config.human.near_cells)
            h, lang = config.human, config.language
            kappa = np.full(known.shape, h.kappa_other)
            for x, y in cells:
                kappa[y, x] = h.kappa_match
            out["language"] = language_loglik(kappa, lang)
        return out

    def kappa_at(self, world: World, cells: Iterable[int]) -> dict[int, float] | None:
        """The grounder's kappa for the objects in detected `cells` of the true `world`; an empty
        cell (a false positive) is left out, so it keeps the background kappa. None without words."""
        if self.kappa is None:
            return None
        out = {}
        for cell in cells:
            obj = world.object_at(*world.cell_xy(cell))
            if obj is not None:
                out[cell] = self.kappa[obj.id]
        return out


def place_cells(world: World, place: Place, near: int) -> list[tuple[int, int]]:
    """The cells a place phrase names: the furniture's own cells for 'on', every free cell within
    `near` cells (Chebyshev) of the landmark for 'by'."""
    cells = world.landmark_cells(place.landmark)
    if place.relation == "on":
        return cells
    return [
        (x, y)
        for y in range(world.height)
        for x in range(world.width)
        if world.is_free(x, y) and any(max(abs(x - cx), abs(y - cy)) <= near for cx, cy in cells)
    ]


def instruct(world: World, condition: str, rng: np.random.Generator, config: LegsConfig) -> Instruction:
    """Draw the human's instruction under `condition` for the scene's target."""
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")
    assert world.target is not None
    target = world.object(world.target)
    others = [o for o in world.objects if o.id != target.id]
    if condition != "none" and condition.startswith(("wrong", "conflicted")) and not others:
        raise ValueError(f"condition {condition!r} needs a distractor; scene {world.name!r} has none")
    choice_rng, point_rng, speech_rng = rng.spawn(3)
    order = [others[i] for i in choice_rng.permutation(len(others))]
    wrong_a = order[0] if order else target
    # wrong words describe another object of the task's category when there is one that differs
    # from the target in colour or place, else any other object
    same_kind = [o for o in order if o.category == target.category and o.attributes != target.attributes]
    wrong_words = (same_kind or [o for o in order if o is not wrong_a] or [wrong_a])[0]
    points = {"gesture": target, "multimodal": target, "wrong_gesture": wrong_a, "conflicted": wrong_a}
    says = {
        "language": target,
        "multimodal": target,
        "wrong_language": wrong_words,
        "conflicted": wrong_words,
    }
    point, say = points.get(condition), says.get(condition)
    cone = None if point is None else pointing_cone(world, point, point_rng, config.human, config)
    pointed = None if point is None else point.id
    if say is None:
        return Instruction(condition, cone, pointed)
    kind, place = utterance_of(world, say, speech_rng, config.human)
    resolved, kappa = ground(world, say, kind, place, target.category, speech_rng, config.human)
    return Instruction(condition, cone, pointed, _words(say, kind, place), kind, say.id, resolved, kappa)


def pointing_cone(
    world: World, obj: SceneObject, rng: np.random.Generator, h: HumanConfig, config: LegsConfig
) -> GestureCone:
    """The cone of a person standing a few cells away and pointing at `obj` (Eq. 6)."""
    cs = world.cell_size
    aim_at = np.array([(obj.cell[0] + 0.5) * cs, (obj.cell[1] + 0.5) * cs, obj.height])
    stand = _standing_cell(world, obj, rng, h.min_distance, h.max_distance)
    body = np.array([(stand[0] + 0.5) * cs, (stand[1] + 0.5) * cs, h.wrist_height])
    toward = aim_at[:2] - body[:2]
    wrist = body + np.append(0.3 * toward / np.linalg.norm(toward), 0.0)  # an arm's length out
    aim = rayleigh_turn(unit(aim_at - wrist), np.radians(h.aim_sigma_deg), rng)
    vectors = sample_pointing_vectors(wrist, wrist + aim, rng, 0.0, h.vector_noise_deg)
    return gesture_cone(wrist, vectors, config.gesture)


def rayleigh_turn(direction: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """`direction` turned by a Rayleigh(sigma) angle toward a uniformly random side: an isotropic
    2D Gaussian error of a 3D direction."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = unit(np.cross(direction, helper))
    e2 = np.cross(direction, e1)
    phi, angle = rng.uniform(0, 2 * np.pi), rng.rayleigh(sigma)
    return unit(np.cos(angle) * direction + np.sin(angle) * (np.cos(phi) * e1 + np.sin(phi) * e2))


def utterance_of(
    world: World, obj: SceneObject, rng: np.random.Generator, h: HumanConfig
) -> tuple[str, Place | None]:
    """The utterance type drawn from the preregistered mix, and the place it names if any; a
    place needs a landmark by the object, without one the colour is said instead."""
    mix = np.array(h.utterance_mix) / sum(h.utterance_mix)
    kind = UTTERANCE_TYPES[int(rng.choice(len(UTTERANCE_TYPES), p=mix))]
    if kind in ("spatial", "both"):
        place = place_of(world, obj, h.near_cells)
        if place is None:
            return "attribute", None
        return kind, place
    return kind, None


def place_of(world: World, obj: SceneObject, near: int) -> Place | None:
    """'on' the furniture under the object, else 'by' the nearest landmark within `near` cells."""
    under = world.landmark_at(*obj.cell)
    if under is not None:
        return Place("on", under.name)
    best, best_d = None, near + 1
    for landmark in world.landmarks:
        d = min(max(abs(obj.cell[0] - x), abs(obj.cell[1] - y)) for x, y in landmark.cells)
        if d < best_d:
            best, best_d = landmark, d
    return None if best is None else Place("by", best.name)


def ground(
    world: World,
    obj: SceneObject,
    kind: str,
    place: Place | None,
    task: str,
    rng: np.random.Generator,
    h: HumanConfig,
) -> tuple[Place | None, dict[str, float]]:
    """What the grounder makes of words meant for `obj`: the place it resolves and kappa per
    object, right with Table 2's accuracy for the utterance type (the module docstring)."""
    right = rng.random() < getattr(h, f"accuracy_{kind}")
    wrong_part = None if right else ("place" if kind == "spatial" else "attribute")
    if not right and kind == "both":
        wrong_part = ("place", "attribute")[int(rng.integers(2))]
    resolved = place
    if place is not None and wrong_part == "place":
        elsewhere = sorted({m.name for m in world.landmarks} - {place.landmark})
        resolved = Place("by", str(rng.choice(elsewhere))) if elsewhere else None
    if kind in ("attribute", "both"):
        fits = [o for o in world.objects if o.category == obj.category and o.attributes == obj.attributes]
    else:  # the category alone, or a place: the attribute part tells the task's objects nothing
        fits = [o for o in world.objects if o.category == task]
    if wrong_part == "attribute":
        misfits = [o for o in world.objects if o not in fits]
        fits = [misfits[int(rng.integers(len(misfits)))]] if misfits else fits
    return resolved, {o.id: h.kappa_match if o in fits else h.kappa_other for o in world.objects}


def _words(obj: SceneObject, kind: str, place: Place | None) -> str:
    color = " ".join(obj.attributes.values())
    noun = f"{color} {obj.category}" if kind in ("attribute", "both") else obj.category
    return f"find the {noun}" + (f" {place.words()}" if place is not None else "")


def _standing_cell(
    world: World, obj: SceneObject, rng: np.random.Generator, lo: int, hi: int
) -> tuple[int, int]:
    occupied = {o.cell for o in world.objects} | {(world.robot.x, world.robot.y)}
    free = [
        (x, y)
        for y in range(world.height)
        for x in range(world.width)
        if world.is_free(x, y) and (x, y) not in occupied
    ]
    near = [c for c in free if lo <= max(abs(c[0] - obj.cell[0]), abs(c[1] - obj.cell[1])) <= hi]
    candidates = near or free  # a tiny room: anywhere free but on an object
    return candidates[int(rng.integers(len(candidates)))]
