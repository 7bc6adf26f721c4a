"""Readers of a fleet's tables: machines, tread readings and usage (CSV files), one reader per file.

A fleet (``[fleet]`` of a pipeline definition, docs/fleet.md) is described by

* ``machines.csv``: ``machine, design[, sensor_height_m][, notes]`` -- one row per mixer wagon;
* ``tread.csv``: ``machine, tyre, date, hours[, km], depth_mm`` -- tread-depth readings, ``hours``
  the machine's operating-hours counter at the reading, ``km`` its odometer when known;
* ``usage.csv`` (optional): ``machine, date, operating_hours, auger_hours, km`` -- the use of each
  machine per period (from a logbook or telematics), the period ending on ``date``;
* a ``logs`` folder with one sub-folder per machine holding its logger files.

Each reader returns a :class:`pandas.DataFrame` with a ``line`` column (the
CSV line of each row, for messages) and refuses bad input with an
:class:`~feedmix.errors.InputFileError` naming file, line and column.  Lines
starting with ``#`` are comments; a comment containing "synthetic",
"example" or "invented" marks the file as not measured (``attrs["example"]``).
Depths may grow between readings: a depth gauge reads to a few tenths of a
millimetre, so measured wear lines are noisy.
"""

from __future__ import annotations

import csv
import datetime as dt
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..calibration import EXAMPLE_WORDS
from ..designs import name_problem
from ..errors import InputFileError
from ..iotools import MAX_TABLE_BYTES, csv_lines


#: Tyre labels accepted for each wheel of the model's axle (wheel 1 is the left tyre in the direction of
#: travel, docs/model.md, section 2).
TYRE_WHEELS = {"left": 1, "l": 1, "1": 1, "right": 3, "r": 3, "3": 3}

#: Deepest plausible tread reading [mm] (agricultural implement tyres have at most about 30 mm of tread).
MAX_DEPTH_MM = 60.0


def _cell(path, kind: str, text: str, line: int, column: str):
    if kind == "text":
        return text
    if kind == "name":
        why = name_problem(text)
        if why:
            raise InputFileError(path, f"{text!r}: {why}", line=line, column=column)
        return text
    if kind == "date":
        try:
            return dt.date.fromisoformat(text)
        except ValueError:
            raise InputFileError(path, f"{text!r} is not a date; expected YYYY-MM-DD", line=line,
                                 column=column) from None
    if kind in ("number", "optional number"):
        if kind == "optional number" and text == "":
            return math.nan
        try:
            v = float(text)
        except ValueError:
            raise InputFileError(path, f"{text!r} is not a number", line=line, column=column) from None
        if not math.isfinite(v) or v < 0:
            raise InputFileError(path, f"{text!r} must be a finite number >= 0", line=line, column=column)
        return v
    raise AssertionError(kind)  # pragma: no cover


def read_table(path, columns: dict, optional: dict | None = None) -> pd.DataFrame:
    """Read a comma-separated table with the ``columns`` ``{name: kind}`` required and ``optional`` ones.

    Kinds: ``text``, ``name`` (becomes a folder name), ``date`` (ISO 8601),
    ``number`` (finite, >= 0), ``optional number`` (empty cell: NaN).
    Returns the rows with a ``line`` column; ``attrs["example"]`` is True
    when a comment marks the file as synthetic, an example or invented.
    """
    path = Path(path)
    optional = optional or {}
    lines, comments = csv_lines(path, MAX_TABLE_BYTES)
    expected = ",".join([*columns, *optional])
    if not lines:
        raise InputFileError(path, f"no header and no data; expected columns {expected}")
    head_no, head = lines[0]
    cols = [c.strip() for c in next(csv.reader([head]))]
    for need in columns:
        if need not in cols:
            raise InputFileError(path, f"missing column {need!r}; found {','.join(cols)}, expected {expected}",
                                 line=head_no)
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise InputFileError(path, f"column {dup[0]!r} appears twice", line=head_no)
    kinds = {**columns, **{k: v for k, v in optional.items() if k in cols}}
    idx = {c: cols.index(c) for c in kinds}
    if len(lines) == 1:
        raise InputFileError(path, "a header but no rows", line=head_no)
    rows = []
    for no, ln in lines[1:]:
        cells = [c.strip() for c in next(csv.reader([ln]))]
        if len(cells) != len(cols):
            raise InputFileError(path, f"{len(cells)} cells where the header has {len(cols)}", line=no)
        row = {c: _cell(path, kinds[c], cells[i], no, c) for c, i in idx.items()}
        row["line"] = no
        rows.append(row)
    df = pd.DataFrame(rows)
    for c, kind in optional.items():
        if c not in df:
            df[c] = math.nan if "number" in kind else ""
    df.attrs["example"] = any(w in ln.lower() for ln in comments for w in EXAMPLE_WORDS)
    df.attrs["path"] = str(path)
    return df


