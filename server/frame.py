"""The frame: what every viewer, the recording and the replay get of one moment of a session.

One typed, versioned model (docs/architecture.md, "The frame"). The session builds a `Frame` from
its episode and the agent's snapshot, encodes it to compact JSON once, commits that text to the
recording and then sends the same text to every websocket viewer; the replay page reads the same
text back from the recording. `docs/frame.schema.json` and the JSDoc typedefs of
`frontend/frame.js` are generated from this model (`python -m server.frame_schema`).

Per-cell maps travel quantised (`server.stream.quantise`): uint8 round(255 * value / max),
base64-encoded, row-major over (H, W), cell (x, y) at index y * W + x.
Validation refuses NaN and infinity: a non-finite number fails where the frame is built, before it
can reach a viewer or poison a recording that JSON cannot hold.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Final, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from legs_core.config import VisionConfig
from legs_core.observation import GestureCone
from legs_core.planning import PlanStats
from legs_core.world import World
from robot_bridge import Detection, LookResult, PrimitiveResult

from .grounding import InstructionGrounding, Mark

SCHEMA_VERSION: Final = 1  # bump on any change a reader of an older frame would misread
MATCHING_KAPPA_FRACTION = 0.5  # a mark "matches" the words at kappa >= this fraction of the best
MAX_MATCHING_MARKS = 5  # and at most this many of them are shown

Status = Literal["running", "paused", "done"]
ActionName = Literal["FORWARD", "BACKWARD", "TURN_LEFT", "TURN_RIGHT", "LOOK", "FIND", "RECENTRE"]
LayerName = Literal["belief", "vision", "gesture", "language"]


class _Model(BaseModel):
    model_config = ConfigDict(
        frozen=True, extra="forbid", allow_inf_nan=False, json_schema_serialization_defaults_required=True
    )


class FrameCone(_Model):
    """A pointing gesture's cone in the map frame (paper Eq. 6)."""

    apex: tuple[float, float, float] = Field(description="The wrist, metres in the map frame (x, y, z up).")
    axis: tuple[float, float, float] = Field(description="Unit pointing direction in the map frame.")
    sigma_deg: float = Field(ge=0, description="sigma_g of Eq. 6, the cone's opening, degrees.")
    sigma_depth_deg: float | None = Field(
        ge=0,
        description="The opening within the plane the camera cannot resolve (a photo's depth), "
        "degrees; null for a cone without depth uncertainty.",
    )
    depth_normal: tuple[float, float, float] | None = Field(
        description="Unit normal of that plane in the map frame; null with sigma_depth_deg."
    )

    @classmethod
    def of(cls, cone: GestureCone) -> FrameCone:
        apex, axis = _rounded(cone.apex), _rounded(cone.axis)
        depth = None if cone.sigma_depth is None else round(float(np.degrees(cone.sigma_depth)), 3)
        normal = None if cone.depth_normal is None else _rounded(cone.depth_normal)
        sigma = round(float(np.degrees(cone.sigma)), 3)
        return cls(apex=apex, axis=axis, sigma_deg=sigma, sigma_depth_deg=depth, depth_normal=normal)


class FrameDetection(_Model):
    """An object the robot's detector reported on the step's LOOK."""

    object_id: str | None = Field(description="The scene object it is, when the robot knows; else null.")
    label: str = Field(description="The detector's label.")
    bbox: tuple[int, int, int, int] = Field(description="x0, y0, x1, y1 in image pixels, exclusive end.")
    score: float = Field(description="The detector's confidence.")
    cell: tuple[int, int] | None = Field(description="The map cell (x, y) of the object; null if unknown.")
    sought: bool = Field(
        description="True when it is of the category the robot was told to find (any before words), "
        "so it counts as a detection of Eq. 4."
    )


class FrameFound(_Model):
    """What the episode's FIND named."""

    cell: int = Field(ge=-1, description="Row-major index of the named cell; -1 when no cell was in view.")
    object_id: str | None = Field(description="The scene object in that cell; null if none.")
    label: str | None = Field(description="That object's description (e.g. 'red cup'); null if none.")
    success: bool | None = Field(
        description="Whether it is the true target: only when the target is revealed and known, else null."
    )


