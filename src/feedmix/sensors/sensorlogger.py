"""Sensor Logger (Kelvin Choi, iOS/Android) CSV files from a recording's zip.

Each sensor is its own file, named after it (``Accelerometer.csv``,
``TotalAcceleration.csv``, ``Gyroscope.csv``, ``AccelerometerUncalibrated.csv``),
with the header ``time,seconds_elapsed,z,y,x`` (note the order ``z, y, x``;
columns are taken by name). ``time`` is the UTC epoch in nanoseconds, as an
integer (kept exact here); ``seconds_elapsed`` counts from the start of the
recording and may be negative for samples buffered before it, so it is used
only when ``time`` is absent.

The header has no units; the app documents them (awesome-sensor-logger,
UNITS.md): acceleration in m/s^2 (``Accelerometer`` without gravity,
``TotalAcceleration`` with it), gyroscope in rad/s. The sensor is therefore
taken from the file name (:data:`SENSORS`).

**The platform.** iOS and Android differ by a sign in all three acceleration
axes, unless "Standardise Units & Frames" was on, which makes iOS follow
Android (awesome-sensor-logger, CROSSPLATFORM.md); uncalibrated acceleration
is in g on iOS (without standardisation) and m/s^2 on Android. The
recording's ``Metadata.csv`` (columns ``platform`` and ``standardisation``)
says which: it is read when it lies beside the file. Else ``--platform
ios|android`` says it; else Android's convention is taken and the report
notes that the sign depends on the platform. iOS acceleration without
standardisation is negated here, so every log follows Android's axes
(x right, y to the top, z out of the screen; +g along z lying flat). An
uncalibrated file whose platform is unknown is refused (its unit is not known).

Default axes: the phone lying flat, screen up, top forward
(``lateral=-x, longitudinal=y, vertical=z``).
"""

from __future__ import annotations

import csv
import io

from ..errors import InputFileError
from .axes import PHONE_FLAT
from .rawlog import Clock, Head, RawLog, require_acceleration, take_channel
from .text import read_table, split_row

NAME = "sensorlogger"
DEFAULT_AXES = PHONE_FLAT

#: File-name key (letters of the stem, lower case) -> channel prefix and documented unit (None: by platform).
SENSORS = {
    "accelerometeruncalibrated": ("acc", None),
    "totalacceleration": ("acc", "m/s^2"),
    "accelerometer": ("acc", "m/s^2"),
    "gyroscopeuncalibrated": ("gyro", "rad/s"),
    "gyroscope": ("gyro", "rad/s"),
}

PLATFORMS = ("ios", "android")

#: Name of the recording's metadata file, beside the sensor files.
METADATA_FILE = "Metadata.csv"

_TRUE = {"true", "1", "yes", "on"}


def _names(head_line: str) -> list[str]:
    return [c.lower() for c in split_row(head_line, ",")]


def sniff(head) -> int:
    """3 for ``seconds_elapsed`` with the axes x, y, z; 2 for ``time`` and x, y, z in a file named after a sensor.

    A bare ``time,x,y,z`` header is written by many tools (edited exports of other apps among them), so
    without ``seconds_elapsed`` it counts only when the file carries a Sensor Logger sensor's name.
    """
    names = set(_names(head.first()))
    if not {"x", "y", "z"} <= names:
        return 0
    if "seconds_elapsed" in names:
        return 3
    return 2 if "time" in names and any(key in head.stem for key in SENSORS) else 0


def recording_metadata(path) -> dict | None:
    """The first row of the ``Metadata.csv`` beside ``path`` (keys lower case), or None when there is none."""
    meta = path.parent / METADATA_FILE
    if not meta.is_file() or meta.resolve() == path.resolve():
        return None
    try:
        with open(meta, "rb") as f:
            text = f.read(1 << 16).decode("utf-8-sig", errors="replace")
        rows = list(csv.DictReader(io.StringIO(text)))
    except (OSError, csv.Error):
        return None
    if not rows:
        return None
    return {str(k).strip().lower(): str(v).strip() for k, v in rows[0].items() if k is not None and v is not None}


