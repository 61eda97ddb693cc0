"""The paper's simulated environments (section 4.3) as seeded scene generators: the one home of
random scenes, for the benches, the gymnasium environment and the tests.

The paper names five environments (small, small-ambiguous, medium, large, large-ambiguous) over
5x5, 10x10 and 20x20 grids and gives no further numbers; ours are documented here. Every room
has furniture (a chair, table, counter or shelf of one or two cells, whose tops objects stand on)
and a window and a door on its edge: the landmarks of the known map that place words name
("the cup on the table", "by the window"). Ambiguity is the number of look-alikes of the target
(same category and colour, which no detector tells apart) and how close they stand to it; other
distractors differ in category or colour. Obstacle cells are drawn at random; a layout in which
some object cannot be seen from a reachable pose is redrawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import VisionConfig
from ..domain import MOVES, pack_pose, transition_table
from ..observation import FanSensor
from ..world import Landmark, Pose, SceneObject, World

CATEGORIES = ("cup", "bottle", "book", "bowl", "plant", "box", "can", "phone")
COLORS = ("red", "blue", "green", "yellow", "white", "black")
FURNITURE = (("chair", 0.45), ("table", 0.75), ("counter", 0.9), ("shelf", 1.6))
FEATURES = ("window", "door")
ON_FURNITURE = 0.5  # the chance that an object stands on a free furniture top rather than the floor


@dataclass(frozen=True)
class EnvironmentSpec:
    name: str
    size: int
    lookalikes: int  # identical distractors of the target
    others: int  # distractors of another category or colour
    obstacle_density: float
    lookalike_radius: int | None  # look-alikes within this many cells of the target; None: anywhere
    max_steps: int
    furniture: int = 3  # pieces of furniture
    cell_size: float = 1.0


ENVIRONMENTS: dict[str, EnvironmentSpec] = {
    spec.name: spec
    for spec in (
        EnvironmentSpec("small", 5, 0, 2, 0.08, None, 100, furniture=2),
        EnvironmentSpec("small-ambiguous", 5, 2, 1, 0.08, 2, 100, furniture=2),
        EnvironmentSpec("medium", 10, 1, 3, 0.10, None, 200),
        EnvironmentSpec("large", 20, 1, 4, 0.10, None, 400, furniture=5),
        EnvironmentSpec("large-ambiguous", 20, 3, 3, 0.10, 4, 400, furniture=5),
    )
}
# Table 3 isolates planning (no human input): the medium room with nothing of the target's kind
# but the target, and three objects of other kinds that the detector confuses with it at the
# confusion rate (the paper's room has distractors too)
SOLVER_ENVIRONMENT = EnvironmentSpec("medium-unambiguous", 10, 0, 3, 0.10, None, 200)


def speed_environment(size: int) -> EnvironmentSpec:
    """`legs bench speed`'s room: a square of `size`, the target and three look-alikes."""
    return EnvironmentSpec(f"speed-{size}x{size}", size, 3, 0, 0.10, None, 10 * size, furniture=0)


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
    landmarks = _furniture(spec, obstacles, rng) + _features(n, rng)
    tops = {c: m.height for m in landmarks if m.height > 0 for c in m.cells}
    category, color = str(rng.choice(CATEGORIES)), str(rng.choice(COLORS))
    taken: set[tuple[int, int]] = set()

    def place(candidates: list[tuple[int, int]]) -> tuple[int, int]:
        open_tops = [c for c in candidates if c in tops and c not in taken]
        pool = (
            open_tops
            if open_tops and rng.random() < ON_FURNITURE
            else [c for c in candidates if c not in taken]
        )
        cell = pool[int(rng.integers(len(pool)))]
        taken.add(cell)
        return cell

    target_xy = place(free)

    def near(xy: tuple[int, int]) -> bool:
        r = spec.lookalike_radius
        return r is None or max(abs(xy[0] - target_xy[0]), abs(xy[1] - target_xy[1])) <= r

    objects = [SceneObject("target", target_xy, category, {"color": color}, tops.get(target_xy, 0.0))]
    for i in range(spec.lookalikes):
        near_cells = [c for c in free if near(c) and c not in taken]
        if not near_cells:
            break
        xy = place(near_cells)
        objects.append(SceneObject(f"lookalike_{i}", xy, category, {"color": color}, tops.get(xy, 0.0)))
    for i in range(spec.others):
        other_category, other_color = category, color
        while (other_category, other_color) == (category, color):
            other_category, other_color = str(rng.choice(CATEGORIES)), str(rng.choice(COLORS))
        xy = place(free)
        objects.append(
            SceneObject(f"other_{i}", xy, other_category, {"color": other_color}, tops.get(xy, 0.0))
        )
    robot_xy = next(c for c in (free[i] for i in rng.permutation(len(free))) if c not in taken)
    robot = Pose(robot_xy[0], robot_xy[1], int(rng.integers(4)))
    return World(
        spec.name, n, n, spec.cell_size, obstacles, tuple(objects), robot, "target", tuple(landmarks)
    )


