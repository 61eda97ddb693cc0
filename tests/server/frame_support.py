"""Frames for tests of what carries them (the hub, the scene view): real `Frame`s of a real world."""

from __future__ import annotations

import numpy as np

from legs_core.config import VisionConfig
from legs_core.world import World, load_scene
from server.frame import Frame, FramePlan, Published
from server.stream import quantise


def frame_at(
    step: int, world: World | None = None, belief: np.ndarray | None = None, **fields: object
) -> Frame:
    """A frame of `world` (the kitchen) at `step`, uniform belief unless given."""
    world = world or load_scene("kitchen")
    p = np.full(world.shape, 1.0 / world.shape[0] / world.shape[1]) if belief is None else belief
    text, peak = quantise(p)
    values: dict[str, object] = {
        "t": 0.0,
        "recording": 1,
        "step": step,
        "status": "paused",
        "shape": world.shape,
        "pose": (world.robot.x, world.robot.y, world.robot.heading),
        "action": None,
        "outcome": None,
        "belief": text,
        "belief_peak": peak,
        "layers": {},
        "layer": "belief",
        "cone": None,
        "fan": [],
        "detections": [],
        "entropy": float(np.log(p.size)),
        "max_belief": float(p.max()),
        "max_cell": int(p.argmax()),
        "found": None,
        "instruction": None,
        "instructions": [],
        "grounder": None,
        "marks": None,
        "solver": "pouct",
        "plan": FramePlan(simulations=0, depth=0, seconds=0.0, values={}),
        "error": None,
        "target": None,
        "target_belief": None,
    }
    return Frame(**(values | fields))  # type: ignore[arg-type]


def published_at(step: int, world: World | None = None) -> Published:
    world = world or load_scene("kitchen")
    return Published.of(
        frame_at(step, world), world=world, vision=VisionConfig(), history=(), look=None, grounding=None
    )
