"""Pydantic models of the HTTP API (the edge: engine values stay dataclasses inside)."""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Login(_Strict):
    token: str = Field(min_length=1, description="the operator token printed by `legs serve`")


class AuthState(BaseModel):
    operator: bool


class Instruction(_Strict):
    text: str = Field(min_length=1, max_length=500, description="what the person said, e.g. 'the red cup'")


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

    origin: tuple[float, float] = Field(description="the person's position on the map (x, y), metres")
    direction: tuple[float, float] = Field(
        description="from origin to the pointed-at spot (dx, dy), metres; the ray aims at what stands there"
    )
    wrist_height: float = Field(1.3, gt=0.0, le=3.0, description="height of the pointing hand, metres")

    @field_validator("origin", "direction")
    @classmethod
    def _finite(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not all(math.isfinite(v) for v in value):
            raise ValueError("must be finite numbers")
        return value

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
    w_v: float | None = Field(None, ge=0.0, le=10.0)
    w_g: float | None = Field(None, ge=0.0, le=10.0)
    w_l: float | None = Field(None, ge=0.0, le=10.0)


class Budget(_Strict):
    num_sims: int | None = Field(None, ge=1, le=1_000_000)
    time_budget_s: float | None = Field(None, ge=0.0, le=30.0)
    max_depth: int | None = Field(None, ge=1, le=200)
    exploration: float | None = Field(None, ge=0.0)


class SettingsPatch(_Strict):
    """Live changes; fields left out stay as they are."""

    solver: Literal["greedy", "heuristic", "pomcp", "pouct"] | None = None
    belief: Literal["histogram", "particles"] | None = None
    weights: Weights | None = None
    planner: Budget | None = None
    step_interval_s: float | None = Field(None, ge=0.0, le=10.0)
    continuous: bool | None = None
    pause_after_find_s: float | None = Field(None, ge=0.0, le=60.0)
    reveal_target: bool | None = None
    layer: Literal["belief", "vision", "gesture", "language"] | None = None
    use_embeddings: bool | None = None

    def changes(self) -> dict[str, Any]:
        """The patch as Session.configure expects it: engine groups under their config names."""
        data = self.model_dump(exclude_none=True)
        if "weights" in data:
            data["fusion"] = data.pop("weights")
        return data


class BuiltinScene(_Strict):
    name: str = Field(min_length=1, description="a shipped scene, see GET /api/scenes")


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


class Health(BaseModel):
    status: Literal["ok"]
    session: str
    viewers: int = Field(description="websocket viewers connected now")
    loop_steps: int = Field(description="steps the session loop has taken since the server started")
    step_ms: float | None = Field(
        description="mean work time of the loop's recent steps (planning, acting, "
        "publishing; not the pacing), milliseconds"
    )
