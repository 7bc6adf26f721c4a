"""Time bases: from a file's clock to seconds, then sorted, de-duplicated, gap-checked and resampled.

Rules (the same for every format; the ingestion report counts each):

Clock
    A numeric clock with a known unit is an *epoch* clock when its first
    value lies between 2000 and 2100 (:data:`EPOCH_RANGE`), else *elapsed*
    time. A numeric clock without a unit is accepted only when exactly one of
    s, ms, us, ns puts it in that range (an epoch clock is recognisable by its
    size); elapsed numbers without a unit are refused, never guessed.
    ISO 8601 strings are read as UTC (a time without a zone is taken as UTC
    and the report says so). Sample counters need their tick (or the rate)
    and are unwrapped when they roll over.
Order
    Rows out of order are sorted (stable), and counted. A clock that steps
    back by more than :data:`RESET_STEPS` median steps (a reset, or two
    recordings in one file), or whose steps mostly decrease, is refused with
    the line where it happens.
Duplicates
    Rows with the same time and the same values are exact duplicates: all
    but the first are dropped. Rows with the same time and different values
    are conflicting: they are replaced by one row holding their mean
    (missing values ignored), and counted.
Gaps and rate
    The sample period is fitted inside the gap-free stretches (time spanned
    over sample periods held, see :func:`find_gaps`); a step longer than
    :data:`GAP_FACTOR` periods (by more than the float noise
    :data:`GAP_TOLERANCE`) is a gap. The input rate is one over the period.
Resampling
    The clean samples are interpolated linearly onto a uniform grid from the
    first sample, at the requested rate or by default the input rate. When
    that downsamples, the log is low-pass filtered first (:func:`low_pass`).
    Grid points strictly inside a gap are NaN and ``valid`` is false there:
    nothing is interpolated across a gap.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from ..errors import InputFileError

#: Epoch clocks start between these times [s since 1970-01-01 UTC]: 2000-01-01 and 2099-12-03.
EPOCH_RANGE = (946_684_800.0, 4_100_000_000.0)

#: Seconds per unit of a numeric clock.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
#: The name of a numeric clock's unit from its factor to seconds (a parsed time unit's factor).
TIME_UNIT_NAMES = {factor: name for name, factor in TIME_UNITS.items()}

#: A step longer than this many median steps is a gap.
GAP_FACTOR = 3.0

#: Relative margin above ``GAP_FACTOR`` typical steps before a step is a gap: float noise of the clock
#: (an epoch clock in float64 seconds resolves 2.4e-7 s, 2.4e-4 of a 1 ms step) must not make one.
GAP_TOLERANCE = 1e-3

#: Output rates below this fraction of the input rate are downsampling: the log is low-pass filtered first.
DOWNSAMPLING = 0.99

#: Order of the anti-alias Butterworth filter, and its cut-off as a fraction of the output rate
#: (0.4: 80 % of the output Nyquist frequency; forward-backward order 16 attenuates 0.5 x rate by ~31 dB).
LOW_PASS_ORDER = 8
LOW_PASS_CUTOFF = 0.4

#: A backward step longer than this many median steps is a clock reset (refused).
RESET_STEPS = 10.0

_ZONE = re.compile(r"(?:Z|[+-]\d\d:?\d\d)$", re.IGNORECASE)


def clock_seconds(path, clock, lines: np.ndarray) -> tuple[np.ndarray, pd.Timestamp | None, dict]:
    """Seconds since the first timed row [s], that row's UTC time (None for elapsed clocks), a description."""
    kind = _CLOCKS.get(clock.kind)
    if kind is None:  # pragma: no cover - readers only build known kinds
        raise ValueError(f"unknown clock kind {clock.kind!r}")
    return kind(path, clock, lines)


