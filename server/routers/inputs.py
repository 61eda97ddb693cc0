"""Human input: typed instruction, speech, pointing (image or a ray drawn on the map)."""

from __future__ import annotations

import asyncio
import re
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, File, HTTPException, Request, UploadFile, status

from ..grounding import drawn_ray_cone
from ..models import ConeOut, GroundingOut, Instruction, Ray, SpeechOut
from ..perception import image_gesture, transcribe
from ..session import cone_json
from ..uploads import AUDIO, IMAGE, read_upload
from .deps import Operator, SessionDep

router = APIRouter(prefix="/api", tags=["input"], dependencies=[Operator])


@router.post(
    "/instruction",
    summary="A typed instruction, grounded against the scene's objects and the robot's camera frames",
)
async def instruction(body: Instruction, session: SessionDep) -> GroundingOut:
    grounding = await session.instruct(body.text)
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


@router.post("/gesture/image", summary="A photo of the person pointing, taken by the robot's camera")
async def gesture_image(
    request: Request, session: SessionDep, file: Annotated[UploadFile, File()]
) -> ConeOut:
    data = await read_upload(file, IMAGE)
    camera = await session.latest_camera_pose()
    loop = asyncio.get_running_loop()
    cone = await loop.run_in_executor(
        request.app.state.perception_pool, image_gesture, data, camera, session.config.gesture
    )
    await session.point(cone, "image")
    return ConeOut(**cone_json(cone))
