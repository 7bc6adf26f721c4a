"""Reading feedmix's own input files: TOML definitions, a duty cycle, tread-depth readings.

The one place where the model's inputs come from disk (the model modules read
nothing); field-logger CSVs have their readers in :mod:`feedmix.sensors`,
Parquet is written by :mod:`feedmix.datasets`.  Every problem with a file is
a one-line :class:`~feedmix.errors.InputFileError` naming file, line and column;
every file is read through :mod:`feedmix.userfiles` (a regular file, its size
bounded before it is read).
"""

from __future__ import annotations

import csv
import math
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np

from .calibration import EXAMPLE_WORDS, REQUIRED, TreadData
from .dutycycle import DutyCycle, DutyCycleError, cycle_from_mapping
from .errors import InputFileError
from .userfiles import MAX_NESTING, MAX_TEXT_BYTES, nesting_depth, read_text

#: Largest table read [bytes] (tread readings, the fleet's tables; a million readings is about 40 MB).
MAX_TABLE_BYTES = 200 * 2**20


def read_toml(path: str | Path) -> dict:
    """Read a TOML file, turning a missing file or a syntax error into a one-line error."""
    path = Path(path)
    text = read_text(path, MAX_TEXT_BYTES)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(path, f"not valid TOML: {exc}") from None
    except RecursionError:
        doc = None
    if doc is None or nesting_depth(doc) > MAX_NESTING:
        raise InputFileError(path, f"tables and arrays nested more than {MAX_NESTING} deep; feedmix's go 4 deep")
    return doc


def load_cycle(path) -> DutyCycle:
    """Read the ``[duty_cycle]`` table of a TOML file (pipeline definition or a file of its own)."""
    data = read_toml(path)
    if "duty_cycle" not in data:
        raise DutyCycleError(f"{path}: no [duty_cycle] table")
    from .params import MixerParams

    # a phase inherits the file's [mixer] values it does not set (the paper's without a [mixer])
    return cycle_from_mapping(data["duty_cycle"], str(path),
                              MixerParams.from_mapping(data.get("mixer", {}), where=f"{path} [mixer]"))


def csv_lines(path, max_bytes: int = MAX_TABLE_BYTES) -> tuple[list[tuple[int, str]], list[str]]:
    """A commented CSV's data lines ``(line number, text)`` (blank and ``#`` lines left out) and its comments.

    Refuses, naming the file: a missing file, a pipe, device or folder, one that is not UTF-8 text,
    and one above ``max_bytes`` (:func:`feedmix.userfiles.read_text`).
    """
    path = Path(path)
    text = read_text(path, max_bytes, encoding="utf-8-sig", hint="of a table")
    raw = text.splitlines()
    comments = [ln for ln in raw if ln.lstrip().startswith("#")]
    return [(i, ln) for i, ln in enumerate(raw, start=1) if ln.strip() and not ln.lstrip().startswith("#")], comments


def read_tread_csv(path) -> TreadData:
    """Read and check a tread-depth CSV (see module docstring).

    Refuses, naming file, line and column: a missing column, a non-numeric
    or negative value, hours that do not increase for a tyre, a depth that
    grows with use, fewer than two measurements of a tyre.
    """
    path = Path(path)
    lines, comments = csv_lines(path)
    if not lines:
        raise InputFileError(path, "no header and no data; expected columns tyre,hours,depth_mm")
    header_line, header = lines[0]
    cols = [c.strip() for c in next(csv.reader([header]))]
    for need in REQUIRED:
        if need not in cols:
            raise InputFileError(path, f"missing column {need!r}; found {cols}, expected tyre,hours,depth_mm",
                                 line=header_line)
    idx = {c: cols.index(c) for c in REQUIRED}
    if len(lines) == 1:
        raise InputFileError(path, "a header but no measurements", line=header_line)
    tyres, hours, depth, where = [], [], [], []
    for no, ln in lines[1:]:
        cells = [c.strip() for c in next(csv.reader([ln]))]
        if len(cells) < len(cols):
            raise InputFileError(path, f"{len(cells)} cells where the header has {len(cols)}", line=no)
        vals = {}
        for key in ("hours", "depth_mm"):
            try:
                vals[key] = float(cells[idx[key]])
            except ValueError:
                raise InputFileError(path, f"{cells[idx[key]]!r} is not a number", line=no, column=key) from None
            if not math.isfinite(vals[key]) or vals[key] < 0:
                raise InputFileError(path, f"{cells[idx[key]]!r} must be a finite number >= 0", line=no, column=key)
        tyres.append(cells[idx["tyre"]])
        hours.append(vals["hours"])
        depth.append(vals["depth_mm"] * 1e-3)
        where.append(no)
    last = {}
    for t, h, d, no in zip(tyres, hours, depth, where):
        if t in last:
            h0, d0 = last[t]
            if h <= h0:
                raise InputFileError(path, f"hours {h:g} do not increase for tyre {t!r} (previous {h0:g}); "
                                     "list each tyre's measurements in order of use", line=no, column="hours")
            if d > d0:
                raise InputFileError(path, f"depth {d * 1e3:g} mm grows with use for tyre {t!r} "
                                     f"(previous {d0 * 1e3:g} mm)", line=no, column="depth_mm")
        last[t] = (h, d)
    counts = Counter(tyres)  # (tyres.count per tyre was quadratic: minutes for a large table)
    few = [t for t, c in counts.items() if c < 2]
    if few:
        raise InputFileError(path, f"tyre {few[0]!r} has one measurement; a wear line needs at least two")
    example = any(word in ln.lower() for ln in comments for word in EXAMPLE_WORDS)
    return TreadData(tyres, np.asarray(hours), np.asarray(depth), where, str(path), example)
