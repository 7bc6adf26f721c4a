"""The report in a real browser: headless Chromium loads it without console errors or requests,
every image decodes, and the first screen is not blank.

Needs Debian's Chromium: ``apt-get update && apt-get install -y chromium`` (or set
FEEDMIX_CHROMIUM to a Chromium/Chrome executable).  Skipped, saying so, when absent.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib import image as mpimg

from feedmix.pipeline.runner import build_report

from .browser import CHROMIUM, inspect_page, needs_chromium

pytestmark = [needs_chromium, pytest.mark.slow]  # a headless browser and a built report: 40 s


@pytest.fixture(scope="module")
def page(run_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("browser")
    build_report(run_folder, out)
    return inspect_page(CHROMIUM, out / "report.html", screenshot=out / "screen.png")


def test_loads_without_console_errors_or_requests(page):
    assert page["console"] == []
    assert page["requests"] == []
    assert page["title"].startswith("Tyre wear of the mobile feed mixer")
    assert page["sections"] >= 9


def test_every_image_decodes(page):
    assert len(page["images"]) == 11  # 6 study figures, the gain map, 4 for the field log
    for img in page["images"]:
        assert img["ok"] and img["complete"], img["alt"]
        assert img["width"] > 0 and img["height"] > 0, img["alt"]
        assert img["scheme"] == "data"


def test_screenshot_not_blank(page):
    shot = mpimg.imread(io.BytesIO(page["screenshot"]), format="png")
    grey = shot[..., :3].mean(axis=2)
    assert shot.shape[0] >= 900 and shot.shape[1] >= 1200
    # text and tables: a real share of non-white pixels, and contrast
    assert np.mean(grey < 0.9) > 0.02
    assert grey.std() > 0.05