#: Friction coefficients a machines table may give for a yard [-] (from ice, about 0.1, to dry concrete, about 1,
#: with margin; assumed).
YARD_FRICTION = (0.05, 1.5)


def read_machines(path, designs) -> pd.DataFrame:
    """The fleet's machines: ``machine``, ``design`` (a known design), ``sensor_height_m`` [m] (NaN: the
    definition's ``fusion.sensor_height``), ``yard_friction`` [-] (the friction coefficient of the yard the
    machine stands on while mixing; NaN: not known) and ``notes``."""
    df = read_table(path, {"machine": "name", "design": "text"},
                    {"sensor_height_m": "optional number", "yard_friction": "optional number", "notes": "text"})
    seen = {}
    for _, r in df.iterrows():
        if r["machine"] in seen:
            raise InputFileError(path, f"machine {r['machine']!r} is listed twice (first on line "
                                       f"{seen[r['machine']]})", line=r["line"], column="machine")
        seen[r["machine"]] = r["line"]
        if r["design"] not in designs:
            raise InputFileError(path, f"design {r['design']!r} is not a design; known: {', '.join(designs)}",
                                 line=r["line"], column="design")
        if r["sensor_height_m"] > 5.0:
            raise InputFileError(path, f"sensor height {r['sensor_height_m']:g} m is not on a mixer wagon "
                                       "(expected 0-5 m above the mixer's centre of mass)", line=r["line"],
                                 column="sensor_height_m")
        if not (YARD_FRICTION[0] <= r["yard_friction"] <= YARD_FRICTION[1]) and not math.isnan(r["yard_friction"]):
            raise InputFileError(path, f"yard friction {r['yard_friction']:g} is not a friction coefficient of a "
                                       f"tyre on a yard (expected {YARD_FRICTION[0]:g} to {YARD_FRICTION[1]:g}; "
                                       "empty: not known)", line=r["line"], column="yard_friction")
    return df


def _known_machine(path, df, machines, column="machine"):
    known = set(machines["machine"])
    for _, r in df.iterrows():
        if r[column] not in known:
            raise InputFileError(path, f"machine {r[column]!r} is not in the machines table", line=r["line"],
                                 column=column)


def read_tread(path, machines: pd.DataFrame) -> pd.DataFrame:
    """Tread readings: ``machine``, ``tyre`` (left/right), ``wheel`` (1 or 3), ``date``, ``hours`` [h],
    ``km`` [km] (NaN when not read), ``depth_mm`` [mm], ``line``.

    Refuses unknown machines and tyres, depths above :data:`MAX_DEPTH_MM`, hours
    that do not increase with the date for a tyre, and a tyre read fewer than twice.
    """
    df = read_table(path, {"machine": "text", "tyre": "text", "date": "date", "hours": "number",
                           "depth_mm": "number"}, {"km": "optional number"})
    _known_machine(path, df, machines)
    wheel = []
    for _, r in df.iterrows():
        w = TYRE_WHEELS.get(r["tyre"].lower())
        if w is None:
            raise InputFileError(path, f"tyre {r['tyre']!r}: expected left or right (wheel 1 or 3 of the axle)",
                                 line=r["line"], column="tyre")
        if r["depth_mm"] > MAX_DEPTH_MM:
            raise InputFileError(path, f"depth {r['depth_mm']:g} mm is deeper than any tyre tread "
                                       f"(at most {MAX_DEPTH_MM:g} mm)", line=r["line"], column="depth_mm")
        wheel.append(w)
    df["wheel"] = wheel
    df = df.sort_values(["machine", "wheel", "date", "hours"], kind="stable", ignore_index=True)
    for (m, w), g in df.groupby(["machine", "wheel"], sort=False):
        if len(g) < 2:
            raise InputFileError(path, f"machine {m!r} tyre {g['tyre'].iloc[0]!r} is read once; a wear line needs "
                                       "at least two readings", line=int(g["line"].iloc[0]))
        back = g["hours"].diff().to_numpy()[1:] < 0
        if back.any():
            bad = g.iloc[1:][back].iloc[0]
            raise InputFileError(path, f"hours {bad['hours']:g} fall below the previous reading's of machine "
                                       f"{m!r} tyre {bad['tyre']!r}: the counter runs forward with the date",
                                 line=int(bad["line"]), column="hours")
    return df


