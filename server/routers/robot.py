"""Robot commands: move primitives, look, find (as steps of the search), stand, sit, stop."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from pydantic import Field

from legs_core.domain import Action

from ..frame import FrameOutcome
from ..models import Ok
from .deps import OPERATOR_ERRORS, Operator, SessionDep, ok

router = APIRouter(prefix="/api/robot", tags=["robot"], dependencies=[Operator])
Command = Literal["forward", "backward", "turn_left", "turn_right", "look", "find", "stand", "sit"]


class CommandOut(Ok):
    """A manual command's answer: the step count, and what the robot did with a move."""

    outcome: FrameOutcome | None = Field(
        default=None,
        description="What the robot did with the move (done, blocked; moved; why); None for look, "
        "find, stand and sit. A refused move answers 409 with the robot's reason instead.",
    )


@router.post("/stop", summary="STOP: halt the loop and the robot now (works while the planner runs)")
async def stop(session: SessionDep) -> Ok:
    await session.stop()
    return ok(session)


@router.post("/heartbeat", summary="The operator console is still open (robots with a watchdog need it)")
async def heartbeat(session: SessionDep) -> Ok:
    session.heartbeat()
    return ok(session)


@router.post(
    "/{command}",
    summary="Drive the robot by hand while the loop is paused; stand powers the motors on",
    responses=OPERATOR_ERRORS,
)
async def command(command: Command, session: SessionDep) -> CommandOut:
    if command in ("stand", "sit"):
        await session.posture(command)
        return CommandOut(**ok(session).model_dump())
    action = Action[command.upper()]
    await session.command(action)
    outcome = session.episode.outcome if action.is_move else None
    return CommandOut(**ok(session).model_dump(), outcome=outcome)
