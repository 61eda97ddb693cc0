"""Calibrated kappa per mark (kappa.py, calibration.py): the relation arithmetic, ambiguity said as
equal kappa, the marks worth drawing, the labelled data and the kappa evaluation."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from legs_core.perception.calibration import CalibrationError, load_calibration
from legs_core.perception.embeddings import LexicalEmbedder
from legs_core.perception.grounding import Grounding, OfflineGrounder, ground
from legs_core.perception.grounding_data import LabelError, frame_marks, load_labels, render_room
from legs_core.perception.grounding_eval import evaluate_kappa, plot_reliability, reliability
from legs_core.perception.kappa import middle_probability, ordinal_probability, touching_groups
from legs_core.perception.regions import Region

BLUE, RED = (35, 70, 200), (200, 30, 35)
LABELS = Path(__file__).parent / "data" / "grounding_labels" / "pointing.yaml"


def room(objects: list[tuple[int, tuple[int, int, int]]]) -> np.ndarray:
    """A wall, a grey floor and cups (trapezoids) standing on it at x, in a colour."""
    rgb = np.full((480, 640, 3), (222, 220, 214), np.uint8)
    rgb[200:] = (120, 120, 124)
    for x, colour in objects:
        points = np.array([[x - 14, 330], [x + 14, 330], [x + 8, 292], [x - 8, 292]], np.int32)
        cv2.fillPoly(rgb, [points], colour)
    return rgb


def cup_at(result: Grounding, x: int) -> int:
    """Index of the mark whose box holds the cup at x (the highest kappa among several)."""
    held = [i for i, r in enumerate(result.regions) if r.box[0] <= x <= r.box[2] and 285 <= r.box[1] <= 300]
    assert held, f"no mark on the cup at x={x}"
    return max(held, key=lambda i: result.kappa[i])


def test_ordinal_counts_the_candidates_ahead_exactly() -> None:
    x = np.array([0.1, 0.3, 0.5, 0.7])  # four candidates left to right
    ahead_from_left = (x[None, :] < x[:, None]).astype(float)  # j lies further left than i
    groups = np.arange(4)
    q = np.ones(4)
    for rank in (1, 2, 3, 4):
        np.testing.assert_allclose(ordinal_probability(q, ahead_from_left, rank, groups), np.eye(4)[rank - 1])
    q_with_doubt = np.array([0.5, 1.0, 1.0, 1.0])  # the leftmost may not be a candidate at all
    second = ordinal_probability(q_with_doubt, ahead_from_left, 2, groups)
    np.testing.assert_allclose(second, [0.0, 0.5, 0.5, 0.0])


def test_parts_of_one_thing_count_once() -> None:
    regions = [
        Region((10, 100, 30, 140), 800.0, RED),
        Region((30, 100, 50, 140), 800.0, RED),  # the shadowed half of the same cup
        Region((200, 100, 240, 140), 1600.0, RED),
        Region((0, 90, 640, 480), 200000.0, (120, 120, 124)),  # the floor touches both cups
    ]
    groups = touching_groups(regions, (640, 480))
    assert groups[0] == groups[1] and len({groups[0], groups[2], groups[3]}) == 3
    x = np.array([20.0, 40.0, 220.0, 320.0])
    ahead = (x[None, :] < x[:, None]).astype(float)
    q = np.array([1.0, 1.0, 1.0, 0.0])
    np.testing.assert_allclose(ordinal_probability(q, ahead, 2, groups)[2], 1.0)  # the second cup


def test_the_middle_one() -> None:
    x = np.array([0.1, 0.3, 0.5, 0.7, 0.9])
    right_of = (x[None, :] > x[:, None]).astype(float)
    groups = np.arange(5)
    np.testing.assert_allclose(middle_probability(np.r_[np.ones(3), 0, 0], right_of, groups), [0, 1, 0, 0, 0])
    four = middle_probability(np.r_[np.ones(4), 0], right_of, groups)  # two middle ones: both
    np.testing.assert_allclose(four[:4], [0, 1, 1, 0])


def test_four_blue_cups_are_four_equal_candidates_and_the_rest_low() -> None:
    xs = [120, 260, 400, 540]
    rgb = room([(x, BLUE) for x in xs])
    result = ground(rgb, "the blue cup", OfflineGrounder(LexicalEmbedder()), ocr=False)
    cups = [cup_at(result, x) for x in xs]
    kappa = result.kappa[cups]
    assert kappa.min() > 0.6 and kappa.max() - kappa.min() < 0.1
    others = np.delete(result.kappa, cups)
    assert others.max(initial=0.0) < 0.3


@pytest.mark.parametrize(
    ("text", "which"),
    [
        ("the blue cup on the right", 3),
        ("the leftmost cup", 0),
        ("the second blue cup from the left", 1),
        ("the third cup from the left", 2),
        ("the red cup", 4),
    ],
)
def test_place_and_colour_words_pick_one_cup(text: str, which: int) -> None:
    xs = [120, 260, 400, 540, 330]
    rgb = room([(x, BLUE) for x in xs[:4]] + [(xs[4], RED)])
    rgb[250:265, 300:360] = (120, 120, 124)  # nothing else
    result = ground(rgb, text, OfflineGrounder(LexicalEmbedder()), ocr=False)
    if "red" not in text:  # the red cup stands between the second and third: count blue ones only
        rgb = room([(x, BLUE) for x in xs[:4]])
        result = ground(rgb, text, OfflineGrounder(LexicalEmbedder()), ocr=False)
    target = cup_at(result, xs[which])
    assert result.best == target
    others = np.delete(result.kappa, target)
    assert result.kappa[target] > others.max() + 0.3


def test_only_matching_marks_are_shown_one_per_place() -> None:
    regions = (
        Region((10, 10, 50, 50), 1600.0, BLUE),
        Region((12, 12, 48, 48), 1300.0, BLUE),  # the same cup again
        Region((100, 10, 140, 50), 1600.0, BLUE),
        Region((200, 10, 240, 50), 1600.0, RED),
    )
    grounding = Grounding("the blue cup", regions, np.array([0.8, 0.9, 0.7, 0.1]), (), "offline")
    assert grounding.shown() == [1, 2]
    assert grounding.shown(threshold=0.75) == [1]


def test_a_calibration_file_without_its_models_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "calibration.yaml"
    bad.write_text("kind: {classes: [object]}\n")
    with pytest.raises(CalibrationError, match=r"calibration\.yaml"):
        load_calibration(bad)
    with pytest.raises(CalibrationError, match="no such calibration file"):
        load_calibration(tmp_path / "missing.yaml")
    shipped = load_calibration()
    assert shipped.provenance["counts"] and shipped.referent_coef.shape == (4,)


def test_label_files_are_checked(tmp_path: Path) -> None:
    text = (
        "image_root: .\ninstructions: [{text: the cup, referents: [cup]}]\n"
        "frames: [{image: a.png, split: SPLIT, items: {NAME: {box: [0, 0, 5, 5], kind: object}}}]\n"
    )
    path = tmp_path / "labels.yaml"
    path.write_text(text.replace("SPLIT", "train").replace("NAME", "cup"))
    with pytest.raises(LabelError, match="split must be fit or held_out"):
        load_labels(path)
    path.write_text(text.replace("SPLIT", "fit").replace("NAME", "mug"))
    with pytest.raises(LabelError, match="unknown items"):
        load_labels(path)
    path.write_text("frames: [{image: a.png, split: fit")
    with pytest.raises(LabelError, match=r"labels\.yaml"):
        load_labels(path)


def test_the_shipped_labels_name_existing_items() -> None:
    frames = load_labels(LABELS)
    assert {f.split for f in frames} == {"fit", "held_out"}
    assert all(len(f.instructions) >= 30 for f in frames)


def test_rendered_rooms_are_labelled_and_evaluated(tmp_path: Path) -> None:
    frames = [render_room(seed, "held_out") for seed in (3, 4)]
    assert all(f.instructions for f in frames)
    for f in frames:  # every instruction names objects of the room, the ambiguous ones several
        assert all(all(f.items[r].kind == "object" for r in i.referents) for i in f.instructions)
    marks = frame_marks(frames, ocr=False)
    outcomes = evaluate_kappa(marks, OfflineGrounder(LexicalEmbedder()))
    assert len(outcomes) == sum(len(f.instructions) for f in frames)
    kappa, labels = np.concatenate([o.kappa for o in outcomes]), np.concatenate([o.labels for o in outcomes])
    table, ece = reliability(kappa, labels)
    assert table[:, 2].sum() == sum(len(o.kappa) for o in outcomes) and 0.0 <= ece <= 1.0
    out = tmp_path / "reliability.png"
    plot_reliability(outcomes, out, "test")
    assert cv2.imread(str(out)) is not None


@pytest.mark.slow
def test_on_the_held_out_real_frames_the_right_cup_comes_first() -> None:
    """The issue's figure on the frames the calibration never saw (needs ../shared/data/pointing)."""
    frames = [f for f in load_labels(LABELS) if f.split == "held_out"]
    if not all(f.image_path is not None and f.image_path.is_file() for f in frames):
        pytest.skip("the shared pointing frames are not here")
    outcomes = evaluate_kappa(frame_marks(frames), OfflineGrounder())
    clear = [o for o in outcomes if not o.ambiguous]
    assert np.mean([o.top1 for o in clear]) >= 0.9
    assert np.mean([o.separated for o in clear]) >= 0.8
    assert np.mean([o.spread <= 0.1 for o in outcomes if o.ambiguous]) >= 0.9
