"""End to end in headless Debian Chromium (Playwright): the console as a person, a visitor and an
attacker use it.

Needs `apt-get install chromium` (/usr/bin/chromium) and the Python `playwright` package; never
`playwright install`. The screenshots land in tests/server/artifacts/. Each test starts `legs serve`
in a subprocess, as a user does; they are slow (about a minute together), so they run with `-m slow`.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.server.server_support import spawned_serve

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(os.environ.get("LEGS_TEST_ARTIFACTS", Path(__file__).parent / "artifacts"))
TOKEN = "browser-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
XSS = "<img src=x onerror=window.__xss=1>"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
# every page records what its Content-Security-Policy blocked (an init script is not subject to it)
CSP_WATCH = (
    "document.addEventListener('securitypolicyviolation', (e) => "
    "(window.__csp = window.__csp || []).push(e.violatedDirective + ' ' + e.blockedURI));"
)

pytestmark = [
    pytest.mark.slow,
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(), reason="needs Debian's chromium (apt-get install chromium)"
    ),
]


@contextlib.contextmanager
def serve(tmp_path: Path, *extra: str) -> Iterator[str]:
    """`legs serve` in a subprocess, as a user starts it; yields the console's base URL."""
    with spawned_serve(tmp_path, TOKEN, "--step-interval", "0.25", *extra) as base:
        yield base


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with serve(tmp_path_factory.mktemp("serve")) as base:
        yield base


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    playwright = pytest.importorskip("playwright.sync_api")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with playwright.sync_playwright() as p:
        # launch() gives Chromium a fresh temporary profile (it refuses an explicit --user-data-dir)
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield browser
        browser.close()


@pytest.fixture
def context(chromium: Any) -> Iterator[Any]:
    """A fresh browser profile (no cookies) whose pages record page errors and CSP violations."""
    ctx = chromium.new_context(viewport={"width": 1600, "height": 1000})
    ctx.add_init_script(CSP_WATCH)
    ctx.errors = []
    ctx.on("page", lambda page: page.on("pageerror", lambda exc: ctx.errors.append(str(exc))))
    yield ctx
    ctx.close()


def _console(context: Any, base: str) -> Any:
    """The operator console, logged in through its ?token= link, with its first frame drawn."""
    page = context.new_page()
    page.goto(f"{base}/?token={TOKEN}")
    page.wait_for_function("() => window.__legsFrames >= 1 && map.frame !== null && operator")
    page.click("#reset")
    page.wait_for_function("() => map.frame.step === 0 && map.frame.status === 'paused'")
    return page


def _clean(page: Any) -> None:
    """No script error and nothing the Content-Security-Policy had to block."""
    assert page.evaluate("() => window.__csp || []") == []


def _session(base: str) -> dict:
    return httpx.get(base + "/api/session", timeout=5).json()


def test_console_runs_a_search_and_shows_it_live(served: str, context: Any, tmp_path: Path):
    page = _console(context, served)
    assert page.locator("#login-card").is_hidden()
    uniform = page.evaluate("() => map.frame.belief")

    page.fill("#instruction", "the red cup")
    page.click("#send")
    page.wait_for_function("() => map.frame.instruction === 'the red cup'")
    assert page.evaluate("() => map.frame.belief") != uniform
    assert "the red cup" in page.inner_text("#instruction-shown")

    box = page.locator("#map").bounding_box()  # drag a pointing ray: left edge, row 8, to the right
    page.mouse.move(box["x"] + 0.03 * box["width"], box["y"] + 0.15 * box["height"])
    page.mouse.down()
    page.mouse.move(box["x"] + 0.5 * box["width"], box["y"] + 0.15 * box["height"], steps=8)
    page.mouse.up()
    page.wait_for_function("() => map.frame.cone !== null")
    cone = page.evaluate("() => map.frame.cone")
    assert cone["axis"][0] > 0.8 and abs(cone["axis"][1]) < 0.1

    frames_before = page.evaluate("() => window.__legsFrames")
    page.click("#run")
    page.wait_for_function(
        f"() => window.__legsFrames >= {frames_before} + 5 && map.frame.step >= 4", timeout=30_000
    )
    assert page.inner_text("#status-pill").lower() in ("running", "done")
    running = page.evaluate("() => map.frame")
    assert running["belief"] != uniform and running["step"] >= 4

    page.frame_locator("#view3d-frame").locator("canvas").first.wait_for(timeout=30_000)
    time.sleep(3)  # let the 3D view draw the latest frames
    page.locator("#view3d").screenshot(path=str(ARTIFACTS / "view3d.png"))
    page.screenshot(path=str(ARTIFACTS / "console.png"), full_page=True)
    page.click("#stop")
    page.wait_for_function("() => ['paused', 'done'].includes(map.frame.status)")
    recording = page.evaluate("() => map.frame.recording")
    replay = context.new_page()
    replay.goto(f"{served}/replay/{recording}")
    replay.wait_for_function("() => frames.length > 3")
    replay.locator("#slider").fill("1")
    assert replay.inner_text("#pos").startswith("2 /")
    replay.screenshot(path=str(ARTIFACTS / "replay.png"))
    watch = context.new_page()
    watch.goto(f"{served}/watch")
    watch.wait_for_function("() => window.__legsFrames >= 1")
    watch.frame_locator("#view3d-frame").locator("canvas").first.wait_for(timeout=30_000)
    time.sleep(3)
    assert watch.locator("#run").count() == 0 and watch.locator("#stop").count() == 0
    watch.screenshot(path=str(ARTIFACTS / "watch.png"))
    for p in (page, replay, watch):
        _clean(p)
    assert not context.errors, context.errors
    assert (ARTIFACTS / "view3d.png").stat().st_size > 10_000


