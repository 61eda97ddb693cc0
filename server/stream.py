"""Frames and their fan-out: one encoded frame, many subscribers, stale frames dropped per client.

A frame (`server.frame.Frame`, docs/architecture.md "The frame") is encoded to compact JSON once,
when it is published (`server.frame.Published`), and the same text goes to every websocket
viewer. Each subscriber has a small queue; when it is full the oldest frame is dropped, so that a
slow viewer sees fewer, newer frames and never slows the loop; and frames go out at most
MAX_FRAMES_PER_S times a second (the newest one then).
Per-cell maps travel quantised: uint8 0..255 of value / max, base64-encoded, row-major.
"""

from __future__ import annotations

import asyncio
import base64
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .recording import Event

if TYPE_CHECKING:
    from .frame import Published
    from .workers import RecorderThread

MAX_FRAMES_PER_S = 20.0  # per viewer: more than a person can follow; bounds the cost of many viewers


def quantise(values: np.ndarray) -> tuple[str, float]:
    """(base64 of uint8 round(255 * v / max), max) for a non-negative per-cell map."""
    flat = np.asarray(values, dtype=float).ravel()
    peak = float(flat.max()) if flat.size else 0.0
    scaled = flat / peak if peak > 0 else np.zeros_like(flat)
    return base64.b64encode(np.rint(255 * scaled).astype(np.uint8).tobytes()).decode("ascii"), peak


def dequantise(text: str, peak: float) -> np.ndarray:
    """The inverse of `quantise`, up to the 1/255 quantisation step."""
    return np.frombuffer(base64.b64decode(text), dtype=np.uint8).astype(float) / 255.0 * peak


def likelihood_layer(loglik: np.ndarray | None) -> np.ndarray | None:
    """A log-likelihood map as a likelihood relative to its best cell, exp(ll - max) in [0, 1]."""
    if loglik is None:
        return None
    finite = np.where(np.isfinite(loglik), loglik, -np.inf)
    return np.exp(finite - finite.max())


class Subscription:
    """One viewer's waiting frames; `put` drops the oldest when `maxsize` are already waiting."""

    def __init__(self, maxsize: int) -> None:
        self._frames: deque[Published] = deque(maxlen=maxsize)
        self._ready = asyncio.Event()
        self.dropped = 0

    def put(self, frame: Published) -> None:
        if len(self._frames) == self._frames.maxlen:
            self.dropped += 1
        self._frames.append(frame)
        self._ready.set()

    async def wait(self) -> None:
        """Until a frame is waiting."""
        await self._ready.wait()

    async def get(self) -> Published:
        """The oldest waiting frame."""
        await self._ready.wait()
        frame = self._frames.popleft()
        if not self._frames:
            self._ready.clear()
        return frame

    def take_newest(self) -> Published:
        """The newest waiting frame; the older ones are dropped. Call after `wait`."""
        frame = self._frames.pop()
        self.dropped += len(self._frames)
        self._frames.clear()
        self._ready.clear()
        return frame


class Hub:
    """Publishes frames to every subscriber, at most `max_rate_hz` times a second (then the newest
    frame, as soon as the interval allows); remembers the latest frame for late joiners."""

    def __init__(self, queue_size: int = 2, max_rate_hz: float | None = MAX_FRAMES_PER_S) -> None:
        self._queue_size = queue_size
        self._period = 0.0 if max_rate_hz is None else 1.0 / max_rate_hz
        self._subscribers: set[Subscription] = set()
        self._sent_at = -float("inf")
        self._flush: asyncio.TimerHandle | None = None
        self.latest: Published | None = None

    def subscribe(self) -> Subscription:
        sub = Subscription(self._queue_size)
        if self.latest is not None:
            sub.put(self.latest)
        self._subscribers.add(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        self._subscribers.discard(sub)

    @property
    def viewers(self) -> int:
        return len(self._subscribers)

    def publish(self, frame: Published) -> None:
        """Hand `frame` to every subscriber, now or when the rate allows; on the event loop thread."""
        self.latest = frame
        wait = self._period - (time.monotonic() - self._sent_at)
        if wait <= 0:
            self._broadcast()
        elif self._flush is None:
            self._flush = asyncio.get_running_loop().call_later(wait, self._broadcast)

    def _broadcast(self) -> None:
        self._flush = None
        self._sent_at = time.monotonic()
        frame = self.latest
        if frame is None:
            return
        for sub in self._subscribers:
            sub.put(frame)


class Publisher:
    """Publishes the session's frames: each one is committed to the recording with its step's
    events before any listener gets it (a crash loses at most the step in flight, never a frame
    a viewer saw); listeners run on the event loop, in order."""

    def __init__(self, recorder: RecorderThread) -> None:
        self.recorder = recorder
        self.latest: Published | None = None
        self._listeners: list[Callable[[Published], None]] = []

    def add_listener(self, listener: Callable[[Published], None]) -> None:
        self._listeners.append(listener)

    def latest_json(self) -> dict[str, Any] | None:
        """The latest published frame as JSON-ready data (None before the first)."""
        return None if self.latest is None else self.latest.frame.model_dump(mode="json")

    async def publish(
        self, recording: int, step: int, frame: Published, events: Sequence[Event], done: bool
    ) -> None:
        """Commit `events` and the frame (and, `done`, the end of the recording), then hand it out."""
        await self.recorder.commit(recording, step, [*events, Event("frame", frame.text)], done)
        self.latest = frame
        for listener in self._listeners:
            listener(frame)
