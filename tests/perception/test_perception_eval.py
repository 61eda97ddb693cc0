"""Gesture evaluation (Table 1) on the shipped synthetic YouRefIt-format fixture, and the dataset readers."""

import json
from pathlib import Path

import numpy as np
import pytest

from legs_core.config import GestureConfig
from legs_core.observation.gesture import GestureCone
from legs_core.perception.cli import main_eval_gesture
from legs_core.perception.dataset import DatasetError, load_samples
from legs_core.perception.gesture_eval import angular_error_deg, box_coverage, evaluate_gesture, format_table

FIXTURE = Path(__file__).parent / "data" / "gesture_synthetic"


def test_fixture_loads_with_landmarks_and_boxes() -> None:
    samples = load_samples(FIXTURE)
    assert len(samples) == 12
    with_people = [s for s in samples if s.skeleton is not None]
    assert len(with_people) == 10
    for s in samples:
        x0, y0, x1, y1 = s.bbox
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 360
        assert s.image.is_file()


def test_gesture_evaluation_on_the_fixture() -> None:
    evaluation = evaluate_gesture(load_samples(FIXTURE), GestureConfig())
    assert (evaluation.n_detected, evaluation.n_samples) == (
        10,
        12,
    )  # MediaPipe finds nobody in the empty frames
    rows = {row.representation: row for row in evaluation.rows}
    assert list(rows) == ["eye", "nose", "shoulder", "elbow", "cone", "cone_3d"]
    for row in rows.values():
        assert 0.0 <= row.coverage.mean <= 1.0 and row.coverage.ci95 >= 0
        assert 0.0 <= row.angular_error_deg.mean < 45.0 and row.angular_error_deg.ci95 > 0
    # the synthetic people aim eye-to-wrist: that vector misses by landmark noise only
    assert rows["eye"].angular_error_deg.mean < 10.0
    assert rows["eye"].coverage.mean >= 0.8
    # the 3D cone (world landmarks and intrinsics shipped) is scored in the image and in 3D
    assert evaluation.spatial is not None and evaluation.spatial.n == 10
    assert 0.0 < evaluation.spatial.angular_error_deg.mean < 45.0
    assert 0.0 <= evaluation.spatial.inside_sigma.mean <= 1.0
    table = format_table(evaluation)
    assert "Gesture Cone (3D)" in table and "10/12" in table and "in 3D, 10 targets" in table


def test_coverage_and_angular_error_in_the_image_plane() -> None:
    cone = GestureCone(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.radians(10.0), 0.0)
    assert box_coverage(cone, (100, -5, 110, 5)) == 1.0  # well inside the cone's opening
    assert box_coverage(cone, (100, 50, 110, 60)) == 0.0  # about 27 degrees off
    assert 0.3 < box_coverage(cone, (100, 0, 110, 40)) < 0.7  # straddling the edge
    assert angular_error_deg(cone, (100, 95, 110, 105)) == pytest.approx(np.degrees(np.arctan2(100, 105)))


def test_eval_gesture_command_json(capsys) -> None:
    assert main_eval_gesture(["--dataset", str(FIXTURE), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["detection_rate"] == pytest.approx(10 / 12, abs=1e-3)
    assert [r["representation"] for r in report["rows"]] == [
        "eye",
        "nose",
        "shoulder",
        "elbow",
        "cone",
        "cone_3d",
    ]
    assert report["spatial_3d"]["n"] == 10
    assert report["config"]["single_vector_opening_deg"] == 15.0


def test_dataset_errors_are_named(tmp_path: Path, capsys) -> None:
    with pytest.raises(DatasetError, match=r"no annotations\.json"):
        load_samples(tmp_path)
    (tmp_path / "annotations.json").write_text(
        json.dumps({"samples": [{"image": "a.png", "bbox": [1, 2, 0, 4]}]})
    )
    with pytest.raises(DatasetError, match="width and height must be positive"):
        load_samples(tmp_path)
    assert main_eval_gesture(["--dataset", str(tmp_path / "missing")]) == 2
    assert "no annotations.json" in capsys.readouterr().err


@pytest.mark.slow
def test_yourefit_pth_index_is_read(tmp_path: Path) -> None:
    torch = pytest.importorskip("torch")
    rows = [("a.jpg", "a.jpg", [10, 20, 30, 40], "the cup on the left", "spatial")]
    torch.save(rows, tmp_path / "yourefit_val.pth")
    (sample,) = load_samples(tmp_path)
    assert sample.image == tmp_path / "images" / "a.jpg"
    assert sample.bbox == (10.0, 20.0, 40.0, 60.0)  # x, y, w, h -> x0, y0, x1, y1
    assert (sample.phrase, sample.condition, sample.skeleton) == ("the cup on the left", "spatial", None)
