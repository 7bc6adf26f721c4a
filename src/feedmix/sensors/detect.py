"""The reader registry and format detection.

:data:`READERS` maps a format name (``--format NAME``) to its reader module,
which provides ``NAME``, ``DEFAULT_AXES``, ``sniff(head)`` and
``read(src, options)``. ``sniff`` looks at the file name and the first
:data:`HEAD_LINES` lines (header *and* data rows) and returns how surely the
file is of its format: 0 (not at all), 1 (a header it can read, e.g. any
header naming an acceleration column), 2 (its format's signature) or 3
(a signature no other format writes). Auto-detection takes the highest score;
a tie goes to the first reader in :data:`DETECT_ORDER`. So a phyphox export
with custom, unquoted labels is still phyphox (its numbers, written
``1.234567890E-2``, are phyphox's signature), not a generic logger.

Raw CAN logs are recognised before that and refused (:mod:`.can`); binary
data, empty files and files above the size limit are refused before anything
is parsed (:mod:`.text`).
"""

from __future__ import annotations

import itertools
import zipfile
from pathlib import Path

from ..errors import InputFileError, ParameterError
from . import arduino, can, mapping, matlab, phyphox, physicstoolbox, picoquake, sensorlogger, shimmer, xsens
from .rawlog import Head
from .text import MAX_BYTES, open_source, read_bytes

#: Format name -> reader module.
READERS = {m.NAME: m for m in (phyphox, sensorlogger, matlab, xsens, shimmer, picoquake, physicstoolbox, arduino,
                                mapping)}

#: Order in which auto-detection breaks ties (``mapping`` is never detected).
DETECT_ORDER = ("shimmer", "xsens", "picoquake", "sensorlogger", "phyphox", "matlab", "physicstoolbox", "arduino")

#: Names accepted by ``--format``.
FORMATS = ("auto", *READERS)

#: Lines shown to the sniffers.
HEAD_LINES = 60


def reader_for(name: str):
    """The reader module registered as ``name``."""
    try:
        return READERS[name]
    except KeyError:
        raise ParameterError(f"--format {name!r}: expected one of {', '.join(FORMATS)}") from None


def scores(head: Head) -> dict[str, int]:
    """Each detectable reader's score for ``head`` (see the module docstring)."""
    return {name: int(READERS[name].sniff(head)) for name in DETECT_ORDER}


def detect(head: Head) -> str:
    """The name of the reader that recognises ``head`` most surely."""
    score = scores(head)
    best = max(score.values())
    if best > 0:
        return next(name for name in DETECT_ORDER if score[name] == best)
    first = head.first()
    shown = first if len(first) <= 60 else first[:57] + "..."
    raise InputFileError(head.path, f"not a known logger format (first line {shown!r}); name it with "
                                    f"--format ({', '.join(READERS)}) or describe it with --map MAPPING.toml "
                                    "(see docs/ingest.md)", line=head.lines.index(first) + 1 if first else None)


#: Names of a zip archive's members shown in the error.
ZIP_NAMES_SHOWN = 4


def _zip_contents(path: Path) -> str:
    """`` holding A.csv, B.csv, ...`` for a zip archive's CSV members (or all members), or '' if unreadable."""
    try:
        with zipfile.ZipFile(path) as z:
            names = [i.filename for i in itertools.islice(z.infolist(), 1000) if not i.is_dir()]
    except (OSError, zipfile.BadZipFile, ValueError):
        return ""
    names = ["".join(c if c.isprintable() else "?" for c in n)[:60] for n in names]  # the error stays one line
    csvs = [n for n in names if n.lower().endswith((".csv", ".txt"))] or names
    if not csvs:
        return ""
    shown = ", ".join(csvs[:ZIP_NAMES_SHOWN]) + (f" and {len(csvs) - ZIP_NAMES_SHOWN} more"
                                                if len(csvs) > ZIP_NAMES_SHOWN else "")
    return f" holding {shown}"


def open_log(path: Path, fmt: str = "auto", max_bytes: int = MAX_BYTES):
    """``(format name, reader module, source)`` for ``path``, after the checks every file gets."""
    path = Path(path)
    if fmt != "auto":
        reader_for(fmt)
    magic = read_bytes(path, max_bytes, limit=16)
    can.check_bytes(path, magic)
    if magic.startswith(b"PK\x03\x04"):
        raise InputFileError(path, f"is a zip archive{_zip_contents(path)}, not a CSV: unzip it and ingest the "
                                   "sensor's CSV (a Sensor Logger recording: e.g. TotalAcceleration.csv, with "
                                   "Metadata.csv beside it; a phyphox export: Raw Data.csv), or export an Excel "
                                   "sheet as CSV")
    src = open_source(path, max_bytes)
    if not any(ln.strip() for ln in src.lines):
        raise InputFileError(path, "file is empty (blank lines only)")
    can.check_lines(path, src.lines)
    name = detect(Head(path, src.lines[:HEAD_LINES])) if fmt == "auto" else fmt
    return name, READERS[name], src
