"""The auger speed track across gaps in the log (feedmix.fusion.speed)."""

import numpy as np

from feedmix.fusion import FusionSettings
from feedmix.fusion.inputs import prepare
from feedmix.fusion.orchestrate import plan_segments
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
