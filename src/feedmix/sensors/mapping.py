"""Any other CSV, through a column mapping written in TOML (``--map MAPPING.toml``).

A mapping says how to split the file, which column is the clock, which
columns are which channels and in what unit, and (optionally) which
sensor axis is lateral. Every table but ``[channels]`` is optional::

    # mixer-logger.toml
    [csv]
    delimiter = ";"        # default: sniffed among , ; tab |
    decimal = ","          # default: sniffed ("." or ",")
    comment = "#"          # skip lines starting with this; default: none
    skip_lines = 2         # lines above the header to skip; default 0
    units_row = false      # a row of units right under the header; default false

    [time]
    column = "Zeit"        # omit for a file without a clock (then give rate)
    unit = "ms"            # s, ms, us, ns; "iso" for date-time strings; "samples" for a counter
    origin = "auto"        # "start" (elapsed), "epoch" (since 1970 UTC) or "auto" (by size)
    format = "%d.%m.%Y %H:%M:%S.%f"   # only with unit = "iso", when not ISO 8601
    rate = 200.0           # [Hz], for unit = "samples" or no column

    [channels]             # channel = { column = "...", unit = "..." }, or just "column"
    acc_x = { column = "AccX", unit = "g" }
    acc_y = { column = "AccY", unit = "g" }
    acc_z = { column = "AccZ", unit = "g" }
    gyro_z = { column = "GyrZ", unit = "deg/s" }
    omega = { column = "Schnecke", unit = "rpm" }     # auger speed
    V = { column = "v_GPS", unit = "km/h" }           # forward speed

    [axes]                 # default: lateral = "y", longitudinal = "x", vertical = "z"
    lateral = "-y"

Channels are the sensor-frame names of :data:`.rawlog.CHANNELS`: ``acc_x``,
``acc_y``, ``acc_z``, ``gyro_x``, ``gyro_y``, ``gyro_z``, ``omega``, ``V``.
A channel given as a bare column name takes its unit from the header
(``"AccX (g)"``) or the units row. Units are those of :mod:`.units`
(``m/s^2``, ``g``, ``mg``, ``rad/s``, ``deg/s``, ``rpm``, ``m/s``, ``km/h``...);
a unit that cannot be found is an error, never a guess. An unknown table
or key is an error naming it. ``--axis`` on the command line overrides
``[axes]``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputFileError, ParameterError
from .axes import IDENTITY, parse_axes
from .rawlog import CHANNELS, Clock, RawLog, require_acceleration, take_channel
from .text import DELIMITER_NAMES, read_table
from .timebase import TIME_UNIT_NAMES
from .units import TIME, parse_unit, split_name_unit

NAME = "mapping"
DEFAULT_AXES = IDENTITY

#: Table -> allowed keys.
KEYS = {
    "csv": {"delimiter", "decimal", "comment", "skip_lines", "units_row"},
    "time": {"column", "unit", "origin", "format", "rate"},
    "channels": set(CHANNELS),
    "axes": {"lateral", "longitudinal", "vertical"},
}
TIME_UNITS = ("s", "ms", "us", "ns", "iso", "samples")
ORIGINS = ("auto", "start", "epoch")


def sniff(head) -> bool:
    """A mapping is never detected: it is chosen with ``--map``."""
    return False


def load_mapping(path) -> dict:
    """Read and check a mapping file; an unknown table, key or value is an error naming it."""
    from ..iotools import read_toml

    doc = read_toml(path)
    for table, body in doc.items():
        if table not in KEYS:
            raise InputFileError(path, f"unknown table [{table}]; allowed: {', '.join(KEYS)} (see docs/ingest.md)")
        if not isinstance(body, dict):
            raise InputFileError(path, f"[{table}] must be a table")
        for key in body:
            if key not in KEYS[table]:
                raise InputFileError(path, f"unknown key {key!r} in [{table}]; allowed: "
                                           f"{', '.join(sorted(KEYS[table]))} (see docs/ingest.md)")
    if not doc.get("channels"):
        raise InputFileError(path, "no [channels] table: name at least the acceleration columns")
    for ch, spec in doc["channels"].items():
        if isinstance(spec, str):
            continue
        if not isinstance(spec, dict) or "column" not in spec or set(spec) - {"column", "unit"}:
            raise InputFileError(path, f"[channels] {ch} must be a column name or {{ column = ..., unit = ... }}")
    time = doc.get("time", {})
    if "unit" in time and time["unit"] not in TIME_UNITS:
        raise InputFileError(path, f"[time] unit {time['unit']!r}: expected one of {', '.join(TIME_UNITS)}")
    if "origin" in time and time["origin"] not in ORIGINS:
        raise InputFileError(path, f"[time] origin {time['origin']!r}: expected one of {', '.join(ORIGINS)}")
    if "rate" in time and not (isinstance(time["rate"], (int, float)) and time["rate"] > 0):
        raise InputFileError(path, f"[time] rate must be a positive number [Hz], not {time['rate']!r}")
    if doc.get("axes"):
        try:
            parse_axes([f"{k}={v}" for k, v in doc["axes"].items()], source=f"{path} [axes]")
        except ParameterError as exc:
            raise InputFileError(path, str(exc)) from None
    return doc


def read(src, options) -> RawLog:
    """Read a CSV as the mapping ``options.mapping`` says; see the module docstring."""
    path, lines = src.path, src.lines
    doc, mpath = options.mapping, options.mapping_path
    if doc is None:
        raise InputFileError(path, "format 'mapping' needs a mapping file: --map MAPPING.toml")
    csv = doc.get("csv", {})
    comment = csv.get("comment")
    start = int(csv.get("skip_lines", 0))
    header = next((i for i in range(start, len(lines))
                   if lines[i].strip() and not (comment and lines[i].lstrip().startswith(comment))), None)
    if header is None:
        raise InputFileError(path, "no header line after the skipped lines")
    table = read_table(src, header, delimiter=csv.get("delimiter"), decimal=csv.get("decimal"),
                       comment=comment, units_row=bool(csv.get("units_row", False)))
    channels, sources = {}, {}
    for ch, spec in doc["channels"].items():
        col, unit = (spec, None) if isinstance(spec, str) else (spec["column"], spec.get("unit"))
        name = _column(path, table, col, mpath)
        how = f"mapping {mpath}" if unit else "header"
        unit = unit or table.unit_of(name) or split_name_unit(name)[1]
        channels[ch], sources[ch] = take_channel(table, name, ch, unit, how)
    require_acceleration(path, channels)
    clock, note = _clock(path, table, doc.get("time", {}), mpath, options.rate)
    variant = {"mapping": str(mpath), "delimiter": DELIMITER_NAMES.get(table.delimiter, table.delimiter)}
    return RawLog(NAME, path, channels, clock, table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines),
                  dropped=dict(table.dropped), notes=[note] if note else [], variant=variant,
                  given_axes={k: str(v) for k, v in doc.get("axes", {}).items()})


def _column(path, table, col, mpath) -> str:
    if table.has(col):
        return col
    lower = {n.lower(): n for n in table.names}
    if col.lower() in lower:
        return lower[col.lower()]
    raise InputFileError(path, f"column {col!r} of mapping {mpath} is not in the header "
                               f"(columns: {', '.join(n for n in table.names if n)})", line=table.header_line)


def _clock(path, table, spec, mpath, cli_rate):
    rate = spec.get("rate") or cli_rate
    if "column" not in spec:
        if not rate:
            raise InputFileError(path, f"mapping {mpath} names no time column and no rate; add [time] rate")
        return (Clock("counter", None, np.arange(len(table.lines), dtype=np.float64), tick=1.0 / rate),
                f"no time column: rows taken as samples at {rate:g} Hz")
    col = _column(path, table, spec["column"], mpath)
    unit = spec.get("unit")
    if unit is None:
        header_unit = parse_unit(table.unit_of(col) or split_name_unit(col)[1])
        if header_unit is not None and header_unit.quantity == TIME:
            unit = TIME_UNIT_NAMES[header_unit.factor]
    if unit == "iso":
        return Clock("iso", col, table.strings(col).to_numpy(), iso_format=spec.get("format")), None
    if unit == "samples":
        if not rate:
            raise InputFileError(path, f"mapping {mpath}: [time] unit 'samples' needs a rate")
        return Clock("counter", col, table.floats(col), tick=1.0 / rate), None
    ints = table.integers(col)
    values = ints if ints is not None else table.floats(col)
    return Clock("numeric", col, values, unit=unit, origin=spec.get("origin", "auto")), None
