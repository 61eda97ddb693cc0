"""Set-of-Marks grounding: offline grounder, the chat-API grounder against a local server, map cells."""

import base64
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from legs_core.perception.camera import CameraPose, Intrinsics
from legs_core.perception.cli import main_ground
from legs_core.perception.dataset import load_samples
from legs_core.perception.embeddings import LexicalEmbedder
from legs_core.perception.grounding import (
    ChatGrounder,
    GroundingError,
    OfflineGrounder,
    ground,
    kappa_by_cell,
    mark_cells,
    parse_scores,
)
from legs_core.perception.grounding_eval import evaluate_grounding
from legs_core.perception.regions import Region, colour_name, propose_regions, same_shade

BLUE, RED = (40, 70, 210), (210, 35, 35)


def scene(objects: list[tuple[tuple[int, int], tuple[int, int, int]]], size=(640, 480)) -> np.ndarray:
    """A plain room: wall, floor, and filled discs (centre, RGB colour) of radius 26 px."""
    width, height = size
    rgb = np.full((height, width, 3), (226, 222, 214), np.uint8)
    rgb[int(height * 0.55) :] = (150, 142, 128)
    for centre, colour in objects:
        cv2.circle(rgb, centre, 26, colour, -1)
    return rgb


def red_among_blue(seed: int) -> tuple[np.ndarray, tuple[int, int]]:
    rng = np.random.default_rng(seed)
    xs = rng.permutation(np.arange(70, 600, 105))[:5]
    centres = [(int(x), int(rng.integers(300, 440))) for x in xs]
    return scene([(c, RED if i == 0 else BLUE) for i, c in enumerate(centres)]), centres[0]


def contains(region: Region, point: tuple[int, int]) -> bool:
    x0, y0, x1, y1 = region.box
    return x0 <= point[0] <= x1 and y0 <= point[1] <= y1


def test_proposals_find_each_object() -> None:
    rgb, _ = red_among_blue(0)
    regions = propose_regions(rgb)
    assert len(regions) <= 20
    blobs = [r for r in regions if colour_name(r.mean_rgb) in ("red", "blue")]
    assert len(blobs) == 5


def test_shades_of_one_colour_join_and_other_colours_and_greys_do_not() -> None:
    shadow = tuple(int(0.55 * c) for c in RED)  # SimRobot's darkest shading
    orange, brown, pink = (240, 140, 30), (120, 80, 40), (240, 130, 180)
    floor, darker_floor, sky = (205, 200, 190), (175, 170, 160), (170, 190, 215)
    rgb = np.uint8([[RED, shadow, orange, brown, pink, BLUE, floor, darker_floor, sky]])
    same = same_shade(cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB)[0].astype(np.float32))
    assert same[0, 1] and same[1, 0]
    assert not same[0, 2:].any() and not same[1, 2:].any()
    assert not same[6:, 6:].any()  # a checkered floor stays in its squares, the sky apart


@pytest.mark.parametrize("seed", range(3))
def test_offline_grounder_picks_the_red_object_among_blue_ones_lexical(seed: int) -> None:
    rgb, red = red_among_blue(seed)
    result = ground(rgb, "the red cup", OfflineGrounder(LexicalEmbedder()), ocr=False)
    assert contains(result.regions[result.best], red)
    assert all(0.0 <= k <= 1.0 for k in result.kappa)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_offline_grounder_picks_the_red_object_among_blue_ones_minilm(seed: int) -> None:
    rgb, red = red_among_blue(seed)
    result = ground(rgb, "find the red cup", OfflineGrounder(), ocr=True)
    assert contains(result.regions[result.best], red)
    second = np.sort(result.kappa)[-2]
    assert result.kappa[result.best] > second + 0.05


@pytest.mark.slow
def test_offline_grounder_reads_text_with_ocr() -> None:
    rgb = scene([((150, 380), BLUE), ((480, 380), BLUE)])
    cv2.rectangle(rgb, (380, 60), (600, 150), (250, 250, 250), -1)
    cv2.putText(rgb, "EXIT", (410, 130), cv2.FONT_HERSHEY_SIMPLEX, 2.0, (20, 20, 20), 5)
    result = ground(rgb, "the exit sign", OfflineGrounder(), ocr=True)
    best = result.regions[result.best]
    assert "EXIT" in best.text.upper()


