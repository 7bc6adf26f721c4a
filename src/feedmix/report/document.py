"""The report as data: sections of blocks that :mod:`.html` and :mod:`.markdown` both render.

Building the text once and rendering it twice keeps the HTML page and the Markdown file
in step: the same headline numbers, tables and captions.  Text may mark ``**strong**``
spans; everything else is plain text (the renderers escape it).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Para:
    """A paragraph; ``kind`` is ``text``, ``note`` (set off) or ``warning``."""

    text: str
    kind: str = "text"


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Headline:
    """The key numbers: rows of (label, value, comment)."""

    rows: list[tuple[str, str, str]]


@dataclass
class Answer:
    """The one answer at the top: the value on the best evidence, its interval, the verdict, what it rests on.

    ``word`` is the verdict's word (:data:`feedmix.verdict.WORDS`), for styling.
    """

    label: str
    value: str
    interval: str
    verdict: str
    word: str
    basis: str


@dataclass
class Table:
    """A table of strings; ``numeric`` marks right-aligned columns."""

    columns: list[str]
    rows: list[list[str]]
    caption: str = ""
    numeric: set[int] = field(default_factory=set)
    small: bool = False


@dataclass
class Figure:
    """A rendered figure: PNG bytes, a file name under ``figures/``, its number and caption."""

    name: str
    png: bytes
    caption: str
    alt: str
    number: int = 0


@dataclass
class Pre:
    """Preformatted text (a config file)."""

    text: str
    caption: str = ""


@dataclass
class Section:
    anchor: str
    title: str
    blocks: list = field(default_factory=list)
    level: int = 2


@dataclass
class Document:
    title: str
    subtitle: str
    sections: list[Section] = field(default_factory=list)

    def figures(self) -> list[Figure]:
        return [b for s in self.sections for b in s.blocks if isinstance(b, Figure)]
