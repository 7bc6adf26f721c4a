"""The contact-law section: it formats the contact stage's outputs (and computes nothing), on a desktop and a phone."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from feedmix.pipeline.runner import build_report, read_run
from feedmix.report.build import _Figures, num, pct
from feedmix.report.contact import READS, contact_section
from feedmix.report.document import Figure, Para, Table
from feedmix.pipeline.stages import REPORT_READS

from .browser import CHROMIUM, Browser, needs_chromium


def _tables(sec) -> dict:
    return {b.caption.split(" (")[0]: b for b in sec.blocks if isinstance(b, Table)}


def test_the_report_reads_what_the_section_formats():
    assert set(READS) <= set(REPORT_READS)


@pytest.mark.slow
def test_section_shows_each_law_and_margin_as_stored(run_folder):
    run = read_run(run_folder)
    figs = _Figures()
    sec = contact_section(run, figs)
    figs.render()  # the PNGs are rendered once the report is assembled
    laws = pd.read_parquet(run_folder / "datasets" / "contact_laws")
    margins = pd.read_parquet(run_folder / "datasets" / "breakaway")
    summary = json.loads((run_folder / "contact_summary.json").read_text())
    assert len(laws) >= 2 and summary["study_contact"] in set(laws["contact"])
    tables = _tables(sec)
    side = tables["The same day and wear law under each contact law"]
    assert len(side.rows) == len(laws)
    for row, (_, law) in zip(side.rows, laws.iterrows()):
        assert row[0].startswith(law["contact"])
        assert row[3:6] == [num(law["ratio"]), pct(law["share"], False), pct(law["gain"])]
    assert sum(r[0].endswith("(this run)") for r in side.rows) == 1
    brk = tables["Breakaway margins of the tyre law per design and phase"]
    assert [r[:2] for r in brk.rows] == margins[["design", "phase"]].astype(str).values.tolist()
    assert [r[4] for r in brk.rows] == [num(x / 1e3) for x in margins["demand"]]
    # the reason for the default quotes the run's own numbers: the sine law's standing share, the demand
    why = sec.blocks[0].text
    sine = laws[laws["contact"] == "sine"]
    assert pct(float(sine["standstill_share"].iloc[0]), False, 0) in why
    assert num(summary["smallest_margin"]["baseline"]["demand"] / 1e3) in why
    assert why.count(". ") + why.endswith(".") == 2 + why.count("eq. ")  # two sentences after the lead-in
    (figure,) = [b for b in sec.blocks if isinstance(b, Figure)]
    assert figure.name == "gain_map" and figure.png.startswith(b"\x89PNG")
    assert f"{summary['map_points']} × {summary['map_points']} days" in figure.caption


@pytest.mark.slow
def test_section_formats_what_it_is_given(run_folder):
    """Change a stored number and the section shows the change: it reads, it does not recompute."""
    run = read_run(run_folder)
    laws = run.contact["contact_laws"].copy()
    laws.loc[0, "gain"] = 0.5
    laws.loc[0, "warnings"] = "phase 'x' integrated from rest"
    run.contact = {**run.contact, "contact_laws": laws}
    figs = _Figures()
    sec = contact_section(run, figs)
    figs.render()  # the PNGs are rendered once the report is assembled
    side = _tables(sec)["The same day and wear law under each contact law"]
    assert side.rows[0][5] == "+50.0 %"
    warnings = [b.text for b in sec.blocks if isinstance(b, Para) and b.kind == "warning"]
    assert any("phase 'x' integrated from rest" in w for w in warnings)


@pytest.mark.slow
def test_section_says_when_the_outputs_are_missing(run_folder):
    run = read_run(run_folder)
    run.contact = {}
    figs = _Figures()
    sec = contact_section(run, figs)
    figs.render()  # the PNGs are rendered once the report is assembled
    assert [b.kind for b in sec.blocks] == ["warning"]


MEASURE = """
(async () => {
  const sec = document.querySelector('section#contact');
  const imgs = Array.from(sec.querySelectorAll('img'));
  for (const i of imgs) { try { await i.decode(); } catch (e) {} }
  return JSON.stringify({
    page: document.documentElement.scrollWidth,
    images: imgs.map(i => ({w: i.naturalWidth, right: i.getBoundingClientRect().right,
                            box: i.closest('div.figscroll') ? i.closest('div.figscroll').getBoundingClientRect().right
                                                            : null})),
    boxes: Array.from(sec.querySelectorAll('div.scroll')).map(d => ({client: d.clientWidth, scroll: d.scrollWidth,
                                                                     right: d.getBoundingClientRect().right}))});
})()
"""


@pytest.fixture(scope="module")
def page(run_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("contact")
    build_report(run_folder, out)
    return out / "report.html"


@pytest.mark.slow
@needs_chromium
@pytest.mark.parametrize("width", [1280, 390])
def test_section_on_a_desktop_and_a_phone(page, width):
    with Browser(CHROMIUM) as b:
        target = b.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        sid = b.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        b.send("Page.enable", session=sid)
        b.send("Emulation.setDeviceMetricsOverride", {"width": width, "height": 900, "deviceScaleFactor": 1,
                                                      "mobile": width < 600}, session=sid)
        b.send("Page.navigate", {"url": page.resolve().as_uri()}, session=sid)
        b.wait_event("Page.loadEventFired")
        res = b.send("Runtime.evaluate", {"expression": MEASURE, "awaitPromise": True, "returnByValue": True},
                     session=sid)
    m = json.loads(res["result"]["value"])
    assert m["page"] <= width
    assert len(m["images"]) == 1 and m["images"][0]["w"] > 0  # the gain map decodes
    # on a phone the figure keeps a legible width and pans inside its own box; the box stays on the page
    assert m["images"][0]["box"] is not None and m["images"][0]["box"] <= width
    if width >= 1280:
        assert m["images"][0]["right"] <= width
    assert len(m["boxes"]) == 2 and all(box["right"] <= width for box in m["boxes"])
    if width >= 1280:  # on a desktop both tables fit their column (1 px: sub-pixel rounding)
        assert all(box["scroll"] <= box["client"] + 1 for box in m["boxes"])
