"""Robot commands: move primitives, look, find (as steps of the search), stand, sit, stop."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter

from legs_core.domain import Action

from ..models import Ok
from .deps import Operator, SessionDep, ok

router = APIRouter(prefix="/api/robot", tags=["robot"], dependencies=[Operator])
Command = Literal["forward", "backward", "turn_left", "turn_right", "look", "find", "stand", "sit"]


@router.post("/stop", summary="STOP: halt the loop and the robot now (works while the planner runs)")
async def stop(session: SessionDep) -> Ok:
    await session.stop()
    return ok(session)


@router.post("/heartbeat", summary="The operator console is still open (robots with a watchdog need it)")
async def heartbeat(session: SessionDep) -> Ok:
    session.heartbeat()
    return ok(session)


@router.post("/{command}", summary="Drive the robot by hand while the loop is paused")
async def command(command: Command, session: SessionDep) -> Ok:
    if command in ("stand", "sit"):
        await session.posture(command)
    else:
        await session.command(Action[command.upper()])
    return ok(session)
