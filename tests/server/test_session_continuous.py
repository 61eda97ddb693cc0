"""Continuous mode (issue 12): a new episode is built completely before it is swapped in, so no
published frame ever shows an episode without the instruction it carried over."""

from __future__ import annotations

import itertools
import time

from server_support import AUTH


def test_no_frame_of_a_continuous_search_lacks_its_carried_instruction(client):
    published = []
    client.app.state.session.add_listener(published.append)  # every frame, none dropped by pacing
    client.patch("/api/session/settings", json={"continuous": True, "pause_after_find_s": 0.0}, headers=AUTH)
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    client.post("/api/session/control", json={"action": "start"}, headers=AUTH)
    deadline = time.time() + 120
    while len({p.frame.recording for p in published}) < 3:  # two episodes after the first
        assert time.time() < deadline, "continuous mode did not start new episodes"
        time.sleep(0.05)
    client.post("/api/session/control", json={"action": "pause"}, headers=AUTH)
    frames = [p.frame for p in published]
    first = next(i for i, f in enumerate(frames) if f.instruction is not None)
    assert all(f.instructions == ["the red cup"] and "language" in f.layers for f in frames[first:])
    starts = [f for prev, f in itertools.pairwise(frames) if f.recording != prev.recording]
    assert all(f.step == 0 and f.status == "running" and f.found is None for f in starts)
