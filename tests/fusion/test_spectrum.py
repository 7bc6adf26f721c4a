"""The noise floor of the acceleration spectrum (feedmix.fusion.spectrum) against scipy's Welch estimate."""

import math

import numpy as np
from scipy.signal import welch

from feedmix.fusion.spectrum import median_psd, noise_floor


def _scipy_floor(x, rate, band=(0.6, 0.95)):
    """The floor as scipy.signal.welch (median average) gives it, over the same valid runs."""
    good = np.isfinite(x)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], good.astype(np.int8), [0]])))
    runs = [(a, b) for a, b in zip(edges[::2], edges[1::2])]
    nper = 256 if any(b - a >= 256 for a, b in runs) else max(16, max(b - a for a, b in runs))
    acc, weight = 0.0, 0
    for a, b in runs:
        if b - a >= nper:
            seg = x[a:b]
            f, pxx = welch(seg - seg.mean(), fs=rate, nperseg=nper, average="median")
            acc, weight = acc + pxx * (b - a), weight + b - a
    nyq = rate / 2
    sel = (f >= band[0] * nyq) & (f <= band[1] * nyq)
    return math.sqrt(np.mean((acc / weight)[sel]) * nyq)


def test_median_psd_is_scipy_welch():
    # Batched frames against scipy's segment loop, even and odd segment lengths, segment counts odd and even (the
    # median's bias correction depends on them); a tolerance of 1e-12 relative is rounding of the FFTs.
    rng = np.random.default_rng(11)
    for n, nper in [(256, 256), (1_000, 256), (1_129, 256), (5_000, 100), (777, 37)]:
        x = rng.normal(size=n)
        f, ref = welch(x, fs=50.0, nperseg=nper, average="median")
        bins = np.arange(1, (nper + 1) // 2)
        got = median_psd(x, 50.0, nper, bins)
        assert np.allclose(got, ref[bins], rtol=1e-12, atol=0)


def test_noise_floor_matches_scipy_with_gaps_and_short_runs():
    # A sinusoid plus white noise (the floor is the noise's std), a log with gaps (runs of valid samples weighted by
    # their length), and one whose runs are all shorter than a segment (the segment shrinks to the longest run).
    rng = np.random.default_rng(12)
    t = np.arange(20_000) / 100.0
    clean = np.sin(2 * np.pi * 3.0 * t) + 0.05 * rng.normal(size=t.size)
    gapped = clean.copy()
    gapped[3_000:3_100] = np.nan
    gapped[10_000:19_000] = np.nan
    short = rng.normal(size=2_000)
    short[::150] = np.nan
    for x in (clean, gapped, short):
        assert abs(noise_floor(x, 100.0) / _scipy_floor(x, 100.0) - 1.0) < 1e-12
    # and it is the noise level: 0.05 within the scatter of a median over 155 segments (a few per cent)
    assert abs(noise_floor(clean, 100.0) / 0.05 - 1.0) < 0.05