def _numeric(path, clock, lines):
    v = np.asarray(clock.values)
    finite = np.isfinite(v) if v.dtype.kind == "f" else np.ones(len(v), bool)
    if not finite.any():
        raise InputFileError(path, "time column has no numeric value", column=clock.column)
    ref = v[int(np.argmax(finite))]
    unit, origin = clock.unit, clock.origin
    if unit is None:
        unit = next((u for u, f in TIME_UNITS.items() if EPOCH_RANGE[0] <= abs(float(ref)) * f <= EPOCH_RANGE[1]),
                    None)
        if unit is None:
            raise InputFileError(path, f"time has no unit and its first value {float(ref):g} is no epoch clock "
                                       "in s, ms, us or ns; write the unit in the header, e.g. 'time (ms)', "
                                       "or give it in a --map file", line=int(lines[int(np.argmax(finite))]),
                                 column=clock.column)
        origin = "epoch"
    factor = TIME_UNITS[unit]
    if origin == "auto":
        origin = "epoch" if EPOCH_RANGE[0] <= float(ref) * factor <= EPOCH_RANGE[1] else "start"
    if v.dtype.kind in "iu":
        t = (v - ref).astype(np.float64) * factor
    else:
        t = (v - ref) * factor
    t0 = None
    if origin == "epoch":
        ns_per_unit = round(factor * 1e9)
        whole = int(round(float(ref))) if v.dtype.kind == "f" else int(ref)  # exact below 2**53 units
        ref_ns = whole * ns_per_unit + int(round((float(ref) - whole) * ns_per_unit))
        t0 = pd.Timestamp(ref_ns, unit="ns", tz="UTC")
    desc = {"column": clock.column, "kind": "epoch" if origin == "epoch" else "elapsed", "unit": unit}
    return t, t0, desc


def _iso(path, clock, lines):
    s = pd.Series(clock.values, dtype=object).astype(str).str.strip()
    fmt = clock.iso_format or "ISO8601"
    dt = pd.to_datetime(s, format=fmt, utc=True, errors="coerce")
    blank = s.str.lower().isin({"", "nan", "nat", "none"})
    bad = dt.isna() & ~blank
    if bad.any():
        i = int(np.argmax(bad.to_numpy()))
        raise InputFileError(path, f"not a date-time: {s.iloc[i]!r}", line=int(lines[i]), column=clock.column)
    if dt.isna().all():
        raise InputFileError(path, "time column has no value", column=clock.column)
    ns = dt.dt.as_unit("ns").astype("int64").to_numpy()
    nat = dt.isna().to_numpy()
    ref = ns[int(np.argmax(~nat))]
    t = np.where(nat, np.nan, (ns - ref).astype(np.float64) * 1e-9)
    desc = {"column": clock.column, "kind": "date-time", "unit": "ISO 8601" if fmt == "ISO8601" else fmt}
    naive = clock.naive or not s[~blank].str.contains(_ZONE).any()
    if naive:
        desc["zone"] = "none given; taken as UTC"
    return t, pd.Timestamp(int(ref), unit="ns", tz="UTC"), desc


def _counter(path, clock, lines):
    if not clock.tick:
        raise InputFileError(path, "the file has a sample counter but no clock or rate; give the sample "
                                   "rate with --rate HZ", column=clock.column)
    v = np.asarray(clock.values, dtype=np.float64)
    if not np.isfinite(v).any():
        raise InputFileError(path, "sample counter has no value", column=clock.column)
    ok = np.isfinite(v)
    steps = np.diff(v[ok])
    wraps = 0
    if clock.modulus:
        wrap = steps < -clock.modulus / 2
        wraps = int(wrap.sum())
        steps = np.where(wrap, steps + clock.modulus, steps)
    counts = np.full(len(v), np.nan)
    counts[ok] = np.concatenate([[0.0], np.cumsum(steps)])
    t = counts * clock.tick
    desc = {"column": clock.column or "(row number)", "kind": "sample counter",
            "unit": f"{clock.tick:g} s per count"}
    if wraps:
        desc["rollovers"] = wraps
    t0 = clock.start_utc
    if t0 is not None:
        desc["kind"] = "sample counter from a UTC start time"
    return t, t0, desc


