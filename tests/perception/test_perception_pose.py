"""Pointing: synthetic skeletons with known geometry, and the real frames of ../shared/data/pointing."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from perception_synthetic import (
    CAMERA,
    CUPS,
    INTRINSICS,
    PERSON_FEET,
    cup_pixels,
    person_landmarks,
    skeleton_of,
)

from legs_core.config import GestureConfig
from legs_core.observation.gesture import angle_between, cell_points, gesture_loglik
from legs_core.perception.camera import CameraPose, Intrinsics
from legs_core.perception.cli import main_gesture
from legs_core.perception.landmarks import Skeleton
from legs_core.perception.pose import (
    NoGesture,
    Pointing,
    PoseError,
    point_from_frame,
    pointing_from_skeleton,
    score_candidates,
)
from legs_core.world import World

REPO = Path(__file__).resolve().parents[2]
POINTING_DATA = REPO.parent / "shared" / "data" / "pointing"  # ../shared/data/pointing from the repo root
FRAMES = sorted(POINTING_DATA.glob("*_color.png"))
needs_frames = pytest.mark.skipif(not FRAMES, reason=f"real pointing frames not found in {POINTING_DATA}")


@pytest.mark.parametrize("arm", ["left", "right"])
@pytest.mark.parametrize("target", range(len(CUPS)))
@pytest.mark.parametrize("posed", [True, False])
def test_chosen_candidate_is_the_one_pointed_at(arm: str, target: int, posed: bool) -> None:
    skeleton = skeleton_of(person_landmarks(PERSON_FEET, CUPS[target], arm))
    result = pointing_from_skeleton(skeleton, INTRINSICS, camera_pose=CAMERA if posed else None)
    assert isinstance(result, Pointing)
    assert result.arm.side == arm and result.arm.confidence > 0.6
    scores = score_candidates(result, cup_pixels(), INTRINSICS)
    assert int(np.argmax(scores.probability)) == target
    assert scores.probability.sum() == pytest.approx(1.0)
    # the floor under each candidate pixel is found where the cup stands (unposed, the floor through
    # the soles lies 2-3 cm above the true floor, which moves far points by about 0.1 m)
    floor_points = CAMERA.to_map(scores.floor_points)
    np.testing.assert_allclose(floor_points[:, :2], CUPS[:, :2], atol=1e-6 if posed else 0.15)


def test_map_cone_has_the_wrist_as_apex_and_aims_at_the_target() -> None:
    points = person_landmarks(PERSON_FEET, CUPS[0], "right")
    result = pointing_from_skeleton(skeleton_of(points), INTRINSICS, camera_pose=CAMERA)
    assert isinstance(result, Pointing) and result.cone_map is not None
    np.testing.assert_allclose(result.cone_map.apex, points[16], atol=1e-6)
    eye_vector = CAMERA.directions_to_map(result.vectors["eye"])
    assert np.degrees(angle_between(eye_vector, CUPS[0] - points[16])) < 0.5  # eye-rooted pointing
    # the cone's axis passes closer to the target than to any other cup
    offs = angle_between(CUPS - result.cone_map.apex, result.cone_map.axis[None, :])
    assert int(np.argmin(offs)) == 0


@pytest.mark.parametrize("target", range(len(CUPS)))
def test_map_cone_is_the_gesture_observation_of_the_pomdp(target: int) -> None:
    """The map-frame cone plugs into legs_core's Eq. 6 and favours the target's cell over the others'."""
    world = World.from_dict(
        {
            "size": [10, 10],
            "cell_size": 0.5,
            "robot": {"x": 0, "y": 0},
            "objects": [
                {"id": f"cup{i}", "cell": [int(x / 0.5), int(y / 0.5)], "category": "cup"}
                for i, (x, y, _) in enumerate(CUPS)
            ],
        }
    )
    skeleton = skeleton_of(person_landmarks(PERSON_FEET, CUPS[target], "right" if target < 2 else "left"))
    result = pointing_from_skeleton(skeleton, INTRINSICS, camera_pose=CAMERA)
    assert isinstance(result, Pointing) and result.cone_map is not None
    loglik = gesture_loglik(result.cone_map, cell_points(world), world.shape)
    cup_logliks = [loglik[o.cell[1], o.cell[0]] for o in world.objects]
    assert int(np.argmax(cup_logliks)) == target


def depth_image(points_map: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """A metric depth image (0 = no reading) with each landmark's true depth around its pixel."""
    depth = np.zeros((INTRINSICS.height, INTRINSICS.width))
    truth = CAMERA.to_camera(points_map)
    for (u, v), z in zip(np.round(skeleton.pixels).astype(int), truth[:, 2], strict=True):
        depth[v - 1 : v + 2, u - 1 : u + 2] = z
    return depth


def test_cone_opening_grows_with_the_spread_of_the_vectors() -> None:
    """Eq. 6: sigma_g follows the spread of the vectors (landmarks placed by depth, as measured)."""
    cfg = GestureConfig(sigma_min_deg=1.0)
    base = person_landmarks(PERSON_FEET, CUPS[1], "right")
    wrist = base[16]
    back = (base[12] - wrist) / np.linalg.norm(base[12] - wrist)
    base[14] = wrist + 0.29 * back  # elbow, eye and nose on the shoulder-wrist line: no spread
    base[5] = wrist + 0.75 * back
    base[0] = wrist + 0.8 * back
    sideways = np.cross(back, [0.0, 0.0, 1.0])
    spreads, sigmas = [], []
    for offset in (0.0, 0.03, 0.06, 0.12):
        points = base.copy()
        points[14] += offset * sideways  # the elbow off the line one way, the eye the other
        points[5] -= offset * sideways
        skeleton = skeleton_of(points)
        depth = depth_image(points, skeleton)
        result = pointing_from_skeleton(skeleton, INTRINSICS, depth=depth, camera_pose=CAMERA, cfg=cfg)
        assert isinstance(result, Pointing) and result.lift == "depth"
        spreads.append(result.cone.spread)
        sigmas.append(result.cone.sigma)
    assert spreads[0] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(spreads) > 0)
    assert np.all(np.diff(sigmas) > 0)


