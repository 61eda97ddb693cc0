"""The dashboard in front of visitors: forgery refused, inputs that used to give a 500, headers,
the hidden target, escaping (issue 16)."""

from __future__ import annotations

import dataclasses
import html
import struct
import zlib

import pytest
from fastapi.testclient import TestClient
from markdown_it import MarkdownIt
from server_support import AUTH, TOKEN, frame, make_settings

from server.app import create_app
from server.cli import operator_token
from server.security import content_security_policy, cross_site_reason
from server.text import markdown_text
from server.uploads import MAX_IMAGE_PIXELS

XSS = "<img src=x onerror=alert(1)>"
MUTATIONS = [
    ("post", "/api/robot/turn_left", None),
    ("post", "/api/robot/look", None),
    ("post", "/api/robot/stop", None),
    ("post", "/api/session/control", {"action": "step"}),
    ("patch", "/api/session/settings", {"reveal_target": True}),
    ("post", "/api/instruction", {"text": "the red cup"}),
    ("post", "/api/gesture/ray", {"origin": [0.5, 4.5], "direction": [3.0, 0.0]}),
    ("post", "/api/scene/builtin", {"name": "office"}),
]


def _observable(client) -> dict:
    state = client.get("/api/session").json()
    f = state["frame"]
    return {
        "belief": f["belief"],
        "pose": f["pose"],
        "step": f["step"],
        "status": f["status"],
        "recording": f["recording"],
        "settings": state["settings"],
        "scene": state["scene"],
    }


def _login(client) -> str:
    response = client.post("/api/login", json={"token": TOKEN})
    assert response.status_code == 200
    return response.json()["csrf"]


@pytest.mark.parametrize(("method", "path", "body"), MUTATIONS)
@pytest.mark.parametrize(
    "headers",
    [
        {"Origin": "http://testserver:9999"},  # another port of the same host: same site, not same origin
        {"Origin": "http://evil.example"},
        {"Origin": "null"},  # a sandboxed frame or a file: page
        {"Sec-Fetch-Site": "same-site"},  # a browser that sent no Origin
        {"Sec-Fetch-Site": "cross-site"},
    ],
)
def test_a_cross_origin_mutation_with_the_cookie_is_403_and_changes_nothing(
    client, method, path, body, headers
):
    csrf = _login(client)
    before = _observable(client)
    response = client.request(method, path, json=body, headers={**headers, "X-CSRF-Token": csrf})
    assert response.status_code == 403, response.text
    assert "refused" in response.json()["detail"]
    assert _observable(client) == before


def test_a_cross_origin_mutation_is_refused_even_with_the_bearer_token(client):
    before = _observable(client)
    response = client.post("/api/robot/stop", headers={**AUTH, "Origin": "http://evil.example"})
    assert response.status_code == 403
    assert _observable(client) == before


def test_a_no_cors_multipart_scene_upload_from_another_port_is_refused(client):
    """What the attacker page sent: a multipart no-cors POST of a scene, with the cookie."""
    _login(client)
    before = _observable(client)
    scene = b"name: pwned\nsize: [3, 3]\nrobot: {x: 0, y: 0}\n"
    response = client.post(
        "/api/scene",
        files={"file": ("s.yaml", scene, "text/plain")},
        headers={"Origin": "http://localhost:9999", "Sec-Fetch-Mode": "no-cors"},
    )
    assert response.status_code == 403
    assert _observable(client) == before


@pytest.mark.parametrize(("method", "path", "body"), MUTATIONS)
def test_the_login_cookie_without_the_csrf_header_is_403_and_changes_nothing(client, method, path, body):
    _login(client)
    before = _observable(client)
    for csrf in (None, "0" * 64):
        headers = {"X-CSRF-Token": csrf} if csrf else {}
        response = client.request(method, path, json=body, headers=headers)
        assert response.status_code == 403 and "CSRF" in response.json()["detail"]
    assert _observable(client) == before


def test_the_console_s_own_requests_pass(client):
    csrf = _login(client)
    same = {"Origin": "http://testserver", "Sec-Fetch-Site": "same-origin", "X-CSRF-Token": csrf}
    assert client.post("/api/robot/turn_left", headers=same).status_code == 200
    assert frame(client)["pose"][2] == 1


def test_cross_site_reason_reads_origin_then_sec_fetch_site():
    from starlette.datastructures import Headers

    def reason(**h: str) -> str | None:
        return cross_site_reason(Headers({k.replace("_", "-"): v for k, v in h.items()}))

    assert reason(host="localhost:8000", origin="http://localhost:8000") is None
    assert reason(host="localhost:8000", origin="http://localhost:8001") is not None
    assert reason(host="localhost:8000", origin="http://localhost:8000.evil.example") is not None
    assert reason(host="localhost:8000", sec_fetch_site="none") is None  # typed into the address bar
    assert reason(host="localhost:8000") is None  # curl: the token decides


