"""Shimmer3 logs exported by Consensys (or ShimmerCapture) as CSV.

Consensys writes a first line telling Excel the delimiter (``"sep=;"`` or
``sep=,`` or a tab), a header of ``<device>_<signal>_<CAL|RAW>`` names, an
optional row of ``CAL``/``RAW`` flags, a row of units, and every line ends
with the delimiter::

    "sep=;"
    Shimmer_40AC_Timestamp_Unix_CAL;Shimmer_40AC_Accel_LN_X_CAL;...;Shimmer_40AC_Gyro_X_CAL;...;
    ms;m/(s^2);...;deg/s;...;
    1.595933810034E12;-1.434782608695652;...;0.13740458015267176;...;

ShimmerCapture and Consensys can also write the header as four rows --
the device (``Shimmer_40AC`` in every column), the signal names
(``Timestamp_Unix``, ``Accel_LN_X``), the format (``CAL``/``RAW``) and the
units -- which are read the same way (the header block is found above the
first data row, see :func:`.columns.find_header`).

Units come from the units row (``m/(s^2)``, ``deg/s``, ``ms``); uncalibrated
``RAW`` columns (``no_units``) are not used. The time is
``Timestamp_Unix_CAL`` (UTC epoch in ms, written in scientific notation) when
present, else ``TimestampSync_Unix_CAL``, else ``Timestamp_CAL`` (ms since
the start). The ms resolution makes duplicate timestamps common at 51.2 Hz
and above; they are averaged (see :mod:`.timebase`).

The accelerometer is taken from the low-noise one (``Accel_LN``), else the
wide-range one (``Accel_WR``), else the MPU's (:data:`ACCEL_PREFERENCE`).

Default axes: the unit mounted with its x forward, y left, z up
(``lateral=y, longitudinal=x, vertical=z``).
"""

from __future__ import annotations

import re

from ..errors import InputFileError
from .axes import IDENTITY
from .rawlog import Clock, RawLog, require_acceleration, take_channel
from .columns import find_header
from .text import DELIMITER_NAMES, read_table, split_row
from .timebase import TIME_UNIT_NAMES
from .units import TIME, parse_unit

NAME = "shimmer"
DEFAULT_AXES = IDENTITY

ACCEL_PREFERENCE = ("LN", "WR", "MPU", "")
TIME_PREFERENCE = (("Timestamp_Unix_CAL", "epoch"), ("TimestampSync_Unix_CAL", "epoch"),
                   ("Timestamp_CAL", "start"))

_ACCEL = re.compile(r"(?:^|_)Accel_(?:(LN|WR|MPU)_)?([XYZ])(?:_CAL|_RAW)?$")
_GYRO = re.compile(r"(?:^|_)Gyro_(?:MPU_)?([XYZ])(?:_CAL|_RAW)?$")
_RAW = re.compile(r"_RAW$", re.IGNORECASE)
_NAMES = re.compile(r"Timestamp_Unix_CAL|Timestamp_CAL|(?:^|[_,;\t])Accel_(?:LN|WR|MPU)_[XYZ]")


def sniff(head) -> int:
    """3 for Shimmer signal names (``..._Timestamp_Unix_CAL``, ``Accel_LN_X``...) in the header block."""
    block = find_header(head.lines)
    rows = head.lines[:block.data] if block is not None else head.lines[:2]
    text = " ".join(rows)
    if _NAMES.search(text) or re.search(r"_(CAL|RAW)\b", text) and "Timestamp" in text:
        return 3
    return 0


def read(src, options) -> RawLog:
    """Read a Consensys CSV; see the module docstring."""
    path, lines = src.path, src.lines
    block = find_header(lines)
    if block is None or block.header < 0:
        raise InputFileError(path, "no header with Shimmer signal names above the data rows")
    header, delimiter = block.header, block.delimiter
    if block.units_row is None and header > 0 and _NAMES.search(lines[header - 1]) and not _NAMES.search(
            lines[header]):
        # the row under the signal names was not recognised as units (an unknown unit): it is the units row
        block.header, block.units_row, block.skip = header - 1, header, 0
        header = header - 1
    if block.units_row is None:
        raise InputFileError(path, "no units row below the signal names (e.g. 'ms;m/(s^2);...'): export "
                                   "the CSV with its units row, or use --map", line=header + 1)
    names = split_row(lines[header], delimiter)
    if block.device_row is not None and block.device_row < header:
        device = split_row(lines[block.device_row], delimiter)
        names = [f"{d}_{n}" if d and n and not n.startswith(d) else n
                 for d, n in zip(device + [""] * len(names), names)]
    flags = split_row(lines[header + 1], delimiter) if block.skip else []
    if flags:
        names = [f"{n}_{f.upper()}" if f and n and not n.upper().endswith(("_CAL", "_RAW")) else n
                 for n, f in zip(names, flags + [""] * len(names))]
    table = read_table(src, header, delimiter=delimiter, units_row=True, skip_after_header=block.skip,
                       names=names)
    channels, sources = {}, {}
    accel = {}
    for name in table.names:
        if (m := _ACCEL.search(name)) and parse_unit(table.unit_of(name)) is not None:
            accel.setdefault(m.group(1) or "", {})[m.group(2).lower()] = name
    group = next((g for g in ACCEL_PREFERENCE if g in accel), None)
    if group is None:
        found = [n for n in table.names if _ACCEL.search(n)]
        raw = [n for n in found if _RAW.search(n) or str(table.unit_of(n)).lower() in ("no_units", "none")]
        if found and len(raw) == len(found):
            raise InputFileError(path, f"no calibrated accelerometer column: only uncalibrated ones "
                                       f"({', '.join(raw)}); export CAL data", line=table.header_line)
        if found:
            bad = next(n for n in found if n not in raw)
            raise InputFileError(path, f"accelerometer unit {table.unit_of(bad)!r} in the units row is not known "
                                       "(expected m/(s^2), m/s^2 or g)", line=table.header_line + 1 + block.skip,
                                 column=bad)
        raise InputFileError(path, "no accelerometer column (Accel_LN_X, Accel_WR_X, Accel_MPU_X...)",
                             line=table.header_line)
    for axis, name in sorted(accel[group].items()):
        ch = f"acc_{axis}"
        channels[ch], sources[ch] = take_channel(table, name, ch, table.unit_of(name), "units row")
    for name in table.names:
        if (m := _GYRO.search(name)) and parse_unit(table.unit_of(name)) is not None:
            ch = f"gyro_{m.group(1).lower()}"
            if ch not in channels:
                channels[ch], sources[ch] = take_channel(table, name, ch, table.unit_of(name), "units row")
    require_acceleration(path, channels)
    clock = None
    for suffix, origin in TIME_PREFERENCE:
        col = next((n for n in table.names if n.endswith(suffix)), None)
        if col:
            unit = parse_unit(table.unit_of(col))
            unit_name = TIME_UNIT_NAMES.get(unit.factor) if unit is not None and unit.quantity == TIME else None
            if unit_name is None:
                raise InputFileError(path, f"time unit {table.unit_of(col)!r} in the units row is not one of "
                                           "s, ms, us, ns", line=table.header_line + 1 + block.skip, column=col)
            clock = Clock("numeric", col, table.floats(col), unit=unit_name, origin=origin)
            break
    if clock is None:
        raise InputFileError(path, "no Timestamp column", line=table.header_line)
    return RawLog(NAME, path, channels, clock, table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines),
                  dropped=dict(table.dropped), variant={"delimiter": DELIMITER_NAMES[table.delimiter],
                                                       "accelerometer": group or "Accel"})
