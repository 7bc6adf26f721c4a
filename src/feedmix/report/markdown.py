"""Render a :class:`~feedmix.report.document.Document` as Markdown, figures linked from ``figures/``.

Text is plain text with ``**strong**`` spans (:mod:`.document`), and some of it
comes from the user: log file names, design and phase names, the run folder's
name, the definition.  :func:`text` makes each piece one line of literal text:
line breaks become spaces, and every character that could start Markdown or
raw HTML (a heading, a list, a quote, a link or a remote image, a code span,
an HTML tag or entity) is escaped, so what renders is exactly the text.
"""

from __future__ import annotations

import re
from urllib.parse import quote

from .document import Answer, Bullets, Document, Figure, Headline, Para, Pre, Table

_STRONG = re.compile(r"\*\*(.+?)\*\*")
#: Line breaks of every kind (CommonMark ends a line at \n and \r; editors also at the Unicode separators).
_BREAKS = re.compile(r"[\r\n\v\f\x1c-\x1e\x85\u2028\u2029]+")
#: Inline Markdown and HTML: backslash, code span, emphasis, strikethrough, links and images, tags, entities,
#: table cells, a heading's closing #s; an underscore only where it could emphasise (not inside a word).
_INLINE = re.compile(r"[\\`*\[\]<&|~#]|(?<![0-9A-Za-z])_|_(?![0-9A-Za-z])")
_ENTITIES = {"<": "&lt;", "&": "&amp;"}
#: What makes a line a block of its own when it starts it: heading, quote, list, rule, setext, fence, table.
_BLOCK_START = re.compile(r"[#>+\-=]|\d{1,9}[.)]")


def _escape(s: str) -> str:
    return _INLINE.sub(lambda m: _ENTITIES.get(m.group(), "\\" + m.group()), s)


def text(value, line_start: bool = False) -> str:
    """``value`` as one line of literal Markdown text, ``**strong**`` spans kept.

    ``line_start``: the text begins a line (a paragraph, a list item, a quote),
    so a leading ``#``, ``>``, ``-``, ``+``, ``=`` or ``1.`` is escaped too.
    """
    s = _BREAKS.sub(" ", str(value)).replace("\t", " ")
    parts = _STRONG.split(s)  # even indices: plain text; odd: the inside of a **strong** span
    out = "".join(_escape(p) if i % 2 == 0 else f"**{_escape(p)}**" for i, p in enumerate(parts))
    if line_start:
        out = out.lstrip(" ")  # four leading spaces would make a code block
        m = _BLOCK_START.match(out)
        if m:
            out = out[:m.end() - 1] + "\\" + out[m.end() - 1:]
    return out


def _cell(value) -> str:
    return text(value)


def _fence(body: str) -> str:
    """A code fence longer than any run of backticks in ``body``, so nothing in it can close the block."""
    longest = max((len(m) for m in re.findall(r"`+", body)), default=0)
    return "`" * max(3, longest + 1)


def _table(columns, rows, numeric=frozenset(), caption="") -> list[str]:
    out = [f"**{text(caption)}**", ""] if caption else []
    out.append("| " + " | ".join(_cell(c) for c in columns) + " |")
    out.append("|" + "|".join("---:" if i in numeric else "---" for i in range(len(columns))) + "|")
    out.extend("| " + " | ".join(_cell(c) for c in r) + " |" for r in rows)
    return out + [""]


def _block(b) -> list[str]:
    if isinstance(b, Para):
        return [("> " if b.kind != "text" else "") + text(b.text, line_start=True), ""]
    if isinstance(b, Bullets):
        return [f"- {text(i, line_start=True)}" for i in b.items] + [""]
    if isinstance(b, Answer):
        return [f"> {text(b.label, line_start=True)}", ">", f"> **{text(b.value)}** {text(b.interval)}", ">",
                f"> {text(b.verdict, line_start=True)}", ">", f"> {text(b.basis, line_start=True)}", ""]
    if isinstance(b, Headline):
        return _table(["", "value", "comment"], [[f"**{k}**", v, c] for k, v, c in b.rows])
    if isinstance(b, Table):
        return _table(b.columns, b.rows, b.numeric, b.caption)
    if isinstance(b, Figure):
        return [f"![{text(b.alt)}](figures/{quote(b.name, safe='')}.png)", "", f"*Figure {b.number}.* {text(b.caption)}",
                ""]
    if isinstance(b, Pre):
        body = b.text.rstrip("\n")
        fence = _fence(body)
        return ([f"**{text(b.caption)}**", ""] if b.caption else []) + [fence, body, fence, ""]
    raise TypeError(f"unknown report block {type(b).__name__}")


def render(doc: Document) -> str:
    """The whole report as Markdown text."""
    out = [f"# {text(doc.title)}", "", f"*{text(doc.subtitle)}*", ""]
    for s in doc.sections:
        out += ["#" * s.level + " " + text(s.title), ""]
        for b in s.blocks:
            out += _block(b)
    return "\n".join(out).rstrip("\n") + "\n"
