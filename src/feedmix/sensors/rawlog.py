"""What a reader returns: channels in SI on the file's own clock, before any clean-up.

Readers only split their format and convert units; sorting, duplicates,
gaps, axes and resampling are the same for every format and live in
:mod:`.timebase`, :mod:`.axes` and :mod:`.ingest`.

Channel names (sensor frame, SI):

========== ==================================== ==========
name       meaning                              unit
========== ==================================== ==========
acc_x..z   acceleration along the sensor axes   [m s^-2]
gyro_x..z  angular velocity about them          [rad s^-1]
omega      auger angular speed                  [rad s^-1]
V          forward speed of the mixer           [m s^-1]
========== ==================================== ==========
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputFileError
from .units import ACCELERATION, ANGULAR_VELOCITY, SPEED, parse_unit

#: Channel -> quantity its unit must measure.
CHANNELS = {
    "acc_x": ACCELERATION, "acc_y": ACCELERATION, "acc_z": ACCELERATION,
    "gyro_x": ANGULAR_VELOCITY, "gyro_y": ANGULAR_VELOCITY, "gyro_z": ANGULAR_VELOCITY,
    "omega": ANGULAR_VELOCITY, "V": SPEED,
}


@dataclass
class Clock:
    """A file's time information before it is turned into seconds (see :func:`.timebase.clock_seconds`).

    kind : ``"numeric"`` (a number per row, in ``unit``; epoch or elapsed by
        ``origin``), ``"iso"`` (date-time strings), ``"counter"`` (a sample
        counter of ``tick`` seconds, wrapping at ``modulus``) or ``"parts"``
        (``values`` is a dict of UTC year, month, day, hour, minute, second, nano).
    """

    kind: str
    column: str | None
    values: object
    unit: str | None = None
    origin: str = "auto"
    tick: float | None = None
    modulus: int | None = None
    iso_format: str | None = None
    naive: bool = False
    start_utc: object = None  # UTC time (pandas Timestamp) of a counter's first sample, when the file says it


@dataclass
class RawLog:
    """One file as read: channels [SI] on the file's clock, with where each came from."""

    format: str
    path: Path
    channels: dict[str, np.ndarray]
    clock: Clock
    lines: np.ndarray
    sources: dict[str, dict]
    default_axes: dict[str, str]
    rows_read: int
    dropped: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    variant: dict = field(default_factory=dict)
    rate: float | None = None  # nominal sample rate written in the file [Hz]
    given_axes: dict[str, str] = field(default_factory=dict)  # axes written in the file or mapping
    platform: dict | None = None  # the phone's platform and what it changed (phone apps only)


def take_channel(table, column: str, channel: str, unit_text: str | None, how: str) -> tuple[np.ndarray, dict]:
    """Column ``column`` of ``table`` as channel ``channel`` in SI, and a record of its source.

    ``unit_text`` is the unit as written (header, units row, format default
    or mapping) and ``how`` says where it came from, for the report. A
    missing or unknown unit, a unit of the wrong quantity and an all-missing
    column are errors naming the column.
    """
    unit = parse_unit(unit_text)
    want = CHANNELS[channel]
    if unit is None:
        what = f"unit {unit_text!r} is not known" if unit_text else "has no unit"
        raise InputFileError(table.path, f"{what}; write it in the header, e.g. '{column} (m/s^2)', "
                                         "or give it in a --map file (see docs/ingest.md)",
                             line=table.header_line, column=column)
    if unit.quantity != want:
        raise InputFileError(table.path, f"unit {unit.text!r} measures {unit.quantity.replace('_', ' ')}, "
                                         f"not the {want.replace('_', ' ')} of {channel}",
                             line=table.header_line, column=column)
    raw = table.floats(column)
    if not np.isfinite(raw).any():
        raise InputFileError(table.path, "column has no numeric value (all empty, NaN or infinite)",
                             line=table.header_line, column=column)
    with np.errstate(over="ignore"):  # a value beyond float range in SI (1e308 g) becomes inf: not finite, not used
        values = raw if unit.factor == 1.0 else raw * unit.factor
    return values, {"column": column, "unit": unit.text, "factor_to_si": unit.factor, "from": how}


def require_acceleration(path, channels: dict) -> None:
    """Refuse a file without any acceleration channel (e.g. a gyroscope-only log)."""
    if not any(k.startswith("acc_") for k in channels):
        have = ", ".join(channels) if channels else "none"
        raise InputFileError(path, f"no acceleration column found (channels found: {have}); "
                                   "a lateral acceleration is required")


@dataclass(frozen=True)
class Head:
    """What format detection looks at: the file name and its first lines."""

    path: Path
    lines: list[str]

    @property
    def stem(self) -> str:
        """The file name without extension, lower case, letters and digits only."""
        return "".join(ch for ch in self.path.stem.lower() if ch.isalnum())

    def first(self, skip=lambda ln: not ln.strip()) -> str:
        """The first line for which ``skip`` is false, or ``''``."""
        return next((ln for ln in self.lines if not skip(ln)), "")


@dataclass(frozen=True)
class ReadOptions:
    """Options a reader may need: the sample rate of a file without a clock [Hz], a mapping, the phone's platform."""

    rate: float | None = None
    mapping: dict | None = None
    mapping_path: Path | None = None
    platform: str | None = None  # "ios" or "android", from --platform
