"""Operator auth: a bearer token or the cookie the login form sets; watching needs neither.

A wrong or missing token is answered 401 before the endpoint runs, so nothing changes.
"""

from __future__ import annotations

import secrets

from fastapi import HTTPException, Request, status

COOKIE = "legs_operator"


def new_token() -> str:
    return secrets.token_urlsafe(18)


def presented_token(request: Request) -> str | None:
    """The token in `Authorization: Bearer ...`, else in the login cookie."""
    header = request.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value:
        return value.strip()
    return request.cookies.get(COOKIE)


def token_ok(request: Request, token: str | None) -> bool:
    """Whether `token` is this server's operator token (compared in constant time)."""
    expected: str = request.app.state.token
    return token is not None and secrets.compare_digest(token.encode(), expected.encode())


def is_operator(request: Request) -> bool:
    return token_ok(request, presented_token(request))


def require_operator(request: Request) -> None:
    """FastAPI dependency of every mutating endpoint."""
    if not is_operator(request):
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            "operator token missing or wrong: send 'Authorization: Bearer <token>' or log in at /",
            headers={"WWW-Authenticate": "Bearer"},
        )