def test_hanging_arms_are_no_gesture() -> None:
    result = pointing_from_skeleton(skeleton_of(person_landmarks(PERSON_FEET, None)), INTRINSICS)
    assert isinstance(result, NoGesture)
    assert "no arm extended" in result.reason


def test_a_frame_without_a_person_is_no_gesture() -> None:
    frame = np.full((360, 640, 3), 200, np.uint8)
    result = point_from_frame(frame)
    assert isinstance(result, NoGesture) and result.reason == "no person found"


def test_bad_frames_and_intrinsics_are_named() -> None:
    with pytest.raises(PoseError, match="RGB uint8"):
        point_from_frame(np.zeros((10, 10), np.uint8))
    with pytest.raises(PoseError, match="intrinsics are for 1280x720"):
        point_from_frame(np.zeros((360, 640, 3), np.uint8), INTRINSICS)


def test_depth_places_the_landmarks_where_they_are() -> None:
    points = person_landmarks(PERSON_FEET, CUPS[2], "left")
    skeleton = skeleton_of(points)
    truth = CAMERA.to_camera(points)
    depth = depth_image(points, skeleton)
    small_body = dataclasses.replace(skeleton, world=skeleton.world * 0.8)  # body model 20% too small
    result = pointing_from_skeleton(small_body, INTRINSICS, depth=depth)
    assert isinstance(result, Pointing) and result.lift == "depth"
    np.testing.assert_allclose(result.wrist, truth[15], atol=0.02)


def test_a_broken_pose_model_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "bad.task"
    bad.write_bytes(b"not a zip")
    with pytest.raises(PoseError, match="MediaPipe cannot load it"):
        point_from_frame(np.zeros((36, 64, 3), np.uint8), model_path=bad)


@needs_frames
@pytest.mark.parametrize("frame", FRAMES, ids=lambda p: p.name)
def test_real_frames_point_from_the_wrist_to_the_floor(frame: Path) -> None:
    from legs_core.perception.draw import read_rgb

    k = Intrinsics.load(POINTING_DATA / "intrinsics.json")
    result = point_from_frame(read_rgb(frame), k)
    assert isinstance(result, Pointing), result
    assert result.arm.confidence > 0.6
    wrist_px = result.skeleton.pixels[16 if result.arm.side == "right" else 15]
    np.testing.assert_allclose(k.project(result.wrist[None])[0], wrist_px, atol=3.0)  # apex: the wrist
    assert result.floor.height(result.wrist) > 0.3  # the wrist is above the floor...
    assert result.cone.axis @ result.floor.normal < 0  # ...and the ray goes down
    assert result.floor_hit is not None
    hit_px = k.project(result.floor_hit[None])[0]
    assert hit_px[1] > wrist_px[1]  # in the image, it meets the floor below the wrist
    assert 0 <= hit_px[0] < k.width and 0 <= hit_px[1] < k.height


@needs_frames
def test_gesture_command_writes_json_and_the_annotated_frame(tmp_path: Path, capsys) -> None:
    out = tmp_path / "annotated.png"
    pose = tmp_path / "pose.json"
    pose.write_text(
        json.dumps(
            {"matrix": CameraPose.looking_at(np.array([0, 0, 2.5]), np.array([0, 4, 0])).matrix.tolist()}
        )
    )
    code = main_gesture(
        [
            str(FRAMES[0]),
            "--intrinsics",
            str(POINTING_DATA / "intrinsics.json"),
            "--json",
            "--candidates",
            "425,520",
            "592,487",
            "760,478",
            "931,515",
            "--annotate",
            str(out),
            "--camera-pose",
            str(pose),
        ]
    )
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["result"] == "pointing"
    assert len(report["landmarks"]) == 33
    assert set(report["representations"]) == {"eye", "nose", "shoulder", "elbow", "cone"}
    assert "cone_map" in report
    assert sum(c["probability"] for c in report["candidates"]) == pytest.approx(1.0, abs=1e-3)
    from legs_core.perception.draw import read_rgb

    annotated = read_rgb(out)
    assert annotated.shape == (720, 1280, 3)
    assert np.abs(annotated.astype(int) - read_rgb(FRAMES[0]).astype(int)).sum() > 0


def test_gesture_command_names_a_missing_image(tmp_path: Path, capsys) -> None:
    assert main_gesture([str(tmp_path / "nope.png")]) == 2
    assert "nope.png: no such image file" in capsys.readouterr().err