def _furniture(spec: EnvironmentSpec, obstacles: np.ndarray, rng: np.random.Generator) -> list[Landmark]:
    """Pieces of one or two free cells, not touching each other."""
    n = spec.size
    used: set[tuple[int, int]] = set()
    pieces = []
    for _ in range(spec.furniture):
        for _attempt in range(20):
            x, y = int(rng.integers(n)), int(rng.integers(n))
            dx, dy = ((1, 0), (0, 1))[int(rng.integers(2))]
            cells = [(x, y)] + ([(x + dx, y + dy)] if rng.random() < 0.5 else [])
            ok = all(0 <= cx < n and 0 <= cy < n and not obstacles[cy, cx] for cx, cy in cells)
            if ok and not any(abs(cx - ux) <= 1 and abs(cy - uy) <= 1 for cx, cy in cells for ux, uy in used):
                name, height = FURNITURE[int(rng.integers(len(FURNITURE)))]
                pieces.append(Landmark(name, tuple(cells), height))
                used.update(cells)
                break
    return pieces


def _features(n: int, rng: np.random.Generator) -> list[Landmark]:
    """A window and a door, each on a different edge cell of the room."""
    edge = sorted({(x, y) for x in range(n) for y in range(n) if x in (0, n - 1) or y in (0, n - 1)})
    picks = rng.choice(len(edge), size=len(FEATURES), replace=False)
    return [Landmark(name, (edge[int(i)],)) for name, i in zip(FEATURES, picks, strict=True)]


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
    the robot at the door facing in, so that all five are in view or near it (paper section 4.3).
    Two cups stand on furniture (a table and a counter), one on the floor."""
    cups = [(4, 5), (6, 6), (5, 3)]
    landmarks = (
        Landmark("table", ((4, 5), (4, 6)), 0.75),
        Landmark("counter", ((6, 6), (7, 6)), 0.9),
        Landmark("shelf", ((7, 4),), 1.6),
        Landmark("chair", ((3, 7),), 0.45),
        Landmark("window", ((9, 5),)),
        Landmark("door", ((0, 5),)),
    )
    objects = [
        SceneObject("target", cups[0], "cup", {"color": "red"}, 0.75),
        SceneObject("lookalike_0", cups[1], "cup", {"color": "red"}, 0.9),
        SceneObject("lookalike_1", cups[2], "cup", {"color": "red"}, 0.0),
        SceneObject("other_0", (7, 4), "bottle", {"color": "green"}, 1.6),
        SceneObject("other_1", (3, 7), "book", {"color": "blue"}, 0.45),
    ]
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[0, 0:3] = obstacles[9, 6:9] = True
    return World(
        "entropy-ablation", 10, 10, 1.0, obstacles, tuple(objects), Pose(2, 5, 0), "target", landmarks
    )
