"""The paper's simulated environments (section 4.3) as seeded scene generators.

The paper names five environments (small, small-ambiguous, medium, large, large-ambiguous) over
5x5, 10x10 and 20x20 grids and gives no further numbers; ours are documented here. Ambiguity is
the number of look-alikes of the target (same category and colour, which the robot's detector
cannot tell apart) and how close they stand to it; other distractors differ in category or colour.
Objects stand on the floor or on furniture (heights below), which gives spatial words ("on the
table") and 3D pointing something to work with. Obstacle cells are drawn at random; a layout in
which some object cannot be reached is redrawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import VisionConfig
from ..domain import MOVES, pack_pose, transition_table
from ..observation import FanSensor
from ..world import PLACES, Pose, SceneObject, World

CATEGORIES = ("cup", "bottle", "book", "bowl", "plant", "box", "can", "phone")
COLORS = ("red", "blue", "green", "yellow", "white", "black")


@dataclass(frozen=True)
class EnvironmentSpec:
    name: str
    size: int
    lookalikes: int  # identical distractors of the target
    others: int  # distractors of another category or colour
    obstacle_density: float
    lookalike_radius: int | None  # look-alikes within this many cells of the target; None: anywhere
    max_steps: int
    cell_size: float = 1.0


ENVIRONMENTS: dict[str, EnvironmentSpec] = {
    spec.name: spec
    for spec in (
        EnvironmentSpec("small", 5, 0, 2, 0.08, None, 100),
        EnvironmentSpec("small-ambiguous", 5, 2, 1, 0.08, 2, 100),
        EnvironmentSpec("medium", 10, 1, 3, 0.10, None, 200),
        EnvironmentSpec("large", 20, 1, 4, 0.10, None, 400),
        EnvironmentSpec("large-ambiguous", 20, 3, 3, 0.10, 4, 400),
    )
}
# Table 3 isolates planning (no human input): the medium room with nothing that looks like the
# target, so that success measures search, not a coin flip between look-alikes.
SOLVER_ENVIRONMENT = EnvironmentSpec("medium-unambiguous", 10, 0, 3, 0.10, None, 200)


def generate(spec: EnvironmentSpec, rng: np.random.Generator, vision: VisionConfig | None = None) -> World:
    """A random scene of `spec`; every object's cell can be seen from some reachable pose."""
    for _ in range(100):
        world = _draw(spec, rng)
        if _all_visible(world, vision or VisionConfig()):
            return world
    raise RuntimeError(f"could not lay out a connected {spec.name} scene in 100 draws")


def _draw(spec: EnvironmentSpec, rng: np.random.Generator) -> World:
    n = spec.size
    obstacles = rng.random((n, n)) < spec.obstacle_density
    free = [(int(x), int(y)) for y, x in zip(*np.nonzero(~obstacles), strict=True)]
    order = rng.permutation(len(free))
    target_xy = free[order[0]]
    rest = [free[i] for i in order[1:]]
    category, color = str(rng.choice(CATEGORIES)), str(rng.choice(COLORS))

    def near(xy: tuple[int, int]) -> bool:
        r = spec.lookalike_radius
        return r is None or max(abs(xy[0] - target_xy[0]), abs(xy[1] - target_xy[1])) <= r

    lookalike_cells = [xy for xy in rest if near(xy)][: spec.lookalikes]
    rest = [xy for xy in rest if xy not in lookalike_cells]
    objects = [_object("target", target_xy, category, color, rng)]
    objects += [_object(f"lookalike_{i}", xy, category, color, rng) for i, xy in enumerate(lookalike_cells)]
    for i, xy in enumerate(rest[: spec.others]):
        other_category, other_color = category, color
        while (other_category, other_color) == (category, color):
            other_category, other_color = str(rng.choice(CATEGORIES)), str(rng.choice(COLORS))
        objects.append(_object(f"other_{i}", xy, other_category, other_color, rng))
    robot_xy = rest[spec.others]
    robot = Pose(robot_xy[0], robot_xy[1], int(rng.integers(4)))
    return World(spec.name, n, n, spec.cell_size, obstacles, tuple(objects), robot, "target")


def _object(
    oid: str, xy: tuple[int, int], category: str, color: str, rng: np.random.Generator
) -> SceneObject:
    _, height = PLACES[int(rng.integers(len(PLACES)))]
    return SceneObject(oid, xy, category, {"color": color}, height)


def _all_visible(world: World, vision: VisionConfig) -> bool:
    """Every object's cell lies in the fan of some pose reachable from the robot's start."""
    table = transition_table(world)
    start = pack_pose(world, world.robot)
    seen = {start}
    frontier = [start]
    while frontier:
        pose = frontier.pop()
        for a in MOVES:
            nxt = int(table[pose, a])
            if nxt not in seen:
                seen.add(nxt)
                frontier.append(nxt)
    sensor = FanSensor(world, vision)
    visible = set()
    for pose in seen:
        visible.update(sensor.fan(pose)[0].tolist())
    return all(world.cell_index(*o.cell) in visible for o in world.objects)


def entropy_scene() -> World:
    """The entropy ablation's room: 10x10, five objects of which three are identical red cups,
    the robot at the door facing in, so that all five are in view or near it (paper section 4.3)."""
    cups = [(4, 5), (6, 6), (5, 3)]
    objects = [
        SceneObject("target", cups[0], "cup", {"color": "red"}, 0.75),
        SceneObject("lookalike_0", cups[1], "cup", {"color": "red"}, 0.75),
        SceneObject("lookalike_1", cups[2], "cup", {"color": "red"}, 0.0),
        SceneObject("other_0", (7, 4), "bottle", {"color": "green"}, 0.9),
        SceneObject("other_1", (3, 7), "book", {"color": "blue"}, 0.45),
    ]
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[0, 0:3] = obstacles[9, 6:9] = True
    return World("entropy-ablation", 10, 10, 1.0, obstacles, tuple(objects), Pose(2, 5, 0), "target")
