"""The HTTP edge: refuse cross-site mutations, and send the headers that keep pages unframed and inert.

Two jobs, in one ASGI middleware so that both apply to every route (and to 404s):

- Forgery: a mutating request (POST, PUT, PATCH, DELETE) that a browser sent from another origin is
  answered 403 before any endpoint runs, so it changes nothing. A browser says where a request
  comes from in `Origin` (sent with every cross-origin and every POST request, no-cors included) or
  `Sec-Fetch-Site`; either must name this server. Clients that are not browsers (curl, scripts)
  send neither and pass on to the token check. Together with the CSRF header that cookie-
  authenticated mutations need (server/auth.py), this is OWASP's "verifying origin with standard
  headers" plus a synchronizer token.
- Headers: a strict Content-Security-Policy (scripts, styles and connections from this origin only,
  no inline script, the 3D view's origin as the only frame), `X-Frame-Options: DENY` and
  `frame-ancestors 'none'` (no page of ours may be framed), `X-Content-Type-Options: nosniff`,
  no Referer (the console's first URL carries the token).
"""

from __future__ import annotations

import re
from urllib.parse import urlsplit

from starlette.datastructures import Headers
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
SAME_SITE_VALUES = frozenset({"same-origin", "none"})  # `none`: typed in the address bar, a bookmark
_HOSTNAME = re.compile(r"^(?:[A-Za-z0-9-]{1,63}(?:\.[A-Za-z0-9-]{1,63})*|\[[0-9A-Fa-f:.]+\])$")


def cross_site_reason(headers: Headers) -> str | None:
    """Why a mutating request is not from a page of this server, or None when nothing says so."""
    host = (headers.get("host") or "").lower()
    origin = headers.get("origin")
    if origin is not None:
        if origin == "null" or urlsplit(origin).netloc.lower() != host:
            return f"cross-origin request refused: Origin {origin!r} is not this server ({host or 'no Host'})"
        return None
    site = headers.get("sec-fetch-site")
    if site is not None and site not in SAME_SITE_VALUES:
        return f"cross-site request refused: Sec-Fetch-Site is {site!r}, expected 'same-origin'"
    return None


def hostname(host: str) -> str | None:
    """The host name of a Host header ("localhost:8000" -> "localhost"), None if it is not one."""
    name = host[: host.index("]") + 1] if host.startswith("[") and "]" in host else host.rsplit(":", 1)[0]
    return name if _HOSTNAME.fullmatch(name) else None


def content_security_policy(host: str, viser_port: int | None) -> str:
    """The pages' policy: everything from this origin; the 3D view (same host, its own port) framed."""
    name = hostname(host)
    frame = f"http://{name}:{viser_port} https://{name}:{viser_port}" if name and viser_port else "'none'"
    return "; ".join(
        (
            "default-src 'self'",
            "script-src 'self'",
            "style-src 'self'",
            "img-src 'self' data: blob:",
            "media-src 'self' blob:",
            "connect-src 'self'",
            f"frame-src {frame}",
            "object-src 'none'",
            "base-uri 'none'",
            "form-action 'self'",
            "frame-ancestors 'none'",
        )
    )


STATIC_HEADERS = (
    (b"x-frame-options", b"DENY"),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
    (b"cross-origin-resource-policy", b"same-origin"),
    (b"permissions-policy", b"camera=(self), microphone=(self), geolocation=()"),
)


class EdgeGuard:
    """ASGI middleware: 403 for a cross-site mutation; the security headers on every response."""

    def __init__(self, app: ASGIApp, viser_port: int | None) -> None:
        self.app = app
        self.viser_port = viser_port

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        policy = content_security_policy(headers.get("host", ""), self.viser_port).encode()

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                present = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(b"content-security-policy", policy), *STATIC_HEADERS]
                message["headers"] = [*message.get("headers", []), *(h for h in extra if h[0] not in present)]
            await send(message)

        reason = cross_site_reason(headers) if scope["method"] in UNSAFE_METHODS else None
        if reason is not None:
            await JSONResponse({"detail": reason}, 403)(scope, receive, send_with_headers)
            return
        await self.app(scope, receive, send_with_headers)
