"""End to end in a real headless browser: Debian's chromium driven by Python playwright.

Loads the page, sees the canvas, presses Play, and checks on the server side that the session
walked; saves a screenshot (into the test's tmp dir; with ``STEPSAFE_UPDATE_SCREENSHOT=1`` it
refreshes the README's docs/screenshot.png instead) after closing viser's "Software WebGL
rendering detected" notice with its own close button (SwiftShader here; a GPU shows none); then
adds an obstacle by clicking the ground where the initial camera shows a chosen point; types a
decimal into a field (no warning), a refused value (the field reverts), a speed by Enter, and
reads the final status once the run reaches the path end.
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


def field(page, label: str):
    """The text input of the panel row labelled ``label``."""
    return page.locator(f".mantine-Flex-root:has(label:text-is('{label}')) input").first


def type_and_enter(page, label: str, text: str) -> None:
    """Replace a field's text key by key, as a person types, then press Enter."""
    box = field(page, label)
    box.click()
    box.press("Control+a")
    # Slower than viser's 50 ms update throttle: its client keeps only the latest pending
    # message, so a key and Enter within 50 ms could lose the key.
    box.press_sequentially(text, delay=120)
    page.wait_for_timeout(200)
    box.press("Enter")


def ground_pixel(served, x: float, y: float) -> tuple[float, float]:
    """Where the ground point (x, y) [m] shows in the 1280 x 800 page, by the initial camera."""
    import numpy as np

    from app.web.camera import FOV, project

    cam = served.server.initial_camera
    uv = project(np.array([[x, y, 0.0]]), cam.position, cam.look_at, fov=FOV, aspect=1.6)[0]
    return float(uv[0] * 1280), float(uv[1] * 800)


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
                notice = page.locator("#webgl-software-rendering")
                # Software WebGL: close the notice with its own close button. At 1-3 frames/s
                # a press can come before the button listens: press until the notice is gone.
                for _ in range(10):
                    if not notice.count():
                        break
                    notice.locator("button").dispatch_event("click")
                    wait_until(lambda: not notice.count(), 3.0)
                assert not notice.count()
                rows = len(served.live.trace.rows)
                page.get_by_role("button", name="Play", exact=True).click(timeout=30_000)
                assert wait_until(lambda: served.live.playing, 10.0)
                assert wait_until(lambda: len(served.live.trace.rows) >= rows + 6, 30.0)
                assert served.live.biped.time > 2.0 and not served.live.fallen
                page.wait_for_timeout(500)
                page.screenshot(path=str(screenshot))
                # Add an obstacle by clicking the ground, below the path, away from the robot.
                target = (3.0, -1.2)
                px, py = ground_pixel(served, *target)
                page.get_by_role("button", name="Add (click ground)").click(timeout=30_000)
                # The client arms click events only once the server's enable message arrives,
                # which under load (software WebGL) can take a while: click until it lands. The
                # add mode is one-shot, so a late duplicate click cannot add a second obstacle.
                for _ in range(15):
                    page.mouse.click(px, py)
                    if wait_until(lambda: len(served.live.planner.obstacles) >= 3, 2.0):
                        break
                page.wait_for_timeout(500)
                assert len(served.live.planner.obstacles) == 3
                x, y = served.live.planner.obstacles[-1].center_at(0.0)
                print("clicked", (px, py), "for", target, "landed", (x, y))
                assert abs(x - target[0]) < 0.3 and abs(y - target[1]) < 0.3
                # A decimal typed key by key applies once, on Enter, with no warning.
                type_and_enter(page, "gamma (0, 1]", "0.55")
                assert wait_until(lambda: served.live.planner.config.gamma == 0.55, 10.0)
                assert [m for m in served.live.frame().messages if m[1] != "info"] == []
                assert page.get_by_text("must be in").count() == 0
                # A refused value reverts its field to the session's value.
                type_and_enter(page, "gamma (0, 1]", "0")
                assert wait_until(lambda: field(page, "gamma (0, 1]").input_value() == "0.55", 10.0)
                assert served.live.planner.config.gamma == 0.55
                # Full speed to the path end; the status says the run is over.
                type_and_enter(page, "Speed [x real time]", "8")
                assert wait_until(lambda: served.live.speed == 8.0, 10.0)
                assert wait_until(lambda: served.live.reached_end, 120.0)
                text = "reached the path end at step"
                assert wait_until(lambda: page.get_by_text(text).count() > 0, 20.0)
                assert page.get_by_text("Reached the path end").count() > 0
            finally:
                browser.close()
    finally:
        served.stop()
    assert screenshot.stat().st_size > 10_000
