"""Names from the user cannot inject markup: the attack (a hostile log name, duty-cycle name and
definition), then the promise (the HTML has only feedmix's elements and attributes; the Markdown
only feedmix's headings, links and images; the hostile text shows up as text)."""

from __future__ import annotations

import json
import re
import shutil
from html.parser import HTMLParser

import pytest

from feedmix.pipeline.runner import build_report
from feedmix.report.document import Bullets, Document, Figure, Headline, Para, Pre, Section, Table
from feedmix.report.html import render as render_html
from feedmix.report.markdown import render as render_md
from feedmix.report.markdown import text as md_text

from .conftest import LOG_STEM

# a file name may hold anything but '/' and NUL: quotes, angle brackets, newlines
LOG = 'x"><meta http-equiv=refresh content=0;url=https:evil.example>\n# Log'
CYCLE = "x\n\n# Headline ![pwn](https://evil.example/p.png) [click](https://evil.example)"
SOURCE = "<img src=https://evil.example/q.png> `code` **ok** _em_ | cell"
CONFIG_TAIL = "\n# ```\n```\n# Injected\n<img src=https://evil.example/c.png>\n```\n"


class Elements(HTMLParser):
    """Every start tag with its attributes, and all text."""

    def __init__(self, page: str):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []
        self.feed(page)

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def hostile_run(run_folder, tmp_path):
    """A copy of the run folder whose field log, duty cycle and definition carry the names above."""
    root = tmp_path / "run"
    shutil.copytree(run_folder, root)
    for old, new in [(f"datasets/logs/log={LOG_STEM}", f"datasets/logs/log={LOG}"),
                     (f"datasets/fusion/log={LOG_STEM}", f"datasets/fusion/log={LOG}"),
                     (f"ingest/{LOG_STEM}.ingest.json", f"ingest/{LOG}.ingest.json"),
                     (f"fusion/{LOG_STEM}.json", f"fusion/{LOG}.json")]:
        (root / old).rename(root / new)
    ws = json.loads((root / "wear_summary.json").read_text())
    ws["duty_cycle"]["name"], ws["duty_cycle"]["source"] = CYCLE, SOURCE
    ws["duty_cycle"]["phases"][0]["name"] = LOG
    (root / "wear_summary.json").write_text(json.dumps(ws))
    with open(root / "config.toml", "a") as fh:
        fh.write(CONFIG_TAIL)
    build_report(root, root)
    return (root / "report.html").read_text(), (root / "report.md").read_text()


@pytest.fixture(scope="module")
def pages(run_folder, tmp_path_factory):
    return hostile_run(run_folder, tmp_path_factory.mktemp("hostile"))


@pytest.mark.slow
def test_html_has_only_feedmix_elements_and_attributes(pages):
    page = Elements(pages[0])
    metas = [a for t, a in page.tags if t == "meta"]
    assert len(metas) == 3 and not any("refresh" in str(a).lower() for a in metas)  # charset, CSP, viewport
    ids = [a["id"] for _, a in page.tags if "id" in a]
    assert ids and all(re.fullmatch(r"[a-z0-9-]+", i) for i in ids) and len(ids) == len(set(ids))
    for tag, attrs in page.tags:
        assert set(attrs) <= {"id", "class", "src", "alt", "href", "lang", "charset", "http-equiv", "content",
                              "name", "scope"}, (tag, attrs)
        assert "evil.example" not in attrs.get("src", "") + attrs.get("href", "") + attrs.get("content", "")
        if tag == "img":
            assert attrs["src"].startswith("data:image/png;base64,")
        if tag == "a":
            assert attrs["href"][1:] in ids  # in-page links only, each to an existing id
    assert not any(t in ("script", "iframe", "object", "embed", "base", "link", "form") for t, _ in page.tags)
    text = "".join(page.text)
    # the names show up as text, whole (the log's newline is kept as whitespace in HTML text)
    assert LOG.replace("\n", " ") in text.replace("\n", " ")
    assert "<img src=https://evil.example/q.png>" in text and "# Injected" in text