def test_stop_and_the_active_tab_keep_their_colour_when_hovered(served: str, context: Any):
    page = _console(context, served)
    stop = page.locator("#stop")
    plain = stop.evaluate("(el) => getComputedStyle(el).backgroundImage")
    stop.hover()
    hovered = stop.evaluate("(el) => [getComputedStyle(el).backgroundImage, getComputedStyle(el).color]")
    assert "linear-gradient" in plain and "linear-gradient" in hovered[0], hovered
    assert hovered[1] == "rgb(255, 255, 255)"
    stop.screenshot(path=str(ARTIFACTS / "stop-hover.png"))
    tab = page.locator("#layer-tabs button.on")
    tab.hover()
    assert tab.evaluate("(el) => getComputedStyle(el).backgroundColor") == "rgb(29, 36, 51)"
    assert tab.evaluate("(el) => getComputedStyle(el).color") == "rgb(255, 255, 255)"
    page.locator("#layer-tabs").screenshot(path=str(ARTIFACTS / "tab-hover.png"))
    _clean(page)


def test_instructions_replace_unless_added_and_spaces_are_refused(served: str, context: Any):
    page = _console(context, served)
    page.fill("#instruction", "     ")
    page.click("#send")
    assert "no words" in page.inner_text("#status-line")
    assert page.evaluate("() => map.frame.instruction") is None

    def send(text: str, button: str, count: int) -> float:
        page.fill("#instruction", text)
        page.click(button)
        page.wait_for_function(f"() => (map.frame.instructions || []).length === {count}")
        page.wait_for_function(f"() => map.frame.instruction.endsWith({text!r})")
        return float(page.evaluate("() => map.frame.max_belief"))

    once = send("the red cup", "#send", 1)
    alone = page.evaluate("() => map.frame.belief")
    again = send("the red cup", "#send", 1)  # replaces: the same belief, not twice the evidence
    assert again == pytest.approx(once, rel=1e-6) and page.evaluate("() => map.frame.belief") == alone
    send("by the window", "#add", 2)  # an explicit add keeps both, grounded together
    assert page.evaluate("() => map.frame.instructions") == ["the red cup", "by the window"]
    assert page.evaluate("() => map.frame.belief") != alone
    assert page.inner_text("#instruction-shown").startswith("“the red cup” + “by the window”")
    page.locator("aside").screenshot(path=str(ARTIFACTS / "instruction-add.png"))
    assert send("the red cup", "#send", 1) == pytest.approx(once, rel=1e-6)  # and a new one replaces both
    _clean(page)


def test_after_find_a_banner_says_what_was_found_and_run_is_off(served: str, context: Any):
    page = _console(context, served)
    page.fill("#instruction", "the red cup")
    page.click("#send")
    page.wait_for_function("() => map.frame.instruction === 'the red cup'")
    page.click("[data-cmd=find]")
    page.wait_for_function("() => map.frame.status === 'done'")
    banner = page.locator("#result")
    banner.wait_for(state="visible")
    text = banner.inner_text()
    assert text.startswith("FIND: the robot names ") and "Press ↺ Reset to search again." in text
    assert "true target is hidden" in text  # right or wrong is not for visitors while hidden
    assert page.inner_text("#status-line").startswith("FIND after 1 step:")  # no stale "start"
    assert page.is_disabled("#run") and page.is_disabled("#step") and page.is_disabled("[data-cmd=forward]")
    assert page.is_enabled("#reset") and page.is_enabled("#stop")
    page.screenshot(path=str(ARTIFACTS / "result-banner.png"), full_page=True)
    page.check("#reveal")
    page.wait_for_function("() => map.frame.found && map.frame.found.success !== undefined")
    page.wait_for_function("() => /right|wrong/.test(document.getElementById('result').innerText)")
    page.locator("#result").screenshot(path=str(ARTIFACTS / "result-revealed.png"))
    page.uncheck("#reveal")
    page.click("#reset")
    page.wait_for_function("() => map.frame.status === 'paused' && map.frame.step === 0")
    assert banner.is_hidden() and page.is_enabled("#run")
    _clean(page)


