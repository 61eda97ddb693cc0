"""The pointing ray in 3D from one frame: depth from the arm's foreshortening, the depth-plane
opening of the cone, the three real frames labelled by eye, and what `legs gesture` reports."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from perception_synthetic import CAMERA, INTRINSICS, PERSON_FEET, person_landmarks, skeleton_of

from legs_core.observation.gesture import GestureCone, angle_between, gesture_cone, gesture_loglik, unit
from legs_core.perception.camera import Intrinsics
from legs_core.perception.cli import main_gesture
from legs_core.perception.landmarks import ARMS, Skeleton
from legs_core.perception.lift import lift_skeleton
from legs_core.perception.pose import (
    DEFAULT_GESTURE,
    Pointing,
    point_from_frame,
    pointing_from_skeleton,
    pointing_vectors,
    quiet_native_logs,
    score_candidates,
)

REPO = Path(__file__).resolve().parents[2]
POINTING_DATA = REPO.parent / "shared" / "data" / "pointing"
CUP_PIXELS = ["425,520", "592,487", "760,478", "931,515"]  # cups A-D, data/pointing/README.md
# Labelled by eye (which cup, how sure): t1 the right arm reaches out to her right and down, in line
# with the outer left cup A in the image (sure, about 0.8); t2 she turns to her left and points
# across her body with the right arm, down to the outer right cup D (fairly sure, about 0.65; the
# inner cup C lies nearly straight below the hand); t3 as t1, the hand farther out (sure, about 0.85).
LABELS = {"0126_t1_color.png": 0, "0126_t2_color.png": 3, "0126_t3_color.png": 0}
needs_frames = pytest.mark.skipif(
    not all((POINTING_DATA / name).is_file() for name in LABELS), reason=f"no frames in {POINTING_DATA}"
)


def flattened(skeleton: Skeleton, side: str, keep: float = 0.3) -> Skeleton:
    """The skeleton as MediaPipe reports an arm reaching toward the camera: the arm's world depth
    relative to its shoulder shrunk to `keep` of the truth (its weakest axis)."""
    shoulder, elbow, wrist, _ = ARMS[side]
    world = skeleton.world.copy()
    arm = [elbow, wrist, *(range(17, 23))]
    world[arm, 2] = world[shoulder, 2] + keep * (world[arm, 2] - world[shoulder, 2])
    return Skeleton(skeleton.pixels, skeleton.visibility, world, skeleton.image_size)


def true_axis(points_map: np.ndarray, side: str) -> np.ndarray:
    """The cone's axis from the true landmarks, camera frame."""
    cam = CAMERA.to_camera(points_map)
    return gesture_cone(cam[ARMS[side][2]], pointing_vectors(cam, side), DEFAULT_GESTURE).axis


@pytest.mark.parametrize("posed", [True, False])
def test_an_arm_reaching_toward_the_camera_points_toward_it(posed: bool) -> None:
    target = np.array([2.3, 0.6, 0.0])  # on the floor 2.6 m in front of her, near the camera
    points = person_landmarks(PERSON_FEET, target, "right")
    skeleton = flattened(skeleton_of(points), "right")
    result = pointing_from_skeleton(skeleton, INTRINSICS, camera_pose=CAMERA if posed else None)
    assert isinstance(result, Pointing) and result.lift == "foreshortening"
    truth = true_axis(points, "right")
    assert truth[2] < -0.5  # the arm really points toward the camera
    assert np.degrees(angle_between(result.cone.axis, truth)) < (3.0 if posed else 8.0)
    assert result.cone.axis[2] < -0.45
    for name, vector in result.vectors.items():
        assert vector[2] < -0.2, name  # all four vectors point toward the camera, as the arm does
        assert np.degrees(angle_between(vector, result.cone.axis)) < 25.0, name
    # MediaPipe's own depth, kept (the body placed, the arm not rebuilt), flattens the ray
    kept = lift_skeleton(skeleton, INTRINSICS, None, CAMERA.floor() if posed else None).points
    flat_axis = gesture_cone(kept[16], pointing_vectors(kept, "right"), DEFAULT_GESTURE).axis
    assert np.degrees(angle_between(flat_axis, truth)) > 15.0


