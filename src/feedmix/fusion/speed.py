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


#: Gaps of at least this fraction of the envelope's window are bridged (:func:`envelope`); shorter ones are
#: filled by interpolation.  A line drawn across h samples leaves out h samples of the other vibration (the
#: angular mode at 3.1 Hz is 8x the auger line on the simulated mixer), which leaks into the envelope and its
#: phase: a 1 s gap in an 8 s window dipped the envelope by 9 % and swung the speed by 14 %; one sample in
#: a hundredth of the window does not move them measurably.
SHORT_GAP = 0.01


#: Blocks per FFT batch of :func:`convolve_same`: its temporaries (2 MB) stay under the mmap threshold of
#: :func:`feedmix.fusion.io.large_allocations_by_mmap`, reused instead of faulted in again per batch.
_CONV_BATCH = 16


def convolve_same(x, kernel):
    """Linear convolution of ``x`` (complex, long) with a short real ``kernel``, centred as ``x`` ("same").

    Overlap-add (Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed., 2010,
    sec. 8.7.3): blocks of ``nfft - L + 1`` samples, ``nfft`` the power of two at or above
    ``8 L``, each convolved by FFT; sample ``k`` of the result is
    ``sum_j kernel[j] x[k + (L - 1) // 2 - j]`` (as ``numpy.convolve(x, kernel, "same")``),
    to rounding.
    """
    x = np.asarray(x)
    n, L = len(x), len(kernel)
    nfft = 1 << int(math.ceil(math.log2(8 * L)))
    S = nfft - L + 1
    nb = -(-n // S)
    K = np.fft.fft(kernel, nfft)
    full = np.zeros((nb + 1) * S, dtype=complex)
    for a in range(0, nb, _CONV_BATCH):
        b = min(nb, a + _CONV_BATCH)
        blk = np.zeros((b - a) * S, dtype=complex)
        part = x[a * S:b * S]
        blk[:len(part)] = part
        y = np.fft.ifft(np.fft.fft(blk.reshape(b - a, S), nfft, axis=1) * K, axis=1)
        full[a * S:b * S] += y[:, :S].ravel()
        full[(a + 1) * S:(b + 1) * S].reshape(b - a, S)[:, :L - 1] += y[:, S:]  # each block's tail
    s0 = (L - 1) // 2
    return full[s0:s0 + n]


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

    Missing samples are interpolated.  Where the window touches a gap of at least
    :data:`SHORT_GAP` of its length the envelope is biased (the other vibration is missing
    from the window), so there it is bridged: its magnitude and unwrapped phase are
    interpolated between the unbiased values on either side.  Within half a window of the
    log's ends the window runs off the log and the envelope falls towards half its value:
    there the values just inside are held (as the speed is, :func:`track_speed`); a falling
    envelope read as a load change raised the unbalance random walk, and the fused unbalance
    rang by +-0.8 % with a 20 times wider interval over the first and last 8 s.
    """
    x = spectrum._fill_gaps(acc)
    x = x - np.mean(x)
    n = len(x)
    n_win = _window(revs, omega_ref, rate, n)
    w = np.hanning(n_win)
    w /= w.sum()
    env = 2.0 * convolve_same(x * np.exp(-1j * theta0), w)
    bad = np.zeros(n, dtype=bool)
    bad[:n_win // 2] = bad[n - n_win // 2:] = True
    for a, b in long_gaps(acc, SHORT_GAP * n_win):
        bad[max(0, a - n_win // 2):min(n, b + n_win // 2 + 1)] = True
    if bad.any() and not bad.all():
        idx = np.arange(n)
        mag = np.interp(idx[bad], idx[~bad], np.abs(env[~bad]))
        ph = np.unwrap(np.angle(env))
        env[bad] = mag * np.exp(1j * np.interp(idx[bad], idx[~bad], ph[~bad]))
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
    # and of long gaps, beyond the stretch the envelope bridges (half a window either side, see envelope)
    n_win = _window(revs, med0, rate, n)
    for a, b in long_gaps(acc, SHORT_GAP * n_win):
        trusted[max(0, a - half - n_win // 2):min(n, b + half + n_win // 2)] = False
    if np.any(trusted):
        idx = np.arange(n)
        w = np.interp(idx, idx[trusted], w[trusted])
    med = float(np.median(w[on])) if np.any(on) else med0
    w = np.where(on, w, med)
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])
    return SpeedTrack(w, phase, on, env_abs, "spectrum", med, {"t": centres.tolist(), "omega": speeds.tolist()})
