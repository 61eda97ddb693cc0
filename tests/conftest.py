import json
import os
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

# gRPC (the Spot SDK) and absl/glog (MediaPipe) log INFO lines to stderr unless told before they load;
# warnings and errors still show
os.environ.setdefault("GRPC_VERBOSITY", "ERROR")
os.environ.setdefault("GLOG_minloglevel", "2")

from legs_core.config import LegsConfig
from legs_core.world import World


def corridor(
    width: int = 6,
    height: int = 1,
    obstacles: tuple[tuple[int, int], ...] = (),
    objects: tuple[dict, ...] = (),
    robot: tuple[int, int, int] = (0, 0, 0),
) -> World:
    """A small scene built through the same validation as scene files."""
    return World.from_dict(
        {
            "name": "test",
            "size": [width, height],
            "cell_size": 1.0,
            "obstacles": [list(c) for c in obstacles],
            "objects": list(objects),
            "robot": {"x": robot[0], "y": robot[1], "heading": robot[2]},
        }
    )


@pytest.fixture
def config() -> LegsConfig:
    return LegsConfig()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


class _FakeVLM(BaseHTTPRequestHandler):
    """Speaks POST /v1/chat/completions; answers with the scores the test put on the server."""

    def do_POST(self) -> None:
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        self.server.requests.append(
            {"path": self.path, "auth": self.headers.get("Authorization"), "body": body}
        )
        status, content = self.server.reply
        payload = {
            "id": "cmpl-1",
            "object": "chat.completion",
            "model": body.get("model"),
            "choices": [
                {
                    "index": 0,
                    "finish_reason": "stop",
                    "message": {"role": "assistant", "content": content, "refusal": None},
                }
            ],
        }
        data = json.dumps(payload if status == 200 else {"error": {"message": "overloaded"}}).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args) -> None:
        pass


@pytest.fixture
def vlm_server() -> Iterator[ThreadingHTTPServer]:
    """A local OpenAI-compatible chat-completions server: set `.reply` = (status, content), read
    `.requests`; its API base URL is `.base_url`."""
    server = ThreadingHTTPServer(("127.0.0.1", 0), _FakeVLM)
    server.requests = []
    server.reply = (200, json.dumps({"scores": [{"mark": 2, "score": 0.9}, {"mark": 1, "score": 0.2}]}))
    server.base_url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server
    server.shutdown()
    server.server_close()