def test_a_restarted_server_says_the_console_s_token_is_refused(client):
    client.cookies.set("legs_operator", "the-token-of-the-last-run")
    assert client.get("/api/auth").json() == {"operator": False, "csrf": None, "token_refused": True}
    response = client.post("/api/robot/heartbeat")
    assert response.status_code == 401 and "refused" in response.json()["detail"]


@pytest.mark.parametrize("path", ["/", "/watch", "/replay/1", "/docs", "/api/session", "/no-such-page"])
def test_every_response_carries_the_security_headers(client, path):
    headers = client.get(path).headers
    csp = headers["content-security-policy"]
    assert "script-src 'self'" in csp and "frame-ancestors 'none'" in csp and "object-src 'none'" in csp
    assert "unsafe-inline" not in csp
    assert headers["x-frame-options"] == "DENY"
    assert headers["x-content-type-options"] == "nosniff"
    assert headers["referrer-policy"] == "no-referrer"


def test_the_csp_frames_only_the_3d_view_on_the_console_s_host():
    csp = content_security_policy("192.168.1.7:8000", 8080)
    assert "frame-src http://192.168.1.7:8080 https://192.168.1.7:8080;" in csp
    assert "frame-src http://[::1]:8080" in content_security_policy("[::1]:8000", 8080)
    assert "frame-src 'none'" in content_security_policy("bad host\r\n:1", 8080)
    assert "frame-src 'none'" in content_security_policy("localhost:8000", None)


def test_pages_have_no_inline_script_or_style(client):
    """The CSP allows neither, so a page that had one would break; none may come back."""
    for page in ("/", "/watch", "/replay/1", "/docs"):
        html = client.get(page).text
        assert "<script>" not in html and "style=" not in html and "onclick" not in html, page


@pytest.mark.parametrize(
    ("scene", "field"),
    [
        (f"name: '{XSS}'\nsize: [3, 3]\nrobot: {{x: 0, y: 0}}\n", "name"),
        (
            "name: ok\nsize: [3, 3]\nrobot: {x: 0, y: 0}\n"
            f"objects: [{{id: '{XSS}', cell: [1, 1], category: cup}}]\n",
            "objects.0.id",
        ),
        (
            "name: ok\nsize: [3, 3]\nrobot: {x: 0, y: 0}\n"
            "objects: [{id: c, cell: [1, 1], category: cup, attributes: {color: '<b>red</b>'}}]\n",
            "objects.0.attributes.color",
        ),
        ("name: huge\nsize: [100000, 100000]\nrobot: {x: 0, y: 0}\n", "size.0"),
        ("name: x\nsize: [3, 3]\ncell_size: .inf\nrobot: {x: 0, y: 0}\n", "cell_size"),
    ],
)
def test_scene_names_and_ids_must_be_plain_words(client, scene, field):
    before = _observable(client)
    response = client.post("/api/scene", files={"file": ("s.yaml", scene, "text/yaml")}, headers=AUTH)
    assert response.status_code == 422
    assert response.json()["detail"].startswith(f"file: {field}:"), response.json()
    assert _observable(client) == before


def test_builtin_scene_names_are_validated(client):
    response = client.post("/api/scene/builtin", json={"name": XSS}, headers=AUTH)
    assert response.status_code == 422 and response.json()["detail"].startswith("name:")


