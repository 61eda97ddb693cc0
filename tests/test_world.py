import numpy as np
import pytest

from legs_core.config import LegsConfig
from legs_core.domain import MOVES, Action, pack_pose, transition, transition_table, unpack_pose
from legs_core.sim.scenarios import EnvironmentSpec, generate
from legs_core.world import Pose, SceneError, World, example_scenes, load_scene

VALID = {
    "name": "t",
    "size": [4, 3],
    "obstacles": [[1, 1]],
    "objects": [
        {"id": "cup", "cell": [3, 2], "category": "cup", "attributes": {"color": "red"}, "height": 0.5}
    ],
    "robot": {"x": 0, "y": 0, "heading": 1},
    "target": "cup",
}


def with_change(path: str, value: object) -> dict:
    data = {**VALID, "objects": [dict(VALID["objects"][0])], "robot": dict(VALID["robot"])}
    node = data
    *parents, leaf = path.split(".")
    for part in parents:
        node = node[int(part)] if part.isdigit() else node[part]
    node[leaf] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("objects.0.cell", [1, 1], "objects.0.cell: object 'cup' is on an obstacle"),
        ("objects.0.cell", [4, 0], "objects.0.cell: [4, 0] is outside the 4x3 map"),
        ("robot.x", 9, "robot: pose [9, 0] is outside"),
        ("robot.heading", 7, "robot.heading"),
        ("colour", "red", "colour: Extra inputs are not permitted"),
        ("objects.0.shape", "round", "objects.0.shape: Extra inputs are not permitted"),
        ("target", "mug", "target: 'mug' is not the id of an object"),
        ("size", [0, 3], "size must be at least"),
        ("obstacles", [[0, 5]], "obstacles.0: cell [0, 5] is outside"),
        ("cell_size", -1, "cell_size"),
    ],
)
def test_bad_scene_is_rejected_naming_the_field(path: str, value: object, message: str) -> None:
    with pytest.raises(SceneError) as err:
        World.from_dict(with_change(path, value), source="bad.yaml")
    assert message in str(err.value)
    assert str(err.value).startswith("bad.yaml: ")


def test_missing_field_and_unparsable_file_are_named(tmp_path) -> None:
    data = {k: v for k, v in VALID.items() if k != "robot"}
    with pytest.raises(SceneError, match="robot: Field required"):
        World.from_dict(data)
    broken = tmp_path / "broken.yaml"
    broken.write_text("size: [3, 3\n")
    with pytest.raises(SceneError, match=r"broken\.yaml: not valid yaml"):
        World.load(broken)
    with pytest.raises(SceneError, match="unknown scene 'nowhere'"):
        load_scene("nowhere")


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_scene_round_trips_through_a_file(tmp_path, suffix: str) -> None:
    world = World.from_dict(VALID)
    path = tmp_path / f"scene{suffix}"
    world.save(path)
    again = World.load(path)
    assert again.to_dict() == world.to_dict()
    assert again.object("cup").description == "red cup"
    assert again.object("cup").height == 0.5
    assert again.target_cell == 2 * 4 + 3


def test_shipped_scenes_load() -> None:
    names = example_scenes()
    assert {"kitchen", "office"} <= set(names)
    for name in names:
        world = load_scene(name)
        assert world.target is not None and world.target_cell is not None


def test_a_static_view_keeps_the_map_and_hides_the_objects() -> None:
    world = World.from_dict(
        {
            **VALID,
            "landmarks": [
                {"name": "table", "cells": [[3, 2]], "height": 0.75},
                {"name": "window", "cells": [[0, 0]]},
            ],
        }
    )
    view = world.static_view()
    assert view.objects == () and view.target is None and view.landmarks == world.landmarks
    assert (view.obstacles == world.obstacles).all() and view.robot == world.robot
    assert view.height_map()[2, 3] == 0.75 and view.height_map()[0, 0] == 0.0
    assert World.from_dict(world.to_dict()).landmarks == world.landmarks


def test_primitives_move_in_the_robot_frame() -> None:
    world = World.from_dict({**VALID, "obstacles": []})
    start = Pose(1, 1, 1)  # facing +y
    assert transition(world, start, Action.FORWARD) == Pose(1, 2, 1)
    assert transition(world, start, Action.BACKWARD) == Pose(1, 0, 1)
    assert transition(world, start, Action.TURN_LEFT) == Pose(1, 1, 2)
    assert transition(world, start, Action.TURN_RIGHT) == Pose(1, 1, 0)
    assert transition(world, start, Action.LOOK) == start
    assert transition(world, Pose(1, 2, 1), Action.FORWARD) == Pose(1, 2, 1)  # the map's edge


def test_transitions_never_enter_obstacles_or_leave_the_map() -> None:
    for seed in range(5):
        world = generate(EnvironmentSpec("dense", 9, 1, 1, 0.3, None, 50), np.random.default_rng(seed))
        table = transition_table(world)
        for index in range(table.shape[0]):
            here = unpack_pose(world, index)
            for a in MOVES:
                nxt = unpack_pose(world, table[index, a])
                assert world.in_bounds(nxt.x, nxt.y)
                if world.is_free(here.x, here.y):
                    assert world.is_free(nxt.x, nxt.y)
                assert table[index, a] == pack_pose(world, transition(world, here, a))


def test_config_round_trip_and_unknown_fields() -> None:
    cfg = LegsConfig().replace(planner={"num_sims": 77}, fusion={"w_g": 0.0})
    again = LegsConfig.from_dict(cfg.to_dict())
    assert again == cfg and again.planner.num_sims == 77
    with pytest.raises(ValueError, match="unknown field"):
        LegsConfig.from_dict({"planner": {"sims": 3}})
    with pytest.raises(ValueError, match="unknown config group"):
        LegsConfig.from_dict({"planer": {}})
