"""Time bases: epoch units, ISO, counters; sorting, duplicates, resets; gaps and resampling."""

import numpy as np
import pandas as pd
import pytest

from feedmix.errors import InputFileError
from feedmix.sensors.rawlog import Clock
from feedmix.sensors import ingest_file
from feedmix.sensors.timebase import clean, clock_seconds, find_gaps, resample

LINES = np.arange(2, 7)


@pytest.mark.parametrize("unit, scale", [("s", 1), ("ms", 1e3), ("us", 1e6), ("ns", 1e9)])
def test_epoch_unit_is_recognised_by_size(unit, scale):
    v = (1_714_566_000 + np.arange(5) * 0.01) * scale
    t, t0, desc = clock_seconds("f.csv", Clock("numeric", "time", v, unit=None), LINES)
    assert desc == {"column": "time", "kind": "epoch", "unit": unit}
    # float64 epoch values carry ~1e-16 relative error: 1.7e9 s * 2.2e-16 = 4e-7 s
    np.testing.assert_allclose(t, np.arange(5) * 0.01, atol=1e-6)
    assert abs((t0 - pd.Timestamp(1_714_566_000, unit="s", tz="UTC")).total_seconds()) < 1e-6


def test_elapsed_time_without_unit_is_refused():
    with pytest.raises(InputFileError, match=r"f\.csv, line 2, column 'time': time has no unit .*12\.5"):
        clock_seconds("f.csv", Clock("numeric", "time", np.array([12.5, 12.6]), unit=None), LINES)


def test_known_unit_elapsed_and_epoch():
    t, t0, desc = clock_seconds("f", Clock("numeric", "t", np.array([100.0, 110.0]), unit="ms"), LINES)
    assert desc["kind"] == "elapsed" and t0 is None and t.tolist() == [0.0, 0.01]
    ns = np.array([1_714_566_000_000_000_001, 1_714_566_000_010_000_001], dtype=np.int64)
    t, t0, _ = clock_seconds("f", Clock("numeric", "t", ns, unit="ns", origin="epoch"), LINES)
    assert t0.value == 1_714_566_000_000_000_001  # int64 ns stays exact


def test_iso_strings_and_zone_note():
    t, t0, desc = clock_seconds("f", Clock("iso", "ts", np.array(["2024-05-01T10:00:00Z", "2024-05-01T10:00:00.5Z"])),
                                LINES)
    assert t.tolist() == [0.0, 0.5] and "zone" not in desc
    _, _, desc = clock_seconds("f", Clock("iso", "ts", np.array(["2024-05-01 10:00:00", "2024-05-01 10:00:01"])), LINES)
    assert desc["zone"] == "none given; taken as UTC"


def test_counter_unwraps_rollover():
    t, _, desc = clock_seconds("f", Clock("counter", "n", np.array([65534, 65535, 0, 1.0]), tick=0.01, modulus=65536),
                               LINES)
    np.testing.assert_allclose(t, [0, 0.01, 0.02, 0.03], atol=1e-12)
    assert desc["rollovers"] == 1


def _clean(t, a):
    return clean("f.csv", np.asarray(t, float), {"acc_lat": np.asarray(a, float)}, np.arange(2, 2 + len(t)))


def test_out_of_order_rows_are_sorted_and_counted():
    t, ch, lines, shift, info = _clean([0.0, 0.02, 0.01, 0.03], [0, 2, 1, 3])
    assert t.tolist() == [0, 0.01, 0.02, 0.03] and ch["acc_lat"].tolist() == [0, 1, 2, 3]
    assert info["out_of_order"] == 1 and lines.tolist() == [2, 4, 3, 5]


def test_exact_and_conflicting_duplicates():
    t, ch, _, _, info = _clean([0.0, 0.01, 0.01, 0.02, 0.02, 0.03], [0, 1, 1, 2, 4, 5])
    assert t.tolist() == [0, 0.01, 0.02, 0.03]
    assert ch["acc_lat"].tolist() == [0, 1, 3, 5]  # conflicting pair 2, 4 -> mean 3
    assert info["dropped"] == {"exact duplicate": 1, "conflicting duplicate (averaged)": 1}


def test_clock_reset_is_refused_with_line():
    t = np.r_[np.arange(50) * 0.01, np.arange(20) * 0.01]
    with pytest.raises(InputFileError, match=r"f\.csv, line 52: clock jumps back by 0\.49 s .*split the file there"):
        _clean(t, np.zeros(70))


def test_mostly_decreasing_clock_is_refused():
    with pytest.raises(InputFileError, match=r"f\.csv, line 3: time runs backwards: 9 of 9 steps decrease"):
        _clean(np.arange(10)[::-1] * 0.01, np.zeros(10))


def test_untimed_rows_dropped_and_shift_returned():
    t, _, _, shift, info = _clean([np.nan, 5.0, 5.01, 5.02], [9, 0, 1, 2])
    assert shift == 5.0 and t[0] == 0.0 and info["dropped"] == {"no time": 1}


def test_gaps_and_no_interpolation_across_them():
    t = np.r_[np.arange(10) * 0.01, 0.5 + np.arange(10) * 0.01]
    step, gaps = find_gaps(t)
    assert step == pytest.approx(0.01) and gaps.tolist() == [9]
    a = np.ones_like(t)
    grid, values, in_gap = resample(t, {"a": a}, 100.0, gaps)
    inside = (grid > 0.09 + 1e-9) & (grid < 0.5 - 1e-9)
    assert in_gap.tolist() == inside.tolist() and in_gap.sum() == 40
    assert np.isnan(values["a"][inside]).all() and (values["a"][~inside] == 1).all()


