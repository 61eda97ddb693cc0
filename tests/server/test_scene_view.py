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