def test_posed_cone_meets_the_floor_at_the_target() -> None:
    target = np.array([2.3, 0.6, 0.0])
    points = person_landmarks(PERSON_FEET, target, "right")
    result = pointing_from_skeleton(flattened(skeleton_of(points), "right"), INTRINSICS, camera_pose=CAMERA)
    assert isinstance(result, Pointing) and result.floor_hit_map is not None
    truth = true_axis(points, "right")
    wrist = CAMERA.to_camera(points)[16]
    truth_hit = CAMERA.to_map(result.floor.intersect(wrist, truth)[0])
    assert np.linalg.norm(result.floor_hit_map[:2] - truth_hit[:2]) < 0.1


def test_candidates_along_the_image_line_score_closer_than_across_it() -> None:
    """One frame measures the ray across its image line well and along it (depth) poorly: two
    candidates the same angle off the axis score alike along it, apart across it."""
    points = person_landmarks(PERSON_FEET, np.array([1.4, 2.9, 0.0]), "right")  # out to her right
    result = pointing_from_skeleton(skeleton_of(points), INTRINSICS, camera_pose=CAMERA)
    assert isinstance(result, Pointing)
    cone = result.cone
    assert cone.sigma_depth is not None and cone.depth_normal is not None
    assert cone.sigma_depth > cone.sigma + np.radians(1.0)
    within = np.cross(cone.depth_normal, cone.axis)
    off = np.radians(20.0)
    along = cone.apex + np.cos(off) * cone.axis + np.sin(off) * within
    across = cone.apex + np.cos(off) * cone.axis + np.sin(off) * cone.depth_normal
    loglik = gesture_loglik(cone, np.stack([along, across]), (1, 2))[0]
    assert loglik[0] > loglik[1]
    # floor candidates on the axis's image line differ only in depth: across its plane by about 0
    hit = INTRINSICS.project(result.floor_hit[None])[0]
    start = INTRINSICS.project(cone.apex[None])[0]
    pixels = np.stack([hit, start + 1.4 * (hit - start), start + 0.7 * (hit - start)])
    scores = score_candidates(result, pixels, INTRINSICS)
    np.testing.assert_allclose(scores.across_deg, 0.0, atol=0.5)
    np.testing.assert_allclose(scores.image_angle_deg, 0.0, atol=0.5)
    assert np.all(np.abs(scores.along_deg[1:]) > 3.0)


def test_depth_plane_splits_eq6_and_reduces_to_it() -> None:
    apex, axis = np.array([0.0, 0.0, 4.0]), np.array([1.0, 0.0, 0.0])
    normal = unit(np.cross(apex, axis))
    round_cone = GestureCone(apex, axis, np.radians(15.0), 0.0)
    same = GestureCone(apex, axis, np.radians(15.0), 0.0, np.radians(15.0), normal)
    wide = GestureCone(apex, axis, np.radians(15.0), 0.0, np.radians(40.0), normal)
    rng = np.random.default_rng(1)
    points = apex + unit(axis + 0.2 * rng.normal(size=(50, 3)))
    np.testing.assert_allclose(
        gesture_loglik(same, points, (1, 50)), gesture_loglik(round_cone, points, (1, 50)), atol=0.02
    )
    within = apex + unit(axis + 0.4 * np.cross(normal, axis))
    across = apex + unit(axis + 0.4 * normal)
    ll = gesture_loglik(wide, np.stack([within, across]), (1, 2))[0]
    assert ll[0] > ll[1]
    assert ll[1] == pytest.approx(-(np.arctan(0.4) ** 2) / (2 * np.radians(15.0) ** 2), rel=1e-6)