def test_a_photo_is_placed_by_the_typed_camera_pose_and_previewed_without_changing_the_belief(
    served: str, context: Any, tmp_path: Path
):
    """The console sends the photo's camera pose and apply=false with a "preview only" upload, and
    the belief stays as it was whatever the photo shows."""
    from PIL import Image

    page = _console(context, served)
    before = page.evaluate("() => map.frame.belief")
    pose = '{"position": [1, 0.5, 1.4], "yaw_deg": 90, "pitch_deg": -20}'
    page.fill("#photo-pose", pose)
    page.check("#photo-preview")
    photo = tmp_path / "photo.png"
    Image.new("RGB", (64, 48), (120, 120, 120)).save(photo)
    # what the console puts in the form besides the file (Playwright does not show multipart bodies)
    page.evaluate(
        """() => { window.__sent = []; const send = window.fetch;
        window.fetch = (url, opts) => { if (opts && opts.body instanceof FormData)
          window.__sent.push(Object.fromEntries([...opts.body.entries()].filter(([k]) => k !== "file")));
          return send(url, opts); }; }"""
    )
    with page.expect_response(lambda r: r.url.endswith("/api/gesture/image")):
        page.set_input_files("#gesture-file", str(photo))
    assert page.evaluate("() => window.__sent") == [{"apply": "false", "camera_pose": pose}]
    page.wait_for_function("() => document.getElementById('status-line').innerText.length > 0")
    assert page.evaluate("() => map.frame.belief") == before
    _clean(page)


def test_labels_stay_readable_on_pale_yellow_cells_and_marks_are_few(served: str, context: Any):
    page = _console(context, served)
    page.fill("#instruction", "the red cup")
    page.click("#send")
    page.wait_for_function("() => map.frame.instruction !== null")
    page.click("#layer-tabs button[data-layer=language]")
    # the label under the object on the palest cell: white text needs a dark outline there
    contrast = page.evaluate(
        """() => map.scene.objects.map((o) => {
        const c = map.cellPx, cs = map.scene.cell_size;
        const [px, py] = map.px((o.cell[0] + 0.5) * cs, (o.cell[1] + 0.5) * cs);
        const cell = map.ctx.getImageData(px - c / 2 + 2, py - c / 2 + 2, 1, 1).data;
        const d = map.ctx.getImageData(px - c / 2, py + c * 0.2, c, c * 0.28).data;
        let dark = 0, light = 0;
        for (let i = 0; i < d.length; i += 4) {
          const lum = 0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2];
          if (lum < 60) dark++; else if (lum > 235) light++;
        }
        return { id: o.id, cell: 0.2126 * cell[0] + 0.7152 * cell[1] + 0.0722 * cell[2], dark, light };
    }).sort((a, b) => b.cell - a.cell)[0]"""
    )
    assert contrast["cell"] > 180, contrast  # a pale cell, where white alone vanished
    assert contrast["dark"] > 20 and contrast["light"] > 20, contrast
    page.locator("#map").screenshot(path=str(ARTIFACTS / "map-labels.png"))
    marks = [t for t in page.locator("#kappa span").all_inner_texts() if t.startswith("mark")]
    assert len(marks) <= 5
    page.locator("#kappa").screenshot(path=str(ARTIFACTS / "marks.png"))
    _clean(page)


def test_a_refused_token_is_said_and_the_api_docs_render(served: str, context: Any):
    context.add_cookies([{"name": "legs_operator", "value": "token-of-the-last-run", "url": served}])
    page = context.new_page()
    page.goto(served + "/")
    page.locator("#login-why").wait_for(state="visible")
    assert "token was refused" in page.inner_text("#login-why")
    assert page.is_disabled("#run")
    page.locator("#login-card").screenshot(path=str(ARTIFACTS / "token-refused.png"))
    docs = context.new_page()
    docs.goto(served + "/docs")
    docs.locator(".opblock").first.wait_for(timeout=20_000)
    assert "Unable to render" not in docs.inner_text("body")
    assert docs.locator(".opblock").count() >= 15
    docs.screenshot(path=str(ARTIFACTS / "docs.png"))
    for p in (page, docs):
        _clean(p)


