"""The product names no file outside the repository (issue 11, item 7).

A user who clones feedmix has only the repository: every source the README, the docs, the
code, the pipeline definitions, the sample data and the tests cite must be inside it
(docs/model.md) or in the literature.  This test scans every tracked file of the product for
paths that leave the repository and for citations of the development notes, and fails with
``file:line`` of each hit.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THIS = Path(__file__).resolve()

#: Top-level folders and files that make up the product.
PRODUCT = ("src", "docs", "tests", "pipelines", "data", "README.md", "pyproject.toml")

#: (pattern, what it is).  Each pattern names a file outside the repository or cites the
#: development notes; docs/model.md and the literature replace them.
FORBIDDEN = [
    (re.compile(r"\.\./shared\b"), "a path into ../shared, outside the repository"),
    (re.compile(r"(?<![\w.])/work/"), "an absolute path of the development machine"),
    (re.compile(r"\bshared/(notes|seed)\b"), "the shared notes or seed folder"),
    (re.compile(r"\bnotes/[\w.-]+\.md\b"), "a file of the notes folder"),
    (re.compile(r"\bmodel\.md item\b", re.I), "an item of the notes' model.md"),
    (re.compile(r"\b(style|paper)\.md\b"), "a notes or seed file (cite the paper by title)"),
    (re.compile(r"\bnotes item\b", re.I), "a citation of the notes"),
    (re.compile(r"\(notes[,)]", re.I), "a citation of the notes"),
    (re.compile(r"""(#|"|')\s*notes:\s""", re.I), "a citation of the notes"),
    (re.compile(r"""\bnotes ["']""", re.I), "a citation of the notes"),
    (re.compile(r"\bthe notes\b(?!\s*(of|list|field|key|column)\b)", re.I), "a citation of the notes"),
]


def offending(text: str) -> list[tuple[int, str, str]]:
    """(line number, line, reason) of every forbidden reference in ``text``."""
    hits = []
    for no, line in enumerate(text.splitlines(), start=1):
        for pattern, reason in FORBIDDEN:
            if pattern.search(line):
                hits.append((no, line.strip(), reason))
    return hits


def product_files() -> list[Path]:
    """Tracked regular files of the product (``git ls-files``; a walk of the folders without git)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--", *PRODUCT], cwd=ROOT, capture_output=True,
                             check=True).stdout.decode()
        paths = [ROOT / p for p in out.split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        paths = []
        for top in PRODUCT:
            base = ROOT / top
            if base.is_file():
                paths.append(base)
            for dirpath, dirnames, filenames in os.walk(base):
                dirnames[:] = [d for d in dirnames if not d.startswith(".") and d != "__pycache__"
                               and not d.endswith(".egg-info")]
                paths.extend(Path(dirpath) / f for f in filenames)
    # symlinks (src/feedmix/_bundled points at data/ and pipelines/) are scanned at their targets
    return sorted(p for p in paths if p.is_file() and not p.is_symlink() and p.resolve() != THIS)


def read_text(path: Path) -> str | None:
    """The file as text, or None for a binary file (Parquet, images)."""
    raw = path.read_bytes()
    if b"\0" in raw:
        return None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return None


def test_the_scan_covers_the_product():
    files = {p.relative_to(ROOT).as_posix() for p in product_files()}
    # the files that used to cite the notes must be among those scanned, or the test proves nothing
    for must in ("README.md", "docs/fusion.md", "src/feedmix/params.py", "src/feedmix/wear.py",
                 "pipelines/default.toml", "tests/test_params.py"):
        assert must in files
    assert "tests/test_no_outside_refs.py" not in files


@pytest.mark.slow
def test_no_product_file_names_a_file_outside_the_repository():
    hits = []
    for path in product_files():
        text = read_text(path)
        if text is None:
            continue
        hits += [f"{path.relative_to(ROOT)}:{no}: {reason}: {line}" for no, line, reason in offending(text)]
    assert not hits, "cite docs/model.md or the literature instead:\n" + "\n".join(hits)


@pytest.mark.parametrize("line", [
    "functions; `../shared/notes/model.md` (outside the repository) the findings behind them.",
    '"assumed: 5 km/h, a typical feeding-alley speed (notes, model.md item 2)"',
    '* **Measurement** (notes, "Sensors"): `acc_lat = x2\'\' + H phi\'\'`',
    "/work/venv/bin/python tests/benchmarks/bench_fusion.py",
    "    # notes item 3: phi = A (cos wt - cos wn t)",
    "    the notes' ``phi = A (cos(omega t) - cos(omega_n t))`` with",
    '        0.75, "1", "notes: tyres are replaced at about 75 % lug wear",',
    'Wear model (energy or Archard-type wear, notes "Slip energy and the',
    "the findings (model.md item 4)",
    "the paper: /work/shared/seed/paper.md",
])
def test_the_scan_catches_outside_references(line):
    assert offending(line), line


@pytest.mark.parametrize("line", [
    '"assumed: 5 km/h, a typical feeding-alley speed (docs/model.md, section 13)"',
    "* **Measurement** ([docs/model.md](model.md#12-observation-model-of-the-hopper-accelerometer), section 12):",
    "    notes: list[str] = field(default_factory=list)",
    '    assert any("Absolute acceleration" in n for n in rep["notes"])',
    '        "notes": notes,',
    "                  dropped=dict(table.dropped), notes=notes, rate=rate,",
    "    Notes",
    "report notes it.",
    "    docs/          model.md (the model, its sources and limits), ingest.md, fusion.md",
    "tread_csv = \"../data/tread_depths_example.csv\"",
])
def test_the_scan_accepts_references_inside_the_repository(line):
    assert not offending(line), offending(line)