def test_chat_grounder_sends_marked_image_and_reads_structured_scores(vlm_server) -> None:
    rgb = scene([((150, 380), BLUE), ((330, 380), RED), ((500, 380), BLUE)])
    regions = [
        Region((124, 354, 176, 406), 2704.0, BLUE),
        Region((304, 354, 356, 406), 2704.0, RED),
        Region((474, 354, 526, 406), 2704.0, BLUE),
    ]
    grounder = ChatGrounder(vlm_server.base_url, "gpt-4o", api_key="sk-test", timeout_s=10)
    result = ground(rgb, "the red cup", grounder, regions=regions, ocr=False)
    np.testing.assert_allclose(result.kappa, [0.2, 0.9, 0.0])  # mark 3 unscored -> 0
    assert result.best == 1
    (request,) = vlm_server.requests
    assert request["path"] == "/v1/chat/completions"
    assert request["auth"] == "Bearer sk-test"
    body = request["body"]
    assert body["model"] == "gpt-4o"
    assert body["response_format"]["type"] == "json_schema"
    assert body["response_format"]["json_schema"]["schema"]["required"] == ["scores"]
    user = next(m for m in body["messages"] if m["role"] == "user")
    assert "the red cup" in user["content"][0]["text"]
    url = user["content"][1]["image_url"]["url"]
    assert url.startswith("data:image/png;base64,")
    png = np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8)
    marked = cv2.imdecode(png, cv2.IMREAD_COLOR)
    assert marked.shape == rgb.shape
    assert np.abs(marked[:, :, ::-1].astype(int) - rgb.astype(int)).sum() > 0  # marks drawn on it


@pytest.mark.parametrize(
    "reply, message",
    [
        ((500, ""), "HTTP 500"),
        ((200, "not json at all"), "is not"),
        ((200, json.dumps({"marks": []})), "is not"),
    ],
)
def test_chat_grounder_errors_are_named(vlm_server, reply, message) -> None:
    vlm_server.reply = reply
    grounder = ChatGrounder(vlm_server.base_url, "m")
    region = Region((10, 10, 50, 50), 1600.0, RED)
    with pytest.raises(GroundingError, match=message):
        grounder.score(scene([]), [region], "the red cup")


def test_a_refusal_or_an_empty_answer_is_named() -> None:
    with pytest.raises(GroundingError, match="refused"):
        parse_scores({"choices": [{"message": {"content": None, "refusal": "I cannot help"}}]}, 2)
    with pytest.raises(GroundingError, match="no choices"):
        parse_scores({"choices": []}, 2)


def test_chat_grounder_unreachable_server_is_named() -> None:
    grounder = ChatGrounder("http://127.0.0.1:9/v1", "m", timeout_s=2)
    with pytest.raises(GroundingError, match="cannot reach"):
        grounder.score(scene([]), [Region((10, 10, 50, 50), 1600.0, RED)], "x")


def test_ground_command_with_the_chat_grounder(vlm_server, tmp_path: Path, capsys) -> None:
    rgb, _ = red_among_blue(1)
    image = tmp_path / "scene.png"
    cv2.imwrite(str(image), rgb[:, :, ::-1])
    out = tmp_path / "marks.png"
    code = main_ground(
        [
            str(image),
            "the red cup",
            "--grounder",
            "chat",
            "--base-url",
            vlm_server.base_url,
            "--no-ocr",
            "--json",
            "--annotate",
            str(out),
        ]
    )
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["grounder"] == "chat" and report["best_mark"] == 2
    assert report["shown_marks"] == [2]  # the one mark at kappa >= 0.5
    assert set(report["timing_s"]) == {"load_models", "ground"}
    assert report["referring"]["noun"] == "cup" and report["referring"]["colours"] == ["red"]
    assert out.is_file()


def test_marks_map_to_cells_through_the_camera() -> None:
    k = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)
    camera = CameraPose.looking_at(np.array([2.5, 0.0, 1.5]), np.array([2.5, 3.0, 0.0]))
    feet = np.array([[1.2, 2.3, 0.0], [3.7, 3.6, 0.0], [2.5, 30.0, 0.0]])  # the last one is off the map
    pixels = k.project(camera.to_camera(feet))
    regions = [Region((int(u) - 10, int(v) - 30, int(u) + 10, round(v)), 600.0, RED) for u, v in pixels]
    cells = mark_cells(regions, k, camera, cell_size=1.0, shape=(5, 5))
    assert cells.tolist() == [2 * 5 + 1, 3 * 5 + 3, -1]
    assert kappa_by_cell(cells, np.array([0.7, 0.2, 0.9])) == {11: 0.7, 18: 0.2}


def test_eval_grounding_on_a_generated_dataset(tmp_path: Path) -> None:
    samples = []
    for seed in range(3):
        rgb, red = red_among_blue(seed)
        cv2.imwrite(str(tmp_path / f"{seed}.png"), rgb[:, :, ::-1])
        samples.append(
            {
                "image": f"{seed}.png",
                "bbox": [red[0] - 26, red[1] - 26, 52, 52],
                "phrase": "the red cup",
                "condition": "attribute",
            }
        )
    (tmp_path / "annotations.json").write_text(json.dumps({"samples": samples}))
    rows = evaluate_grounding(load_samples(tmp_path), OfflineGrounder(LexicalEmbedder()), ocr=False)
    by_condition = {r.condition: r for r in rows}
    assert set(by_condition) == {"attribute", "all"}
    assert by_condition["all"].n == 3
    assert by_condition["all"].detection_accuracy == 1.0
    assert by_condition["all"].grounding_accuracy == 1.0
    assert by_condition["all"].iou25 == 1.0