def platform_of(path, given: str | None, stem: str) -> dict:
    """The platform record: name, where it came from, standardisation; see the module docstring."""
    meta = recording_metadata(path)
    if meta is not None and meta.get("platform", "").lower() in PLATFORMS:
        name = meta["platform"].lower()
        if given and given != name:
            raise InputFileError(path, f"--platform {given} contradicts {METADATA_FILE} beside it "
                                       f"(platform {name}); leave --platform out or remove the wrong file")
        std = meta.get("standardisation", "").lower()
        return {"name": name, "from": str(path.parent / METADATA_FILE),
                "standardised": std in _TRUE if std else False,
                **({"app_version": meta["appversion"]} if meta.get("appversion") else {})}
    if given:
        return {"name": given, "from": "--platform", "standardised": False}
    return {"name": None, "from": None, "standardised": None}


def read(src, options) -> RawLog:
    """Read one Sensor Logger sensor file; see the module docstring."""
    path = src.path
    stem = Head(path, []).stem
    sensor = next((key for key in SENSORS if key in stem), None)
    if sensor is None:
        raise InputFileError(path, "a Sensor Logger file whose name does not say the sensor; expected "
                                   "one of Accelerometer.csv, TotalAcceleration.csv, Gyroscope.csv "
                                   "(rename it, or use --map)")
    prefix, unit = SENSORS[sensor]
    platform = platform_of(path, options.platform, stem)
    ios_frame = platform["name"] == "ios" and not platform["standardised"]
    notes = []
    if unit is None:
        if platform["name"] is None:
            raise InputFileError(path, "Sensor Logger 'uncalibrated' acceleration is in g on iOS and m/s^2 on "
                                       f"Android, and no {METADATA_FILE} lies beside the file; give --platform "
                                       "ios|android (or the unit with --map, see docs/ingest.md)")
        unit = "g" if ios_frame else "m/s^2"
    header = next(i for i, ln in enumerate(src.lines) if ln.strip())
    table = read_table(src, header, delimiter=",", decimal=".")
    by_lower = {n.lower(): n for n in table.names}
    channels, sources = {}, {}
    for axis in "xyz":
        if axis in by_lower:
            ch = f"{prefix}_{axis}"
            channels[ch], sources[ch] = take_channel(table, by_lower[axis], ch, unit,
                                                     f"Sensor Logger documentation ({sensor})")
    require_acceleration(path, channels)
    if ios_frame:
        for ch in [c for c in channels if c.startswith("acc_")]:
            channels[ch] = -channels[ch]
            sources[ch]["sign"] = "negated: iOS axes to Android's"
        platform["effect"] = "acceleration axes negated (iOS without 'Standardise Units & Frames')"
    elif platform["name"] is None:
        platform["effect"] = "none: taken as Android"
        notes.append("the sign of every acceleration axis depends on the platform (iOS is the negative of "
                     f"Android unless 'Standardise Units & Frames' was on) and no {METADATA_FILE} lies beside "
                     "the file: taken as Android; give --platform ios if it was recorded on an iPhone")
    else:
        platform["effect"] = "none: Android's axes" if platform["name"] == "android" else \
            "none: standardised to Android's axes by the app"
    if "time" in by_lower:
        col = by_lower["time"]
        ints = table.integers(col)
        values = ints if ints is not None else table.floats(col)
        clock = Clock("numeric", col, values, unit="ns", origin="epoch")
    elif "seconds_elapsed" in by_lower:
        col = by_lower["seconds_elapsed"]
        clock = Clock("numeric", col, table.floats(col), unit="s", origin="start")
        notes.append("no 'time' column: seconds_elapsed used, no UTC timestamp")
    else:  # pragma: no cover - sniff requires one of them
        raise InputFileError(path, "no time column", line=table.header_line)
    return RawLog(NAME, path, channels, clock, table.lines, sources, DEFAULT_AXES, rows_read=len(table.lines),
                  dropped=dict(table.dropped), notes=notes, variant={"sensor": sensor}, platform=platform)