def read_usage(path, machines: pd.DataFrame) -> pd.DataFrame:
    """Use per period: ``machine``, ``date`` (end of the period), ``operating_hours`` [h],
    ``auger_hours`` [h], ``km`` [km], ``line``; auger hours may not exceed operating hours."""
    df = read_table(path, {"machine": "text", "date": "date", "operating_hours": "number",
                           "auger_hours": "number", "km": "number"})
    _known_machine(path, df, machines)
    for _, r in df.iterrows():
        if r["auger_hours"] > r["operating_hours"] * (1 + 1e-9):
            raise InputFileError(path, f"auger hours {r['auger_hours']:g} exceed the operating hours "
                                       f"{r['operating_hours']:g}", line=r["line"], column="auger_hours")
        if r["operating_hours"] > 24 * 366:
            raise InputFileError(path, f"{r['operating_hours']:g} operating hours in one period: more than a year's "
                                       "hours; give one row per day, week or month", line=r["line"],
                                 column="operating_hours")
    return df.sort_values(["machine", "date"], kind="stable", ignore_index=True)


def usage_at_readings(readings: pd.DataFrame, usage: pd.DataFrame | None) -> pd.DataFrame:
    """The readings with the distance and auger hours their machine's usage had run up at each reading.

    The usage rows are periods ending at their dates; their cumulative km and auger hours are
    interpolated linearly in time at each reading's date.  The first period starts at the
    machine's first reading when that lies within one period before its end, else one period
    (the second's length) before.  Only differences between a tyre's readings enter the wear
    fit (each tyre's new depth is fitted), so a common start cancels.  A machine whose readings
    fall outside its usage (or without usage) keeps ``km`` as read and gets no ``auger_hours``
    (NaN: the fit uses auger share x hours and km per hour x hours, averages of the usage).

    Parameters
    ----------
    readings : DataFrame
        :func:`read_tread`.
    usage : DataFrame or None
        :func:`read_usage`.

    Returns
    -------
    DataFrame
        A copy of ``readings`` with ``km`` filled where it was not read and a column ``auger_hours`` [h].
    """
    out = readings.copy()
    out["auger_hours"] = np.nan
    if usage is None:
        return out
    for machine, rows in out.groupby("machine", sort=False):
        u = usage[usage["machine"] == machine]
        if len(u) < 2:
            continue
        ends = np.array([_days(d) for d in u["date"]], dtype=float)
        first = _days(min(rows["date"]))
        span = ends[1] - ends[0]
        start = first if ends[0] - span <= first <= ends[0] else ends[0] - span
        at = np.array([_days(d) for d in rows["date"]], dtype=float)
        if np.any(np.diff(ends) <= 0) or at.min() < start or at.max() > ends[-1]:
            continue
        t = np.concatenate([[start], ends])
        km = np.interp(at, t, np.concatenate([[0.0], np.cumsum(u["km"].to_numpy(float))]))
        aug = np.interp(at, t, np.concatenate([[0.0], np.cumsum(u["auger_hours"].to_numpy(float))]))
        read = rows["km"].to_numpy(float)
        out.loc[rows.index, "km"] = np.where(np.isfinite(read), read, km)
        out.loc[rows.index, "auger_hours"] = aug
    return out


def _days(date) -> float:
    return float(date.toordinal())


def machine_logs(folder, machines: pd.DataFrame) -> dict[str, list[Path]]:
    """Logger files per machine: every file in ``folder/<machine>/`` (sorted), [] when a machine has none.

    Files whose names start with '.' are skipped; a sub-folder named like no
    machine is refused (a typo would silently drop its logs).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError(folder, "fleet.logs must be a folder with one sub-folder per machine")
    known = set(machines["machine"])
    out = {m: [] for m in machines["machine"]}
    for sub in sorted(folder.iterdir()):
        if sub.name.startswith("."):
            continue
        if not sub.is_dir():
            raise InputFileError(sub, "expected only sub-folders named after the machines in fleet.logs")
        if sub.name not in known:
            raise InputFileError(sub, f"no machine {sub.name!r} in the machines table; known: "
                                      f"{', '.join(sorted(known))}")
        out[sub.name] = [p for p in sorted(sub.iterdir()) if p.is_file() and not p.name.startswith(".")
                         and not p.name.lower().endswith(("metadata.csv", ".md", ".txt", ".json"))]
    return out