def test_a_page_on_another_port_cannot_drive_the_robot(served: str, context: Any, tmp_path: Path):
    """The forgery of the issue: a page on another localhost port posts to the API, no-cors and by a
    form, with the operator's cookie attached (SameSite lets it through between ports)."""
    _console(context, served)  # the operator is logged in: the cookie is in this browser
    before = _session(served)
    evil = tmp_path / "evil"
    evil.mkdir()
    (evil / "index.html").write_text(
        f"""<!doctype html><body>
<form id="f" method="POST" action="{served}/api/session/control" enctype="text/plain">
<input name='{{"action": "start", "x": "' value='"}}'></form>
<script>
Promise.allSettled([
  fetch("{served}/api/robot/turn_left", {{method: "POST", mode: "no-cors", credentials: "include"}}),
  fetch("{served}/api/robot/look", {{method: "POST", mode: "no-cors", credentials: "include"}}),
]).then(() => {{ window.__sent = true; document.getElementById("f").submit(); }});
</script></body>"""
    )
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(evil))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    assert [c["name"] for c in context.cookies(served)] == ["legs_operator"]  # sent to any port of the host
    sent: set[str] = set()  # the forged requests the browser really sent
    answered: dict[str, int] = {}
    page = context.new_page()
    page.on("request", lambda r: sent.add(r.url.split("/api/")[-1]))
    page.on("response", lambda r: answered.__setitem__(r.url.split("/api/")[-1], r.status))
    forged = {"robot/turn_left", "robot/look", "session/control"}
    try:
        page.goto(f"http://127.0.0.1:{server.server_address[1]}/")
        deadline = time.time() + 15
        while not (forged <= sent and "session/control" in answered):
            assert time.time() < deadline, (sent, answered)
            page.wait_for_timeout(100)  # (events reach the handlers only inside Playwright calls)
    finally:
        server.shutdown()
    # the form's navigation shows the answer; the fetches' answers the browser withholds from the
    # page (Cross-Origin-Resource-Policy), and the state below shows that they changed nothing
    assert answered["session/control"] == 403
    after = _session(served)
    assert after["frame"]["pose"] == before["frame"]["pose"]
    assert after["frame"]["step"] == before["frame"]["step"] and after["frame"]["status"] == "paused"


def test_names_from_a_scene_file_and_an_instruction_render_as_text(context: Any, tmp_path: Path):
    """A scene file the operator loads by path is the engine's, not the API's (which refuses such
    names): its markup must still show as text, in the console, the visitors' page and the replay."""
    scene = tmp_path / "xss.yaml"
    scene.write_text(
        f"name: '{XSS}'\nsize: [6, 6]\ncell_size: 0.5\nrobot: {{x: 0, y: 0, heading: 0}}\n"
        f"objects:\n  - {{id: '{XSS}', cell: [4, 4], category: cup, attributes: {{color: red}}}}\n"
        "  - {id: book, cell: [1, 4], category: book, attributes: {color: blue}}\n"
    )
    with serve(tmp_path, "--scene", str(scene)) as base:
        page = _console(context, base)
        page.fill("#instruction", XSS)
        page.click("#send")
        page.wait_for_function(f"() => map.frame.instruction === {XSS!r}")
        page.click("summary")  # open "Scene & recordings"
        page.wait_for_function("() => document.getElementById('recordings').innerText.includes('#')")
        assert XSS in page.inner_text("#recordings")
        assert XSS in page.inner_text("#instruction-shown")
        assert page.locator("#recordings img, #instruction-shown img, #kappa img").count() == 0
        recording = page.evaluate("() => map.frame.recording")
        page.screenshot(path=str(ARTIFACTS / "xss-console.png"), full_page=True)
        watch = context.new_page()
        watch.goto(base + "/watch")
        watch.wait_for_function(f"() => map.frame && map.frame.instruction === {XSS!r}")
        assert XSS in watch.inner_text("#instruction-shown")
        replay = context.new_page()
        replay.goto(f"{base}/replay/{recording}")
        replay.wait_for_function("() => frames.length >= 1")
        assert XSS in replay.inner_text("#title") and XSS in replay.inner_text("#inputs")
        for p in (page, watch, replay):
            assert p.evaluate("() => window.__xss") is None
            assert p.locator("img[src=x]").count() == 0
            _clean(p)
        replay.screenshot(path=str(ARTIFACTS / "xss-replay.png"), full_page=True)
    assert not context.errors, context.errors
