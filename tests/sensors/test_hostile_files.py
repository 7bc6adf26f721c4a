"""Mutated sample logs: every reader answers with data or a one-line error, never a traceback.

Each sample file of tests/data/sensors is mutated (seeded) the ways real exports go wrong: cut off, a
line dropped, duplicated or swapped, a cell replaced by NaN, inf, text, a huge or tiny number or a
control character, a header or unit cell replaced (a unit of another quantity, an unknown one), a column
spoilt throughout, the time negated or rescaled, a header alone. The
reader must either return a log with a finite, strictly increasing clock, or raise a FeedmixError
whose message is one line, and print no NumPy warning on the way.
"""

import random
import zlib

import numpy as np
import pytest

from feedmix.errors import FeedmixError
from feedmix.sensors import ingest_file

from .conftest import DATA

#: A NumPy warning would print lines of its own on the user's terminal, beside the one-line error.
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

SAMPLES = sorted(p for p in DATA.rglob("*") if p.is_file() and p.suffix in (".csv", ".txt"))
#: Mutations per sample file (30 files: 1800 logs, about 5 s).
MUTATIONS = 60
GARBAGE = ["", ",", ";", "\t", "nan", "inf", "-inf", "1e309", "abc", '"', "'", "#", "//", "::", "1e-320", "0",
           "-0", "99999999999999999999999", "1,5", "1.2.3", "\x00", "é", "\ufeff", " ", "NaN", "null",
           "2024-13-45", "25:61:61", "E", "-", "+"]


def _split(line):
    sep = next((s for s in (",", ";", "\t") if s in line), ",")
    return sep, line.split(sep)


def mutate(text: str, rng: random.Random) -> str:
    """One seeded mutation of a log's text (see the module docstring)."""
    lines = text.split("\n")
    kind = rng.randrange(11)
    if kind == 0 and len(lines) > 2:
        del lines[rng.randrange(len(lines))]
    elif kind == 1:
        return text[:rng.randrange(len(text) + 1)]
    elif kind == 2:
        i = rng.randrange(len(lines))
        sep, cells = _split(lines[i])
        cells[rng.randrange(len(cells))] = rng.choice(GARBAGE)
        lines[i] = sep.join(cells)
    elif kind == 3:
        i = rng.randrange(len(lines))
        lines[i:i] = [lines[i]] * rng.randrange(1, 5)
    elif kind == 4:
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == 5:
        pos = rng.randrange(len(text) + 1)
        return text[:pos] + rng.choice(GARBAGE) + text[pos:]
    elif kind == 6:
        return "\n".join(lines[:rng.randrange(1, 4)])
    elif kind == 7:
        bad, col = rng.choice(GARBAGE), rng.randrange(6)
        for i, line in enumerate(lines):
            sep, cells = _split(line)
            if len(cells) > col and cells[col][:1].isdigit():
                cells[col] = bad
                lines[i] = sep.join(cells)
    elif kind == 8:
        scale = rng.choice([-1.0, -1e6, 1e-6, 1e12])
        for i, line in enumerate(lines):
            sep, cells = _split(line)
            try:
                cells[0] = repr(float(cells[0]) * scale)
            except ValueError:
                continue
            lines[i] = sep.join(cells)
    elif kind == 9:
        return mutate(mutate(text, rng), rng)
    else:  # a cell of the header block (metadata lines, names, units row): the lines above the first number
        head = next((i for i, ln in enumerate(lines) if ln[:1].isdigit() or ln[:2] in ("-0", "-1")), len(lines))
        i = rng.randrange(max(head, 1))
        sep, cells = _split(lines[i])
        cells[rng.randrange(len(cells))] = rng.choice(GARBAGE + ["fortnights", "min", "m/(s^2)", "g", "deg/s"])
        lines[i] = sep.join(cells)
    return "\n".join(lines)


@pytest.mark.parametrize("sample", SAMPLES, ids=lambda p: str(p.relative_to(DATA)))
def test_mutated_logs_give_data_or_one_line(tmp_path, sample):
    rng = random.Random(zlib.crc32(str(sample.relative_to(DATA)).encode()))
    text = sample.read_text(encoding="utf-8", errors="replace")
    meta = sample.parent / "Metadata.csv"
    read = 0
    for k in range(MUTATIONS):
        folder = tmp_path / f"m{k}"
        folder.mkdir()
        if meta.is_file() and meta != sample:
            (folder / meta.name).write_bytes(meta.read_bytes())
        path = folder / sample.name
        path.write_text(mutate(text, rng), encoding="utf-8", errors="replace")
        mapping = sample.with_suffix(".toml")
        try:
            log, _ = ingest_file(path, mapping=mapping if mapping.is_file() else None)
        except FeedmixError as exc:
            assert "\n" not in str(exc).strip(), f"mutation {k}: {exc!r}"
            continue
        t = log["t"].to_numpy()
        assert np.all(np.isfinite(t)) and np.all(np.diff(t) > 0), f"mutation {k}"
        read += 1
    # the mutations are mostly survivable: a reader that refused everything would pass the loop above
    if sample.name not in ("can_gvret.csv", "can_canedge.csv", "Metadata.csv"):
        assert read > 0
