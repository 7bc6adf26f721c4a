"""Ingest stage: logger files in, one clean uniform log and a report per file out.

:func:`ingest_file` runs the steps in order and returns the normalised log
and its report, without writing anything; :func:`ingest_files` does it for
many files, writes ``DIR/<stem>.parquet`` and ``DIR/<stem>.ingest.json``
atomically, and keeps going past a bad file.

Steps: detect the format (:mod:`.detect`) -> read it (one reader per format)
-> clock to seconds -> sensor axes to vehicle axes (:mod:`.axes`) -> drop rows
without lateral acceleration -> sort, duplicates, resets (:func:`.timebase.clean`)
-> gaps -> uniform resampling with NaN inside gaps (:func:`.timebase.resample`).

The normalised log (:data:`UNITS` gives the columns, in order):

=========== ======================================================= ===========
column      meaning                                                 unit
=========== ======================================================= ===========
t           time from the first sample                              [s]
timestamp   UTC time of the sample (only when the source has one)   UTC
acc_lat     lateral acceleration (ISO 8855: positive to the left)   [m s^-2]
acc_long    longitudinal acceleration (forward), when present       [m s^-2]
acc_vert    vertical acceleration (up), when present                [m s^-2]
gyro_x..z   angular velocity about the sensor axes, when present    [rad s^-1]
omega       auger angular speed, when present                       [rad s^-1]
V           forward speed, when present                             [m s^-1]
valid       false inside a gap, across a dropped sample, or where      bool
            acc_lat is missing
=========== ======================================================= ===========
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import FeedmixError, InputFileError, ParameterError
from .axes import apply_axes, merge_axes, parse_axes
from .detect import open_log
from .rawlog import ReadOptions
from .text import MAX_BYTES
from .timebase import BRIDGED_FACTOR, DOWNSAMPLING, GAP_FACTOR, GAP_TOLERANCE, LOW_PASS_CUTOFF, LOW_PASS_ORDER, \
    bridged, clean, clock_seconds, find_gaps, periods, resample
from .units import STANDARD_GRAVITY

#: Normalised column -> unit, in output order.
UNITS = {
    "t": "s", "timestamp": "UTC", "acc_lat": "m s^-2", "acc_long": "m s^-2", "acc_vert": "m s^-2",
    "gyro_x": "rad s^-1", "gyro_y": "rad s^-1", "gyro_z": "rad s^-1", "omega": "rad s^-1", "V": "m s^-1",
    "valid": "bool",
}

#: Largest resampled log [samples]; a higher --rate would only fill memory.
MAX_OUTPUT_SAMPLES = 50_000_000

#: Gaps listed one by one in the report (all are counted).
MAX_GAPS_LISTED = 100

_PASSTHROUGH = ("gyro_x", "gyro_y", "gyro_z", "omega", "V")

#: A mean lateral acceleration above this [m s^-2] (half of g) means the lateral channel carries gravity.
GRAVITY_NOTE_LIMIT = 0.5 * STANDARD_GRAVITY

#: Phone platforms accepted by ``--platform``.
PLATFORMS = ("ios", "android")


def ingest_file(path, fmt: str = "auto", mapping=None, axes=(), rate: float | None = None,
                max_bytes: int = MAX_BYTES, platform: str | None = None) -> tuple[pd.DataFrame, dict]:
    """Read one logger file into the normalised log.

    Parameters
    ----------
    path : str or Path
        The logger export.
    fmt : str
        ``"auto"`` or a name of :data:`.detect.READERS`.
    mapping : str or Path, optional
        A TOML column mapping (see :mod:`.mapping`); implies ``fmt="mapping"``.
    axes : iterable of str or dict
        Axis specs such as ``["lateral=-y"]`` (see :mod:`.axes`), overriding the
        mapping's and the format's defaults.
    rate : float, optional
        Output sample rate [Hz]; default the file's median rate. Also the
        sample rate of a file that has no clock of its own.
    max_bytes : int
        Files larger than this [bytes] are refused.
    platform : {"ios", "android"}, optional
        The phone's platform, for apps whose axes depend on it (Sensor
        Logger); a ``Metadata.csv`` beside the file says it too.

    Returns
    -------
    log : DataFrame
        The columns of :data:`UNITS` that the file provides.
    report : dict
        What was found and done (JSON-serialisable).
    """
    path = Path(path)
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise ParameterError(f"--rate {rate!r}: expected a positive sample rate [Hz]")
    if platform is not None and platform not in PLATFORMS:
        raise ParameterError(f"--platform {platform!r}: expected one of {', '.join(PLATFORMS)}")
    user_axes = dict(axes) if isinstance(axes, dict) else parse_axes(axes)
    doc = None
    if mapping is not None:
        from .mapping import load_mapping

        doc = load_mapping(mapping)
        fmt = "mapping" if fmt == "auto" else fmt
    try:
        name, reader, src = open_log(path, fmt, max_bytes)
        raw = reader.read(src, ReadOptions(rate=rate, mapping=doc, mapping_path=Path(mapping) if mapping else None,
                                           platform=platform))
        if raw.platform is None and platform is not None:
            raw.platform = {"name": platform, "from": "--platform", "effect": f"none: {raw.format} axes do not "
                                                                              "depend on the platform"}
        log, report = normalise(raw, user_axes, rate)
    except FeedmixError:
        raise
    except (ValueError, OverflowError, pd.errors.ParserError) as exc:
        raise InputFileError(path, f"cannot be read: {exc}") from None
    report["format_detected"] = fmt == "auto"
    return log, report


def normalise(raw, user_axes: dict, rate: float | None) -> tuple[pd.DataFrame, dict]:
    """The normalised log and report of a reader's :class:`.rawlog.RawLog`."""
    path = raw.path
    t, t0, clock = clock_seconds(path, raw.clock, raw.lines)
    defaults, notes = merge_axes(raw.given_axes, raw.default_axes)
    wanted, more = merge_axes(user_axes, defaults)
    notes = list(raw.notes) + notes + more
    vehicle, used = apply_axes(path, raw.channels, wanted)
    lat = vehicle["acc_lat"]
    mean_lat = float(np.nanmean(lat)) if np.isfinite(lat).any() else 0.0
    if abs(mean_lat) > GRAVITY_NOTE_LIMIT:
        notes.append(f"the lateral channel carries gravity (mean acc_lat {mean_lat:.3g} m/s^2, lateral="
                     f"{used['lateral']}): check --axis")
    channels = {**vehicle, **{k: raw.channels[k] for k in _PASSTHROUGH if k in raw.channels}}
    raw.channels = {}  # the sensor-axis arrays are no longer needed: free them before resampling
    lines = raw.lines
    dropped = dict(raw.dropped)
    no_lat = ~np.isfinite(channels["acc_lat"])
    if no_lat.any():
        dropped["no lateral acceleration"] = int(no_lat.sum())
        t, lines = t[~no_lat], lines[~no_lat]
        channels = {k: v[~no_lat] for k, v in channels.items()}
    t, channels, lines, shift, info = clean(path, t, channels, lines)
    dropped.update(info.pop("dropped"))
    step, gaps = find_gaps(t)
    steps = np.diff(t)
    regular = np.delete(steps, gaps) if len(gaps) else steps
    one = regular.max() < 1.5 * step and regular.min() > 0.5 * step  # every step one period (the usual case)
    per_period = regular if one else regular / periods(regular, step)
    rate_mean = float(f"{1.0 / step:.9g}")  # 9 digits: 1 / (1 / 50) is 50, not 49.99999999999996
    rate_median = float(f"{1.0 / float(np.median(regular)):.9g}")
    if abs(rate_mean / rate_median - 1) > 0.01:
        notes.append(f"the steps of the clock vary (median rate {rate_median:.6g} Hz, fitted rate {rate_mean:.6g} Hz "
                     "outside gaps: a coarse or jittery clock); the fitted rate is the input rate")
    rate_out = float(rate) if rate else nice_rate(1.0 / step, per_period)
    gap_total = float(steps[gaps].sum())
    del steps
    n_out = int(np.floor(t[-1] * rate_out)) + 1
    if n_out > MAX_OUTPUT_SAMPLES:
        raise ParameterError(f"{path}: resampling {t[-1]:.6g} s at {rate_out:g} Hz would give {n_out} samples, "
                             f"more than {MAX_OUTPUT_SAMPLES}; choose a lower --rate")
    grid, values, in_gap = resample(t, channels, rate_out, gaps, rate_in=rate_mean)
    del channels, per_period, regular  # the samples live on in values: keep the peak memory down
    filtered = rate_out < DOWNSAMPLING * rate_mean
    # a point interpolated across a dropped sample is not a measurement (timebase.bridged)
    n_bridged = 0
    if len(t) > 1:
        br = bridged(t, grid, step, in_gap)
        n_bridged = int(br.sum())
        valid = ~in_gap & ~br & np.isfinite(values["acc_lat"])
        del br
    else:
        valid = ~in_gap & np.isfinite(values["acc_lat"])

    data = {"t": grid}
    if t0 is not None:
        data["timestamp"] = (t0 + pd.Timedelta(shift, unit="s")) + pd.to_timedelta(grid, unit="s")
    data.update({k: values[k] for k in UNITS if k in values})
    data["valid"] = valid
    log = pd.DataFrame(data, copy=False)

    gap_list = [{"after_s": float(t[i]), "before_s": float(t[i + 1]), "duration_s": float(t[i + 1] - t[i]),
                 "line": int(lines[i + 1])} for i in gaps[:MAX_GAPS_LISTED]]
    report = {
        "file": str(path),
        "format": raw.format,
        "variant": raw.variant,
        "rows_read": int(raw.rows_read),
        "rows_used": int(len(t)),
        "rows_dropped": dropped,
        "rows_out_of_order": info.get("out_of_order", 0),
        "conflicting_duplicate_times": info.get("conflicting_duplicate_times", 0),
        "duplicate_rule": "same time and values: keep one; same time, different values: mean of the rows",
        "clock": clock,
        "start_utc": (t0 + pd.Timedelta(shift, unit="s")).isoformat() if t0 is not None else None,
        "duration_s": float(t[-1]),
        "rate_hz": {"input": rate_mean, "input_median": rate_median, "input_mean": rate_mean, "output": rate_out,
                    "file_nominal": raw.rate, "rule": "input: 1 / sample period fitted inside the gap-free stretches (time over periods)"},
        "resampling": {"method": "linear interpolation onto k / output rate",
                       "low_pass": {"filter": f"Butterworth order {LOW_PASS_ORDER}, forward-backward (zero phase)",
                                    "cutoff_hz": LOW_PASS_CUTOFF * rate_out} if filtered else None},
        "gaps": {"rule": f"step > {GAP_FACTOR:g} x sample period, by more than {GAP_TOLERANCE:g} "
                         f"({GAP_FACTOR * step * (1 + GAP_TOLERANCE):.6g} s)",
                 "count": int(len(gaps)), "total_s": gap_total,
                 "listed": gap_list},
        "samples_out": int(len(grid)),
        "samples_invalid": int((~valid).sum()),
        "samples_bridged": n_bridged,
        "bridged_rule": (f"a grid point inside a step longer than {BRIDGED_FACTOR:g} sample periods (a dropped "
                         "sample) is interpolated, not measured: valid = false"),
        "units": raw.sources,
        "platform": raw.platform,
        "axes": {"used": used, "format_default": raw.default_axes, "given": {**raw.given_axes, **user_axes}},
        "columns": {k: UNITS[k] for k in log.columns},
        "notes": notes,
    }
    return log, report


