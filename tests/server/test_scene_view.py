"""The viser 3D view of a session: built from the session's frames, on its own port."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from server_support import AUTH, make_settings

from server.app import create_app

viser = pytest.importorskip("viser")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_scene_view_draws_the_session(tmp_path):
    from server.scene_view import SceneView

    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        view = SceneView(server)
        settings = make_settings(tmp_path)
        settings.on_session, settings.viser_port = view.attach, server.get_port()
        with TestClient(create_app(settings)) as client:
            assert client.get("/api/view").json() == {"viser_port": server.get_port()}
            client.post(
                "/api/gesture/ray", json={"origin": [0.25, 4.25], "direction": [4.0, 0.0]}, headers=AUTH
            )
            client.post("/api/robot/look", headers=AUTH)
            deadline = time.time() + 10
            while view._cone is None or view._look is None:  # drawn on the view's thread
                assert time.time() < deadline, "the view did not draw the frames"
                time.sleep(0.05)
            assert view._robot.position[0] == pytest.approx(0.25)
            assert view._heatmap.image.shape == (160, 160, 3)
            assert "Step 1" in view._status.content
            assert not view._target_ring.visible
            client.patch("/api/session/settings", json={"reveal_target": True}, headers=AUTH)
            deadline = time.time() + 10
            while not view._target_ring.visible:
                assert time.time() < deadline
                time.sleep(0.05)
            client.post("/api/scene/builtin", json={"name": "office"}, headers=AUTH)
            deadline = time.time() + 10
            while view._world is None or view._world.name != "office":  # a new scene is drawn anew
                assert time.time() < deadline
                time.sleep(0.05)
            assert view._cone is None and view._heatmap.image.shape[:2] == tuple(
                16 * n for n in view._world.shape
            )
    finally:
        server.stop()


def test_heatmap_image_rows_are_map_rows():
    from legs_core.world import load_scene
    from server.scene_view import PIXELS_PER_CELL, layer_image
    from server.stream import quantise

    world = load_scene("kitchen")
    values = np.zeros(world.shape)
    values[0, 1] = 1.0  # cell (x=1, y=0): bottom row of the map, second column
    image = layer_image(quantise(values)[0], world)
    hot = np.argwhere(image.sum(axis=2) == image.sum(axis=2).max())
    rows, cols = hot[:, 0] // PIXELS_PER_CELL, hot[:, 1] // PIXELS_PER_CELL
    # viser lays image row 0 along the -y edge of the image plane (seen in the browser test's screenshot)
    assert set(rows) == {0} and set(cols) == {1}


def test_the_camera_fan_is_clipped_to_the_map():
    from legs_core.config import VisionConfig
    from legs_core.world import load_scene
    from server.scene_view import fan_segments

    world, vision = load_scene("kitchen"), VisionConfig()  # 5 m x 5 m; the fan reaches 4 m
    size = np.array([world.width, world.height]) * world.cell_size
    for pose in [(0, 0, 2), (0, 0, 3), (9, 9, 0), (5, 5, 1), (0, 0, 0)]:
        segments = fan_segments(pose, world, vision)
        xy = segments[..., :2].reshape(-1, 2)
        assert len(segments) > 0 and (xy >= -1e-9).all() and (xy <= size + 1e-9).all(), pose
    inside = fan_segments((2, 5, 0), world, vision)  # facing +x from the middle: cut at x = 5 m
    assert inside[..., 0].max() == pytest.approx(5.0) and len(inside) < 26


def test_clip_segment_keeps_the_part_inside():
    from server.scene_view import clip_segment

    a, b = np.array([-1.0, 1.0]), np.array([3.0, 1.0])
    assert np.allclose(clip_segment(a, b, (2.0, 2.0)), [[0.0, 1.0], [2.0, 1.0]])
    assert clip_segment(np.array([3.0, 3.0]), np.array([4.0, 5.0]), (2.0, 2.0)) is None
    assert np.allclose(
        clip_segment(np.array([0.5, 0.5]), np.array([1.0, 1.5]), (2.0, 2.0)), [[0.5, 0.5], [1.0, 1.5]]
    )


def test_the_side_panel_shows_user_text_as_text():
    from frame_support import frame_at

    from server.frame import FrameFound
    from server.scene_view import status_markdown

    evil = "<img src=x onerror=alert(1)> **bold** [link](http://evil.example)"
    found = FrameFound(cell=88, object_id="cup_window", label=evil, success=None)
    text = status_markdown(frame_at(3, instructions=[evil], instruction=evil, found=found))
    assert "<img" not in text and "**bold**" not in text and "](http" not in text
    assert "&lt;img" in text and "\\*\\*bold\\*\\*" in text
    assert "FIND → " in text and "Step 3" in text


def test_only_the_marks_that_match_the_words_are_shown():
    from server.frame import MAX_MATCHING_MARKS, matching_marks
    from server.grounding import Mark

    kappas = [0.9, 0.2, 0.5, 0.85, 0.44, 0.46, 0.7, 0.6, 0.95]
    marks = [Mark("hand", i + 1, (0, 0, 1, 1), -1, k) for i, k in enumerate(kappas)]
    shown = matching_marks(marks)
    assert [m.kappa for m in shown] == [0.95, 0.9, 0.85, 0.7, 0.6][:MAX_MATCHING_MARKS]
    assert matching_marks(marks[:3]) == [marks[0], marks[2]] and matching_marks([]) == []
