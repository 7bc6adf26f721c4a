"""Physics Toolbox Sensor Suite (Vieyra Software, Android/iOS) CSV exports.

The app writes one row per reading with a ``time`` column and the short
column names its screens show for each sensor (Vieyra Software, *Physics
Toolbox Sensor Suite*; the g-force meter shows the ratio of the normal force
to the weight, in g)::

    time,gFx,gFy,gFz,TgF
    0.003,-0.035,-0.167,1.003,1.017

========================= ====================================== ==============
columns                   sensor                                 unit
========================= ====================================== ==============
``gFx, gFy, gFz, TgF``    g-force meter: the accelerometer with   g
                          gravity (``TgF`` or ``gFTotal``: total)
``ax, ay, az, aT``        linear accelerometer (gravity removed) m/s^2
``wx, wy, wz, wT``        gyroscope                              rad/s
others (``Bx``, ``p``,    magnetometer, barometer, light, GPS... not used
``Lux``, ``Latitude``...)
========================= ====================================== ==============

A unit written in the header (``ax (m/s^2)``) is used instead of the
documented one. The *multi record* mode writes several sensors into one
file, each row filling only its own sensor's cells (the others empty); the
normalised log is sampled on the accelerometer's rows, so a sensor read
only on rows of its own is not kept, and the report says so. When both the g-force meter and the linear
accelerometer are present, the g-force meter is taken (the phone's
accelerometer as measured; the linear one is a sensor-fusion estimate whose
gravity removal can follow a slow sway) and the report says so.

``time`` is seconds from the start of the recording, or a time of day
``HH:MM:SS:mmm`` (the app's clock format, milliseconds after a colon) or
``HH:MM:SS.mmm``, counted from the first row (past midnight too), or a
date-time. ``#`` lines above the header (``# sensor: ...``, ``# Requested
Sample Rate: 50 Hz``) are metadata; the rate written there is the nominal
rate in the report (the rate used is always fitted to the clock).

Default axes: the phone lying flat, screen up, top forward
(``lateral=-x, longitudinal=y, vertical=z``).
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import InputFileError
from .arduino import logger_clock
from .axes import PHONE_FLAT
from .columns import classify, find_header, metadata
from .rawlog import CHANNELS, RawLog, require_acceleration, take_channel
from .text import DELIMITER_NAMES, read_table, split_row
from .units import split_name_unit

NAME = "physicstoolbox"
DEFAULT_AXES = PHONE_FLAT

#: Column name (as the app writes it) -> channel and documented unit; ``None``: a total, not used.
COLUMNS = {
    "gFx": ("acc_x", "g"), "gFy": ("acc_y", "g"), "gFz": ("acc_z", "g"), "TgF": None, "gFTotal": None,
    "ax": ("acc_x", "m/s^2"), "ay": ("acc_y", "m/s^2"), "az": ("acc_z", "m/s^2"), "aT": None,
    "wx": ("gyro_x", "rad/s"), "wy": ("gyro_y", "rad/s"), "wz": ("gyro_z", "rad/s"), "wT": None,
}
#: The accelerometer groups, in order of preference.
ACCELEROMETERS = (("g-force meter (with gravity)", ("gFx", "gFy", "gFz")),
                  ("linear accelerometer (gravity removed)", ("ax", "ay", "az")))

_RATE = re.compile(r"([0-9]*\.?[0-9]+)\s*hz", re.IGNORECASE)


def sniff(head) -> int:
    """3 for the g-force meter's ``gFx, gFy`` (or ``TgF``) beside ``time``; 2 for ``ax, ay, az, aT`` or
    ``wx, wy, wz, wT`` beside ``time`` (the totals are the app's)."""
    block = find_header(head.lines)
    if block is None or block.header < 0:
        return 0
    names = {split_name_unit(c)[0].strip() for c in split_row(head.lines[block.header], block.delimiter)}
    if "time" not in {n.lower() for n in names}:
        return 0
    if {"gFx", "gFy"} <= names or "TgF" in names:
        return 3
    if {"ax", "ay", "az", "aT"} <= names or {"wx", "wy", "wz", "wT"} <= names:
        return 2
    return 0


def read(src, options) -> RawLog:
    """Read a Physics Toolbox export; see the module docstring."""
    path = src.path
    block = find_header(src.lines)
    if block is None or block.header < 0:
        raise InputFileError(path, "no 'time,gFx,gFy,gFz,...' header above the data rows")
    meta = metadata(list(block.meta))
    table = read_table(src, block.header, delimiter=block.delimiter, comment="#")
    cells = [(name.strip(), col, unit) for col in table.names if col for name, unit in [split_name_unit(col)]]
    names = {name for name, _, _ in cells}
    time_col = next((col for name, col, _ in cells if name.lower() == "time"), None)
    if time_col is None:
        raise InputFileError(path, "no 'time' column", line=table.header_line)
    group = next(((label, cols) for label, cols in ACCELEROMETERS if names & set(cols)), None)
    if group is None:
        raise InputFileError(path, "no accelerometer columns (gFx, gFy, gFz or ax, ay, az); a lateral acceleration "
                                   "is required", line=table.header_line)
    label, chosen = group
    channels, sources, ignored = {}, {}, []
    for name, col, written in cells:
        if col == time_col:
            continue
        if name in COLUMNS:
            spec = COLUMNS[name]
            if spec is None or (spec[0].startswith("acc_") and name not in chosen):
                ignored.append(col)
                continue
            channel, unit = spec
            unit, how = (written, "header") if written else (unit, "format (Physics Toolbox documentation)")
        else:
            c = classify(col)  # e.g. a GPS 'Speed (m/s)' column
            if c.kind not in CHANNELS or c.unit is None:
                ignored.append(col)
                continue
            channel, unit, how = c.kind, c.unit, "header"
        if channel in channels:
            ignored.append(f"{col} (a second {channel}; the first is used)")
            continue
        channels[channel], sources[channel] = take_channel(table, col, channel, unit, how)
    require_acceleration(path, channels)
    notes = [f"accelerometer: the {label}"]
    notes += _apart_from_acceleration(channels, sources)
    other = [lb for lb, cols in ACCELEROMETERS if lb != label and names & set(cols)]
    if other:
        notes.append(f"the {other[0]} is in the file too and is not used")
    if ignored:
        notes.append(f"ignored columns: {', '.join(ignored)}")
    rate = next((float(m.group(1)) for k, v in meta.items() if "rate" in k and (m := _RATE.search(v))), None)
    return RawLog(NAME, path, channels, logger_clock(path, table, time_col, split_name_unit(time_col)[1] or "s"),
                  table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines), dropped=dict(table.dropped),
                  notes=notes, rate=rate,
                  variant={"delimiter": DELIMITER_NAMES.get(table.delimiter, table.delimiter), "accelerometer": label,
                           **({"metadata": meta} if meta else {})})


def _apart_from_acceleration(channels, sources) -> list[str]:
    """Drop the channels read only on rows without an acceleration (multi record); say which.

    The normalised log is sampled where the lateral acceleration is; a sensor whose readings all sit on
    rows of their own would be a column without a value.
    """
    acc = np.zeros(len(next(iter(channels.values()))), dtype=bool)
    for name, v in channels.items():
        if name.startswith("acc_"):
            acc |= np.isfinite(v)
    apart = [name for name, v in channels.items() if not name.startswith("acc_") and not np.isfinite(v[acc]).any()]
    for name in apart:
        del channels[name], sources[name]
    if not apart:
        return []
    return [f"{', '.join(apart)}: read on rows of their own (multi record), never beside an acceleration, so not "
            "kept (the fusion uses the acceleration; export the sensor on its own to keep it)"]
