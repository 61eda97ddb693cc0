"""End to end in headless Debian Chromium (Playwright): the console runs a search the way a person would.

Needs `apt-get install chromium` (/usr/bin/chromium) and the Python `playwright` package; never
`playwright install`. The screenshots land in tests/server/artifacts/.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from server.bench_load import free_port, serve_command

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(os.environ.get("LEGS_TEST_ARTIFACTS", Path(__file__).parent / "artifacts"))
TOKEN = "browser-test-token"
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

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(), reason="needs Debian's chromium (apt-get install chromium)"
    ),
]


@pytest.fixture
def served(tmp_path: Path) -> Iterator[str]:
    """`legs serve` in a subprocess, as a user starts it; yields the console's base URL."""
    port, viser_port = free_port(), free_port()
    cmd = serve_command(port, viser_port, tmp_path / "rec.sqlite", TOKEN, "--step-interval", "0.25")
    log = (tmp_path / "serve.log").open("w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=Path(__file__).parents[2])
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 60
        while True:
            try:
                if httpx.get(base + "/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert proc.poll() is None, (tmp_path / "serve.log").read_text()
            assert time.time() < deadline, "legs serve did not come up"
            time.sleep(0.3)
        yield base
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        log.close()


def test_console_runs_a_search_and_shows_it_live(served: str, tmp_path: Path):
    playwright = pytest.importorskip("playwright.sync_api")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with playwright.sync_playwright() as p:
        # launch() gives Chromium a fresh temporary profile (it refuses an explicit --user-data-dir)
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1600, "height": 1000})
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(f"{served}/?token={TOKEN}")
        page.wait_for_function("() => window.__legsFrames >= 1 && map.frame !== null")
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
        assert int(page.inner_text("#st-step")) >= 1

        page.frame_locator("#view3d-frame").locator("canvas").first.wait_for(timeout=30_000)
        time.sleep(3)  # let the 3D view draw the latest frames
        page.locator("#view3d").screenshot(path=str(ARTIFACTS / "view3d.png"))
        page.screenshot(path=str(ARTIFACTS / "console.png"), full_page=True)
        page.click("#stop")
        page.wait_for_function("() => ['paused', 'done'].includes(map.frame.status)")
        recording = page.evaluate("() => map.frame.recording")
        replay = browser.new_page(viewport={"width": 1400, "height": 900})
        replay.goto(f"{served}/replay/{recording}")
        replay.wait_for_function("() => frames.length > 3")
        replay.locator("#slider").fill("1")
        assert replay.inner_text("#pos").startswith("2 /")
        replay.screenshot(path=str(ARTIFACTS / "replay.png"))
        watch = browser.new_page(viewport={"width": 1400, "height": 900})
        watch.goto(f"{served}/watch")
        watch.wait_for_function("() => window.__legsFrames >= 1")
        watch.frame_locator("#view3d-frame").locator("canvas").first.wait_for(timeout=30_000)
        time.sleep(3)
        assert watch.locator("#run").count() == 0 and watch.locator("#stop").count() == 0
        watch.screenshot(path=str(ARTIFACTS / "watch.png"))
        browser.close()
    assert not errors, errors
    assert (ARTIFACTS / "view3d.png").stat().st_size > 10_000
    shutil.copy(ARTIFACTS / "view3d.png", tmp_path / "view3d.png")