def _parts(path, clock, lines):
    p = clock.values
    frame = pd.DataFrame({k: p[k] for k in ("year", "month", "day", "hour", "minute", "second")})
    dt = pd.to_datetime(frame, errors="coerce", utc=True)
    nano = np.nan_to_num(np.asarray(p.get("nano", 0.0), dtype=np.float64))
    ok = ~dt.isna().to_numpy()
    ns = dt.dt.as_unit("ns").astype("int64").to_numpy() + np.round(nano).astype(np.int64)  # int64: exact to 1 ns
    ref = ns[int(np.argmax(ok))]
    t = np.where(ok, (ns - ref).astype(np.float64) * 1e-9, np.nan)
    return t, pd.Timestamp(int(ref), unit="ns", tz="UTC"), {"column": clock.column, "kind": "epoch",
                                                            "unit": "UTC date and time fields"}


_CLOCKS = {"numeric": _numeric, "iso": _iso, "counter": _counter, "parts": _parts}


def clean(path, t: np.ndarray, channels: dict[str, np.ndarray], lines: np.ndarray):
    """Drop untimed rows, refuse reset clocks, sort, and resolve duplicate times.

    Returns ``(t, channels, lines, shift, counts)``: ``t`` [s] starts at 0,
    ``shift`` [s] is what was subtracted (add it to the first row's UTC time)
    and ``counts`` holds ``rows dropped`` by reason and ``out_of_order``.
    """
    dropped, info = {}, {}
    timed = np.isfinite(t)
    if not timed.all():
        dropped["no time"] = int((~timed).sum())
        t, lines = t[timed], lines[timed]
        channels = {k: v[timed] for k, v in channels.items()}
    if len(t) < 2:
        raise InputFileError(path, f"{len(t)} timed row(s); at least 2 are needed for a rate")
    steps = np.diff(t)
    back = steps < 0
    if back.sum() > 0.5 * len(steps):
        i = int(np.argmax(back)) + 1
        raise InputFileError(path, f"time runs backwards: {int(back.sum())} of {len(steps)} steps decrease "
                                   "(rows in reverse order?)", line=int(lines[i]))
    if not (steps > 0).any():
        raise InputFileError(path, "time does not advance: every row has the same time", line=int(lines[1]))
    reset = back & (-steps > RESET_STEPS * float(np.median(steps[steps > 0]))) if back.any() else back
    if reset.any():
        i = int(np.argmax(reset)) + 1
        raise InputFileError(path, f"clock jumps back by {-steps[i - 1]:.6g} s (from {t[i - 1]:.6g} s to "
                                   f"{t[i]:.6g} s): a clock reset or two recordings in one file; split the "
                                   "file there", line=int(lines[i]))
    info["out_of_order"] = int(back.sum())
    if back.any():
        order = np.argsort(t, kind="stable")
        t, lines = t[order], lines[order]
        channels = {k: v[order] for k, v in channels.items()}
    tied = np.diff(t) == 0
    if tied.any():
        t, channels, lines = _resolve_ties(t, channels, lines, tied, dropped, info)
    shift = float(t[0])
    t = t - shift
    info["dropped"] = dropped
    return t, channels, lines, shift, info


def _resolve_ties(t, channels, lines, tied, dropped, info):
    """Rows of equal time: exact duplicates dropped, conflicting ones averaged (only the tied rows are touched)."""
    involved = np.zeros(len(t), dtype=bool)
    involved[:-1] |= tied
    involved[1:] |= tied
    frame = pd.DataFrame({"t": t[involved], **{k: v[involved] for k, v in channels.items()}})
    sub_lines = lines[involved]
    exact = frame.duplicated().to_numpy()
    if exact.any():
        dropped["exact duplicate"] = int(exact.sum())
        frame, sub_lines = frame[~exact].reset_index(drop=True), sub_lines[~exact]
    same = frame["t"].duplicated(keep=False).to_numpy()
    if same.any():
        merged = frame[same].groupby("t", sort=True).mean()
        n_rows, n_groups = int(same.sum()), len(merged)
        dropped["conflicting duplicate (averaged)"] = n_rows - n_groups
        info["conflicting_duplicate_times"] = n_groups
        first_lines = pd.Series(sub_lines[same]).groupby(frame["t"][same].to_numpy(), sort=True).first()
        frame = pd.concat([frame[~same], merged.reset_index()], ignore_index=True)
        sub_lines = np.concatenate([sub_lines[~same], first_lines.to_numpy()])
    keep = ~involved
    t_all = np.concatenate([t[keep], frame["t"].to_numpy(dtype=np.float64)])
    order = np.argsort(t_all, kind="stable")
    lines = np.concatenate([lines[keep], sub_lines])[order]
    channels = {k: np.concatenate([v[keep], frame[k].to_numpy(dtype=np.float64)])[order]
                for k, v in channels.items()}
    return t_all[order], channels, lines


