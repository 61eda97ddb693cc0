"""Turning operator input into observations with the engine's models (no formulas live here).

- Language: kappa per scene object from `legs_core.perception.embeddings.similarity`, with the
  MiniLM sentence embeddings when they are installed; otherwise, or when the operator turns the
  embeddings off, its lexical word-overlap backend, reported as the "lexical fallback". Either
  way Eq. 5 is `legs_core.observation.language_loglik`.
- A pointing ray drawn on the map becomes a gesture cone through `gesture_cone` (Eq. 6) with all
  vectors along the drawn direction, so its opening is the configured minimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legs_core.config import LegsConfig
from legs_core.observation import (
    GestureCone,
    cell_points,
    gesture_cone,
    gesture_loglik,
    kappa_map,
    language_loglik,
)
from legs_core.perception import embeddings
from legs_core.world import World

WRIST_HEIGHT_M = 1.3  # an adult's pointing hand, when the operator draws a ray on the map


@dataclass(frozen=True)
class Grounding:
    """kappa per object id and which grounder produced it."""

    kappa: dict[str, float]
    grounder: str


def embedder(use_embeddings: bool) -> embeddings.Embedder:
    """The sentence-embedding model (loaded once; blocking) or the lexical fallback."""
    return embeddings.default_embedder() if use_embeddings else embeddings.LexicalEmbedder()


def ground_utterance(world: World, utterance: str, use_embeddings: bool) -> Grounding:
    """kappa of each scene object for `utterance`; blocking (the embedding model may load)."""
    model = embedder(use_embeddings)
    scores = embeddings.similarity(utterance, [o.description for o in world.objects], model)
    name = "lexical fallback (word overlap)" if isinstance(model, embeddings.LexicalEmbedder) else model.name
    return Grounding({o.id: float(k) for o, k in zip(world.objects, scores, strict=True)}, name)


def language_layer(world: World, grounding: Grounding, cfg: LegsConfig) -> np.ndarray:
    """(H, W) log P_l of Eq. 5 from per-object kappa."""
    by_cell = {world.cell_index(*world.object(oid).cell): k for oid, k in grounding.kappa.items()}
    return language_loglik(kappa_map(world.shape, by_cell, cfg.language), cfg.language)


def drawn_ray_cone(
    world: World,
    origin: tuple[float, float],
    direction: tuple[float, float],
    cfg: LegsConfig,
    wrist_height: float = WRIST_HEIGHT_M,
) -> GestureCone:
    """The cone of a person at `origin` (metres) pointing along `direction` on the map.

    The ray aims at the point `origin + direction` at the height of what stands in that cell
    (an object's top, else the floor), as a person points at a thing rather than at the horizon.
    """
    start = np.array([origin[0], origin[1], wrist_height])
    end_xy = np.array(origin) + np.array(direction)
    cx, cy = int(end_xy[0] // world.cell_size), int(end_xy[1] // world.cell_size)
    height = world.height_map()[cy, cx] if world.in_bounds(cx, cy) else 0.0
    axis = np.array([end_xy[0], end_xy[1], height]) - start
    vectors = {"eye": axis, "shoulder": axis, "elbow": axis}
    return gesture_cone(start, vectors, cfg.gesture)


def gesture_layer(world: World, cone: GestureCone) -> np.ndarray:
    """(H, W) log P_g of Eq. 6 for the cone."""
    return gesture_loglik(cone, cell_points(world), world.shape)
