"""Set-of-Marks on the simulated robot's camera frames: one region per shaded object, on its map cell.

SimRobot draws objects as balls lit from above, so k-means cuts each into bands from its lit top
to its shadowed bottom; the proposer must give one region per ball, coloured by its lit side and
with its box's foot on the floor where the ball stands. Marks reach the map through the floor
plane (z = 0), which holds for objects on the floor; the shipped kitchen's other two cups float
at table and counter height, so their marks cannot be placed (the views of the shipped kitchen
below see none of them) and `FLOOR_KITCHEN` puts every object on the floor to test those too.
"""

from __future__ import annotations

import dataclasses

import pytest

from legs_core.perception.embeddings import LexicalEmbedder
from legs_core.perception.grounding import Grounding, OfflineGrounder, ground_frame
from legs_core.perception.regions import box_iou, colour_name
from legs_core.world import Pose, World, load_scene
from robot_bridge import Detection, LookResult, SimRobot

KITCHEN = load_scene("kitchen")
FLOOR_KITCHEN = dataclasses.replace(
    KITCHEN, objects=tuple(dataclasses.replace(o, height=0.0) for o in KITCHEN.objects)
)
CUP_FLOOR = KITCHEN.cell_index(*KITCHEN.object("cup_floor").cell)
RAISED_CUPS = {"cup_window", "cup_table"}


def look_from(world: World, pose: Pose) -> LookResult:
    return SimRobot(world.with_robot(pose)).look()


def marks_on_map(world: World, look: LookResult) -> tuple[Grounding, list[int]]:
    """'the red cup' grounded on the look's frame (offline, lexical), and the map cell of each mark."""
    frame = look.frames[0]
    grounder = OfflineGrounder(LexicalEmbedder())
    result, cells = ground_frame(
        frame.image,
        "the red cup",
        grounder,
        frame.intrinsics,
        frame.map_T_camera,
        world.cell_size,
        world.shape,
        False,
    )
    return result, cells.tolist()


def red_cups(world: World) -> dict[str, int]:
    return {o.id: world.cell_index(*o.cell) for o in world.objects if o.attributes.get("color") == "red"}


def mostly_inside(box: tuple[int, int, int, int], other: tuple[int, int, int, int]) -> bool:
    """At least half of `box` lies inside `other` (a floor square around the ball does not)."""
    ix = max(0, min(box[2], other[2]) - max(box[0], other[0]))
    iy = max(0, min(box[3], other[3]) - max(box[1], other[1]))
    return ix * iy >= 0.5 * (box[2] - box[0]) * (box[3] - box[1])


def in_clear_view(look: LookResult, detection: Detection) -> bool:
    """Wholly inside the frame, at least 8 pixels wide, and overlapping no other object's box."""
    height, width = look.frames[0].image.shape[:2]
    x0, _, x1, y1 = detection.bbox
    others = [d for d in look.detections if d is not detection]
    return (
        x0 > 0
        and x1 < width
        and y1 < height
        and x1 - x0 >= 8
        and all(box_iou(detection.bbox, d.bbox) == 0 for d in others)
    )


def test_a_shaded_ball_is_one_region_coloured_by_its_lit_side_on_its_cell() -> None:
    look = look_from(KITCHEN, Pose(3, 0, 0))
    (cup,) = [d for d in look.detections if d.object_id == "cup_floor"]
    result, cells = marks_on_map(KITCHEN, look)
    on_cup = [i for i, r in enumerate(result.regions) if mostly_inside(r.box, cup.bbox)]
    assert len(on_cup) == 1  # not the lit top, the middle band and the shadow as three
    (i,) = on_cup
    assert box_iou(result.regions[i].box, cup.bbox) > 0.7
    assert colour_name(result.regions[i].mean_rgb) == "red"
    assert cells[i] == CUP_FLOOR
    assert result.best == i


# near and far, ahead and to the side, facing each of the four ways
SHIPPED_VIEWS = [(3, 0, 0), (0, 0, 0), (5, 1, 0), (9, 1, 2), (6, 3, 3), (9, 5, 3), (8, 8, 3)]


@pytest.mark.parametrize("pose", SHIPPED_VIEWS)
def test_the_best_mark_for_the_red_cup_stands_on_the_floor_cups_cell(pose: tuple[int, int, int]) -> None:
    look = look_from(KITCHEN, Pose(*pose))
    assert not {d.object_id for d in look.detections} & RAISED_CUPS
    result, cells = marks_on_map(KITCHEN, look)
    assert result.best is not None and cells[result.best] == CUP_FLOOR


# views with two red cups (all on the floor here) in them, then with one, facing the other ways
FLOOR_VIEWS = [
    (5, 0, 1),
    (6, 0, 1),
    (7, 0, 1),
    (8, 0, 1),
    (0, 5, 0),
    (5, 6, 0),
    (8, 7, 2),
    (3, 8, 3),
    (1, 9, 0),
]


@pytest.mark.parametrize("pose", FLOOR_VIEWS)
def test_every_red_cup_in_view_has_a_red_mark_on_its_cell(pose: tuple[int, int, int]) -> None:
    look = look_from(FLOOR_KITCHEN, Pose(*pose))
    cups = red_cups(FLOOR_KITCHEN)
    clear = {cups[d.object_id] for d in look.detections if d.object_id in cups and in_clear_view(look, d)}
    assert clear
    result, cells = marks_on_map(FLOOR_KITCHEN, look)
    red_marks = {cells[i] for i, r in enumerate(result.regions) if colour_name(r.mean_rgb) == "red"}
    assert clear <= red_marks
    in_view = {cups[d.object_id] for d in look.detections if d.object_id in cups}
    assert result.best is not None and cells[result.best] in in_view


@pytest.mark.slow
@pytest.mark.parametrize("world", [KITCHEN, FLOOR_KITCHEN], ids=["shipped", "all-on-the-floor"])
def test_from_every_pose_that_sees_a_red_cup_on_the_floor_the_best_mark_is_on_one(world: World) -> None:
    cups = red_cups(world)
    placeable = {oid for oid in cups if world.object(oid).height == 0.0}
    misses, views = [], 0
    for pose in (Pose(x, y, h) for y in range(world.height) for x in range(world.width) for h in range(4)):
        if not world.is_free(pose.x, pose.y):
            continue
        look = look_from(world, pose)
        in_view = {d.object_id for d in look.detections if d.object_id in cups}
        clear = {d.object_id for d in look.detections if d.object_id in placeable and in_clear_view(look, d)}
        if not clear or in_view - placeable:
            continue
        views += 1
        result, cells = marks_on_map(world, look)
        if result.best is None or cells[result.best] not in {cups[oid] for oid in in_view}:
            misses.append(pose)
    assert views >= 30 and not misses
