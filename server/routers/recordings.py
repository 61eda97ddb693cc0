"""Recordings: the list, and one recording exported as JSON (the replay page reads the same)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, Request, status
from fastapi.responses import JSONResponse

from ..models import RecordingSummary
from ..recording import RecordingNotFound

router = APIRouter(prefix="/api/recordings", tags=["recordings"])


@router.get("", summary="Every recording, newest first")
async def recordings(request: Request) -> list[RecordingSummary]:
    return [RecordingSummary(**r) for r in request.app.state.recorder.list()]


@router.get("/{recording_id}", summary="One recording as JSON: scene, config and every event in order")
async def export(recording_id: int, request: Request, download: bool = False) -> Any:
    try:
        data = request.app.state.recorder.export(recording_id)
    except RecordingNotFound:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no recording {recording_id}") from None
    headers = (
        {"Content-Disposition": f'attachment; filename="legs-recording-{recording_id}.json"'}
        if download
        else {}
    )
    return JSONResponse(data, headers=headers)
