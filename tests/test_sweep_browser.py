"""`kr5sim sweep report`'s report.html in headless Chromium (tests/browser.py): each of its plots loads,
shown at its PNG's size, and the page is not blank."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from browser import CHECK, CHROMIUM, Browser, region
from test_sweep_report import META, fake_rows

from kr5sim.app.html import png_size
from kr5sim.app.sweep.report import write_report
from kr5sim.app.sweep.report_tables import plot_names

pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="Chromium is not installed (Debian: apt-get install chromium; .ci/run installs it)",
)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    chromium = Browser()
    yield chromium
    assert chromium.close() == [], "Chromium processes were left running"


@pytest.mark.slow
def test_sweep_page_shows_its_plots(browser: Browser, tmp_path: Path) -> None:
    """Every plot of the page (one per varying axis too) loads, at its size, drawn."""
    write_report(fake_rows(), META, tmp_path)
    browser.open(tmp_path / "report.html")
    found = json.loads(browser.evaluate(CHECK))
    assert found["videos"] == []
    images = found["images"]
    assert [image["src"] for image in images] == plot_names(fake_rows())
    shot = browser.screenshot(found["height"])
    for image in images:
        size = png_size(tmp_path / image["src"])
        assert image["complete"] and (image["naturalWidth"], image["naturalHeight"]) == size, image
        assert tuple(image["box"][2:]) == size, image  # shown at its own size, not scaled
        assert region(shot, image["box"]).std() > 10, image  # drawn, not an empty box
    not_white = (shot < 235).any(axis=2).mean()
    assert shot.std() > 30 and 0.05 < not_white < 0.95, (shot.std(), not_white)