class FrameMark(_Model):
    """A Set-of-Marks region of one of the robot's camera frames, scored against the instruction."""

    source: str = Field(description="The camera the frame came from.")
    mark: int = Field(ge=1, description="The number drawn on the mark, 1..N.")
    box: tuple[int, int, int, int] = Field(description="x0, y0, x1, y1 in image pixels, exclusive end.")
    cell: int = Field(
        ge=-1, description="Row-major index of the map cell under the mark's foot; -1 off the map."
    )
    kappa: float = Field(description="kappa of Eq. 5: how well the region matches the words.")


class FrameMarks(_Model):
    """The instruction's Set-of-Marks grounding of the robot's latest camera frames."""

    grounder: str = Field(description="Which grounder scored the marks.")
    error: str | None = Field(description="Why grounding the marks failed; null when it did not.")
    marks: list[FrameMark] = Field(description="Every mark, in the order drawn.")


class FramePlan(_Model):
    """What the planner's last search did."""

    simulations: int = Field(ge=0, description="Simulations run.")
    depth: int = Field(ge=0, description="Deepest tree depth reached.")
    seconds: float = Field(ge=0, description="Time spent planning.")
    values: dict[str, float] = Field(description="Action name -> its value at the root.")

    @classmethod
    def of(cls, stats: PlanStats) -> FramePlan:
        values = {k: round(v, 2) for k, v in stats.action_values.items()}
        return cls(
            simulations=stats.simulations, depth=stats.depth, seconds=round(stats.seconds, 5), values=values
        )


class FrameOutcome(_Model):
    """What the robot did with the last primitive it was asked to carry out."""

    action: ActionName = Field(description="The primitive; RECENTRE: back to the nearest cell centre.")
    outcome: Literal["done", "blocked", "refused", "interrupted"] = Field(
        description="done; blocked (by the map: nothing sent, or on the way); refused (not attempted: "
        "paused, motors off, not connected); interrupted (ended short of its goal)."
    )
    moved: bool = Field(description="Whether the body moved (a step counts only what the robot did).")
    reason: str = Field(description="Why, in the robot's words; empty when it was done.")

    @classmethod
    def of(cls, action: str, result: PrimitiveResult) -> FrameOutcome:
        outcome = result.outcome.value
        return cls(action=action, outcome=outcome, moved=result.moved, reason=result.reason)  # type: ignore[arg-type]


class Frame(_Model):
    """One published moment of a session: the belief, the robot, the human input and the plan.

    Per-cell maps are quantised: base64 of uint8 round(255 * value / peak), row-major over shape
    (cell x, y at index y * W + x)."""

    type: Literal["frame"] = Field(default="frame", description="The websocket message type.")
    schema_version: Literal[1] = Field(
        default=SCHEMA_VERSION, description="The version of this schema the frame follows."
    )
    t: float = Field(description="When the frame was built: seconds since the Unix epoch, server clock.")
    recording: int = Field(description="The recording (one per episode) the frame belongs to.")
    step: int = Field(ge=0, description="Actions taken in the episode so far.")
    status: Status = Field(description="running: the loop runs; paused; done: the episode ended with FIND.")
    shape: tuple[int, int] = Field(description="The map's (H, W): rows, columns.")
    pose: tuple[int, int, int] = Field(
        description="The robot's grid pose: x, y, heading in quarter turns from +x (0..3)."
    )
    action: ActionName | None = Field(description="The last step's action; null before the first.")
    outcome: FrameOutcome | None = Field(
        description="What the robot did with the last primitive asked of it, when that was a move or "
        "a re-centring; null after a LOOK or FIND."
    )
    belief: str = Field(description="b(s_o) of Eq. 3 per cell, quantised with peak belief_peak.")
    belief_peak: float = Field(ge=0, description="The belief's largest value: decoded value * peak = b.")
    layers: dict[str, str] = Field(
        description="Modality (vision, gesture, language) -> its evidence so far as a likelihood "
        "relative to its best cell, exp(ll - max), quantised with peak 1; only modalities seen."
    )
    layer: LayerName = Field(description="The map the 3D view shows: the belief or one modality's layer.")
    cone: FrameCone | None = Field(description="The pointing gesture in effect; null if none.")
    fan: list[int] = Field(description="Row-major indices of the cells in the camera fan from the pose.")
    detections: list[FrameDetection] = Field(description="The last LOOK's detections.")
    entropy: float = Field(ge=0, description="Entropy of the belief, nats.")
    max_belief: float = Field(ge=0, le=1, description="The belief's largest cell probability.")
    max_cell: int = Field(ge=0, description="Row-major index of the most likely cell.")
    found: FrameFound | None = Field(description="What FIND named; null until the episode's FIND.")
    instruction: str | None = Field(description="The instructions in effect joined by '; '; null if none.")
    instructions: list[str] = Field(description="The instructions in effect, oldest first.")
    grounder: str | None = Field(description="Which model grounded the words on the objects; null if none.")
    marks: FrameMarks | None = Field(
        description="The words' Set-of-Marks grounding; null without a camera frame."
    )
    solver: str = Field(description="The planner in use (pouct, pomcp, heuristic, greedy).")
    plan: FramePlan = Field(description="What the last planning search did.")
    error: str | None = Field(
        description="What went wrong last (a failed move, a paused robot); null if nothing."
    )
    target: str | None = Field(description="The true target's object id: only when revealed, else null.")
    target_belief: float | None = Field(
        ge=0, le=1, description="The belief at the true target's cell: only when revealed, else null."
    )


