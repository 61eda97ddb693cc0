"""WS /ws/stream: frames arrive, the belief changes after an instruction, slow viewers lose stale frames."""

from __future__ import annotations

import asyncio
import json

import numpy as np
from frame_support import published_at
from server_support import AUTH

from server.stream import Hub, dequantise, quantise


def _belief(frame: dict) -> np.ndarray:
    return dequantise(frame["belief"], frame["belief_peak"]).reshape(frame["shape"])


def test_websocket_sees_the_belief_change_after_an_instruction_and_a_look(client):
    with client.websocket_connect("/ws/stream") as ws:
        first = json.loads(ws.receive_text())  # the latest frame, at once
        assert first["type"] == "frame" and first["shape"] == [10, 10] and first["instruction"] is None
        assert client.get("/healthz").json()["viewers"] == 1
        client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
        client.post("/api/robot/look", headers=AUTH)
        changed = json.loads(ws.receive_text())
        while changed["action"] != "LOOK":
            changed = json.loads(ws.receive_text())
    before, after = _belief(first), _belief(changed)
    assert after[2, 7] > 1.5 * before[2, 7]  # the floor cup it saw
    assert after[1, 1] < before[1, 1]  # the book beside it: seen, and not a cup
    assert changed["instruction"] == "the red cup"
    assert changed["entropy"] < first["entropy"] and "language" in changed["layers"]
    assert set(changed) >= {
        "step",
        "pose",
        "action",
        "belief",
        "layers",
        "cone",
        "fan",
        "detections",
        "entropy",
        "max_belief",
        "t",
    }


def test_websocket_streams_the_running_loop(client):
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    with client.websocket_connect("/ws/stream") as ws:
        steps = {json.loads(ws.receive_text())["step"] for _ in range(6)}
    client.post("/api/session/control", json={"action": "pause"}, headers=AUTH)
    assert len(steps) >= 4


def test_quantise_round_trip():
    p = np.random.default_rng(0).random((7, 5))
    text, peak = quantise(p)
    assert peak == p.max()
    assert np.allclose(dequantise(text, peak).reshape(7, 5), p, atol=peak / 255)
    assert quantise(np.zeros(3))[1] == 0.0


def test_a_slow_subscriber_keeps_only_the_newest_frames():
    async def scenario() -> tuple[list[int], int, list[int]]:
        hub = Hub(queue_size=2, max_rate_hz=None)
        slow, fast = hub.subscribe(), hub.subscribe()
        seen_fast = []
        for step in range(10):
            hub.publish(published_at(step))
            seen_fast.append((await fast.get()).frame.step)
        slow_seen = [(await slow.get()).frame.step, (await slow.get()).frame.step]
        return slow_seen, slow.dropped, seen_fast

    slow_seen, dropped, fast_seen = asyncio.run(scenario())
    assert slow_seen == [8, 9] and dropped == 8
    assert fast_seen == list(range(10))


def test_take_newest_drops_what_waited_before_it():
    async def scenario() -> tuple[int, int]:
        hub = Hub(queue_size=3, max_rate_hz=None)
        sub = hub.subscribe()
        for step in range(5):
            hub.publish(published_at(step))
        await sub.wait()
        return sub.take_newest().frame.step, sub.dropped

    assert asyncio.run(scenario()) == (4, 4)


def test_the_hub_paces_frames_and_sends_the_newest_when_the_interval_allows():
    async def scenario() -> list[int]:
        hub = Hub(queue_size=4, max_rate_hz=20.0)
        sub = hub.subscribe()
        frames = [published_at(step) for step in range(10)]
        for frame in frames:  # a burst far above 20 frames/s
            hub.publish(frame)
        got = [(await sub.get()).frame.step]
        got.append((await asyncio.wait_for(sub.get(), timeout=0.2)).frame.step)  # within 1/20 s
        return got

    assert asyncio.run(scenario()) == [0, 9]