def _png(width: int, height: int) -> bytes:
    """A real 1-bit grey PNG of width x height black pixels: a few KB that decode to width * height
    pixels (15000 x 15000: 27 KB, as in the issue)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    rows = zlib.compress(bytes((width + 7) // 8 + 1) * height, 9)  # filter byte 0, then the bits
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", rows) + chunk(b"IEND", b"")


@pytest.mark.parametrize("side", [10_000, 15_000])
def test_an_image_that_declares_too_many_pixels_is_413_before_decoding(client, side):
    response = client.post(
        "/api/gesture/image", files={"file": ("bomb.png", _png(side, side), "image/png")}, headers=AUTH
    )
    assert response.status_code == 413
    assert f"{MAX_IMAGE_PIXELS:,}" in response.json()["detail"]


def test_an_upload_that_is_not_an_image_is_422(client):
    response = client.post(
        "/api/gesture/image", files={"file": ("x.png", b"\x89PNG not really", "image/png")}, headers=AUTH
    )
    assert response.status_code == 422 and response.json()["detail"].startswith("file: not a PNG")


@pytest.mark.parametrize(
    ("method", "path", "body", "field"),
    [
        ("post", "/api/gesture/ray", '{"origin": [1e308, 1e308], "direction": [1, 0]}', "origin.0"),
        ("post", "/api/gesture/ray", '{"origin": [1, 1], "direction": [Infinity, 0]}', "direction.0"),
        ("post", "/api/gesture/ray", '{"origin": [NaN, 1], "direction": [1, 0]}', "origin.0"),
        ("patch", "/api/session/settings", '{"planner": {"exploration": 1e308}}', "planner.exploration"),
        ("patch", "/api/session/settings", '{"planner": {"exploration": Infinity}}', "planner.exploration"),
        ("patch", "/api/session/settings", '{"weights": {"w_v": NaN}}', "weights.w_v"),
        ("patch", "/api/session/settings", '{"step_interval_s": -Infinity}', "step_interval_s"),
        ("post", "/api/instruction", '{"text": "     "}', "text"),
        ("post", "/api/instruction", '{"text": "\\t\\n "}', "text"),
        ("post", "/api/instruction", '{"text": "cup", "mode": "stack"}', "mode"),
    ],
)
def test_bad_numbers_and_empty_words_are_422_and_change_nothing(client, method, path, body, field):
    before = _observable(client)
    headers = {**AUTH, "Content-Type": "application/json"}
    response = client.request(method, path, content=body, headers=headers)
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(field)
    assert _observable(client) == before
    assert client.get(f"/api/recordings/{before['recording']}").status_code == 200  # still exportable


@pytest.mark.parametrize("rid", ["9223372036854775808", "0", "-1", "99999999999999999999999", "1.5", "x"])
def test_recording_ids_outside_sqlite_range_are_422(client, rid):
    for path in (f"/api/recordings/{rid}", f"/replay/{rid}"):
        response = client.get(path)
        assert response.status_code == 422, (path, response.status_code)


def test_an_unknown_recording_in_range_is_404(client):
    assert client.get("/api/recordings/9223372036854775807").status_code == 404


def test_a_binary_or_garbage_websocket_message_is_ignored(client):
    with client.websocket_connect("/ws/stream") as ws:
        ws.receive_json()
        ws.send_bytes(b"\x00\xff" * 100)
        ws.send_text("not json {")
        client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
        for _ in range(20):
            if ws.receive_json().get("instruction") == "the red cup":
                break
        else:
            pytest.fail("the stream stopped after a binary message")
    assert client.get("/healthz").json()["viewers"] == 0


def test_the_live_recording_hides_the_target_from_visitors(client):
    client.post("/api/instruction", json={"text": "the red cup"}, headers=AUTH)
    for _ in range(40):
        client.post("/api/session/control", json={"action": "step"}, headers=AUTH)
        if frame(client)["status"] == "done":
            break
    live = frame(client)["recording"]
    public = client.get(f"/api/recordings/{live}").json()
    assert "target" not in public["scene"]
    frames = [e["payload"] for e in public["events"] if e["kind"] == "frame"]
    assert frames and all("target" not in f and "target_belief" not in f for f in frames)
    assert all("success" not in (f["found"] or {}) for f in frames)
    assert client.get(f"/api/recordings/{live}", headers=AUTH).json()["scene"]["target"] == "cup_window"
    client.patch("/api/session/settings", json={"reveal_target": True}, headers=AUTH)
    assert client.get(f"/api/recordings/{live}").json()["scene"]["target"] == "cup_window"


@pytest.mark.parametrize(
    "text",
    [
        XSS,
        "**bold** [link](http://evil.example) ![i](http://evil.example/x.png)",
        "`code` <script>x</script>",
    ],
)
def test_markdown_text_renders_as_the_same_text(text):
    rendered = MarkdownIt("commonmark", {"html": True}).render(markdown_text(text))
    assert rendered.startswith("<p>") and "<img" not in rendered and "<a " not in rendered
    assert "<script" not in rendered and "<strong>" not in rendered and "<code>" not in rendered
    assert html.unescape(rendered.removeprefix("<p>").removesuffix("</p>\n")) == text


def test_markdown_text_flattens_lines_and_caps_length():
    assert "\n" not in markdown_text("a\n# heading\n- item")
    assert len(markdown_text("x" * 1000, limit=50)) == 50


def test_a_token_file_keeps_the_operator_token_across_restarts(tmp_path):
    path = tmp_path / "state" / "legs-token"
    first = operator_token(None, path)
    assert path.stat().st_mode & 0o777 == 0o600
    assert operator_token(None, path) == first  # the restart reads it back
    assert operator_token("from-the-env", path) == "from-the-env"  # LEGS_TOKEN / --token win
    settings = make_settings(tmp_path, step_interval_s=0.02)
    with TestClient(create_app(dataclasses.replace(settings, token=first))) as before:
        before.post("/api/login", json={"token": first})
        cookie = before.cookies["legs_operator"]
    restarted = dataclasses.replace(settings, token=operator_token(None, path))
    with TestClient(create_app(restarted)) as after:
        after.cookies.set("legs_operator", cookie)
        assert after.get("/api/auth").json()["operator"] is True


@pytest.mark.parametrize(("content", "problem"), [("", "found nothing"), ("two words\n", "found spaces")])
def test_a_bad_token_file_is_an_error_naming_it(tmp_path, content, problem):
    path = tmp_path / "token"
    path.write_text(content)
    with pytest.raises(ValueError, match=f"--token-file {path}: expected one token on one line, {problem}"):
        operator_token(None, path)
