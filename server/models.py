"""Pydantic models of the HTTP API (the edge: engine values stay dataclasses inside)."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, field_validator

# What may name a scene, an object, a category or an attribute: letters, digits and a little
# punctuation, never markup (these strings are shown on every viewer's page).
LABEL_PATTERN = r"^[\w][\w .'()-]*$"
Label = Annotated[str, StringConstraints(min_length=1, max_length=64, pattern=LABEL_PATTERN)]
MAX_ID = 2**63 - 1  # SQLite's INTEGER range
Metres = Annotated[float, Field(ge=-1000.0, le=1000.0, allow_inf_nan=False, strict=True)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ErrorOut(BaseModel):
    """Every error answer: what was wrong, naming the field; validation errors list all of them."""

    detail: str
    errors: list[dict[str, Any]] | None = None


class Login(_Strict):
    token: str = Field(min_length=1, max_length=256, description="the operator token printed by `legs serve`")


class AuthState(BaseModel):
    operator: bool
    csrf: str | None = Field(
        default=None, description="send as X-CSRF-Token with every mutation that relies on the login cookie"
    )
    token_refused: bool = Field(
        default=False,
        description="a login cookie came with a token this server no longer accepts (log in again)",
    )


class Instruction(_Strict):
    text: str = Field(min_length=1, max_length=500, description="what the person said, e.g. 'the red cup'")
    mode: Literal["replace", "add"] = Field(
        "replace",
        description="replace: this instruction replaces the previous one; add: both count (e.g. "
        "'the red cup' then 'near the window')",
    )

    @field_validator("text")
    @classmethod
    def _words(cls, value: str) -> str:
        text = " ".join(value.split())
        if not text:
            raise ValueError("must have words, not only spaces")
        return text


class MarkOut(BaseModel):
    source: str = Field(description="the camera whose frame the mark is on")
    mark: int = Field(description="the mark's number as drawn on the frame, 1..N")
    box: tuple[int, int, int, int] = Field(description="x0, y0, x1, y1 in pixels")
    cell: int = Field(description="the map cell under the mark's foot (row-major index), -1 off the map")
    kappa: float = Field(description="how well the mark matches the text, in [0, 1]")


class MarksOut(BaseModel):
    grounder: str = Field(description="offline (region descriptions) or chat (a vision-language model)")
    error: str | None = Field(description="why there are no marks, when their grounding failed")
    marks: list[MarkOut]


class GroundingOut(BaseModel):
    text: str
    kappa: dict[str, float] = Field(description="similarity in [0, 1] of each scene object to the text")
    grounder: str = Field(description="which grounder scored it: the embedding model or the lexical fallback")
    marks: MarksOut | None = Field(
        description="Set-of-Marks grounding of the robot's latest camera frames (null without a frame)"
    )


class SpeechOut(GroundingOut):
    transcript: str


class Ray(_Strict):
    """A pointing ray drawn on the map: where the person stands and where they point, in metres."""

    origin: tuple[Metres, Metres] = Field(description="the person's position on the map (x, y), metres")
    direction: tuple[Metres, Metres] = Field(
        description="from origin to the pointed-at spot (dx, dy), metres; the ray aims at what stands there"
    )
    wrist_height: float = Field(
        1.3, gt=0.0, le=3.0, strict=True, description="height of the pointing hand, metres"
    )

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, value: tuple[float, float]) -> tuple[float, float]:
        if math.hypot(*value) < 1e-6:
            raise ValueError("must not be zero: drag from the person towards what they point at")
        return value


class ConeOut(BaseModel):
    apex: list[float]
    axis: list[float]
    sigma_deg: float


class Control(_Strict):
    action: Literal["start", "pause", "step", "reset"]


class Weights(_Strict):
    w_v: float | None = Field(None, ge=0.0, le=10.0, strict=True)
    w_g: float | None = Field(None, ge=0.0, le=10.0, strict=True)
    w_l: float | None = Field(None, ge=0.0, le=10.0, strict=True)


class Budget(_Strict):
    num_sims: int | None = Field(None, ge=1, le=1_000_000, strict=True)
    time_budget_s: float | None = Field(None, ge=0.0, le=30.0, strict=True)
    max_depth: int | None = Field(None, ge=1, le=200, strict=True)
    exploration: float | None = Field(None, ge=0.0, le=1e6, strict=True, description="UCB1's c")


class SettingsPatch(_Strict):
    """Live changes; fields left out stay as they are."""

    solver: Literal["greedy", "heuristic", "pomcp", "pouct"] | None = None
    belief: Literal["histogram", "particles"] | None = None
    weights: Weights | None = None
    planner: Budget | None = None
    step_interval_s: float | None = Field(None, ge=0.0, le=10.0, strict=True)
    continuous: bool | None = Field(None, strict=True)
    pause_after_find_s: float | None = Field(None, ge=0.0, le=60.0, strict=True)
    reveal_target: bool | None = Field(None, strict=True)
    layer: Literal["belief", "vision", "gesture", "language"] | None = None
    use_embeddings: bool | None = Field(None, strict=True)

    def changes(self) -> dict[str, Any]:
        """The patch as Session.configure expects it: engine groups under their config names."""
        data = self.model_dump(exclude_none=True)
        if "weights" in data:
            data["fusion"] = data.pop("weights")
        return data


class BuiltinScene(_Strict):
    name: Label = Field(description="a shipped scene, see GET /api/scenes")


class _ObjectLabels(BaseModel):
    """The strings of a scene object that viewers see; World.from_dict checks the rest."""

    id: Label
    category: Label
    attributes: dict[Label, Label] = Field(default_factory=dict)
    height: float = Field(0.0, ge=0.0, le=5.0, allow_inf_nan=False)


class SceneLabels(BaseModel):
    """An uploaded scene's names, ids and size, checked before the engine sees the file: names show
    on every viewer's page, so they are plain words; the map is at most 100 x 100 cells."""

    model_config = ConfigDict(allow_inf_nan=False)
    name: Label = "scene"
    size: tuple[Annotated[int, Field(ge=1, le=100)], Annotated[int, Field(ge=1, le=100)]]
    cell_size: float = Field(1.0, gt=0.0, le=10.0)
    objects: list[_ObjectLabels] = Field(default_factory=list, max_length=200)
    target: Label | None = None


class Ok(BaseModel):
    ok: bool = True
    status: str
    step: int


class RecordingSummary(BaseModel):
    id: int
    started: float
    scene: str
    robot: str
    steps: int
    status: str | None = Field(
        None, description="running, done or interrupted (a server stopped mid-episode)"
    )


class Health(BaseModel):
    status: Literal["ok"]
    session: str
    viewers: int = Field(description="websocket viewers connected now")
    loop_steps: int = Field(description="steps the session loop has taken since the server started")
    step_ms: float | None = Field(
        description="mean work time of the loop's recent steps (planning, acting, "
        "publishing; not the pacing), milliseconds"
    )