def nice_rate(rate: float, steps: np.ndarray) -> float:
    """The default output rate [Hz]: the shortest decimal within twice the uncertainty of the mean ``rate``.

    The mean of ``steps`` [s] is uncertain by about ``std(steps) / sqrt(n)``
    (independent steps); a rate written with fewer digits inside twice that
    (e.g. 100 Hz for a measured 99.993 +- 0.05 Hz; at least three significant digits) is as true to the file and
    reads better. The grid times are exact whatever the rate, so this loses
    nothing; a clock without jitter keeps nine significant digits.
    """
    tol = max(2.0 * float(np.std(steps)) / float(np.mean(steps)) / np.sqrt(max(len(steps), 1)), 1e-9)
    for digits in range(3, 10):
        nice = float(f"{rate:.{digits}g}")
        if abs(nice / rate - 1.0) <= tol:
            return nice
    return float(f"{rate:.9g}")


def summary_line(report: dict, out: Path | None = None) -> str:
    """One line for the terminal: format, rows, drops, rate, gaps, lateral axis, platform, notes, output."""
    dropped = sum(report["rows_dropped"].values())
    gaps = report["gaps"]
    gap_text = f"{gaps['count']} gap(s)" + (f" ({gaps['total_s']:.3g} s)" if gaps["count"] else "")
    if report.get("samples_bridged"):
        gap_text += f", {report['samples_bridged']} sample(s) bridged (not valid)"
    rate = report["rate_hz"]
    rate_in = rate.get("input", rate["input_median"])
    line = (f"{report['file']}: {report['format']}, {report['rows_read']} rows ({dropped} dropped), "
            f"{rate_in:.4g} Hz -> {rate['output']:.4g} Hz, {report['duration_s']:.4g} s, {gap_text}, "
            f"lateral={report['axes']['used'].get('lateral')}")
    platform = report.get("platform") or {}
    if platform.get("name"):
        line += f", {platform['name']}"
    line += "".join(f"; note: {n}" for n in report.get("notes", ()))
    return line + (f" -> {out}" if out else "")


