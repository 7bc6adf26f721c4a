"""Shimmer / Consensys: sep= line, units row, trailing delimiter, epoch ms in E12 notation, duplicates."""

import math
import re

import numpy as np
import pandas as pd
import pytest

from feedmix.errors import InputFileError
from feedmix.sensors import ingest_file

from .conftest import DATA, lateral_signal


def test_consensys_export():
    log, rep = ingest_file(DATA / "shimmer_consensys.csv")
    assert rep["format"] == "shimmer" and rep["variant"] == {"delimiter": "semicolon", "accelerometer": "LN"}
    assert rep["clock"] == {"column": "Shimmer_40AC_Timestamp_Unix_CAL", "kind": "epoch", "unit": "ms"}
    assert log["timestamp"].iloc[0] == pd.Timestamp(1_595_933_810_034, unit="ms", tz="UTC")
    assert rep["units"]["acc_y"] == {"column": "Shimmer_40AC_Accel_LN_Y_CAL", "unit": "m/(s^2)",
                                     "factor_to_si": 1.0, "from": "units row"}
    # two repeated timestamps with different values: averaged, one row each
    assert rep["rows_dropped"] == {"conflicting duplicate (averaged)": 2}
    assert rep["conflicting_duplicate_times"] == 2
    # gyro in deg/s -> rad/s
    np.testing.assert_allclose(log["gyro_z"], 2.5 * math.pi / 180, rtol=1e-12)
    # 51.2 Hz written in whole ms gives steps of 19 and 20 ms: the median rate is 50 Hz; the fit of time
    # against sample number (the two merged duplicates leave steps of two periods) finds the 51.2 Hz, to
    # the 1 ms rounding of the clock over its 0.76 s: 1e-3 / 0.76 = 1.3e-3 relative.
    assert rep["rate_hz"]["input_median"] == pytest.approx(50.0, rel=1e-9)
    assert rep["rate_hz"]["input"] == pytest.approx(51.2, rel=1.5e-3)
    assert rep["rate_hz"]["input_mean"] == rep["rate_hz"]["input"]
    assert any("the steps of the clock vary" in n for n in rep["notes"])
    # 20 ms steps of a 1.3 Hz, 0.8 m/s^2 sine: linear interpolation error <= 0.02^2/8 * 53 = 2.7e-3;
    # the two averaged duplicates hold samples 19.5 ms apart, which shifts them by up to 10 ms * 6.5 m/s^3.
    np.testing.assert_allclose(log["acc_lat"], lateral_signal(log["t"]), atol=0.07)


def test_raw_only_columns_are_refused(write):
    text = ('"sep=,"\nS_Timestamp_Unix_RAW,S_Accel_LN_X_RAW,S_Accel_LN_Y_RAW,\n'
            "no_units,no_units,no_units,\n1,2,3,\n2,3,4,\n")
    with pytest.raises(InputFileError, match=r"raw\.csv, line 2: no calibrated accelerometer column: only uncalibrated"):
        ingest_file(write("raw.csv", text))


def test_cal_raw_flag_row_and_elapsed_timestamp(write):
    text = ("sep=\t\nS_Timestamp_CAL\tS_Accel_WR_X_CAL\tS_Accel_WR_Y_CAL\t\nCAL\tCAL\tCAL\t\nmSecs\tm/(sec^2)\tm/(sec^2)\t\n"
            + "".join(f"{k * 10.0}\t0.1\t{k}\t\n" for k in range(5)))
    log, rep = ingest_file(write("wr.csv", text))
    assert rep["variant"]["accelerometer"] == "WR" and rep["clock"]["kind"] == "elapsed"
    np.testing.assert_allclose(log["acc_lat"], np.arange(5.0))


def test_four_row_header_device_names_flags_units():
    log, rep = ingest_file(DATA / "shimmer_four_row_header.csv")
    assert rep["format"] == "shimmer" and rep["variant"]["accelerometer"] == "LN"
    assert rep["clock"] == {"column": "Shimmer_9A4E_Timestamp_Unix_CAL", "kind": "epoch", "unit": "ms"}
    assert rep["units"]["acc_y"]["unit"] == "m/(s^2)"
    # 20 ms steps, 5 decimals: linear interpolation on the samples themselves, 1e-5 rounding
    np.testing.assert_allclose(log["acc_lat"], lateral_signal(log["t"]), atol=1e-5)
    np.testing.assert_allclose(log["gyro_z"], 2.5 * math.pi / 180, rtol=1e-12)


def test_cal_columns_with_an_unknown_unit_are_told_so_not_export_cal(write):
    text = ("sep=,\nS_Timestamp_Unix_CAL,S_Accel_LN_X_CAL,S_Accel_LN_Y_CAL\nms,furlong/fortnight,furlong/fortnight\n"
            "1.5E12,1,2\n1.50000001E12,1,2\n")
    with pytest.raises(InputFileError, match=r"accelerometer unit 'furlong/fortnight' in the units row is not known"):
        ingest_file(write("odd.csv", text))


@pytest.mark.parametrize("unit", ["fortnights", "min", "m/(s^2)"])
def test_timestamp_unit_that_is_not_s_ms_us_ns_is_one_line_with_its_place(write, unit):
    text = (f'"sep=;"\nS_Timestamp_Unix_CAL;S_Accel_LN_X_CAL;S_Accel_LN_Y_CAL;\n{unit};m/(s^2);m/(s^2);\n'
            "1;0.1;0.2;\n2;0.1;0.2;\n3;0.1;0.2;\n")
    with pytest.raises(InputFileError, match=rf"line 3, column 'S_Timestamp_Unix_CAL': time unit '{re.escape(unit)}' "
                                             r"in the units row is not one of s, ms, us, ns"):
        ingest_file(write("t.csv", text))