@dataclass(frozen=True)
class HistoryPoint:
    """One step of the charts: the belief's entropy, its max and, when known, the target's belief."""

    step: int
    entropy: float
    max_belief: float
    target_belief: float | None

    def hidden(self) -> HistoryPoint:
        """The point without the target's belief (for viewers while the target is not revealed)."""
        return replace(self, target_belief=None)


@dataclass(frozen=True, eq=False)
class Published:
    """A frame as published: the model, its JSON text (encoded once, recorded and sent as is), and
    what the 3D view draws besides it (the world, the camera frames, the charts); all immutable."""

    frame: Frame
    text: str
    world: World
    vision: VisionConfig
    history: tuple[HistoryPoint, ...]
    look: LookResult | None
    grounding: InstructionGrounding | None

    @classmethod
    def of(cls, frame: Frame, **rest: Any) -> Published:
        return cls(frame, frame.model_dump_json(), **rest)


def detection(d: Detection, world: World, category: str | None) -> FrameDetection:
    """A robot detection with the map cell of the scene object it is (if the robot knows which);
    sought when that object is of `category` (any, for None)."""
    obj = next((o for o in world.objects if o.id == d.object_id), None)
    return FrameDetection(
        object_id=d.object_id,
        label=d.label,
        bbox=d.bbox,
        score=d.score,
        cell=None if obj is None else obj.cell,
        sought=obj is not None and category in (None, obj.category),
    )


def found(world: World, cell: int) -> FrameFound:
    """FIND's answer at `cell`, with success against the world's target (hidden later unless revealed)."""
    obj = world.object_at(*world.cell_xy(cell)) if cell >= 0 else None
    success = None if world.target_cell is None else cell == world.target_cell
    return FrameFound(
        cell=cell, object_id=obj.id if obj else None, label=obj.description if obj else None, success=success
    )


def marks(grounding: InstructionGrounding | None) -> FrameMarks | None:
    if grounding is None or grounding.mark_grounder is None:
        return None
    return FrameMarks(
        grounder=grounding.mark_grounder,
        error=grounding.mark_error,
        marks=[FrameMark.model_validate(m.to_json()) for m in grounding.marks],
    )


def matching_marks(marks: Sequence[Mark]) -> list[Mark]:
    """The marks worth showing: those that match the words (kappa at least MATCHING_KAPPA_FRACTION
    of the best), the best MAX_MATCHING_MARKS of them, best first."""
    if not marks:
        return []
    best = max(m.kappa for m in marks)
    shown = sorted((m for m in marks if m.kappa >= MATCHING_KAPPA_FRACTION * best), key=lambda m: -m.kappa)
    return shown[:MAX_MATCHING_MARKS]


def scene_json(world: World, reveal: bool) -> dict[str, Any]:
    """The scene for viewers (World.to_dict with each object's description); the target only when revealed."""
    data = world.to_dict()
    if not reveal:
        data.pop("target", None)
    data["descriptions"] = {o.id: o.description for o in world.objects}
    return data


def cone_json(cone: GestureCone) -> dict[str, Any]:
    """The cone as the API answers it (the frame's `cone`)."""
    return FrameCone.of(cone).model_dump()


def _rounded(vector: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (round(float(v), 4) for v in vector)
    return x, y, z


def joined(instructions: Iterable[str]) -> str | None:
    return "; ".join(instructions) or None