def fenced(md: str) -> tuple[str, list[str]]:
    """The Markdown without its code blocks, and the code blocks (CommonMark's backtick fences)."""
    outside, blocks, fence, body = [], [], None, []
    for line in md.splitlines():
        if fence is None and re.fullmatch(r"`{3,}", line):
            fence, body = line, []
        elif fence is not None and re.fullmatch(r"`{3,}", line) and len(line) >= len(fence):
            blocks.append("\n".join(body))
            fence = None
        elif fence is not None:
            body.append(line)
        else:
            outside.append(line)
    assert fence is None, "an unclosed code fence"
    return "\n".join(outside), blocks


def links(prose: str) -> list[tuple[str, str]]:
    """``('!' or '', target)`` of every link and image: an unescaped ``[`` ... unescaped ``](``."""
    return re.findall(r"(?<!\\)(!?)\[(?:[^\]\\]|\\.)*\]\(([^)]*)\)", prose)


@pytest.mark.slow
def test_markdown_has_only_feedmix_headings_links_and_images(pages):
    page, md = Elements(pages[0]), pages[1]
    prose, code = fenced(md)
    # the same headings as the HTML page, none more (a name's newline cannot start a line)
    headings = [line for line in prose.splitlines() if re.match(r" {0,3}#{1,6}( |$)", line)]
    assert len(headings) == sum(t in ("h1", "h2", "h3", "h4", "h5", "h6") for t, _ in page.tags)
    assert not any(line.lstrip().startswith(("# Headline", "# Log", "# Injected")) for line in prose.splitlines())
    # images only from figures/, no links, no raw HTML tags, no code spans outside the code blocks
    found = links(prose)
    assert found and all(bang == "!" and src.startswith("figures/") for bang, src in found)
    assert not re.search(r"(?<!\\)<[A-Za-z/!?]", prose)
    assert not re.search(r"(?<!\\)`", prose)
    # the definition, hostile tail included, stays inside one code block
    assert any(CONFIG_TAIL.strip() in block for block in code)


def test_markdown_text_escapes_and_keeps_strong():
    assert md_text("a\n\n# b") == "a \\# b"
    assert md_text("# title", line_start=True) == "\\# title"
    assert md_text("- item", line_start=True) == "\\- item"
    assert md_text("1. item", line_start=True) == "1\\. item"
    assert md_text("    code", line_start=True) == "code"
    assert md_text("**k_a** = 1e-4 [mm^3/J]") == "**k_a** = 1e-4 \\[mm^3/J\\]"
    assert md_text("![x](http://e/x.png) <b>") == "!\\[x\\](http://e/x.png) &lt;b>"
    assert md_text("field_log_synthetic and _em_") == "field_log_synthetic and \\_em\\_"


def test_renderers_escape_every_block():
    evil = '"><meta http-equiv=refresh content=0>\n# x ![i](https://evil.example/i.png)'
    doc = Document(evil, evil, [
        Section(evil, evil, [Para(evil), Para(evil, "warning"), Bullets([evil]), Headline([(evil, evil, evil)]),
                             Table([evil], [[evil]], evil), Figure(evil, b"\x89PNG", evil, evil, 1),
                             Pre(evil + "\n```\n", evil)]),
        Section(evil, evil, [], level=3)])
    page = Elements(render_html(doc))
    assert [t for t, _ in page.tags if t == "meta"] == ["meta"] * 3
    ids = [a["id"] for _, a in page.tags if "id" in a]
    assert len(ids) == len(set(ids)) == 3 and all(re.fullmatch(r"[a-z0-9-]+", i) for i in ids)
    md = render_md(doc)
    prose, code = fenced(md)
    assert [len(re.match("#+", line).group()) for line in prose.splitlines() if line.startswith("#")] == [1, 2, 3]
    assert "evil.example/i.png)" in prose and all(src.startswith("figures/") for _, src in links(prose))
    assert len(code) == 1 and "```" in code[0]
