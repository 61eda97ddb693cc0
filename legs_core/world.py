"""The grid world of LEGS-POMDP: map, static obstacles, objects and the robot's pose.

Cells are addressed (x, y) with x the column and y the row; per-cell arrays have shape (H, W),
row = y. Headings are 0 = +x (east), 1 = +y (north), 2 = -x, 3 = -y; turning left adds one.
Scene files (YAML or JSON) are validated at the edge with pydantic, so that an error names the
field that is wrong.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

HEADING_VECTORS = ((1, 0), (0, 1), (-1, 0), (0, -1))


class SceneError(ValueError):
    """A scene file or dict that does not describe a valid world."""


@dataclass(frozen=True)
class Pose:
    """Robot pose s_r = (x, y, theta) with theta one of four headings."""

    x: int
    y: int
    heading: int

    @property
    def theta(self) -> float:
        return self.heading * np.pi / 2


@dataclass(frozen=True)
class SceneObject:
    """An object in a cell; whether it is the target is the human's intent, not its category."""

    id: str
    cell: tuple[int, int]
    category: str
    attributes: Mapping[str, str] = field(default_factory=dict)
    height: float = 0.0  # metres above the floor, for 3D pointing rays

    @property
    def description(self) -> str:
        """The phrase a grounder compares an instruction with, e.g. 'red ceramic cup'."""
        return " ".join([*self.attributes.values(), self.category])


@dataclass(frozen=True)
class Landmark:
    """A named part of the static map, known to the robot: furniture that objects stand on
    (`height` is its top, in metres) or a feature of the room that place words name (a window, a
    door; height 0). Names may repeat (two tables). Objects are not landmarks: the robot knows
    them only once it has seen them."""

    name: str
    cells: tuple[tuple[int, int], ...]
    height: float = 0.0