@dataclass
class Outcome:
    """What happened to one file of :func:`ingest_files`: outputs and report, or the error."""

    path: Path
    parquet: Path | None = None
    report_path: Path | None = None
    report: dict | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def ingest_files(paths, out_dir, fmt: str = "auto", mapping=None, axes=(), rate: float | None = None,
                 max_bytes: int = MAX_BYTES, progress=None, platform: str | None = None) -> list[Outcome]:
    """Ingest every file; write ``out_dir/<stem>.parquet`` and ``<stem>.ingest.json`` for the good ones.

    A bad file is recorded in its :class:`Outcome` (nothing is written for
    it) and the others are still ingested. ``progress``, if given, is called
    with each finished :class:`Outcome`. Parameters as :func:`ingest_file`.
    """
    from ..datasets import atomic_path, write_parquet

    out_dir = Path(out_dir)
    user_axes = parse_axes(axes)
    seen: dict[str, Path] = {}
    outcomes = []
    for path in map(Path, paths):
        outcome = Outcome(path)
        try:
            if path.stem in seen:
                raise InputFileError(path, f"its output name {path.stem!r} is taken by {seen[path.stem]}; "
                                           "rename one of them or ingest them into different --out folders")
            seen[path.stem] = path
            log, report = ingest_file(path, fmt, mapping, user_axes, rate, max_bytes, platform)
            parquet, report_path = out_dir / f"{path.stem}.parquet", out_dir / f"{path.stem}.ingest.json"
            report["output"] = str(parquet)
            with atomic_path(report_path, ".json") as tmp:
                tmp.write_text(json.dumps(report, indent=2, default=str) + "\n", encoding="utf-8")
                write_parquet(log, parquet, {k: UNITS[k] for k in log.columns},
                              {"stage": "ingest", "source": str(path), "ingest": report}, dictionary=False)
            outcome.parquet, outcome.report_path, outcome.report = parquet, report_path, report
        except FeedmixError as exc:
            outcome.error = str(exc)
        outcomes.append(outcome)
        if progress is not None:
            progress(outcome)
    return outcomes
