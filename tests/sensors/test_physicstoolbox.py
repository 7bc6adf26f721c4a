"""Physics Toolbox Sensor Suite: g-force meter in g, linear accelerometer, multi record, the app's clock."""

import numpy as np
import pytest

from feedmix.errors import InputFileError
from feedmix.sensors import ingest_file
from feedmix.sensors.detect import scores
from feedmix.sensors.rawlog import Head

from .conftest import DATA, G, lateral_signal


def test_gforce_meter_in_g_on_phone_axes():
    log, rep = ingest_file(DATA / "physicstoolbox_gforce.csv")
    assert rep["format"] == "physicstoolbox" and rep["variant"]["accelerometer"] == "g-force meter (with gravity)"
    assert rep["units"]["acc_x"] == {"column": "gFx", "unit": "g", "factor_to_si": G,
                                     "from": "format (Physics Toolbox documentation)"}
    assert rep["axes"]["used"]["lateral"] == "-x"
    # written with 5 decimals in g (5e-6 g = 4.9e-5 m/s^2) and 1 ms rounding of the clock (at most
    # 2 pi 1.3 x 0.8 x 5e-4 s = 3.3e-3 m/s^2 of interpolation)
    np.testing.assert_allclose(log["acc_lat"], lateral_signal(log["t"] + 0.003), atol=4e-3)
    assert log["acc_vert"].mean() == pytest.approx(G, abs=1e-3)  # 1 g with 1e-4 g noise


def test_multi_record_clock_past_midnight_keeps_the_accelerometer_rows():
    log, rep = ingest_file(DATA / "physicstoolbox_multi_record.csv")
    assert rep["clock"]["kind"] != "epoch" and rep["rows_dropped"] == {"no lateral acceleration": 40}
    assert len(log) == 40 and rep["duration_s"] == pytest.approx(0.39, abs=1e-9)
    assert "gyro_x" not in log.columns
    assert any("read on rows of their own (multi record)" in n for n in rep["notes"])
    assert any("linear accelerometer (gravity removed) is in the file too and is not used" in n for n in rep["notes"])
    np.testing.assert_allclose(log["acc_lat"], lateral_signal(log["t"]), atol=1e-4)  # 5 decimals in g


def test_linear_accelerometer_semicolon_decimal_comma_and_header_units(write):
    rows = "".join(f"{k / 50:.3f};{-0.5 * k:.2f};0,3;0,0;1\n".replace(".", ",") for k in range(5))
    log, rep = ingest_file(write("lin.csv", "time;ax;ay;az;aT\n" + rows))
    assert rep["format"] == "physicstoolbox" and rep["units"]["acc_x"]["unit"] == "m/s^2"
    np.testing.assert_allclose(log["acc_lat"], 0.5 * np.arange(5))
    log, rep = ingest_file(write("u.csv", "# sensor: linear accelerometer\n# Requested Sample Rate: 50 Hz\n"
                                          "time,ax (g),ay (g),az (g),aT (g)\n0,0.1,0,0,0.1\n0.02,0.2,0,0,0.2\n"))
    assert rep["units"]["acc_x"]["from"] == "header" and rep["rate_hz"]["file_nominal"] == 50.0
    np.testing.assert_allclose(log["acc_lat"], [-0.1 * G, -0.2 * G])


def test_gyroscope_only_export_is_refused(write):
    with pytest.raises(InputFileError, match=r"g\.csv, line 1: no accelerometer columns"):
        ingest_file(write("g.csv", "time,wx,wy,wz,wT\n0,0.1,0,0,0.1\n0.01,0.1,0,0,0.1\n"))


@pytest.mark.parametrize("header, best", [
    ("time,gFx,gFy,gFz,TgF", "physicstoolbox"),
    ("time,ax,ay,az,aT", "physicstoolbox"),
    ("time,seconds_elapsed,z,y,x", "sensorlogger"),
    ("Timestamp,X,Y,Z", "matlab"),
    ("millis,ax (g),ay (g),az (g)", "arduino"),
])
def test_detection_between_look_alike_headers(write, header, best):
    path = write("log.csv", header + "\n" + ",".join(["0.5"] * len(header.split(","))) + "\n")
    s = scores(Head(path, path.read_text().splitlines()))
    assert max(s, key=lambda k: (s[k], -list(s).index(k))) == best, s


def test_bare_time_xyz_is_no_apps_format(write):
    # an edited export: no app writes lower-case time,x,y,z without more; refused with the way out, not misread
    path = write("walk.csv", "time,x,y,z\n0,-0.035,-0.167,-0.863\n0.01,-0.025,-0.173,-0.854\n")
    with pytest.raises(InputFileError, match=r"walk\.csv, line 1: not a known logger format .* --map"):
        ingest_file(path)
