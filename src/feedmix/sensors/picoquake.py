"""PLab PicoQuake USB vibration sensor acquisitions (``picoquake acquire`` CSV).

The PicoQuake (an ICM-42688-P IMU on a USB stick, PLab, 2024) writes five
``#`` lines of metadata, a header and one row per sample::

    # PLab PicoQuake Data
    # Time: 2024-04-21 15:54:46.333682, Device: D4E9 (E6632891E36F2029), FW: 1.0.0
    # Num. samples: 10000, Duration: 5.0 s
    # Config: data_rate = 2000.0 Hz, filter = 488 Hz, acc_range = 4 g, gyro_range = 250.0 dps
    # Integrity: True, Skipped samples: 0
    count,a_x,a_y,a_z,g_x,g_y,g_z
    0,0.14404296875,-0.071533203125,-0.5740966796875,-249.99998474121094,...

(later versions of the maker's Python package write the Config values
without their units, ``data_rate = 100.0, filter = 42, acc_range = 4,
gyro_range = 250.0``; both are read), as documented by the maker (PicoQuake documentation, "Acquisition CSV
File"): ``count`` is the sample counter, ``a_*`` are in g and ``g_*`` in
degrees per second; there is no time column. The clock is therefore the
counter at ``data_rate`` (a jump in ``count`` is a dropped sample and becomes
a gap, see :mod:`.timebase`; ``--rate`` stands in when the Config line is
missing). The ``Time`` line is the host's local time without a time zone:
it is kept in the report's metadata, not used as UTC.

Checks the file can be held to, as notes in the report: the number of rows
against ``Num. samples`` (a shorter file was cut off), the counter's dropped
samples against ``Skipped samples``, and samples at the configured
``acc_range`` or ``gyro_range`` (the sensor clipped; a clipped lateral
acceleration understates the vibration).

Default axes: the stick mounted with its x forward, y left, z up
(``lateral=y, longitudinal=x, vertical=z``); give ``--axis`` for another
mounting.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ..errors import InputFileError
from .axes import IDENTITY
from .columns import classify, find_header
from .rawlog import CHANNELS, Clock, RawLog, require_acceleration, take_channel
from .text import DELIMITER_NAMES, read_table

NAME = "picoquake"
DEFAULT_AXES = IDENTITY

#: The first metadata line, the format's signature.
SIGNATURE = re.compile(r"^\s*#\s*PLab\s+PicoQuake\s+Data\b", re.IGNORECASE)
#: Units of the columns as the maker documents them.
COLUMN_UNITS = {"a_x": ("acc_x", "g"), "a_y": ("acc_y", "g"), "a_z": ("acc_z", "g"),
                "g_x": ("gyro_x", "deg/s"), "g_y": ("gyro_y", "deg/s"), "g_z": ("gyro_z", "deg/s")}
#: A sample within this fraction of the configured range counts as clipped.
CLIP_FRACTION = 1e-3

_NUMBER = r"([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
# the units after the values are written by some versions of the maker's software and not by others
_CONFIG = {"data_rate": re.compile(rf"data_rate\s*=\s*{_NUMBER}(?:\s*hz)?\b", re.IGNORECASE),
           "acc_range": re.compile(rf"acc_range\s*=\s*{_NUMBER}(?:\s*g)?\b", re.IGNORECASE),
           "gyro_range": re.compile(rf"gyro_range\s*=\s*{_NUMBER}(?:\s*dps)?\b", re.IGNORECASE),
           "samples": re.compile(rf"num\.?\s*samples\s*:\s*{_NUMBER}", re.IGNORECASE),
           "skipped": re.compile(rf"skipped\s+samples\s*:\s*{_NUMBER}", re.IGNORECASE)}
_TIME = re.compile(r"#\s*Time\s*:\s*([^,]+)", re.IGNORECASE)
_DEVICE = re.compile(r"Device\s*:\s*([^,]+)", re.IGNORECASE)


def sniff(head) -> int:
    """3 when a line above the data is the ``# PLab PicoQuake Data`` signature."""
    return 3 if any(SIGNATURE.match(ln) for ln in head.lines[:10]) else 0


