"""Shared dependencies of the routers: the session, the hub, the operator check."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from ..auth import require_operator
from ..models import Ok
from ..session import Session

Operator = Depends(require_operator)


def get_session(request: Request) -> Session:
    session: Session = request.app.state.session
    return session


SessionDep = Annotated[Session, Depends(get_session)]


def ok(session: Session) -> Ok:
    return Ok(status=session.episode.status, step=session.episode.step)
