"""The page's layout on a desktop and a phone: tables scroll in their own box, the headline comes first,
and cells read as text.

The structural checks read the HTML; the geometric ones measure the page in headless
Chromium at 1280 px (a desktop) and 390 px (a phone) and are skipped, saying so, without it.
"""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import pytest

from feedmix.pipeline.runner import build_report
from feedmix.report import html as html_render
from feedmix.report.build import _calibration_blocks

from .browser import CHROMIUM, Browser, needs_chromium


@pytest.fixture(scope="module")
def page(run_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("layout")
    build_report(run_folder, out)
    return out / "report.html"


class _Outline(HTMLParser):
    """Each <table> with the tag and class of its parent; the order of top-level landmarks in <main>."""

    def __init__(self):
        super().__init__()
        self.stack: list[tuple[str, str]] = []
        self.tables: list[tuple[str, str]] = []
        self.landmarks: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(self.stack[-1] if self.stack else ("", ""))
        if self.stack and self.stack[-1][0] == "main" and tag in ("section", "nav", "h1"):
            self.landmarks.append(f"{tag}#{a.get('id', '')}")
        self.stack.append((tag, a.get("class") or ""))

    def handle_endtag(self, tag):
        while self.stack:
            if self.stack.pop()[0] == tag:
                break


def _outline(path) -> _Outline:
    p = _Outline()
    p.feed(path.read_text(encoding="utf-8"))
    return p


@pytest.mark.slow
def test_every_table_in_a_scrolling_box(page):
    o = _outline(page)
    assert len(o.tables) >= 10  # the headline and the run's tables: the check is not vacuous
    assert all(parent == ("div", "scroll") for parent in o.tables), o.tables
    css = html_render.CSS.replace(" ", "")
    assert "div.scroll{overflow-x:auto;" in css


@pytest.mark.slow
def test_headline_before_contents(page):
    """In the DOM (so in every browser, without CSS, in a screen reader) the headline precedes the contents."""
    marks = _outline(page).landmarks
    assert marks[0] == "h1#"
    assert marks[1] == "section#headline"
    assert marks[2] == "nav#"


class _Cells(HTMLParser):
    """The text of every table cell."""

    def __init__(self):
        super().__init__()
        self.cells: list[str] = []
        self._open = False

    def handle_starttag(self, tag, attrs):
        if tag in ("td", "th"):
            self._open = True
            self.cells.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._open = False

    def handle_data(self, data):
        if self._open:
            self.cells[-1] += data


@pytest.mark.slow
def test_cells_read_as_text_not_as_python(page):
    """No cell shows a raw dict or list (``{'delimiter': 'comma', ...}``) or a JSON object."""
    p = _Cells()
    p.feed(page.read_text(encoding="utf-8"))
    assert len(p.cells) > 100
    raw = [c for c in p.cells if re.search(r"[{\[]\s*['\"]", c) or re.search(r"['\"]\s*:\s", c)]
    assert raw == []
    assert "variant" in p.cells and "delimiter comma, decimal point" in p.cells  # the default log's ingestion


def test_calibration_as_rows():
    """A likelihood calibration (the fusion summary's ``calibration``) reads as one row per fitted parameter."""
    cal = {"params": {"C2": 317874.7, "f": 0.9999999999999999}, "std": {"C2": 18110.2, "f": 0.0},
           "start": {"C2": 248000.0, "f": 0.5}, "log_likelihood": 15696.9, "success": False,
           "message": "the optimum lies on a search bound (not identified)", "window_s": 59.99999999999872,
           "fitted_description": {"C2": "transverse stiffness of the suspension [N m^-1]",
                                  "f": "tyre-road friction coefficient, sets the contact law's F_k [-]"},
           "iterations": 41}
    table, note = _calibration_blocks(cal)
    assert table.columns[:3] == ["parameter", "meaning", "unit"]
    assert table.rows == [["C2", "transverse stiffness of the suspension", "N m⁻¹", "248,000", "317,875", "18,110"],
                          ["f", "tyre-road friction coefficient, sets the contact law's F_k", "-", "0.5", "1", "0"]]
    # a fit that is not identified says so where the numbers are, and unknown keys are not dropped
    assert note.kind == "warning" and "not identified" in note.text and "first 60 s" in note.text
    assert "iterations: 41" in note.text


MEASURE = """
JSON.stringify({
  page: document.documentElement.scrollWidth,
  headline_top: document.querySelector('table.headline').getBoundingClientRect().top,
  headline_right: Math.max(...Array.from(document.querySelectorAll('table.headline td, table.headline th'))
                           .map(e => e.getBoundingClientRect().right)),
  boxes: Array.from(document.querySelectorAll('div.scroll')).map(d => ({
      caption: (d.querySelector('caption') || {textContent: d.firstElementChild.className}).textContent,
      client: d.clientWidth, scroll: d.scrollWidth, right: d.getBoundingClientRect().right})),
  images: Array.from(document.images).map(i => (i.closest('div.figscroll') || i).getBoundingClientRect().right)
})
"""


def _measure(path, width: int, height: int) -> dict:
    """Lay the page out in a viewport of ``width`` x ``height`` CSS px (mobile emulation below 600 px)."""
    with Browser(CHROMIUM) as b:
        target = b.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        sid = b.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        b.send("Page.enable", session=sid)
        b.send("Emulation.setDeviceMetricsOverride", {"width": width, "height": height, "deviceScaleFactor": 1,
                                                      "mobile": width < 600}, session=sid)
        b.send("Page.navigate", {"url": path.resolve().as_uri()}, session=sid)
        b.wait_event("Page.loadEventFired")
        res = b.send("Runtime.evaluate", {"expression": MEASURE, "returnByValue": True}, session=sid)
    return json.loads(res["result"]["value"])


@pytest.mark.slow
@needs_chromium
def test_phone_page_never_wider_than_the_screen(page):
    m = _measure(page, 390, 844)
    assert m["page"] <= 390, "the page scrolls sideways on a phone"
    for box in m["boxes"]:
        assert box["right"] <= 390, box  # a wide table scrolls inside its box, not the page
    # a figure keeps a legible width and pans inside its own box, which stays on the screen
    assert all(right <= 390 for right in m["images"])
    # the headline's numbers, interval included, are on the first screen and inside its width
    assert m["headline_top"] < 844
    assert m["headline_right"] <= 390
    # the tables of a run are wider than a phone: the wrapper is what keeps them on the screen
    assert any(box["scroll"] > box["client"] for box in m["boxes"])


@pytest.mark.slow
@needs_chromium
def test_desktop_tables_fit_their_column(page):
    m = _measure(page, 1280, 900)
    assert m["page"] <= 1280
    # every table, the Tyres table included, fits the text column (1 px: sub-pixel rounding of the widths)
    wide = [box["caption"] for box in m["boxes"] if box["scroll"] > box["client"] + 1]
    assert wide == []