@needs_frames
@pytest.mark.parametrize("name", sorted(LABELS))
def test_labelled_frames_point_at_their_cup(name: str, capsys) -> None:
    frame = POINTING_DATA / name
    code = main_gesture(
        [
            str(frame),
            "--intrinsics",
            str(POINTING_DATA / "intrinsics.json"),
            "--json",
            "--candidates",
            *CUP_PIXELS,
        ]
    )
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["result"] == "pointing" and report["lift"] == "foreshortening"
    label = LABELS[name]
    assert report["pointed"]["candidate"] == label
    assert report["pointed"]["margin_loglik"] > 1.0
    cup = report["candidates"][label]
    assert cup["sigmas"] <= 2.0 and cup["angle_deg"] < 25.0
    side = {0, 1} if label < 2 else {2, 3}
    assert sum(c["probability"] for i, c in enumerate(report["candidates"]) if i in side) > 0.9
    assert 0.6 < report["wrist_height_m"] < 1.6
    axis = np.array(report["cone"]["axis_cam"])
    for rep, entry in report["representations"].items():
        assert np.degrees(angle_between(np.array(entry["direction_cam"]), axis)) < 30.0, rep


@needs_frames
def test_nothing_is_pointed_at_when_no_candidate_is_near_the_cone(capsys) -> None:
    frame = POINTING_DATA / "0126_t1_color.png"  # she points to her right: offer only the left cups
    intrinsics = str(POINTING_DATA / "intrinsics.json")
    assert (
        main_gesture([str(frame), "--intrinsics", intrinsics, "--json", "--candidates", *CUP_PIXELS[2:]]) == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert report["pointed"]["candidate"] is None
    assert "within 2 sigmas" in report["pointed"]["reason"]
    assert all(not c["inside_sigma"] for c in report["candidates"])


@needs_frames
def test_depth_image_places_the_arm(tmp_path: Path) -> None:
    """A frame with an aligned depth image takes the landmarks' depth from it."""
    from legs_core.perception.draw import read_rgb

    k = Intrinsics.load(POINTING_DATA / "intrinsics.json")
    rgb = read_rgb(POINTING_DATA / "0126_t1_color.png")
    plain = point_from_frame(rgb, k)
    assert isinstance(plain, Pointing)
    depth = np.zeros((k.height, k.width))
    pixels = np.round(plain.skeleton.pixels).astype(int)
    nearer = plain.points_cam[:, 2].copy()
    nearer[16] -= 0.3  # the depth image says the right wrist is 0.3 m nearer the camera
    for (u, v), z in zip(pixels, nearer, strict=True):
        depth[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3] = z
    result = point_from_frame(rgb, k, depth=depth)
    assert isinstance(result, Pointing) and result.lift == "depth"
    assert result.wrist[2] == pytest.approx(nearer[16], abs=0.01)
    assert result.cone.axis[2] < plain.cone.axis[2] - 0.2


def test_native_log_lines_are_dropped_and_the_rest_passed_on(capfd) -> None:
    with quiet_native_logs():
        os.write(2, b"INFO: Created TensorFlow Lite XNNPACK delegate for CPU.\n")
        os.write(2, b"W0000 00:00:1797356590.76 13126 inference_runner_litert.cc:1433] Input tensor\n")
        os.write(2, b"E0000 a real error\n")
    err = capfd.readouterr().err
    assert err == "E0000 a real error\n"


@needs_frames
def test_gesture_command_prints_no_mediapipe_log_lines() -> None:
    frame = POINTING_DATA / "0126_t2_color.png"
    code = (
        "import sys; from legs_core.perception.cli import main_gesture; sys.exit(main_gesture(sys.argv[1:]))"
    )
    run = subprocess.run(
        [sys.executable, "-c", code, str(frame)], capture_output=True, text=True, timeout=120, cwd=REPO
    )
    assert run.returncode == 0, run.stderr
    assert "pointing with the right arm" in run.stdout
    assert run.stderr == ""