def periods(steps: np.ndarray, step: float) -> np.ndarray:
    """How many sample periods of ``step`` [s] each of ``steps`` [s] spans (at least 1): 2 for one missing sample."""
    return np.maximum(np.rint(steps / step), 1.0)


def find_gaps(t: np.ndarray, factor: float = GAP_FACTOR) -> tuple[float, np.ndarray]:
    """The typical step (sample period) [s] and the indices ``i`` where ``t[i+1] - t[i]`` is a gap.

    The sample period is a fit of time against sample number inside the
    gap-free stretches: the time they span over the number of periods they
    hold, each step counted as the whole number of periods it spans
    (:func:`periods`), so that a missing sample (a step of two periods) does
    not lengthen it and a jittery clock alternating 49 and 59 ms steps gets
    54 ms, where the median would say 49 or 59. A gap is a step longer than
    ``factor`` periods by more than :data:`GAP_TOLERANCE` (float noise: a step
    of exactly ``factor`` periods is no gap). Starting from the median step,
    period and gaps are iterated to a fixed point.
    """
    steps = np.diff(t)
    # the start only has to be near the period: the median of at most ~200 000 evenly spread steps
    step = float(np.median(steps[::max(1, len(steps) // 200_000)]))
    gaps = np.flatnonzero(steps > factor * step * (1 + GAP_TOLERANCE))
    for _ in range(10):
        regular = np.ones(len(steps), dtype=bool)
        regular[gaps] = False
        if not regular.any():
            break
        reg = steps[regular]
        if reg.max() < 1.5 * step and reg.min() > 0.5 * step:
            new_step = float(reg.mean())  # every step is one period: the fit is the mean
        else:
            new_step = float(reg.sum() / periods(reg, step).sum())
        new_gaps = np.flatnonzero(steps > factor * new_step * (1 + GAP_TOLERANCE))
        done = np.array_equal(new_gaps, gaps) and abs(new_step - step) <= 1e-12 * step
        step, gaps = new_step, new_gaps
        if done:
            break
    return step, gaps


def low_pass(values: np.ndarray, rate: float, cutoff: float) -> np.ndarray:
    """Zero-phase low-pass of uniformly sampled ``values`` [any unit] at ``rate`` [Hz] below ``cutoff`` [Hz].

    A Butterworth filter of order :data:`LOW_PASS_ORDER` run forwards and
    backwards (``scipy.signal.sosfiltfilt``: no phase shift, twice the
    attenuation in dB); each stretch of finite values is filtered on its own,
    NaN stays NaN. Stretches too short for the filter's padding are left as
    they are.
    """
    from scipy.signal import butter, sosfiltfilt

    sos = butter(LOW_PASS_ORDER, cutoff, btype="low", fs=rate, output="sos")
    out = values.copy()
    finite = np.isfinite(values)
    edges = np.flatnonzero(np.diff(np.r_[0, finite.astype(np.int8), 0]))
    pad = 3 * (2 * len(sos) + 1)
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a > pad:
            out[a:b] = sosfiltfilt(sos, values[a:b], padlen=pad)
    return out


#: A grid point inside a step of the clock longer than this many sample periods (a dropped sample, short
#: of a gap) is interpolated across the missing sample: not a measurement, so not ``valid``.  A jittery
#: clock's steps (49/59 ms around 54 ms: 1.1 periods) stay below it.
BRIDGED_FACTOR = 1.5


def bridged(t: np.ndarray, grid: np.ndarray, step: float, in_gap: np.ndarray) -> np.ndarray:
    """Grid points interpolated across a dropped sample: inside a step longer than :data:`BRIDGED_FACTOR` periods.

    A linear interpolation across a missing sample misses the signal's curvature by about
    ``A (omega dt)^2 / 8``: on a 3 Hz line of 11 m/s^2 at 50 Hz, 0.2 m/s^2, twenty times a
    MEMS accelerometer's noise, and a Kalman filter would take it as a measurement.

    Parameters
    ----------
    t : ndarray
        Sorted sample times [s].
    grid : ndarray
        Output times [s].
    step : float
        Sample period [s].
    in_gap : ndarray of bool
        Grid points inside a gap (already invalid).

    Examples
    --------
    >>> bridged(np.array([0.0, 1.0, 3.0, 4.0]), np.arange(5.0), 1.0, np.zeros(5, bool)).tolist()
    [False, False, True, False, False]
    """
    seg = np.searchsorted(t, grid, side="right")
    seg -= 1
    np.clip(seg, 0, len(t) - 2, out=seg)
    out = (t[seg + 1] - t[seg]) > BRIDGED_FACTOR * step
    out &= grid > t[seg]
    out &= grid < t[seg + 1]
    out &= ~in_gap
    return out


def resample(t: np.ndarray, channels: dict[str, np.ndarray], rate: float, gaps: np.ndarray,
             rate_in: float | None = None):
    """Linear interpolation of ``channels`` onto ``k / rate`` [s], NaN strictly inside the gaps.

    When ``rate`` is below :data:`DOWNSAMPLING` times ``rate_in`` [Hz] (the
    input's typical rate), the channels are first interpolated onto a uniform
    grid at ``rate_in``, low-pass filtered there below ``LOW_PASS_CUTOFF x
    rate`` (:func:`low_pass`, each gap-free stretch on its own), and only then
    interpolated onto the output grid, so that nothing above the output's
    Nyquist frequency folds into the log.

    Parameters
    ----------
    t : ndarray
        Sorted, unique sample times [s], starting at 0.
    channels : dict of ndarray
        Values at ``t`` [SI].
    rate : float
        Output sample rate [Hz].
    gaps : ndarray of int
        Indices ``i`` of the steps ``t[i] -> t[i+1]`` that are gaps.
    rate_in : float, optional
        Typical input rate [Hz]; needed for the anti-alias filter when downsampling.

    Returns
    -------
    grid : ndarray
        Output times [s].
    values : dict of ndarray
        Interpolated channels [SI]; NaN inside gaps and next to missing values.
    in_gap : ndarray of bool
        True for grid points strictly inside a gap.

    Examples
    --------
    >>> g, v, in_gap = resample(np.array([0.0, 1.0, 2.0, 6.0, 7.0]), {"a": np.arange(5.0)}, 1.0, np.array([2]))
    >>> v["a"].tolist()
    [0.0, 1.0, 2.0, nan, nan, nan, 3.0, 4.0]
    """
    n = int(np.floor(t[-1] * rate + 1e-9)) + 1
    grid = np.arange(n, dtype=np.float64)
    grid /= rate
    is_gap = np.zeros(len(t), dtype=bool)
    is_gap[gaps] = True
    if len(gaps):
        seg = np.searchsorted(t, grid, side="right")  # in place from here: this runs on millions of samples
        seg -= 1
        np.clip(seg, 0, len(t) - 1, out=seg)
        in_gap = is_gap[seg] & (grid > t[seg])
        del seg
    else:
        in_gap = np.zeros(n, dtype=bool)
    filtered = rate_in is not None and rate < DOWNSAMPLING * rate_in
    if filtered:
        n_in = int(np.floor(t[-1] * rate_in + 1e-9)) + 1
        fine = np.arange(n_in) / rate_in
        fseg = np.clip(np.searchsorted(t, fine, side="right") - 1, 0, len(t) - 1)
        fine_gap = is_gap[fseg] & (fine > t[fseg])
    values = {}
    for name, v in channels.items():
        if filtered:
            f = np.interp(fine, t, v)
            f[fine_gap] = np.nan
            out = np.interp(grid, fine, low_pass(f, rate_in, LOW_PASS_CUTOFF * rate))
        else:
            out = np.interp(grid, t, v)
        out[in_gap] = np.nan
        values[name] = out
    return grid, values, in_gap
