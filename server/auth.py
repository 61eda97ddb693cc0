"""Operator auth: a bearer token, or the login cookie plus a CSRF header; watching needs neither.

- `Authorization: Bearer <token>` (scripts, curl): enough for every endpoint. A browser never adds
  it by itself, so a forged request cannot carry it.
- The login cookie (the console): it identifies the operator, but a browser attaches it to
  requests that other sites make, so a mutation with the cookie must also carry
  `X-CSRF-Token: <csrf>`, where csrf = HMAC-SHA256(token, "legs-csrf"). The console gets it from
  `POST /api/login` or `GET /api/auth`, whose answers no other origin can read; another site can
  neither compute it nor add a custom header without a CORS preflight, which this server never grants.

A wrong or missing token is answered 401, a cookie without its CSRF header 403, both before the
endpoint runs, so nothing changes.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

from fastapi import HTTPException, Request, status

COOKIE = "legs_operator"
CSRF_HEADER = "X-CSRF-Token"


def new_token() -> str:
    return secrets.token_urlsafe(18)


def token_from_file(path: Path) -> str:
    """The token kept in `path` (a Docker secret, or a file of the operator's), so that a restart
    keeps it and the open consoles stay logged in; a missing file is created with a new token,
    readable by its owner only. ValueError for an empty file or one that cannot be written."""
    try:
        token = path.read_text().strip()
    except FileNotFoundError:
        token = new_token()
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except OSError as exc:
            raise ValueError(f"--token-file {path}: cannot create it ({exc.strerror})") from None
        with os.fdopen(fd, "w") as out:
            out.write(token + "\n")
        return token
    except OSError as exc:
        raise ValueError(f"--token-file {path}: cannot read it ({exc.strerror})") from None
    if not token or any(c.isspace() for c in token):
        found = "spaces" if token else "nothing"
        raise ValueError(f"--token-file {path}: expected one token on one line, found {found}")
    return token


def csrf_token(token: str) -> str:
    """The CSRF value the console sends with cookie-authenticated mutations (derived, not stored)."""
    return hmac.new(token.encode(), b"legs-csrf", hashlib.sha256).hexdigest()


def bearer_token(request: Request) -> str | None:
    """The token in `Authorization: Bearer ...`, if that header is there."""
    scheme, _, value = request.headers.get("authorization", "").partition(" ")
    return value.strip() if scheme.lower() == "bearer" and value.strip() else None


def token_ok(request: Request, token: str | None) -> bool:
    """Whether `token` is this server's operator token (compared in constant time)."""
    expected: str = request.app.state.token
    return token is not None and secrets.compare_digest(token.encode(), expected.encode())


def is_operator(request: Request) -> bool:
    """For reads: the bearer token or the login cookie (a read changes nothing to forge)."""
    return token_ok(request, bearer_token(request) or request.cookies.get(COOKIE))


def cookie_refused(request: Request) -> bool:
    """A login cookie is there but holds another token (e.g. the server restarted with a new one)."""
    cookie = request.cookies.get(COOKIE)
    return cookie is not None and not token_ok(request, cookie)


def _unauthorized(message: str) -> HTTPException:
    return HTTPException(status.HTTP_401_UNAUTHORIZED, message, headers={"WWW-Authenticate": "Bearer"})


def require_operator(request: Request) -> None:
    """FastAPI dependency of every mutating endpoint."""
    bearer = bearer_token(request)
    if bearer is not None:
        if not token_ok(request, bearer):
            raise _unauthorized("operator token wrong: the bearer token is not this server's")
        return
    if cookie_refused(request):
        raise _unauthorized("operator token refused: the server has another token now; log in again")
    if not token_ok(request, request.cookies.get(COOKIE)):
        raise _unauthorized("operator token missing: send 'Authorization: Bearer <token>' or log in at /")
    sent = request.headers.get(CSRF_HEADER, "")
    if not secrets.compare_digest(sent.encode(), csrf_token(request.app.state.token).encode()):
        raise HTTPException(
            status.HTTP_403_FORBIDDEN,
            f"CSRF check failed: a request with the login cookie needs the {CSRF_HEADER} header "
            "that the console sends",
        )
