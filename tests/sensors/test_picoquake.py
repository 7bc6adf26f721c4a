"""PLab PicoQuake acquisitions: # metadata, sample counter at data_rate, a_* in g, g_* in deg/s, clipping."""

import numpy as np
import pytest

from feedmix.errors import InputFileError
from feedmix.sensors import ingest_file

from .conftest import DATA, G, lateral_signal

HEAD = ("# PLab PicoQuake Data\n# Time: 2024-05-01 09:30:00.125000, Device: 7F3A (E6614103E7654321)\n"
        "# Num. samples: {n}, Duration: 0.05 s\n# Config: {config}\n# Integrity: True, Skipped samples: 0\n"
        "count,a_x,a_y,a_z,g_x,g_y,g_z\n")


def _rows(n, first=0):
    return "".join(f"{first + k},0.0,{0.1 * k},1.0,0,0,0\n" for k in range(n))


def test_acquisition_counter_units_and_notes():
    log, rep = ingest_file(DATA / "picoquake_acquisition.csv")
    assert rep["format"] == "picoquake"
    assert rep["clock"] == {"column": "count", "kind": "sample counter", "unit": "0.01 s per count"}
    assert rep["rate_hz"]["file_nominal"] == 100.0 and rep["rate_hz"]["output"] == 100.0
    assert rep["units"]["acc_y"] == {"column": "a_y", "unit": "g", "factor_to_si": G,
                                     "from": "format (PicoQuake documentation)"}
    assert rep["variant"]["acc_range_g"] == 4.0 and "no time zone" in rep["variant"]["start_local"]
    # count 20 is missing: the grid keeps 40 points over 0.39 s and the interpolated one is not valid
    assert len(log) == 40 and rep["samples_bridged"] == 1 and not log["valid"].iloc[20]
    assert "count skips 1 sample(s): dropped by the sensor" in rep["notes"]
    assert "samples at the sensor's +-250 deg/s range (clipped): gyro_x 3, gyro_y 3, gyro_z 3" in rep["notes"]
    ok = log["valid"].to_numpy()
    # written in g with 17 digits: the only error is the float round trip
    np.testing.assert_allclose(log["acc_lat"][ok], lateral_signal(log["t"][ok]), atol=1e-12)
    # 0.3 m/s^2 and 1 g with 1e-4 g noise (1e-3 m/s^2): the mean of 39 samples within 4 sigma is 7e-4
    assert log["acc_long"].mean() == pytest.approx(0.3, abs=7e-4)
    assert log["acc_vert"].mean() == pytest.approx(G, abs=7e-4)


def test_config_without_units_as_later_versions_write_it(write):
    text = HEAD.format(n=5, config="data_rate = 200.0, filter = 42, acc_range = 2, gyro_range = 250.0") + _rows(5)
    log, rep = ingest_file(write("pq.csv", text))
    assert rep["rate_hz"]["file_nominal"] == 200.0 and rep["variant"]["acc_range_g"] == 2.0
    np.testing.assert_allclose(log["t"], np.arange(5) / 200.0, atol=1e-12)
    np.testing.assert_allclose(log["acc_lat"], 0.1 * np.arange(5) * G)


def test_clipped_acceleration_and_cut_off_file_are_told(write):
    text = HEAD.format(n=10, config="data_rate = 100.0 Hz, acc_range = 2 g") + _rows(3) + "3,0.0,2.0,1.0,0,0,0\n"
    _, rep = ingest_file(write("pq.csv", text))
    assert "samples at the sensor's +-2 g range (clipped): acc_y 1" in rep["notes"]
    assert "the file says 10 samples, 4 rows were read (the file was cut off)" in rep["notes"]


def test_no_rate_is_refused_with_its_place_unless_given(write):
    path = write("pq.csv", HEAD.format(n=4, config="filter = 42 Hz") + _rows(4, first=-2))
    with pytest.raises(InputFileError, match=r"pq\.csv, line 6, column 'count': no 'data_rate = \.\.\.' in the "
                                             r"Config line: give the sample rate with --rate HZ"):
        ingest_file(path)
    log, _ = ingest_file(path, rate=50.0)  # a counter that starts below zero (re-centred) counts from its first
    np.testing.assert_allclose(log["t"], np.arange(4) / 50.0, atol=1e-12)


def test_absurd_rate_is_refused(write):
    with pytest.raises(InputFileError, match=r"data_rate = 0 Hz in the Config line is not a sample rate"):
        ingest_file(write("pq.csv", HEAD.format(n=4, config="data_rate = 0 Hz") + _rows(4)))


def test_signature_wins_over_the_generic_logger(write):
    from feedmix.sensors.detect import scores
    from feedmix.sensors.rawlog import Head

    path = write("pq.csv", HEAD.format(n=4, config="data_rate = 100.0 Hz") + _rows(4))
    s = scores(Head(path, path.read_text().splitlines()))
    assert s["picoquake"] == 3 and max(v for k, v in s.items() if k != "picoquake") < 3


def test_without_count_column_rows_are_consecutive_samples(write):
    text = HEAD.format(n=3, config="data_rate = 100.0 Hz").replace("count,", "") + "0.0,0.1,1.0,0,0,0\n" * 3
    log, rep = ingest_file(write("pq.csv", text))
    assert rep["clock"]["column"] == "(row number)" and "no count column: rows taken as consecutive samples" \
        in rep["notes"]
    np.testing.assert_allclose(log["t"], [0.0, 0.01, 0.02], atol=1e-12)


def test_metadata_counts_beyond_float_range_are_ignored_not_a_crash(write):
    text = HEAD.format(n="1e400", config="data_rate = 100.0 Hz").replace("Skipped samples: 0", "Skipped samples: 1e999")
    log, rep = ingest_file(write("pq.csv", text + _rows(4)))
    assert len(log) == 4 and not any("the file says" in n for n in rep["notes"])
