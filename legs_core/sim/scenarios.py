"""Seeded scene generators for simulation and benchmarks."""

from __future__ import annotations

import numpy as np

from ..world import Pose, SceneObject, World

TARGET = SceneObject("target", (0, 0), "cup", {"color": "red"}, 0.8)


def random_scene(
    width: int,
    height: int,
    rng: np.random.Generator,
    n_distractors: int = 3,
    obstacle_density: float = 0.1,
    cell_size: float = 1.0,
) -> World:
    """A scene with one target, `n_distractors` look-alikes of it and random obstacle cells.

    Cells are drawn without replacement, so nothing overlaps; the robot starts facing east.
    """
    n_cells = width * height
    n_obstacles = round(obstacle_density * n_cells)
    cells = rng.choice(n_cells, size=n_obstacles + n_distractors + 2, replace=False)
    obstacles = np.zeros((height, width), dtype=bool)
    obstacles.flat[cells[:n_obstacles]] = True
    placed = [(int(c % width), int(c // width)) for c in cells[n_obstacles:]]
    objects = [SceneObject("target", placed[0], TARGET.category, TARGET.attributes, TARGET.height)]
    objects += [
        SceneObject(f"distractor_{i}", xy, TARGET.category, TARGET.attributes, TARGET.height)
        for i, xy in enumerate(placed[1:-1])
    ]
    robot = Pose(*placed[-1], 0)
    return World(
        f"random-{width}x{height}", width, height, cell_size, obstacles, tuple(objects), robot, "target"
    )