def read(src, options) -> RawLog:
    """Read a PicoQuake acquisition; see the module docstring."""
    path, lines = src.path, src.lines
    block = find_header(lines)
    if block is None or block.header < 0:
        raise InputFileError(path, "no 'count,a_x,a_y,a_z,...' header above the data rows")
    meta = _metadata(path, lines[:block.header])
    table = read_table(src, block.header, delimiter=block.delimiter, comment="#")
    count = next((c for c in table.names if c.strip().lower() == "count"), None)
    channels, sources, ignored = {}, {}, []
    for col in table.names:
        key = col.strip().lower()
        if col == count or not key:
            continue
        if key in COLUMN_UNITS:
            channel, unit = COLUMN_UNITS[key]
            how = "format (PicoQuake documentation)"
        else:
            c = classify(col)  # a later firmware's extra column named with its unit
            channel, unit, how = c.kind, c.unit, "header"
            if channel not in CHANNELS:
                ignored.append(col)
                continue
        if channel in channels:
            ignored.append(f"{col} (a second {channel}; the first is used)")
            continue
        channels[channel], sources[channel] = take_channel(table, col, channel, unit, how)
    require_acceleration(path, channels)
    rate = meta.get("data_rate") or options.rate
    notes = [f"ignored columns: {', '.join(ignored)}"] if ignored else []
    if not rate:
        raise InputFileError(path, "no 'data_rate = ...' in the Config line: give the sample rate with --rate HZ",
                             line=table.header_line, column=count)
    values = table.floats(count) if count else np.arange(len(table.lines), dtype=np.float64)
    clock = Clock("counter", count, values, tick=1.0 / rate)
    notes += _counter_notes(values, meta) if count else ["no count column: rows taken as consecutive samples"]
    notes += _row_notes(len(table.lines), meta)
    notes += _clip_notes(channels, sources, meta)
    variant = {"delimiter": DELIMITER_NAMES.get(table.delimiter, table.delimiter),
               **{k: meta[k] for k in ("device", "start_local", "acc_range_g", "gyro_range_dps") if k in meta}}
    return RawLog(NAME, path, channels, clock, table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines),
                  dropped=dict(table.dropped), notes=notes, rate=meta.get("data_rate"), variant=variant)


def _metadata(path, above) -> dict:
    """The values of the ``#`` lines above the header that the reader uses."""
    out = {}
    text = "\n".join(above)
    for key, pattern in _CONFIG.items():
        if (m := pattern.search(text)) and math.isfinite(value := float(m.group(1))):  # 1e400 says nothing
            out[key] = value
    if "data_rate" in out and not (0.0 < out["data_rate"] <= 1e6):
        raise InputFileError(path, f"data_rate = {out['data_rate']:g} Hz in the Config line is not a sample rate "
                                   "(expected 0 < rate <= 1 MHz)")
    if "acc_range" in out:
        out["acc_range_g"] = out.pop("acc_range")
    if "gyro_range" in out:
        out["gyro_range_dps"] = out.pop("gyro_range")
    for ln in above:
        if (m := _TIME.match(ln.strip())) and "start_local" not in out:
            out["start_local"] = m.group(1).strip() + " (host's local time, no time zone)"
        if (m := _DEVICE.search(ln)) and "device" not in out:
            out["device"] = m.group(1).strip()
    return out


def _counter_notes(values, meta) -> list[str]:
    """The counter's dropped samples against what the file's Integrity line says."""
    v = values[np.isfinite(values)]
    steps = np.diff(v)
    dropped = int(np.sum(steps[steps > 1] - 1)) if len(steps) else 0
    notes = []
    said = meta.get("skipped")
    if dropped:
        notes.append(f"count skips {dropped} sample(s): dropped by the sensor")
    if said is not None and int(said) != dropped:
        notes.append(f"the file says {int(said)} skipped sample(s), the count column shows {dropped}")
    return notes


def _row_notes(rows, meta) -> list[str]:
    said = meta.get("samples")
    if said is not None and int(said) != rows:
        return [f"the file says {int(said)} samples, {rows} rows were read"
                + (" (the file was cut off)" if rows < said else "")]
    return []


def _clip_notes(channels, sources, meta) -> list[str]:
    """Samples at the configured range, one note per sensor: it saturated there."""
    notes = []
    for kind, key, unit in (("acc_", "acc_range_g", "g"), ("gyro_", "gyro_range_dps", "deg/s")):
        limit = meta.get(key)
        if not limit:
            continue
        counts = {}
        for name, v in channels.items():
            if name.startswith(kind):
                raw = np.abs(v / sources[name]["factor_to_si"])
                counts[name] = int(np.sum(raw >= limit * (1.0 - CLIP_FRACTION)))
        clipped = {k: n for k, n in counts.items() if n}
        if clipped:
            each = ", ".join(f"{k} {n}" for k, n in clipped.items())
            notes.append(f"samples at the sensor's +-{limit:g} {unit} range (clipped): {each}")
    return notes
