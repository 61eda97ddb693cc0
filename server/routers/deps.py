"""Shared dependencies of the routers: the session, the hub, the operator check, the error answers."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Depends, Path, Request

from ..auth import require_operator
from ..models import MAX_ID, ErrorOut, Ok
from ..session import Session

Operator = Depends(require_operator)
RecordingId = Annotated[
    int, Path(ge=1, le=MAX_ID, description="a recording's id (see GET /api/recordings); SQLite's range")
]

_MEANING = {
    400: "the body could not be parsed (not JSON, or broken multipart)",
    401: "operator token missing or wrong",
    403: "refused: a cross-site request, or the login cookie without its CSRF header",
    404: "no such thing",
    409: "not now: the session's state does not allow it (the message says why)",
    413: "too large",
    415: "upload type not accepted",
    422: "invalid input: the message names the field",
    503: "perception not installed",
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI entries for the error answers a route can give (all shaped as ErrorOut)."""
    return {code: {"model": ErrorOut, "description": _MEANING[code]} for code in codes}


OPERATOR_ERRORS = errors(400, 401, 403, 409, 422)


def get_session(request: Request) -> Session:
    session: Session = request.app.state.session
    return session


SessionDep = Annotated[Session, Depends(get_session)]


def ok(session: Session) -> Ok:
    return Ok(status=session.episode.status, step=session.episode.step)
