"""The auger speed track across gaps in the log (feedmix.fusion.speed)."""

import numpy as np
import pytest

from feedmix.fusion import FusionSettings, fuse
from feedmix.fusion.inputs import prepare
from feedmix.fusion.orchestrate import plan_segments
from feedmix.fusion.speed import convolve_same
from feedmix.fusion.synthetic import AccelNoise, synthetic_log
from feedmix.params import MixerParams

from .conftest import H


def test_gaps_neither_move_the_speed_track_nor_cut_load_segments():
    # Gaps of 1 s and 3 s (half and one and a half revolutions) in a stationary log: before, the line drawn across
    # them swung the envelope's phase (speed +-14 % around a 1 s gap) and dipped its magnitude (two load-change
    # segments per gap), so every gap also cost a bank of speed models and extra linearisations.
    p = MixerParams()
    log, _ = synthetic_log(p, "baseline", 600.0, sensor_height=H, seed=3, noise=AccelNoise(dropout=0.0))
    gapped = log.copy()
    z = gapped["acc_lat"].to_numpy().copy()
    z[20_000:20_100] = np.nan
    z[40_000:40_300] = np.nan
    gapped["acc_lat"] = z
    settings = FusionSettings(sensor_height=H)
    ref, gap = (prepare(x, p, "baseline", settings) for x in (log, gapped))
    # the speed within the filter's speed bin (5e-4) of the complete log's, everywhere
    assert np.max(np.abs(gap.omega_t / ref.omega_t - 1.0)) < settings.speed_bin
    assert np.all(gap.track.on)
    segs, _, changing = plan_segments(gap, settings)
    segs_ref, _, changing_ref = plan_segments(ref, settings)
    assert np.array_equal(changing[19_000:41_300], changing_ref[19_000:41_300])
    assert [(s.start, s.end, s.kind) for s in segs] == [(s.start, s.end, s.kind) for s in segs_ref]
    assert [s.kind for s in segs] == ["steady_load"]
    # the envelope's magnitude (the load) across the gaps: within 1 % of the complete log's
    env = gap.track.envelope / ref.track.envelope
    assert np.max(np.abs(env[19_000:41_300] - 1.0)) < 0.01


@pytest.mark.slow
def test_unbalance_does_not_ring_at_the_log_ends():
    # Within half an envelope window (4 s) of the log's ends the window runs off the log and the envelope fell
    # towards half its value; read as a load change it raised the unbalance random walk, and the fused amplitude
    # rang by +-0.8 % with a 20 times wider interval over the first and last 8 s.
    p = MixerParams()
    log, truth = synthetic_log(p, "baseline", 120.0, sensor_height=H, seed=1)
    res = fuse(log, p, "baseline", FusionSettings(sensor_height=H))
    A, sd, t = res.unbalance_force, res.unbalance_force_std, res.t
    ends = (t < 8.0) | (t > t[-1] - 8.0)
    middle = (t > 20.0) & (t < t[-1] - 20.0)
    # the ends as steady as the middle: within 0.1 % of the truth (the middle's error is 0.02 %), intervals
    # within 1.5x of the middle's (a smoother's interval widens somewhat at the ends: less data on one side)
    assert np.max(np.abs(A[ends] / truth["unbalance_force"] - 1.0)) < 1e-3
    assert np.max(sd[ends]) < 1.5 * np.median(sd[middle])
    assert np.all(np.abs(A - truth["unbalance_force"]) < 3.0 * sd)


def test_convolve_same_is_the_direct_convolution():
    # The envelope's low-pass by overlap-add against numpy's direct sum, for logs shorter than one block, a few
    # blocks, and a kernel as long as the log; complex input as the demodulated acceleration is.  Tolerance
    # 1e-12 of the largest output: FFT rounding is about n_fft * 1e-16.
    rng = np.random.default_rng(7)
    for n, L in [(5, 3), (700, 801), (9_000, 801), (20_001, 33), (801, 801)]:
        x = rng.normal(size=n) + 1j * rng.normal(size=n)
        w = np.hanning(L)
        got = convolve_same(x, w)
        ref = np.convolve(x, w, mode="full")[(L - 1) // 2:(L - 1) // 2 + n]
        assert got.shape == (n,)
        assert np.max(np.abs(got - ref)) < 1e-12 * np.max(np.abs(ref))
