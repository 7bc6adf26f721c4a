"""Home-made and generic logger CSVs (Arduino, ESP32, Raspberry Pi, phone apps without a reader of their own).

Such loggers (an MPU6050/LSM6/ADXL on an Arduino or ESP32 writing to an SD
card or a serial console, or a phone app's plain export) have no fixed
layout, so this reader finds the header above the first data row and
classifies every column from the words of its name (:mod:`.columns`)::

    # logger: esp32-imu v0.3
    # rate: 200 Hz
    # acc_unit: g
    millis,ax,ay,az,gx (deg/s),gy (deg/s),gz (deg/s)
    0,0.012,-0.051,1.003,0.12,-0.40,0.05

Names such as ``ax``, ``AcX``, ``acc_x``, ``x_acc``, ``Accel X [g]``,
``acceleration_y_mps2``, ``userAcceleration.x``; ``gx``, ``gyro_x``,
``rotationRate.z``, ``gz_dps``; ``millis``, ``t_ms``, ``timestamp``,
``elapsed (ms)``; ``auger_rpm``; ``speed (km/h)``. A time column of an
RTC's time of day (``12:30:01.250``, no date) counts from the first row, past
midnight too; date-times (ISO 8601) give UTC. Gravity, magnetic field,
orientation and earth-frame ("free") acceleration columns are not taken.

Units come from the header (``(g)``, ``[m/s^2]``, a suffix ``_g``, ``_mps2``),
else from a units row under the header, else from the lines above it
(``# acc_unit: g``, ``# gyro_unit: deg/s``, ``# units: g``, ``# acceleration
in g``); raw sensor counts without a unit are refused, never scaled by a
guess. Lines above the header (``#`` comments, ``key: value`` or ``key,value``
blocks, a ``sep=`` line) are metadata. A log without a time column needs its
rate: ``# rate: 200 Hz`` (also ``sample_rate``, ``fs``, ``odr``) or ``--rate``.
A last line cut short by a power loss is dropped and counted.

Default axes: the board mounted with its x forward, y left, z up
(``lateral=y, longitudinal=x, vertical=z``).
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import InputFileError
from .axes import IDENTITY
from .columns import classify, find_header, metadata, unit_hints
from .rawlog import Clock, RawLog, require_acceleration, take_channel
from .text import DELIMITER_NAMES, read_table, split_row
from .timebase import TIME_UNIT_NAMES
from .units import ACCELERATION, ANGULAR_VELOCITY, TIME, parse_unit

NAME = "arduino"
DEFAULT_AXES = IDENTITY

_RATE_KEYS = ("rate", "sample_rate", "sampling_rate", "sample rate", "sampling rate", "fs", "odr", "frequency",
              "sampling_frequency", "sample_rate_hz", "rate_hz")


def sniff(head) -> int:
    """1 when the header above the first data row names an acceleration column."""
    block = find_header(head.lines)
    if block is None or block.header < 0:
        return 0
    cells = split_row(head.lines[block.header], block.delimiter)
    return int(any((classify(c).kind or "").startswith("acc_") for c in cells))


def read(src, options) -> RawLog:
    """Read a logger CSV; see the module docstring."""
    path, lines = src.path, src.lines
    block = find_header(lines)
    if block is None:
        if not any(ln.strip() and not ln.lstrip().startswith("#") for ln in lines):
            raise InputFileError(path, "only comment lines, no header and no data")
        raise InputFileError(path, "no data rows found (rows of numbers below a header)")
    if block.header < 0:
        raise InputFileError(path, "no header line above the data rows: name the columns, or use --map",
                             line=block.data + 1)
    meta_lines = list(block.meta)
    meta = metadata(meta_lines)
    hints = unit_hints(meta_lines)
    table = read_table(src, block.header, delimiter=block.delimiter, comment="#",
                       units_row=block.units_row is not None, skip_after_header=block.skip)
    channels, sources, time_col, time_unit, ignored = {}, {}, None, None, []
    for col in table.names:
        if not col:
            continue
        c = classify(col)
        kind, unit, how = c.kind, c.unit, "header"
        if unit is None and table.unit_of(col):
            unit, how = table.unit_of(col), "units row"
        if kind == "time":
            if time_col is None:
                time_col, time_unit = col, unit
            continue
        if kind is None or kind in channels:
            ignored.append(col if kind is None else f"{col} (a second {kind}; the first is used)")
            continue
        if unit is None and kind.startswith("acc_") and ACCELERATION in hints:
            unit, how = hints[ACCELERATION], "metadata line"
        if unit is None and kind.startswith("gyro_") and ANGULAR_VELOCITY in hints:
            unit, how = hints[ANGULAR_VELOCITY], "metadata line"
        channels[kind], sources[kind] = take_channel(table, col, kind, unit, how)
    require_acceleration(path, channels)
    rate = _rate(path, meta)
    notes = [f"ignored columns: {', '.join(ignored)}"] if ignored else []
    if time_col is None:
        rate_in = rate or options.rate
        if not rate_in:
            raise InputFileError(path, "no time column and no rate: add a '# rate: 100 Hz' line or give --rate HZ",
                                 line=table.header_line)
        clock = Clock("counter", None, np.arange(len(table.lines), dtype=np.float64), tick=1.0 / rate_in)
        notes.append(f"no time column: rows taken as samples at {rate_in:g} Hz")
    else:
        clock = logger_clock(path, table, time_col, time_unit)
    return RawLog(NAME, path, channels, clock, table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines),
                  dropped=dict(table.dropped), notes=notes, rate=rate,
                  variant={"delimiter": DELIMITER_NAMES.get(table.delimiter, table.delimiter),
                           "metadata": meta})


#: ``HH:MM:SS``, with a fraction after ``.``, ``,`` or ``:`` (Physics Toolbox writes ``13:05:10:250``).
_TIME_OF_DAY = re.compile(r"^(\d{1,2}):(\d{2}):(\d{2}(?:[.,:]\d+)?)$")


def logger_clock(path, table, col, unit_text):
    """The clock of a logger's time column: numbers (in their unit or an epoch by size), times of day or date-times."""
    ints = table.integers(col)
    if ints is None:
        s = table.strings(col).str.strip()
        first = next((c for c in s if c), "")
        if first and _TIME_OF_DAY.match(first):
            return Clock("numeric", col, _seconds_of_day(path, table, col, s), unit="s", origin="start")
        if first and not re.match(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$", first.replace(",", ".")):
            return Clock("iso", col, s.to_numpy())
    unit = parse_unit(unit_text)
    if unit_text is not None and (unit is None or unit.quantity != TIME):
        raise InputFileError(path, f"time unit {unit_text!r} is not one of s, ms, us, ns",
                             line=table.header_line, column=col)
    return Clock("numeric", col, ints if ints is not None else table.floats(col),
                 unit=TIME_UNIT_NAMES[unit.factor] if unit else None)


def _seconds_of_day(path, table, col, cells) -> np.ndarray:
    """``HH:MM:SS.fff`` (an RTC's time of day, no date) as seconds from midnight [s], unwrapped past midnight."""
    parts = cells.str.extract(_TIME_OF_DAY.pattern)
    blank = cells.str.lower().isin(["", "nan", "none", "null"]).to_numpy()
    bad = parts[0].isna().to_numpy() & ~blank
    if bad.any():
        i = int(np.argmax(bad))
        raise InputFileError(path, f"not a time of day (HH:MM:SS): {cells.iloc[i]!r}", line=int(table.lines[i]),
                             column=col)
    sec = (parts[0].astype(float) * 3600 + parts[1].astype(float) * 60
           + parts[2].str.replace("[,:]", ".", regex=True).astype(float)).to_numpy()
    jumps = np.r_[0.0, np.diff(np.nan_to_num(sec, nan=0.0))] < -43_200.0  # back by more than 12 h: midnight
    return sec + 86_400.0 * np.cumsum(jumps)


def _rate(path, meta) -> float | None:
    for key in _RATE_KEYS:
        if key in meta:
            m = re.match(r"^([0-9]*\.?[0-9]+)\s*(hz)?$", meta[key].strip(), re.IGNORECASE)
            if not m:
                raise InputFileError(path, f"metadata '{key}: {meta[key]}' is not a rate in Hz")
            return float(m.group(1))
    return None