@dataclass(frozen=True, eq=False)
class World:
    name: str
    width: int
    height: int
    cell_size: float
    obstacles: np.ndarray  # (H, W) bool
    objects: tuple[SceneObject, ...]
    robot: Pose
    target: str | None = None  # the intended object, known to simulations only
    landmarks: tuple[Landmark, ...] = ()

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    @property
    def n_cells(self) -> int:
        return self.width * self.height

    def in_bounds(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def is_free(self, x: int, y: int) -> bool:
        return self.in_bounds(x, y) and not self.obstacles[y, x]

    def cell_index(self, x: int, y: int) -> int:
        return y * self.width + x

    def cell_xy(self, index: int) -> tuple[int, int]:
        return index % self.width, index // self.width

    def object(self, object_id: str) -> SceneObject:
        for obj in self.objects:
            if obj.id == object_id:
                return obj
        raise KeyError(f"no object with id {object_id!r} in scene {self.name!r}")

    def object_at(self, x: int, y: int) -> SceneObject | None:
        return next((o for o in self.objects if o.cell == (x, y)), None)

    @property
    def target_cell(self) -> int | None:
        return None if self.target is None else self.cell_index(*self.object(self.target).cell)

    def lookalikes(self, object_id: str) -> list[SceneObject]:
        """The objects a category detector cannot tell from `object_id` (itself included): same
        category and attributes. These are what a LOOK detects when searching for it."""
        ref = self.object(object_id)
        return [o for o in self.objects if o.category == ref.category and o.attributes == ref.attributes]

    def height_map(self) -> np.ndarray:
        """(H, W) height in metres of the surface an object in the cell would stand on, from the
        known map: the top of the furniture there, else the floor. Object heights are not used:
        the robot does not know where the objects are."""
        heights = np.zeros(self.shape)
        for landmark in self.landmarks:
            for x, y in landmark.cells:
                heights[y, x] = landmark.height
        return heights

    def landmark_cells(self, name: str) -> list[tuple[int, int]]:
        """The cells of every landmark called `name` ('the table' means any table)."""
        return [c for m in self.landmarks if m.name == name for c in m.cells]

    def landmark_at(self, x: int, y: int) -> Landmark | None:
        """The furniture (height > 0) in cell (x, y), if any."""
        return next((m for m in self.landmarks if m.height > 0 and (x, y) in m.cells), None)

    def static_view(self) -> World:
        """What the robot knows before it looks: the map, its landmarks and its own pose; no
        objects and no target. Planners and beliefs are built on this view."""
        return replace(self, objects=(), target=None)

    def with_robot(self, pose: Pose) -> World:
        return replace(self, robot=pose)

    def with_target(self, target: str | None) -> World:
        return replace(self, target=target)

    def to_dict(self) -> dict[str, Any]:
        ys, xs = np.nonzero(self.obstacles)
        data: dict[str, Any] = {
            "name": self.name,
            "size": [self.width, self.height],
            "cell_size": self.cell_size,
            "obstacles": [[int(x), int(y)] for x, y in zip(xs, ys, strict=True)],
            "objects": [
                {
                    "id": o.id,
                    "cell": list(o.cell),
                    "category": o.category,
                    "attributes": dict(o.attributes),
                    "height": o.height,
                }
                for o in self.objects
            ],
            "robot": {"x": self.robot.x, "y": self.robot.y, "heading": self.robot.heading},
        }
        if self.landmarks:
            data["landmarks"] = [
                {"name": m.name, "cells": [list(c) for c in m.cells], "height": m.height}
                for m in self.landmarks
            ]
        if self.target is not None:
            data["target"] = self.target
        return data

    def save(self, path: str | Path) -> None:
        path = Path(path)
        data = self.to_dict()
        text = json.dumps(data, indent=2) if path.suffix == ".json" else yaml.safe_dump(data, sort_keys=False)
        path.write_text(text)

    @classmethod
    def from_dict(cls, data: Any, source: str = "scene") -> World:
        try:
            spec = _SceneSpec.model_validate(data)
        except ValidationError as exc:
            raise SceneError(f"{source}: {_first_error(exc)}") from None
        width, height = spec.size
        obstacles = np.zeros((height, width), dtype=bool)
        for x, y in spec.obstacles:
            obstacles[y, x] = True
        objects = tuple(
            SceneObject(o.id, (o.cell[0], o.cell[1]), o.category, dict(o.attributes), o.height)
            for o in spec.objects
        )
        robot = Pose(spec.robot.x, spec.robot.y, spec.robot.heading)
        landmarks = tuple(
            Landmark(m.name, tuple((c[0], c[1]) for c in m.cells), m.height) for m in spec.landmarks
        )
        return cls(
            spec.name, width, height, spec.cell_size, obstacles, objects, robot, spec.target, landmarks
        )

    @classmethod
    def load(cls, path: str | Path) -> World:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise SceneError(f"{path}: cannot read scene file ({exc.strerror})") from None
        try:
            data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
        except (json.JSONDecodeError, yaml.YAMLError) as exc:
            raise SceneError(f"{path}: not valid {path.suffix.lstrip('.') or 'YAML'}: {exc}") from None
        return cls.from_dict(data, source=str(path))


def example_scenes() -> list[str]:
    """Names of the scenes that ship in the package (legs_core/scenes/*.yaml)."""
    return sorted(
        p.name.removesuffix(".yaml")
        for p in resources.files("legs_core.scenes").iterdir()
        if p.name.endswith(".yaml")
    )


def load_scene(name_or_path: str | Path) -> World:
    """A shipped scene by name ('kitchen') or any scene file by path."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml", ".json") or path.exists():
        return World.load(path)
    if str(name_or_path) not in example_scenes():
        raise SceneError(
            f"unknown scene {str(name_or_path)!r}: not a file, and not one of {example_scenes()}"
        )
    with resources.as_file(resources.files("legs_core.scenes") / f"{name_or_path}.yaml") as p:
        return World.load(p)


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    msg = str(err["msg"]).removeprefix("Value error, ")
    where = ".".join(str(part) for part in err["loc"])
    return f"{where}: {msg}" if where else msg


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _RobotSpec(_Strict):
    x: int
    y: int
    heading: int = Field(0, ge=0, le=3)


class _ObjectSpec(_Strict):
    id: str = Field(min_length=1)
    cell: tuple[int, int]
    category: str = Field(min_length=1)
    attributes: dict[str, str] = Field(default_factory=dict)
    height: float = Field(0.0, ge=0.0)


class _LandmarkSpec(_Strict):
    name: str = Field(min_length=1, max_length=64)
    cells: list[tuple[int, int]] = Field(min_length=1)
    height: float = Field(0.0, ge=0.0, le=5.0)


class _SceneSpec(_Strict):
    name: str = "scene"
    size: tuple[int, int]
    cell_size: float = Field(1.0, gt=0.0)
    obstacles: list[tuple[int, int]] = Field(default_factory=list)
    objects: list[_ObjectSpec] = Field(default_factory=list)
    robot: _RobotSpec
    target: str | None = None
    landmarks: list[_LandmarkSpec] = Field(default_factory=list)

    @model_validator(mode="after")
    def _check_geometry(self) -> _SceneSpec:
        width, height = self.size
        if width < 1 or height < 1:
            raise ValueError(f"size must be at least [1, 1], got {list(self.size)}")

        def inside(cell: tuple[int, int]) -> bool:
            return 0 <= cell[0] < width and 0 <= cell[1] < height

        blocked = set(self.obstacles)
        for i, cell in enumerate(self.obstacles):
            if not inside(cell):
                raise ValueError(f"obstacles.{i}: cell {list(cell)} is outside the {width}x{height} map")
        seen: set[str] = set()
        for i, obj in enumerate(self.objects):
            if not inside(obj.cell):
                raise ValueError(f"objects.{i}.cell: {list(obj.cell)} is outside the {width}x{height} map")
            if obj.cell in blocked:
                raise ValueError(f"objects.{i}.cell: object {obj.id!r} is on an obstacle at {list(obj.cell)}")
            if obj.id in seen:
                raise ValueError(f"objects.{i}.id: duplicate object id {obj.id!r}")
            seen.add(obj.id)
        for i, landmark in enumerate(self.landmarks):
            for cell in landmark.cells:
                if not inside(cell):
                    raise ValueError(f"landmarks.{i}.cells: {list(cell)} is outside the {width}x{height} map")
        robot = (self.robot.x, self.robot.y)
        if not inside(robot):
            raise ValueError(f"robot: pose {list(robot)} is outside the {width}x{height} map")
        if robot in blocked:
            raise ValueError(f"robot: pose {list(robot)} is on an obstacle")
        if self.target is not None and self.target not in seen:
            raise ValueError(f"target: {self.target!r} is not the id of an object in the scene")
        return self
