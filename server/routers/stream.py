"""WS /ws/stream: every published frame as compact JSON; open to watchers, no token needed.

The stream only sends: what a client sends is read and dropped, whatever its type.
"""

from __future__ import annotations

import asyncio
import contextlib

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from ..stream import Subscription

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
    """The newest waiting frame, whenever there is one (the hub paces them)."""
    while True:
        await sub.wait()
        await websocket.send_text(sub.take_newest().text)


async def _drain(websocket: WebSocket) -> None:
    """Read and ignore whatever the client sends (text, binary, anything malformed), so that a
    disconnect is noticed; the stream only ever sends."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        while (await websocket.receive())["type"] != "websocket.disconnect":
            pass
