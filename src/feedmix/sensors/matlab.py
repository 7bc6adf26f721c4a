"""MATLAB Mobile sensor logs exported to CSV (``writetimetable`` / ``writetable`` of the logged timetables).

MATLAB Mobile logs each sensor as a timetable (``Acceleration``,
``AngularVelocity``, ...) with variables ``X, Y, Z``. Written out they become
``Timestamp,X,Y,Z`` (``writetimetable``, or ``writetable`` of
``timetable2table``), ``Acceleration_Timestamp,X,Y,Z`` (``writetable`` of the
log's struct, whose time variable carries the sensor's name), or, for
timetables joined with ``synchronize``, ``Timestamp,X_Acceleration,
Y_Acceleration,...,X_AngularVelocity,...``. The timestamp is written in the
datetime's display format, by default ``11-Mar-2021 14:23:05.123`` (no zone;
taken as UTC and reported), or ISO 8601, or a number (accepted only when it
is recognisably an epoch clock).

MATLAB Mobile documents acceleration in m/s^2 and angular velocity in
rad/s. Which sensor bare ``X, Y, Z`` columns belong to is taken from the time
column's name (``Acceleration_Timestamp``), else from the file name
(:data:`SENSORS`: ``...accel...`` or ``...angularvelocity...``/``...gyro...``);
a file that says neither is refused (rename it, or use ``--map``). Other
sensors' columns (magnetic field, orientation, position) are ignored.

Default axes: the phone lying flat, screen up, top forward
(``lateral=-x, longitudinal=y, vertical=z``).
"""

from __future__ import annotations

import re

from ..errors import InputFileError
from .axes import PHONE_FLAT
from .columns import classify, find_header, tokens
from .rawlog import Clock, Head, RawLog, require_acceleration, take_channel
from .text import DELIMITER_NAMES, read_table, split_row

NAME = "matlab"
DEFAULT_AXES = PHONE_FLAT

#: Name key (letters, lower case) -> channel prefix and MATLAB Mobile's documented unit.
SENSORS = {"accel": ("acc", "m/s^2"), "angularvelocity": ("gyro", "rad/s"), "gyro": ("gyro", "rad/s")}

#: MATLAB's default datetime display format, e.g. ``11-Mar-2021 14:23:05.123``.
_MATLAB_TIME = re.compile(r"^\d{1,2}-[A-Za-z]{3}-\d{4} \d{1,2}:\d{2}:\d{2}(\.\d+)?$")
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _names(line: str) -> list[str]:
    for delim in (",", ";", "\t"):
        cells = split_row(line, delim)
        if len(cells) > 1:
            return cells
    return []


def _time_column(names) -> str | None:
    return next((n for n in names if "timestamp" in tokens(n) or n.strip().lower() in ("time", "timestamp")), None)


def _sensor_key(text: str) -> str | None:
    key = "".join(ch for ch in text.lower() if ch.isalnum())
    return next((k for k in SENSORS if k in key), None)


def sniff(head) -> int:
    """3 for ``Timestamp`` with ``X, Y, Z`` (bare or ``X_Acceleration``), 2 for MATLAB's datetimes below a header
    or lower-case ``time, x, y, z`` in a file whose name says the sensor."""
    first = head.first()
    names = _names(first)
    lower = {c.lower() for c in names}
    time = _time_column(names)
    if time is None:
        return 0
    if {"x", "y", "z"} <= lower:
        # MATLAB writes Timestamp and X, Y, Z as named in the timetable; a lower-case 'time,x,y,z' is any
        # tool's, and is MATLAB's only when its time column or file name says the sensor
        if "timestamp" in tokens(time) and {"X", "Y", "Z"} <= {c.strip() for c in names}:
            return 3
        return 2 if _sensor_key(time) or _sensor_key(head.stem) else 0
    if any(re.fullmatch(r"[xyz]_(acceleration|angularvelocity)", c) for c in lower):
        return 3
    i = head.lines.index(first)
    row = next((ln for ln in head.lines[i + 1:] if ln.strip()), "")
    cells = _names(row)
    return 2 if cells and _MATLAB_TIME.match(cells[0]) else 0


def read(src, options) -> RawLog:
    """Read one MATLAB Mobile timetable CSV; see the module docstring."""
    path = src.path
    block = find_header(src.lines)
    header = block.header if block is not None and block.header >= 0 else \
        next(i for i, ln in enumerate(src.lines) if ln.strip())
    table = read_table(src, header, delimiter=block.delimiter if block is not None else None)
    col = _time_column(table.names)
    if col is None:
        raise InputFileError(path, "no Timestamp column (expected MATLAB Mobile's 'Timestamp,X,Y,Z')",
                             line=table.header_line)
    bare = {n.lower(): n for n in table.names if n.lower() in ("x", "y", "z")}
    sensor = None
    if bare:
        sensor = _sensor_key(col) or _sensor_key(Head(path, []).stem)
        if sensor is None:
            raise InputFileError(path, "a MATLAB Mobile 'Timestamp,X,Y,Z' file whose name does not say the "
                                       "sensor (Acceleration or AngularVelocity); rename it, or use --map")
    channels, sources = {}, {}
    for name in table.names:
        if name.lower() in bare:
            prefix, unit = SENSORS[sensor]
            ch, how = f"{prefix}_{name.lower()}", f"MATLAB Mobile documentation ({sensor})"
        else:
            kind = classify(name).kind
            if kind is None or not kind.startswith(("acc_", "gyro_")):
                continue
            ch, unit = kind, "m/s^2" if kind.startswith("acc_") else "rad/s"
            how = "MATLAB Mobile documentation (column name)"
        if ch in channels:
            raise InputFileError(path, f"two columns for {ch}: {sources[ch]['column']!r} and {name!r}",
                                 line=table.header_line, column=name)
        channels[ch], sources[ch] = take_channel(table, name, ch, unit, how)
    if bare and len(bare) < 3 and sensor and SENSORS[sensor][0] == "acc":
        missing = sorted({"x", "y", "z"} - set(bare))
        note = f"no {', '.join(m.upper() for m in missing)} column"
    else:
        note = None
    require_acceleration(path, channels)
    cells = table.strings(col).str.strip()
    first = next((c for c in cells if c), "")
    if _NUMBER.match(first.replace(",", ".") if table.decimal == "," else first):
        clock = Clock("numeric", col, table.floats(col), unit=None)
    elif _MATLAB_TIME.match(first):
        fmt = "%d-%b-%Y %H:%M:%S.%f" if "." in first else "%d-%b-%Y %H:%M:%S"
        clock = Clock("iso", col, cells.to_numpy(), iso_format=fmt, naive=True)
    else:
        clock = Clock("iso", col, cells.to_numpy())
    return RawLog(NAME, path, channels, clock, table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines),
                  dropped=dict(table.dropped), notes=[note] if note else [],
                  variant={"sensor": sensor or "from column names",
                           "delimiter": DELIMITER_NAMES[table.delimiter]})
