"""Paused-and-resumed recordings (issue 26): a pause of 30-60 s ended in a ZeroDivisionError (noise floor of an
all-NaN stretch), one of >= 120 s in 'array of sample points is empty' (a speed window inside the pause).
Attack, then promise: the log fuses to a finite, positive slip energy per wheel."""

import numpy as np
import pytest

from feedmix.fusion import spectrum
from feedmix.fusion.orchestrate import fuse
from feedmix.fusion.settings import FusionSettings
from feedmix.fusion.synthetic import AccelNoise, synthetic_log

from .conftest import H


def test_noise_floor_of_a_stretch_without_valid_samples_is_nan():
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 0.1, 4000)
    assert spectrum.noise_floor(x, 100.0) == pytest.approx(0.1, rel=0.15)  # white noise: its own sigma (15 %:
    # the median over 30 segments of a 4000-sample draw scatters by a few per cent)
    for hole in (np.full(3000, np.nan), np.r_[np.full(2990, np.nan), x[:10]]):
        assert np.isnan(spectrum.noise_floor(hole, 100.0))


def test_peak_of_a_window_without_valid_samples_is_nan():
    t = np.arange(6000) / 100.0
    x = np.sin(4.0 * t)
    assert spectrum.peak_frequency(x, 100.0, (2.0, 8.0)) == pytest.approx(4.0, rel=1e-3)
    assert np.isnan(spectrum.peak_frequency(np.full(6000, np.nan), 100.0, (2.0, 8.0)))
    centres, speeds = spectrum.track_auger_speed(np.r_[x, np.full(12000, np.nan), x], 100.0, (2.0, 8.0))
    assert np.isnan(speeds).any() and np.nanmedian(speeds) == pytest.approx(4.0, rel=1e-2)


def paused(log, start_s: float, pause_s: float, rate: float = 100.0):
    """``log`` with ``pause_s`` of no samples inserted at ``start_s`` (as ingest leaves a paused recording: NaN)."""
    out = log.copy()
    i = int(start_s * rate)
    gap = int(pause_s * rate)
    head, tail = out.iloc[:i], out.iloc[i:].copy()
    filler = tail.iloc[:gap].copy()
    for c in filler.columns:
        if c.startswith("acc_"):
            filler[c] = np.nan
    if "valid" in filler.columns:
        filler["valid"] = False
    import pandas as pd

    joined = pd.concat([head, filler, tail], ignore_index=True)
    joined["t"] = np.arange(len(joined)) / rate
    return joined


@pytest.mark.slow
@pytest.mark.parametrize("pause_s", [45.0, 130.0])
def test_a_paused_recording_fuses(params, pause_s):
    log, _ = synthetic_log(params, "baseline", 180.0, rate=100.0, sensor_height=H, noise=AccelNoise(), seed=5)
    res = fuse(paused(log, 90.0, pause_s), params, "baseline", FusionSettings(sensor_height=H,
                                                                                model_uncertainty=False))
    assert all(np.isfinite(v) and v > 0 for v in res.summary["slip_energy_J"].values()), res.summary["slip_energy_J"]
