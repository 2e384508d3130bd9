"""End to end in a real headless browser: Debian's chromium driven by Python playwright.

Loads the page, sees the canvas, presses Play, and checks on the server side that the session
walked; saves a screenshot (into the test's tmp dir; with ``STEPSAFE_UPDATE_SCREENSHOT=1`` it
refreshes the README's docs/screenshot.png instead); then adds an obstacle by clicking the ground.
Skipped, with the reason, where /usr/bin/chromium is absent (``.ci/run`` installs it).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from playwright import sync_api

CHROMIUM = Path("/usr/bin/chromium")
README_SCREENSHOT = Path(__file__).parents[1] / "docs" / "screenshot.png"
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(), reason=f"{CHROMIUM} is absent (.ci/run installs Debian's chromium)"
)


def wait_until(condition, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def test_page_loads_play_walks_and_screenshot(tmp_path):
    from app.web.serve import start_app

    update = os.environ.get("STEPSAFE_UPDATE_SCREENSHOT") == "1"
    screenshot = README_SCREENSHOT if update else tmp_path / "screenshot.png"

    served = start_app(port=0, playing=False, preview=10)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=FLAGS)
            try:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.goto(served.url("127.0.0.1"))
                page.wait_for_selector("canvas", timeout=30_000)
                assert wait_until(lambda: bool(served.server.get_clients()), 10.0)  # connected
                rows = len(served.live.trace.rows)
                page.get_by_role("button", name="Play", exact=True).click(timeout=30_000)
                assert wait_until(lambda: served.live.playing, 10.0)
                assert wait_until(lambda: len(served.live.trace.rows) >= rows + 6, 30.0)
                assert served.live.biped.time > 2.0 and not served.live.fallen
                page.wait_for_timeout(500)
                page.screenshot(path=str(screenshot))
                # Add an obstacle by clicking the ground, near the camera, away from the robot.
                page.get_by_role("button", name="Add (click ground)").click(timeout=30_000)
                # The client arms click events only once the server's enable message arrives,
                # which under load (software WebGL) can take a while: click until it lands. The
                # add mode is one-shot, so a late duplicate click cannot add a second obstacle.
                for _ in range(15):
                    page.mouse.click(200, 700)
                    if wait_until(lambda: len(served.live.planner.obstacles) >= 3, 2.0):
                        break
                page.wait_for_timeout(500)
                assert len(served.live.planner.obstacles) == 3
                x, y = served.live.planner.obstacles[-1].center_at(0.0)
                assert x < 1.5 and y < -0.5  # in front of the camera, below the path
            finally:
                browser.close()
    finally:
        served.stop()
    assert screenshot.stat().st_size > 10_000
