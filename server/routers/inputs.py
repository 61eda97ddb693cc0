"""Human input: typed instruction, speech, pointing (image or a ray drawn on the map)."""

from __future__ import annotations

import asyncio
import re
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, File, Form, HTTPException, Request, UploadFile, status

from ..grounding import drawn_ray_cone
from ..models import ConeOut, GroundingOut, Instruction, Ray, SpeechOut
from ..perception import image_gesture, parse_camera_pose, transcribe
from ..session import cone_json
from ..uploads import AUDIO, IMAGE, read_upload
from .deps import OPERATOR_ERRORS, Operator, SessionDep, errors

router = APIRouter(
    prefix="/api",
    tags=["input"],
    dependencies=[Operator],
    responses={**OPERATOR_ERRORS, **errors(413, 415, 503)},
)


@router.post(
    "/instruction",
    summary="A typed instruction, grounded against the scene's objects and the robot's camera frames",
)
async def instruction(body: Instruction, session: SessionDep) -> GroundingOut:
    grounding = await session.instruct(body.text, mode=body.mode)
    return GroundingOut(text=body.text, **grounding.to_json())


@router.post("/speech", summary="A spoken instruction (audio upload): transcribed, then grounded")
async def speech(request: Request, session: SessionDep, file: Annotated[UploadFile, File()]) -> SpeechOut:
    audio = await read_upload(file, AUDIO)
    suffix = Path(file.filename or "").suffix.lower()
    suffix = suffix if re.fullmatch(r"\.[a-z0-9]{1,5}", suffix) else ".webm"  # only a hint for the decoder
    loop = asyncio.get_running_loop()
    pool = request.app.state.perception_pool
    text = (await loop.run_in_executor(pool, transcribe, audio, suffix, session.world)).strip()
    session.record_input({"modality": "speech", "transcript": text, "bytes": len(audio)})
    if not text:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, "file: no words heard in the recording")
    grounding = await session.instruct(text)
    return SpeechOut(text=text, transcript=text, **grounding.to_json())


@router.post("/gesture/ray", summary="A pointing ray drawn on the map: origin and direction in metres")
async def gesture_ray(body: Ray, session: SessionDep) -> ConeOut:
    cone = drawn_ray_cone(session.world, body.origin, body.direction, session.config, body.wrist_height)
    await session.point(cone, "drawn ray")
    return ConeOut(**cone_json(cone))


class GestureImageOut(ConeOut):
    """The cone added to the belief (or, with apply false, only read), and what placed it."""

    applied: bool
    reading: dict[str, Any]


@router.post(
    "/gesture/image",
    summary="A photo of the person pointing: placed by the robot's camera pose, or by the pose "
    "the operator sets for it; checked for plausibility before the belief changes",
)
async def gesture_image(
    request: Request,
    session: SessionDep,
    file: Annotated[UploadFile, File()],
    camera_pose: Annotated[str | None, Form()] = None,
    intrinsics: Annotated[str | None, Form()] = None,
    apply: Annotated[bool, Form()] = True,
) -> GestureImageOut:
    """camera_pose: JSON {"matrix": 4x4 map_T_camera} or {"position": [x, y, z], "yaw_deg",
    "pitch_deg"} for a photo not taken by the robot (default: the robot's camera now); intrinsics:
    JSON {fx, fy, cx, cy} (default: a 69-degree field of view); apply false reads and checks the
    gesture without changing the belief, so the operator can confirm the pose first."""
    data = await read_upload(file, IMAGE)
    if camera_pose:
        camera, source = parse_camera_pose(camera_pose), "operator"
    else:
        camera, source = (await session.latest_camera()).map_T_camera, "robot camera"
    loop = asyncio.get_running_loop()
    reading = await loop.run_in_executor(
        request.app.state.perception_pool,
        image_gesture,
        data,
        camera,
        session.config.gesture,
        session.world,
        source,
        intrinsics,
    )
    if apply:
        await session.point(reading.cone, f"image ({source})")
    return GestureImageOut(**cone_json(reading.cone), applied=apply, reading=reading.to_json())
