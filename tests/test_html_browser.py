"""report.html in a real browser: headless Chromium (Debian's `chromium`, driven by tests/browser.py)
loads the page from disk and plays every video (H.264 MP4s rendered by kr5sim: the right duration,
frames decoded and painted), loads every image, and paints a page that is not blank. Skipped where
Chromium is missing.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import CHECK, CHROMIUM, Browser, mp4_duration, region, session_members

from kr5sim import run
from kr5sim.app import html, paper, report
from kr5sim.app.html import png_size
from kr5sim.viz import plot_run, write_video

pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="Chromium is not installed (Debian: apt-get install chromium; .ci/run installs it), so"
    " report.html is not checked in a browser",
)
# each video its own length and frame rate: each duration is checked against its own file
VIDEO_SETTLE_S = [0.1, 0.5, 0.9, 1.3]  # [s] simulated after the path's end
VIDEO_FPS = [10, 15, 10, 15]


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    chromium = Browser()
    yield chromium
    assert chromium.close() == [], "Chromium processes were left running"


@pytest.fixture(scope="module")
def paper_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`kr5sim paper`'s files, with short real videos: the paper's line at 1 m/s (1.2-2.4 s simulated)
    rendered small by kr5sim's own write_video, each of its own length and at its own frame rate."""
    out = tmp_path_factory.mktemp("paper")
    videos = {}
    runs = zip(paper.VIDEO_RUNS, paper.VIDEO_FILES, VIDEO_SETTLE_S, VIDEO_FPS, strict=True)
    for (name, planner), file, settle, fps in runs:
        log = run("line", speed=1.0, accel=4.0, rate=50, settle=settle)
        write_video(log, out / file, fps=fps, size=(320, 180))
        errors = {key: log.summary[key] for key in ("pos_err_max_mm", "pos_err_rms_mm")}
        plot_run(log, out / f"{name}_{planner}.png")
        videos[f"{name}_{planner}"] = {"file": file, **errors, "plot": f"{name}_{planner}.png"}
    report.write_report(paper.run(repeats=1), out, videos)  # type: ignore[arg-type]
    return out


@pytest.fixture(scope="module")
def checked(browser: Browser, paper_folder: Path) -> tuple[dict[str, Any], np.ndarray]:
    """What CHECK found on report.html, and a screenshot of the whole page after it."""
    browser.open(paper_folder / "report.html")
    found = json.loads(browser.evaluate(CHECK))
    deadline = time.monotonic() + 10  # [s] the compositor may show a paused video's frame a little later
    while True:
        shot = browser.screenshot(found["height"])
        if all(region(shot, v["box"]).std() > 10 for v in found["videos"]) or time.monotonic() > deadline:
            return found, shot
        time.sleep(0.1)


@pytest.mark.slow
def test_report_plays_its_videos_and_shows_its_images(
    checked: tuple[dict[str, Any], np.ndarray], paper_folder: Path
) -> None:
    """Each of the four videos reaches a playable state (readyState >= 3, no error), plays (its time
    advances), has its file's duration (frames / fps, within a frame) and size; its frame is painted
    (not the page's blank video box). Figure 5 loads at 990 x 675 and is painted."""
    found, shot = checked
    videos, images = found["videos"], found["images"]
    assert [v["src"] for v in videos] == paper.VIDEO_FILES
    for v in videos:
        why = f"{v} (this Chromium's H.264 support: canPlayType = {found['h264']!r})"
        assert v["error"] is None and v["play"] == "ok" and v["readyState"] >= 3, why
        assert v["currentTime"] > 0.1 and v["presented"] > 1, why  # it played: frames were shown
        expected, fps = mp4_duration(paper_folder / v["src"])
        assert abs(v["duration"] - expected) <= 1 / fps + 1e-6, why
        assert (v["width"], v["height"]) == (320, 180), why
        assert region(shot, v["box"]).std() > 10, f"{v['src']}: its box is blank"
    assert [i["src"] for i in images] == [paper.FIGURE, *paper.PLOT_FILES]  # each run's plot by its video
    for image in images:
        size = (990, 675) if image["src"] == paper.FIGURE else png_size(paper_folder / image["src"])
        assert image["complete"] and (image["naturalWidth"], image["naturalHeight"]) == size, image
        assert region(shot, image["box"]).std() > 10, f"{image['src']}: not painted"


def test_report_page_is_not_blank(checked: tuple[dict[str, Any], np.ndarray]) -> None:
    """A screenshot of the whole page shows text, tables, the figure and the videos: not one colour,
    and a good share of it not white."""
    found, shot = checked
    assert shot.shape[0] == found["height"] > 2000  # tables, figure and four videos, one below another
    not_white = (shot < 235).any(axis=2).mean()
    assert shot.std() > 30 and 0.1 < not_white < 0.9, (shot.std(), not_white)


def test_the_check_finds_broken_files(browser: Browser, tmp_path: Path) -> None:
    """The same check on a page whose image is missing and whose videos are missing or not video:
    the browser reports each as broken (so the tests above can fail)."""
    (tmp_path / "garbage.mp4").write_bytes(os.urandom(4096))
    page = html.Page("broken").image("missing.png", "gone", 100, 100)
    page.video("missing.mp4", 320, 180).video("garbage.mp4", 320, 180).write(tmp_path / "page.html")
    browser.open(tmp_path / "page.html")
    found = json.loads(browser.evaluate(CHECK))
    shot = browser.screenshot(found["height"])
    assert [i["naturalWidth"] for i in found["images"]] == [0]
    assert [v["src"] for v in found["videos"]] == ["missing.mp4", "garbage.mp4"]
    for v in found["videos"]:
        assert v["readyState"] == 0 and (v["error"] is not None or v["networkState"] == 3), v
        assert v["play"] == "not tried" and v["duration"] is None  # NaN
        assert region(shot, v["box"]).std() < 1  # the empty box: no frame painted


def test_chromium_is_stopped_completely() -> None:
    """Closing the browser leaves none of its processes running."""
    chromium = Browser()
    pid = chromium.process.pid
    assert session_members(pid)  # it runs: the browser and its helpers
    assert chromium.close() == []
    assert chromium.process.returncode is not None
