"""Recordings: the list, and one recording exported as JSON (the replay page reads the same).

What a visitor (no token) may read: every recording's scene, config and events (the instructions
typed or spoken, as transcribed, the pointing cones, the actions, the observations and the frames),
the same as the visitors' page showed live. The hidden target and everything computed from it
(the scene's `target`, each frame's `target` and `target_belief`, and whether a FIND was right)
are removed unless the operator has turned "reveal target" on; the operator always gets them.
No audio and no camera image is ever recorded.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, Request, status
from fastapi.responses import JSONResponse

from ..auth import is_operator
from ..models import RecordingSummary
from ..recording import RecordingNotFound
from .deps import RecordingId, errors

router = APIRouter(prefix="/api/recordings", tags=["recordings"])
TARGET_FIELDS = ("target", "target_belief")  # a frame's fields that come from the hidden target


@router.get("", summary="Every recording, newest first")
async def recordings(request: Request) -> list[RecordingSummary]:
    return [RecordingSummary(**r) for r in request.app.state.recorder.list()]


@router.get(
    "/{recording_id}",
    summary="One recording as JSON: scene, config and every event in order",
    responses=errors(404, 422),
)
async def export(recording_id: RecordingId, request: Request, download: bool = False) -> Any:
    try:
        data = request.app.state.recorder.export(recording_id)
    except RecordingNotFound:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no recording {recording_id}") from None
    if not (is_operator(request) or request.app.state.session.settings.reveal_target):
        data = without_target(data)
    headers = (
        {"Content-Disposition": f'attachment; filename="legs-recording-{recording_id}.json"'}
        if download
        else {}
    )
    return JSONResponse(data, headers=headers)


def without_target(recording: dict[str, Any]) -> dict[str, Any]:
    """The recording as a visitor may see it: no hidden target, nothing derived from it."""
    scene = {k: v for k, v in recording["scene"].items() if k != "target"}
    events = [_event_without_target(e) for e in recording["events"]]
    return {**recording, "scene": scene, "events": events}


def _event_without_target(event: dict[str, Any]) -> dict[str, Any]:
    if event["kind"] != "frame":
        return event
    frame = {k: v for k, v in event["payload"].items() if k not in TARGET_FIELDS}
    if isinstance(frame.get("found"), dict):
        frame["found"] = {k: v for k, v in frame["found"].items() if k != "success"}
    return {**event, "payload": frame}
