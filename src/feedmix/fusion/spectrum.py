"""Auger speed and noise level from the acceleration log.

The auger speed is the dominant spectral peak of the lateral acceleration
inside a search band around the nominal speed, skipping the model's
lightly damped structural resonances (the ``paper`` model's angular mode
at sqrt(C_K / I2) = 19.4 rad/s is undamped and is often the strongest
line).  Each window's peak is located on the FFT grid and refined by
maximising the windowed discrete-time Fourier transform over continuous
frequency, which resolves far below one FFT bin.

The measurement-noise level is the white floor of the spectrum in its top
band, where the model has no content (its fastest lightly damped mode is
at about 3 Hz and the wheel mode is overdamped).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import minimize_scalar


def _dtft_power(x, w, t):
    """|sum_k x_k e^{-i w t_k}|^2 of a (windowed) series at angular frequency w [rad s^-1]."""
    return float(np.abs(np.dot(x, np.exp(-1j * w * t))) ** 2)


@functools.lru_cache(maxsize=8)
def _peak_grid(n: int, rate: float):
    """Hann window, FFT length and angular-frequency grid [rad s^-1] of :func:`peak_frequency` for ``n`` samples.

    Zero-padded to the power of two at or above ``4 n``: bins of a quarter of 1/T.  Cached: a
    coarse track asks for the same ``n`` in every window (960 windows on an 8 h log).
    """
    nfft = 1 << int(math.ceil(math.log2(4 * n)))
    win = np.hanning(n)
    w = 2 * np.pi * np.fft.rfftfreq(nfft, 1.0 / rate)
    win.flags.writeable = False
    w.flags.writeable = False
    return win, nfft, w


def peak_frequency(x, rate, band, exclude=(), exclude_width=0.05, refine=True):
    """Angular frequency [rad s^-1] of the strongest spectral line of ``x`` inside ``band``.

    Parameters
    ----------
    x : ndarray
        Samples (NaN allowed: replaced by the mean).
    rate : float
        Sample rate [Hz].
    band : (float, float)
        Search band [rad s^-1].
    exclude : sequence of float
        Frequencies [rad s^-1] to skip (structural resonances).
    exclude_width : float
        Relative half-width of the skipped intervals [-].
    refine : bool
        Refine the FFT peak by maximising the DTFT (else: a parabola through the
        log power of the peak bin and its neighbours, about 1 % of a bin).

    Returns
    -------
    float
        The refined peak [rad s^-1], or NaN if the band holds no FFT bin or ``x`` fewer than
        two valid samples (a window inside a paused recording).
    """
    if np.count_nonzero(np.isfinite(x)) < 2:
        return float("nan")
    x = _fill_gaps(x)
    x = x - x.mean()
    n = len(x)
    win, nfft, w = _peak_grid(n, float(rate))
    xw = x * win
    spec = np.abs(np.fft.rfft(xw, nfft)) ** 2
    ok = (w >= band[0]) & (w <= band[1])
    for we in exclude:
        ok &= np.abs(w - we) > exclude_width * we
    if not np.any(ok):
        return float("nan")
    i = int(np.flatnonzero(ok)[np.argmax(spec[ok])])
    dw = w[1] - w[0]
    if not refine:
        if 0 < i < len(spec) - 1:
            a, b, c = np.log(spec[i - 1:i + 2] + 1e-300)
            den = a - 2 * b + c
            return float(w[i] + (0.5 * dw * (a - c) / den if den < 0 else 0.0))
        return float(w[i])
    t = np.arange(n) / rate
    res = minimize_scalar(lambda ww: -_dtft_power(xw, ww, t), bounds=(w[i] - dw, w[i] + dw), method="bounded",
                          options={"xatol": 1e-10 * max(w[i], 1.0)})
    return float(res.x)


def _fill_gaps(x):
    """Linear interpolation over NaN samples (for spectral peaks only)."""
    x = np.asarray(x, dtype=float)
    good = np.isfinite(x)
    if good.all():
        return x.copy()
    idx = np.arange(len(x))
    return np.interp(idx, idx[good], x[good])


def track_auger_speed(acc, rate, band, exclude=(), window=60.0, step=None, refine=True):
    """Auger speed per window of the log: the peak of each window's spectrum.

    Parameters
    ----------
    acc : ndarray
        Lateral acceleration [m s^-2].
    rate : float
        Sample rate [Hz].
    band : (float, float)
        Search band [rad s^-1].
    exclude : sequence of float
        Structural resonances to skip [rad s^-1].
    window : float
        Window length [s]; the whole log when it is shorter.
    step : float, optional
        Hop between windows [s]; half a window by default.
    refine : bool
        See :func:`peak_frequency`.

    Returns
    -------
    (ndarray, ndarray)
        Window centre times [s from the start] and speeds [rad s^-1].
    """
    n = len(acc)
    nw = min(n, max(8, int(round(window * rate))))
    hop = max(1, int(round((step if step else window / 2) * rate)))
    starts = list(range(0, n - nw + 1, hop)) or [0]
    if starts[-1] + nw < n:
        starts.append(n - nw)
    centres = np.array([(s + nw / 2) / rate for s in starts])
    speeds = np.array([peak_frequency(acc[s:s + nw], rate, band, exclude, refine=refine) for s in starts])
    return centres, speeds


def _median_bias(n: int) -> float:
    """Bias of the median of ``n`` chi-squared (2 dof) periodogram values against their mean.

    ``1 + sum_{i=1}^{(n-1)//2} (1/(2i+1) - 1/(2i))`` (Allen et al., "FINDCHIRP", Phys. Rev. D 85,
    122006, 2012, appendix B; the correction scipy.signal.welch applies for ``average="median"``).
    """
    i = np.arange(1, (n - 1) // 2 + 1, dtype=float)
    return float(1.0 + np.sum(1.0 / (2.0 * i + 1.0) - 1.0 / (2.0 * i)))


#: Segments per FFT batch of :func:`median_psd`: a batch holds 256 x this many floats (4 MB, reused from the
#: heap rather than faulted in again per batch).
_PSD_BATCH = 2048


def median_psd(x, rate, nperseg, bins):
    """Welch's one-sided PSD [unit^2 Hz^-1] at the FFT ``bins`` of ``x``, the median over its segments.

    Segments of ``nperseg`` samples overlapping by ``nperseg // 2``, each detrended by its mean and
    tapered by the periodic Hann window; the density is ``2 |X_k|^2 / (rate sum w^2)``
    (Welch, IEEE Trans. Audio Electroacoust. 15(2), 1967) and the median over the
    segments is divided by :func:`_median_bias`.  The same as ``scipy.signal.welch(x, rate,
    nperseg=nperseg, average="median")[1][bins]`` for bins other than 0 and Nyquist, without
    a Python loop over the segments.

    Parameters
    ----------
    x : ndarray
        Samples, NaN-free, at least ``nperseg`` of them.
    rate : float
        Sample rate [Hz].
    nperseg : int
        Segment length [samples].
    bins : ndarray of int
        FFT bins wanted (``0 < bin < nperseg / 2``).
    """
    x = np.ascontiguousarray(x, dtype=float)
    step = nperseg - nperseg // 2  # an overlap of nperseg // 2 (scipy.signal.welch's default)
    nseg = (len(x) - nperseg) // step + 1
    win = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    scale = 2.0 / (rate * np.sum(win * win))
    frames = np.lib.stride_tricks.as_strided(x, (nseg, nperseg), (step * x.strides[0], x.strides[0]),
                                             writeable=False)
    power = np.empty((nseg, len(bins)))
    for a in range(0, nseg, _PSD_BATCH):
        f = frames[a:a + _PSD_BATCH]
        f = (f - f.mean(axis=1, keepdims=True)) * win
        power[a:a + len(f)] = np.abs(np.fft.rfft(f, axis=1)[:, bins]) ** 2
    return np.median(power, axis=0) * (scale / _median_bias(nseg))


def noise_floor(x, rate, band=(0.6, 0.95)):
    """White-noise standard deviation [unit of x] from the top of the spectrum.

    Parameters
    ----------
    x : ndarray
        Samples; only NaN-free stretches at least one segment long are used
        (a filled gap would put a spike, and so broadband power, into the floor).
    rate : float
        Sample rate [Hz].
    band : (float, float)
        Band as fractions of the Nyquist frequency where only noise is expected.

    Returns
    -------
    float
        ``sqrt(S * rate / 2)`` with ``S`` the mean one-sided PSD in the band
        [unit^2 Hz^-1]: the variance of white noise of that density; NaN when ``x``
        holds no NaN-free stretch of 16 samples (a stretch inside a pause).
    """
    x = np.asarray(x, dtype=float)
    good = np.isfinite(x)
    nper = 256
    # runs of valid samples: starts and ends
    edges = np.flatnonzero(np.diff(np.concatenate([[0], good.astype(np.int8), [0]])))
    runs = [(a, b) for a, b in zip(edges[::2], edges[1::2]) if b - a >= nper]
    if not runs:
        nper = max(16, int(np.max(np.diff(edges)[::2])) if len(edges) else 16)
        runs = [(a, b) for a, b in zip(edges[::2], edges[1::2]) if b - a >= nper]
    nyq = rate / 2
    f = np.fft.rfftfreq(nper, 1.0 / rate)
    bins = np.flatnonzero((f >= band[0] * nyq) & (f <= band[1] * nyq) & (f > 0) & (f < nyq))
    acc, weight = 0.0, 0
    if not runs or not len(bins):
        return float("nan")
    for a, b in runs:
        seg = x[a:b]
        # median over segments (bias-corrected): a transient (the auger starting) does not lift the floor
        acc = acc + median_psd(seg - seg.mean(), rate, nper, bins) * (b - a)
        weight += b - a
    return float(math.sqrt(np.mean(acc / weight) * nyq))
