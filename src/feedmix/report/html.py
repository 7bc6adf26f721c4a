"""Render a :class:`~feedmix.report.document.Document` as one self-contained HTML page.

Figures are embedded as base64 PNG, the style sheet is inline, the page has no script,
and a Content-Security-Policy forbids every request except ``data:`` images, so the page
opens the same from a mail attachment, a USB stick or an archive in ten years.

Some text comes from the user (log file names, design and phase names, the run folder's
name, the definition): all text is escaped, every attribute value is escaped with its
quotes, and element ids (section anchors, figure ids) are slugs of ``[a-z0-9-]`` made
unique in the page (:class:`_Slugs`), so no name can end an attribute or add an element.
"""

from __future__ import annotations

import base64
import html
import re

from .document import Answer, Bullets, Document, Figure, Headline, Para, Pre, Table

CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

CSS = """
:root { --ink: #1a1a1a; --muted: #555; --rule: #c8c8c8; --accent: #1b3a6b; --warm: #e08a2c; }
* { box-sizing: border-box; }
body { font-family: "DejaVu Sans", "Helvetica Neue", Arial, sans-serif; color: var(--ink); margin: 0;
       line-height: 1.45; font-size: 15px; background: #fff; }
main { max-width: 62rem; margin: 0 auto; padding: 1.5rem 1.5rem 4rem; }
p, li { overflow-wrap: anywhere; }  /* long paths and overrides break instead of widening a phone page */
h1 { font-size: 1.7rem; margin: 0.2rem 0 0.2rem; color: var(--accent); }
.subtitle { color: var(--muted); margin: 0 0 1rem; }
h2 { font-size: 1.3rem; margin: 2.2rem 0 0.6rem; padding-bottom: 0.2rem; border-bottom: 2px solid var(--accent); }
h3 { font-size: 1.08rem; margin: 1.5rem 0 0.4rem; }
nav.toc { border: 1px solid var(--rule); padding: 0.5rem 1rem; margin: 1rem 0; background: #fafafa; }
nav.toc ol { margin: 0.2rem 0; padding-left: 1.4rem; columns: 2; }
nav.toc a { color: var(--accent); text-decoration: none; }
div.scroll { overflow-x: auto; margin: 0.6rem 0 1rem; }
table { border-collapse: collapse; margin: 0; width: 100%; }
th, td { border-bottom: 1px solid var(--rule); padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #eef1f6; border-bottom: 2px solid var(--accent); font-weight: 600; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
td.num { white-space: nowrap; }
td { min-width: 6em; }  /* a squeezed column keeps short words (two-way) on one line */
table.small { font-size: 0.82rem; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: 0.2rem 0; }
table.headline { border: 2px solid var(--accent); }
table.headline th { width: 34%; background: #eef1f6; border-bottom: 1px solid var(--rule); }
table.headline td.value { font-weight: 700; font-size: 1.05rem; white-space: nowrap; }
table.headline td.comment { color: var(--muted); font-size: 0.9rem; }
div.answer { border: 3px solid var(--accent); padding: 0.6rem 1rem; margin: 0.6rem 0 1rem; background: #f4f6fa; }
div.answer p { margin: 0.25rem 0; }
div.answer .label { font-weight: 600; }
div.answer .value { font-size: 1.9rem; font-weight: 700; color: var(--accent); line-height: 1.15; }
div.answer .interval { font-size: 1rem; font-weight: 400; color: var(--ink); }
div.answer .verdict { font-size: 1.1rem; }
div.answer .verdict strong { padding: 0 0.3rem; border-radius: 3px; }
div.answer.above .verdict strong { background: #d9efd9; }
div.answer.below .verdict strong, div.answer.undecided .verdict strong { background: #fde2c8; }
div.answer.overlaps .verdict strong { background: #eef1f6; }
div.answer .basis { color: #333; font-size: 0.92rem; }
p.note { border-left: 4px solid var(--rule); padding: 0.3rem 0.8rem; color: #333; background: #f7f7f7; }
p.warning { border-left: 4px solid var(--warm); padding: 0.3rem 0.8rem; background: #fff4e8; }
figure { margin: 1rem 0 1.6rem; break-inside: avoid; page-break-inside: avoid; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto; }
figcaption { font-size: 0.9rem; color: #333; margin-top: 0.3rem; }
pre { background: #f6f6f6; border: 1px solid var(--rule); padding: 0.6rem; overflow-x: auto; font-size: 0.8rem;
      white-space: pre-wrap; }
footer { color: var(--muted); font-size: 0.85rem; margin-top: 3rem; border-top: 1px solid var(--rule); }
@media (max-width: 40rem) {
  body { font-size: 14px; }
  main { padding: 0.8rem 0.75rem 3rem; }
  h1 { font-size: 1.3rem; }
  h2 { font-size: 1.12rem; margin-top: 1.6rem; }
  nav.toc ol { columns: 1; }
  caption { position: sticky; left: 0; }
  table.headline, table.headline tbody, table.headline tr, table.headline th, table.headline td {
    display: block; width: auto; }
  table.headline tr { border-bottom: 1px solid var(--rule); padding: 0.2rem 0; }
  table.headline th, table.headline td { border-bottom: none; background: none; padding: 0.1rem 0.5rem; }
  table.headline td.value { white-space: normal; }
  /* a figure keeps a width at which its 8-9 pt text reads (about 9 px); the phone pans across it */
  div.figscroll { overflow-x: auto; }
  div.figscroll img { max-width: none; width: 36rem; }
}
@media print {
  body { font-size: 10.5pt; }
  main { max-width: none; padding: 0; }
  nav.toc { display: none; }
  h2 { break-after: avoid; }
  table, tr { break-inside: avoid; }
  div.scroll { overflow: visible; }  /* paper does not scroll: print the whole table */
}
"""


