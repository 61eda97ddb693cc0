"""Session state, the loop's controls and live settings."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from ..models import Control, Ok, SettingsPatch
from .deps import OPERATOR_ERRORS, Operator, SessionDep, ok

router = APIRouter(prefix="/api/session", tags=["session"])


@router.get("", summary="Session state: scene, config, settings, robot and the latest frame")
async def session_state(session: SessionDep) -> dict[str, Any]:
    return session.state()


@router.post(
    "/control",
    dependencies=[Operator],
    summary="Start, pause, single-step or reset the loop",
    responses=OPERATOR_ERRORS,
)
async def control(body: Control, session: SessionDep) -> Ok:
    actions = {"start": session.start, "pause": session.pause, "step": session.step, "reset": session.reset}
    await actions[body.action]()
    return ok(session)


@router.patch(
    "/settings",
    dependencies=[Operator],
    summary="Change solver, belief, modality weights, planning budget or view live",
    responses=OPERATOR_ERRORS,
)
async def settings(body: SettingsPatch, session: SessionDep) -> dict[str, Any]:
    await session.configure(body.changes())
    return {"settings": session.settings.__dict__.copy(), "config": session.config.to_dict()}
