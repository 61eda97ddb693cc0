"""WS /ws/stream: every published frame as compact JSON; open to watchers, no token needed."""

from __future__ import annotations

import asyncio
import contextlib
import time

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from ..stream import MAX_FRAMES_PER_S, Subscription

router = APIRouter(tags=["stream"])


@router.websocket("/ws/stream")
async def stream(websocket: WebSocket) -> None:
    """Send frames as they come; a client that cannot keep up gets the newest, not all."""
    await websocket.accept()
    hub = websocket.app.state.hub
    sub = hub.subscribe()
    sender = asyncio.create_task(_send(websocket, sub))
    try:
        await _drain(websocket)  # returns when the client goes away
    finally:
        hub.unsubscribe(sub)
        sender.cancel()
        with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError):
            await sender


async def _send(websocket: WebSocket, sub: Subscription) -> None:
    """Each frame as soon as it comes, but at most MAX_FRAMES_PER_S a second (then the newest)."""
    period, last = 1.0 / MAX_FRAMES_PER_S, 0.0
    while True:
        await sub.wait()
        wait = period - (time.monotonic() - last)
        if wait > 0:
            await asyncio.sleep(wait)
        frame = sub.take_newest()
        last = time.monotonic()
        await websocket.send_text(frame.text)


async def _drain(websocket: WebSocket) -> None:
    """Read (and ignore) what the client sends, so that a disconnect is noticed."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        while True:
            await websocket.receive_text()
