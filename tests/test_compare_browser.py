"""`kr5sim compare`'s report.html in headless Chromium (tests/browser.py): its video plays with its
file's duration at the size of the panes side by side, its plot loads, the page is not blank."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from browser import CHECK, CHROMIUM, Browser, mp4_duration, region

from kr5sim.app.compare import compare
from kr5sim.app.compare_report import write_comparison
from kr5sim.app.html import png_size

pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="Chromium is not installed (Debian: apt-get install chromium; .ci/run installs it)",
)
PANE = (320, 180)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    chromium = Browser()
    yield chromium
    assert chromium.close() == [], "Chromium processes were left running"


@pytest.fixture(scope="module", params=["side", "overlay"])
def folder(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """compare's files for two runs of the line at 1 m/s, rendered small at 10 frames/s."""
    out = tmp_path_factory.mktemp(request.param)
    comparison = compare(
        ["planner=analytic", "planner=jacobian,rate=10"], "line", speed=1.0, max_error_mm=None
    )
    write_comparison(comparison, out, layout=request.param, fps=10, size=PANE)
    return out


@pytest.mark.slow
def test_compare_page_plays_its_video(browser: Browser, folder: Path) -> None:
    browser.open(folder / "report.html")
    found = json.loads(browser.evaluate(CHECK))
    (video,) = found["videos"]
    why = f"{video} (H.264: canPlayType = {found['h264']!r})"
    assert video["src"] == "compare.mp4" and video["error"] is None and video["play"] == "ok", why
    assert video["readyState"] >= 3 and video["currentTime"] > 0.1 and video["presented"] > 1, why
    expected, fps = mp4_duration(folder / "compare.mp4")
    assert abs(video["duration"] - expected) <= 1 / fps + 1e-6, why
    side = folder.name.startswith("side")
    assert (video["width"], video["height"]) == ((2 * PANE[0], PANE[1]) if side else PANE), why
    (image,) = found["images"]
    assert image["src"] == "errors.png" and image["complete"]
    assert (image["naturalWidth"], image["naturalHeight"]) == png_size(folder / "errors.png")
    shot = browser.screenshot(found["height"])
    assert region(shot, image["box"]).std() > 10
    not_white = (shot < 235).any(axis=2).mean()
    assert shot.std() > 30 and 0.05 < not_white < 0.95, (shot.std(), not_white)
