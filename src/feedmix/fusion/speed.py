"""Auger speed, phase and on/off state over a log, from the ``omega`` channel or from the acceleration itself.

Without an ``omega`` channel the speed comes in two steps:

1. A coarse track: the strongest spectral line per window
   (:func:`feedmix.fusion.spectrum.track_auger_speed`), skipping the model's
   lightly damped modes.
2. The phase: the lateral acceleration is demodulated with the coarse
   track's integrated phase ``theta0``, ``b(t) = a(t) exp(-i theta0(t))``,
   and low-passed by a Hann window of a few revolutions (complex envelope,
   e.g. Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed.,
   2010, sec. 12.2).  The envelope's unwrapped phase corrects ``theta0``;
   the speed is the phase's derivative, smoothed over two revolutions.

The envelope's magnitude says where the auger line is present (auger on)
and follows the unbalance amplitude, hence the load (:mod:`feedmix.fusion.segments`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import oaconvolve

from . import spectrum


@dataclass
class SpeedTrack:
    """Auger speed over a log.

    Attributes
    ----------
    omega : ndarray, shape (N,)
        Speed [rad s^-1] per sample (the nominal-band median where the auger is off).
    phase : ndarray, shape (N,)
        Integrated phase [rad] (``omega`` integrated; follows the measured line's phase).
    on : ndarray of bool, shape (N,)
        Auger line present (or the ``omega`` channel above ``on_fraction`` of nominal).
    envelope : ndarray, shape (N,)
        Magnitude of the demodulated auger line [m s^-2].
    source : str
        ``"channel"`` or ``"spectrum"``.
    median : float
        Median speed over the samples with the auger on [rad s^-1].
    windows : dict or None
        The coarse track (window centres [s] and speeds [rad s^-1]).
    """

    omega: np.ndarray
    phase: np.ndarray
    on: np.ndarray
    envelope: np.ndarray
    source: str
    median: float
    windows: dict | None


def moving_mean(x, n):
    """Centred moving mean over ``n`` samples, the ends padded with the end values (cumulative sums: O(N))."""
    x = np.asarray(x, dtype=float)
    if n <= 1:
        return x.copy()
    lo, hi = n // 2, n - 1 - n // 2
    pad = np.concatenate([np.full(lo, x[0]), x, np.full(hi, x[-1])])
    c = np.concatenate([[0.0], np.cumsum(pad)])
    return (c[n:] - c[:-n]) / n


#: Gaps shorter than this fraction of the envelope's window are filled by interpolation (a line across a few
#: samples is closer to the signal than leaving them out, which leaks the other vibration into the envelope);
#: longer ones are left out of it (see :func:`envelope`).  A gap of h samples moves the phase rate by about
#: h / n_win (0.75 % for a 1 s gap at 0.5 Hz): under 1 % of the window that is below the filter's speed bin.
SHORT_GAP = 0.01


def long_gaps(acc, min_len) -> list[tuple[int, int]]:
    """``(start, end)`` of the runs of NaN in ``acc`` at least ``min_len`` samples long."""
    miss = ~np.isfinite(np.asarray(acc, dtype=float))
    if not miss.any():
        return []
    d = np.diff(np.concatenate([[0], miss.astype(np.int8), [0]]))
    return [(int(a), int(b)) for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)) if b - a >= min_len]


def _window(revs, omega_ref, rate, n):
    return min(n, max(8, int(round(revs * 2 * math.pi / omega_ref * rate))))


def envelope(acc, rate, theta0, revs, omega_ref):
    """Complex envelope of ``acc`` demodulated by the phase ``theta0`` [rad], Hann low-pass of ``revs`` revolutions.

    Short gaps are interpolated; gaps of at least :data:`SHORT_GAP` of the window are left
    out of the low-pass by normalised convolution (Knutsson & Westin, "Normalized and
    differential convolution", CVPR 1993): the windowed sum of the valid samples divided by
    the window's weight on them, so a gap shorter than the window neither dips the envelope
    nor turns its phase (a line drawn across it would, and the speed track and the load
    segments would follow).  Where less than a quarter of the window's weight is valid the
    envelope is interpolated from its neighbours.
    """
    x = spectrum._fill_gaps(acc)
    n_win = _window(revs, omega_ref, rate, len(x))
    hole = np.zeros(len(x), dtype=bool)
    for a, b in long_gaps(acc, SHORT_GAP * n_win):
        hole[a:b] = True
    x = x - np.mean(x[~hole] if not hole.all() else x)
    w = np.hanning(n_win)
    w /= w.sum()
    if hole.any():
        x[hole] = 0.0
    env = 2.0 * oaconvolve(x * np.exp(-1j * theta0), w, mode="same")
    if hole.any():
        weight = oaconvolve((~hole).astype(float), w, mode="same")
        ok = weight > 0.25
        env[ok] /= weight[ok]
        if ok.any() and not ok.all():
            idx = np.arange(len(x))
            env[~ok] = np.interp(idx[~ok], idx[ok], env[ok].real) + 1j * np.interp(idx[~ok], idx[ok], env[ok].imag)
    return env, float(np.sqrt(np.sum(w * w)))


def line_presence(env_abs, noise_std, env_gain, fraction=0.2, snr=8.0):
    """Auger on where the envelope exceeds ``fraction`` of its 90th percentile and ``snr`` noise levels."""
    level = float(np.percentile(env_abs, 90))
    thr = max(fraction * level, snr * 2.0 * noise_std * env_gain)
    return env_abs > thr, thr


def track_speed(acc, rate, omega_nominal, band, exclude=(), window=60.0, revs=4.0, noise_std=None,
                omega_channel=None, on_fraction=0.3) -> SpeedTrack:
    """Speed, phase and on/off state of the auger over a log.

    Parameters
    ----------
    acc : ndarray
        Lateral acceleration [m s^-2] (NaN where missing).
    rate : float
        Sample rate [Hz].
    omega_nominal : float
        Nominal speed [rad s^-1] (the channel's on/off threshold scale).
    band : (float, float)
        Search band of the coarse track [rad s^-1].
    exclude : sequence of float
        Structural resonances the coarse track skips [rad s^-1].
    window : float
        Window of the coarse track [s].
    revs : float
        Length of the envelope's low-pass window [revolutions].
    noise_std : float, optional
        White-noise level of ``acc`` [m s^-2] (for the presence test).
    omega_channel : ndarray, optional
        Logged speed [rad s^-1] per sample (NaN where missing); used when given.
    on_fraction : float
        With a channel: on where the speed exceeds this fraction of nominal [-].

    Returns
    -------
    SpeedTrack
    """
    n = len(acc)
    dt = 1.0 / rate
    if omega_channel is not None:
        w = np.asarray(omega_channel, dtype=float)
        good = np.isfinite(w)
        idx = np.arange(n)
        w = np.interp(idx, idx[good], w[good])
        # the channel's own noise would random-walk the phase: smooth over about one revolution
        w = moving_mean(w, max(1, int(round(2 * math.pi / max(omega_nominal, 1e-9) * rate))))
        on = w > on_fraction * omega_nominal
        med = float(np.median(w[on])) if np.any(on) else float(np.median(w))
        w_f = np.where(on, w, med)
        phase = np.concatenate([[0.0], np.cumsum(0.5 * (w_f[1:] + w_f[:-1]) * dt)])
        env, _ = envelope(acc, rate, phase, revs, med)
        return SpeedTrack(w_f, phase, on, np.abs(env), "channel", med, None)
    centres, speeds = spectrum.track_auger_speed(acc, rate, band, exclude, window=window, refine=False)
    ok = np.isfinite(speeds)
    if not np.any(ok):
        return SpeedTrack(np.full(n, np.nan), np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n), "spectrum",
                          float("nan"), {"t": centres.tolist(), "omega": speeds.tolist()})
    t = np.arange(n) * dt
    w0 = np.interp(t, centres[ok], speeds[ok])
    med0 = float(np.median(speeds[ok]))
    theta0 = np.concatenate([[0.0], np.cumsum(0.5 * (w0[1:] + w0[:-1]) * dt)])
    env, gain = envelope(acc, rate, theta0, revs, med0)
    env_abs = np.abs(env)
    sigma = noise_std if noise_std is not None else spectrum.noise_floor(acc, rate)
    on, _ = line_presence(env_abs, sigma, gain)
    # phase correction from the envelope where the line is present; held across off stretches
    ph = np.unwrap(np.angle(env))
    if np.any(on):
        idx = np.arange(n)
        ph = np.interp(idx, idx[on], ph[on])
    theta = theta0 + ph
    w = np.gradient(theta, dt)
    w = moving_mean(w, max(1, int(round(2 * 2 * math.pi / med0 * rate))))
    # within half a window of the log's ends and of on/off changes the envelope is biased:
    # hold the speed found just inside
    half = int(round(revs * math.pi / med0 * rate)) + int(round(2 * math.pi / med0 * rate))
    trusted = on.copy()
    edges = np.flatnonzero(np.diff(on.astype(np.int8))) + 1
    for e in [0, n, *edges.tolist()]:
        trusted[max(0, e - half):min(n, e + half)] = False
    # and of long gaps (SHORT_GAP): the envelope's phase rate is off there (about h / n_win for h samples missing)
    for a, b in long_gaps(acc, SHORT_GAP * _window(revs, med0, rate, n)):
        trusted[max(0, a - half):min(n, b + half)] = False
    if np.any(trusted):
        idx = np.arange(n)
        w = np.interp(idx, idx[trusted], w[trusted])
    med = float(np.median(w[on])) if np.any(on) else med0
    w = np.where(on, w, med)
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])
    return SpeedTrack(w, phase, on, env_abs, "spectrum", med, {"t": centres.tolist(), "omega": speeds.tolist()})