def test_three_median_steps_is_not_yet_a_gap():
    t = np.array([0, 0.01, 0.02, 0.05, 0.06, 0.07])  # a step of exactly 3 median steps
    assert find_gaps(t)[1].size == 0


def test_resampling_to_another_rate_interpolates_linearly():
    t = np.arange(11) * 0.1
    grid, values, in_gap = resample(t, {"a": 2 * t}, 20.0, np.array([], int))
    np.testing.assert_allclose(values["a"], 2 * grid, atol=1e-12)  # linear data: exact
    assert len(grid) == 21 and not in_gap.any()


# ---- issue 15: jittery clocks, float noise at the gap limit, low-pass before downsampling ---------------------

def test_missing_samples_do_not_lengthen_the_period():
    t = np.delete(np.arange(1000) * 0.01, np.arange(5, 1000, 10))  # every tenth sample lost: steps of 2 periods
    step, gaps = find_gaps(t)
    assert gaps.size == 0 and step == pytest.approx(0.01, rel=1e-12)  # the plain mean step would be 0.0111


def test_jittery_clock_rate_is_the_mean_step_not_the_median():
    """Steps alternating 49 and 59 ms: the median says 49 or 59 ms (20.4 or 16.9 Hz), the truth is 54 ms."""
    steps = np.tile([0.049, 0.059], 3915)
    t = np.r_[0.0, np.cumsum(steps)]
    step, gaps = find_gaps(t)
    assert gaps.size == 0
    assert 1 / step == pytest.approx(1 / 0.054, rel=1e-9)


def test_jittery_clock_keeps_its_samples_through_ingest(write):
    steps = np.tile([0.049, 0.059], 3915)[:7829]  # 7830 samples, one more 49 ms step: the median says 49 ms
    t = np.r_[0.0, np.cumsum(steps)]
    text = '"Time (s)","Acceleration x (m/s^2)","Acceleration y (m/s^2)"\n' + "".join(
        f"{v:.6f},{np.sin(2 * np.pi * 0.5 * v):.6f},0.5\n" for v in t)
    log, rep = ingest_file(write("jitter.csv", text))
    assert rep["rate_hz"]["input"] == pytest.approx(7829 / t[-1], rel=1e-6)  # 6 decimals of the written times
    assert rep["rate_hz"]["input_median"] == pytest.approx(1 / 0.049, rel=1e-6)
    assert rep["resampling"]["low_pass"] is None
    # 7830 samples in, as many out within the 0.2 % by which the output rate is rounded (to 18.5 Hz)
    assert abs(len(log) - len(t)) <= 0.002 * len(t)
    assert any("the steps of the clock vary" in n for n in rep["notes"])


def test_float_noise_at_exactly_three_steps_is_no_gap():
    # an epoch clock in float64 seconds: 1.7e9 s resolves 2.4e-7 s, so "exactly 3 steps" comes out a little longer
    t = 1_714_566_000.0 + np.array([0, 1, 2, 5, 6, 7, 8]) * 1e-3
    t = t - t[0]
    assert np.diff(t)[2] > 3 * np.median(np.diff(t))  # the noise is there
    assert find_gaps(t)[1].size == 0
    assert find_gaps(np.r_[t[:4], t[3] + 0.0031, t[3] + 0.0041])[1].tolist() == [3]  # 3.1 steps is a gap


def test_downsampling_low_passes_first():
    """A 40 Hz tone sampled at 200 Hz, resampled to 50 Hz: without a filter it folds onto 10 Hz at full size."""
    t = np.arange(4000) / 200.0
    slow = np.sin(2 * np.pi * 1.0 * t)
    fast = 0.5 * np.sin(2 * np.pi * 40.0 * t)
    grid, values, _ = resample(t, {"a": slow + fast}, 50.0, np.array([], int), rate_in=200.0)
    core = slice(50, -50)  # away from the ends, where the forward-backward filter's padding acts
    resid = values["a"][core] - np.sin(2 * np.pi * grid[core])
    # the 40 Hz tone is 2x the cut-off (20 Hz): an order-16 (forward-backward order-8) Butterworth
    # attenuates it by > 90 dB; what is left is the 1 Hz tone's own filter error (< 1e-3)
    assert np.max(np.abs(resid)) < 1e-3
    _, plain, _ = resample(t, {"a": slow + fast}, 50.0, np.array([], int))
    assert np.max(np.abs(plain["a"][core] - np.sin(2 * np.pi * grid[core]))) > 0.4  # the aliasing it prevents


def test_points_interpolated_across_a_dropped_sample_are_not_valid():
    """A dropped sample is bridged by interpolation: the grid point is kept but not valid (not measured)."""
    from feedmix.sensors.timebase import bridged
    t = np.array([0.00, 0.02, 0.04, 0.08, 0.10, 0.12])       # the sample at 0.06 s is missing
    grid = np.arange(7) * 0.02
    out = bridged(t, grid, 0.02, np.zeros(7, dtype=bool))
    assert out.tolist() == [False, False, False, True, False, False, False]
    # a jittery clock (steps 0.9-1.1 periods) bridges nothing
    tj = np.cumsum(np.r_[0.0, np.tile([0.018, 0.022], 10)])
    assert not bridged(tj, np.arange(int(tj[-1] / 0.02)) * 0.02, 0.02, np.zeros(int(tj[-1] / 0.02), bool)).any()