def inline(text: str) -> str:
    """Escape text and turn ``**x**`` into ``<strong>x</strong>``."""
    return re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", html.escape(str(text), quote=False))


def attr(value) -> str:
    """A value escaped for a double-quoted attribute."""
    return html.escape(str(value), quote=True)


class _Slugs:
    """Element ids: lower-case ASCII letters, digits and ``-``, unique within one page."""

    def __init__(self):
        self.used: set[str] = set()

    def __call__(self, name: str) -> str:
        base = re.sub(r"[^a-z0-9]+", "-", str(name).lower()).strip("-") or "section"
        slug, n = base, 1
        while slug in self.used:
            n += 1
            slug = f"{base}-{n}"
        self.used.add(slug)
        return slug


def _scroll(table: str) -> str:
    """A table in its own horizontally scrolling box, so a wide table never widens the page."""
    return f'<div class="scroll">{table}</div>'


def _table(t: Table, cls: str = "") -> str:
    classes = " ".join(c for c in (cls, "small" if t.small else "") if c)
    out = [f'<table class="{attr(classes)}">' if classes else "<table>"]
    if t.caption:
        out.append(f"<caption>{inline(t.caption)}</caption>")
    out.append("<thead><tr>" + "".join(f'<th class="num">{inline(c)}</th>' if i in t.numeric else
                                       f"<th>{inline(c)}</th>" for i, c in enumerate(t.columns)) + "</tr></thead>")
    out.append("<tbody>")
    for row in t.rows:
        out.append("<tr>" + "".join(f'<td class="num">{inline(c)}</td>' if i in t.numeric else
                                    f"<td>{inline(c)}</td>" for i, c in enumerate(row)) + "</tr>")
    out.append("</tbody></table>")
    return _scroll("\n".join(out))


def _block(b, slug) -> str:
    if isinstance(b, Para):
        cls = f' class="{attr(b.kind)}"' if b.kind != "text" else ""
        return f"<p{cls}>{inline(b.text)}</p>"
    if isinstance(b, Bullets):
        return "<ul>" + "".join(f"<li>{inline(i)}</li>" for i in b.items) + "</ul>"
    if isinstance(b, Answer):
        return (f'<div class="answer {attr(b.word)}"><p class="label">{inline(b.label)}</p>'
                f'<p class="value">{inline(b.value)} <span class="interval">{inline(b.interval)}</span></p>'
                f'<p class="verdict">{inline(b.verdict)}</p><p class="basis">{inline(b.basis)}</p></div>')
    if isinstance(b, Headline):
        rows = "".join(f'<tr><th scope="row">{inline(k)}</th><td class="value">{inline(v)}</td>'
                       f'<td class="comment">{inline(c)}</td></tr>' for k, v, c in b.rows)
        return _scroll(f'<table class="headline"><tbody>{rows}</tbody></table>')
    if isinstance(b, Table):
        return _table(b)
    if isinstance(b, Figure):
        data = base64.b64encode(b.png).decode("ascii")
        return (f'<figure id="{slug("fig-" + b.name)}"><div class="figscroll"><img src="data:image/png;base64,{data}" '
                f'alt="{attr(b.alt)}"></div><figcaption><strong>Figure {int(b.number)}.</strong> '
                f"{inline(b.caption)}</figcaption></figure>")
    if isinstance(b, Pre):
        cap = f"<p><strong>{inline(b.caption)}</strong></p>" if b.caption else ""
        return f"{cap}<pre>{html.escape(b.text)}</pre>"
    raise TypeError(f"unknown report block {type(b).__name__}")


def render(doc: Document) -> str:
    """The whole page as a string."""
    slug = _Slugs()
    anchors = [slug(s.anchor) for s in doc.sections]
    toc = "".join(f'<li><a href="#{a}">{inline(s.title)}</a></li>' for s, a in zip(doc.sections, anchors)
                  if s.level == 2)
    body = []
    for i, (s, a) in enumerate(zip(doc.sections, anchors)):
        tag = f"h{min(max(int(s.level), 1), 6)}"
        body.append(f'<section id="{a}"><{tag}>{inline(s.title)}</{tag}>')
        body.extend(_block(b, slug) for b in s.blocks)
        body.append("</section>")
        if i == 0:  # the first section (the headline) comes first, on a phone's first screen too
            body.append(f'<nav class="toc"><strong>Contents</strong><ol>{toc}</ol></nav>')
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{html.escape(str(doc.title))}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<main>\n"
        f"<h1>{inline(doc.title)}</h1>\n<p class=\"subtitle\">{inline(doc.subtitle)}</p>\n"
        + "\n".join(body)
        + f"\n<footer><p>{inline(doc.subtitle)}</p></footer>\n</main>\n</body>\n</html>\n"
    )
