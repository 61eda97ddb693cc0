"""Scenes: the shipped ones, and uploading a scene file (YAML or JSON) for a new episode."""

from __future__ import annotations

import json
from typing import Annotated, Any

import yaml
from fastapi import APIRouter, File, HTTPException, UploadFile, status
from pydantic import ValidationError

from legs_core.world import SceneError, World, example_scenes, load_scene

from ..models import BuiltinScene, SceneLabels
from ..uploads import SCENE, read_upload
from .deps import OPERATOR_ERRORS, Operator, SessionDep, errors

router = APIRouter(prefix="/api", tags=["scene"])


def _unprocessable(message: str) -> HTTPException:
    return HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, message)


@router.get("/scenes", summary="The scenes that ship with LEGS")
async def scenes() -> list[str]:
    return example_scenes()


@router.post(
    "/scene",
    dependencies=[Operator],
    summary="Upload a scene file; starts a new episode on it",
    responses={**OPERATOR_ERRORS, **errors(413, 415)},
)
async def upload_scene(session: SessionDep, file: Annotated[UploadFile, File()]) -> dict[str, Any]:
    data = await read_upload(file, SCENE)
    name = file.filename or "upload"
    try:
        parsed = json.loads(data) if name.lower().endswith(".json") else yaml.safe_load(data)
    except (json.JSONDecodeError, yaml.YAMLError, UnicodeDecodeError) as exc:
        raise _unprocessable(f"file: {name} is not valid YAML or JSON ({exc})") from None
    try:
        SceneLabels.model_validate(parsed)
        world = World.from_dict(parsed, source=name)
    except ValidationError as exc:
        raise _unprocessable(f"file: {_first_error(exc)}") from None
    except SceneError as exc:
        raise _unprocessable(str(exc)) from None
    await session.reset(world)
    return session.state()["scene"]


@router.post(
    "/scene/builtin", dependencies=[Operator], summary="Switch to a shipped scene", responses=OPERATOR_ERRORS
)
async def builtin_scene(body: BuiltinScene, session: SessionDep) -> dict[str, Any]:
    if body.name not in example_scenes():
        raise _unprocessable(f"name: unknown scene {body.name!r}; expected one of {example_scenes()}")
    await session.reset(load_scene(body.name))
    return session.state()["scene"]


def _first_error(exc: ValidationError) -> str:
    """The first problem, naming its field; a name that is not plain words says what is allowed."""
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"]) or "scene"
    if err["type"] == "string_pattern_mismatch":
        return f"{where}: {err['input']!r} is not a plain name (letters, digits, space and . ' ( ) - only)"
    return f"{where}: {err['msg']}"
