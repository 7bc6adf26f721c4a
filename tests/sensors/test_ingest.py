"""The ingest stage and `feedmix ingest`: outputs, reports, gaps, and every kind of bad input."""

import json
import math
import re

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.datasets import read_metadata
from feedmix.sensors import FORMATS, ingest_file

from .conftest import DATA

PHYPHOX = '"Time (s)","Acceleration x (m/s^2)","Acceleration y (m/s^2)"\n'


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def phyphox_rows(t, x=None):
    x = np.zeros_like(t) if x is None else x
    return "".join(f"{ti:.6f},{xi:.6f},0.5\n" for ti, xi in zip(t, x))


def test_cli_writes_parquet_and_report_with_units(tmp_path):
    out = tmp_path / "out"
    res = run("ingest", DATA / "phyphox_tab_comma.csv", DATA / "sensorlogger_Accelerometer.csv", "--out", out)
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    # one line per file; the sample's mean step is 10 ms + 20 us jitter / 39 steps: 99.99 Hz in, 100 Hz out
    assert len(lines) == 2 and "phyphox, 40 rows (0 dropped), 99.99 Hz -> 100 Hz" in lines[0]
    assert "note: ignored columns: Absolute acceleration (m/s^2)" in lines[0]  # the report's remarks are on the line
    assert lines[1].endswith("sensorlogger_Accelerometer.parquet")
    table = pq.read_table(out / "sensorlogger_Accelerometer.parquet")
    assert table.column_names == ["t", "timestamp", "acc_lat", "acc_long", "acc_vert", "valid"]
    assert table.schema.field("acc_lat").metadata[b"unit"] == b"m s^-2"
    assert table.schema.field("t").metadata[b"unit"] == b"s"
    md = read_metadata(out / "sensorlogger_Accelerometer.parquet")
    assert md["stage"] == "ingest" and md["units"]["acc_lat"] == "m s^-2"
    assert md["ingest"]["format"] == "sensorlogger"
    report = json.loads((out / "sensorlogger_Accelerometer.ingest.json").read_text())
    assert report["format"] == "sensorlogger" and report["rows_read"] == 40
    assert report["axes"]["used"]["lateral"] == "-x" and report["units"]["acc_x"]["unit"] == "m/s^2"
    df = table.to_pandas()
    assert df["valid"].all() and str(df["timestamp"].dt.tz) == "UTC"


def test_axis_option_and_rate_option(tmp_path):
    out = tmp_path / "out"
    res = run("ingest", DATA / "phyphox_comma_point.csv", "--out", out, "--axis", "lateral=y,vertical=z",
              "--rate", "50")
    assert res.exit_code == 0, res.output
    report = json.loads((out / "phyphox_comma_point.ingest.json").read_text())
    assert report["axes"]["used"] == {"lateral": "y", "vertical": "z"}  # default longitudinal=y clashed
    assert report["rate_hz"]["output"] == 50.0
    df = pq.read_table(out / "phyphox_comma_point.parquet").to_pandas()
    assert df["acc_lat"].mean() == pytest.approx(0.3, abs=0.01) and len(df) == 20


def test_format_option_and_map_option(tmp_path):
    res = run("ingest", DATA / "mapped_mixer_logger.csv", "--map", DATA / "mapped_mixer_logger.toml",
              "--out", tmp_path)
    assert res.exit_code == 0, res.output
    assert "mapping, 40 rows" in res.output
    res = run("ingest", DATA / "xsens_mti_utc.txt", "--format", "xsens", "--out", tmp_path)
    assert res.exit_code == 0 and "xsens" in res.output
    res = run("ingest", DATA / "xsens_mti_utc.txt", "--format", "excel", "--out", tmp_path / "x")
    assert res.exit_code == 2 and "'excel' is not one of 'auto', 'phyphox'" in res.stderr
    assert not (tmp_path / "x").exists()
    assert FORMATS[0] == "auto"


def test_gap_is_nan_and_invalid_not_interpolated(write, tmp_path):
    t = np.r_[np.arange(20) * 0.01, 1.0 + np.arange(20) * 0.01]
    path = write("gappy.csv", PHYPHOX + phyphox_rows(t, -np.ones_like(t)))
    log, rep = ingest_file(path)
    assert rep["gaps"]["count"] == 1
    gap = rep["gaps"]["listed"][0]
    assert gap["after_s"] == pytest.approx(0.19) and gap["before_s"] == pytest.approx(1.0) and gap["line"] == 22
    inside = (log["t"] > 0.19 + 1e-9) & (log["t"] < 1.0 - 1e-9)
    assert inside.sum() == 80 and rep["samples_invalid"] == 80
    assert log.loc[inside, "acc_lat"].isna().all() and not log.loc[inside, "valid"].any()
    assert (log.loc[~inside, "acc_lat"] == 1.0).all() and log.loc[~inside, "valid"].all()


def test_missing_lateral_values_are_dropped_and_counted(write):
    path = write("holes.csv", PHYPHOX + "0,1,0.5\n0.01,,0.5\n0.02,NaN,0.5\n0.03,1,0.5\n0.04,1,0.5\n")
    log, rep = ingest_file(path)
    assert rep["rows_dropped"] == {"no lateral acceleration": 2}
    assert rep["gaps"]["count"] == 0  # 30 ms against a 10 ms median: not more than 3 steps


# ---- bad input: one line naming the file (and line, column), exit 2, nothing written ----------------------

BAD = {
    "empty": ("empty.csv", "", r"empty\.csv: file is empty$"),
    "blank": ("blank.csv", "\n\n  \n", r"blank\.csv: file is empty \(blank lines only\)$"),
    "header_only": ("header.csv", PHYPHOX, r"header\.csv, line 1: header but no data rows$"),
    "binary": ("garbage.csv", bytes(np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8)),
               r"garbage\.csv: binary data, not a text export \(byte 0x.. at offset \d+\)$"),
    "wrong_delimiter": ("semi.csv", PHYPHOX + "0;1;2\n0.01;1;2\n",
                        r"semi\.csv, line 2: 1 cell\(s\) where the header has 3 \(comma-delimited\): wrong delimiter"),
    "too_many_cells": ("wide.csv", PHYPHOX + "0,1,2\n0.01,1,2,3\n0.02,1,2\n",
                       r"wide\.csv, line 3: 4 cells where the header has 3"),
    "non_numeric": ("text.csv", PHYPHOX + "0,1,2\n0.01,1,2\n0.02,abc,2\n",
                    r"text\.csv, line 4, column 'Acceleration x \(m/s\^2\)': not a number: 'abc'$"),
    "all_nan": ("nan.csv", PHYPHOX + "0,NaN,1\n0.01,NaN,2\n0.02,,3\n",
                r"nan\.csv, line 1, column 'Acceleration x \(m/s\^2\)': column has no numeric value"),
    "clock_reset": ("reset.csv", PHYPHOX + phyphox_rows(np.r_[np.arange(30) * 0.01, np.arange(30) * 0.01]),
                    r"reset\.csv, line 32: clock jumps back by 0\.29 s .*two recordings in one file"),
    "backwards": ("reverse.csv", PHYPHOX + phyphox_rows(np.arange(30)[::-1] * 0.01),
                  r"reverse\.csv, line 3: time runs backwards: 29 of 29 steps decrease"),
    "unknown_format": ("mystery.csv", "foo,bar\n1,2\n", r"mystery\.csv, line 1: not a known logger format"),
    "one_row": ("single.csv", PHYPHOX + "0,1,2\n", r"single\.csv: 1 timed row\(s\); at least 2 are needed"),
    "gps_only_phyphox": ("gps.csv", '"Time (s)","Latitude (°)","Longitude (°)"\n1.134611602E0,3.162790080E1,'
                         "-9.714918850E1\n1.606718750E0,3.162789061E1,-9.714929320E1\n",
                         r"gps\.csv: no acceleration column found \(channels found: none\)"),
    "huge_quoted_header": ("wide_header.csv", '"Time (s)","' + "A" * 200_000 + ' (m/s^2)"\n0,1\n0.01,1\n',
                           r"wide_header\.csv: no acceleration column found"),
    "line_without_newline": ("oneline.csv", "1," * 700_000,
                             r"oneline\.csv, line 1: line longer than 1 MiB: not a logger export"),
    "long_row_below_header": ("longrow.csv", PHYPHOX + "0,1,2\n" + "9," * 700_000 + "\n0.02,1,2\n",
                              r"longrow\.csv, line 3: line longer than 1 MiB"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_input_gives_one_line_exit_2_and_no_output(case, write, tmp_path):
    name, content, message = BAD[case]
    path = write(name, content)
    out = tmp_path / "out"
    res = run("ingest", path, "--out", out)
    assert res.exit_code == 2
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("feedmix: error: ")]
    assert len(errors) == 1
    assert re.search(message, errors[0]), errors[0]
    assert str(path) in errors[0]
    assert "Traceback" not in res.output
    assert not list(out.glob("*")) if out.exists() else True  # nothing, not even a temporary file


def test_a_150_mb_line_is_refused_without_reading_it_into_memory(tmp_path):
    """Issue 15: a 150 MB line without a newline needed more than 6 GB; only the 1 MiB head is decoded now."""
    import subprocess
    import sys

    big = tmp_path / "big.csv"
    with open(big, "wb") as f:
        f.write(PHYPHOX.encode())
        for _ in range(150):
            f.write(b"1.0," * 262_144)  # 150 x 1 MiB, one line
    # VmHWM: the child's own peak resident memory (ru_maxrss would include the forked parent's)
    code = ("import sys; from feedmix.sensors import ingest_file\n"
            "try:\n    ingest_file(sys.argv[1])\nexcept Exception as e:\n    print(e)\n"
            "print(next(ln.split()[1] for ln in open('/proc/self/status') if ln.startswith('VmHWM')))")
    out = subprocess.run([sys.executable, "-c", code, str(big)], capture_output=True, text=True, check=True)
    message, peak_kib = out.stdout.strip().splitlines()
    assert "line 2: line longer than 1 MiB" in message
    # peak resident memory of the whole interpreter (numpy, pandas, pyarrow loaded: ~110 MB) stays
    # below the file's own size: the line is never held in memory
    assert int(peak_kib) * 1024 < big.stat().st_size


def test_file_above_size_limit_is_refused(tmp_path):
    big = tmp_path / "huge.csv"
    big.write_text(PHYPHOX + phyphox_rows(np.arange(30000) * 0.01))
    res = run("ingest", big, "--out", tmp_path / "out", "--max-size", "0.5")
    assert res.exit_code == 2
    assert re.search(r"huge\.csv: file is 6\d\d KiB, above the 512 KiB limit of one ingest \(--max-size\)", res.stderr)
    assert not (tmp_path / "out").exists()


def test_bad_file_among_good_ones(write, tmp_path):
    bad = write("broken.csv", PHYPHOX + "0,1,2\nx,1,2\n")
    out = tmp_path / "out"
    res = run("ingest", DATA / "phyphox_comma_point.csv", bad, DATA / "arduino_esp32_g.csv", "--out", out)
    assert res.exit_code == 2
    assert "broken.csv, line 3, column 'Time (s)': not a number: 'x'" in res.stderr
    assert "1 of 3 file(s) not ingested" in res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["arduino_esp32_g.ingest.json", "arduino_esp32_g.parquet",
                                                     "phyphox_comma_point.ingest.json", "phyphox_comma_point.parquet"]
    assert res.stdout.count("\n") == 2  # progress: one line per ingested file


def test_same_stem_twice_is_refused_for_the_second(tmp_path):
    a = tmp_path / "a"
    a.mkdir()
    (a / "phyphox_comma_point.csv").write_text((DATA / "phyphox_tab_point.csv").read_text())
    res = run("ingest", DATA / "phyphox_comma_point.csv", a / "phyphox_comma_point.csv", "--out", tmp_path / "o")
    assert res.exit_code == 2 and "output name 'phyphox_comma_point' is taken" in res.stderr


def test_bad_axis_and_rate_options(tmp_path):
    res = run("ingest", DATA / "phyphox_comma_point.csv", "--out", tmp_path, "--axis", "lateral=q")
    assert res.exit_code == 2 and "feedmix: error: --axis 'lateral=q'" in res.stderr
    res = run("ingest", DATA / "phyphox_comma_point.csv", "--out", tmp_path, "--rate", "-5")
    assert res.exit_code == 2 and "--rate -5.0: expected a positive sample rate" in res.stderr
    res = run("ingest", "/nonexistent/log.csv", "--out", tmp_path)
    assert res.exit_code == 2 and "log.csv: file not found" in res.stderr


def test_gyro_units_round_trip_in_parquet(tmp_path):
    res = run("ingest", DATA / "shimmer_consensys.csv", "--out", tmp_path)
    assert res.exit_code == 0, res.output
    table = pq.read_table(tmp_path / "shimmer_consensys.parquet")
    assert table.schema.field("gyro_z").metadata[b"unit"] == b"rad s^-1"
    assert table.column("gyro_z").to_numpy()[0] == pytest.approx(2.5 * math.pi / 180)


# ---- the same log written the ways real exports write it: every variant reads alike ------------------------

_HEADER = '"Time (s)","Acceleration x (m/s^2)","Acceleration y (m/s^2)","Acceleration z (m/s^2)"'
_ROWS = [f"{k / 100:.9E},{-0.25 * (k % 5):.9E},{0.2:.9E},{9.8:.9E}" for k in range(50)]
PHYPHOX_VARIANTS = {
    "lf": ("\n".join([_HEADER] + _ROWS) + "\n").encode(),
    "crlf": ("\r\n".join([_HEADER] + _ROWS) + "\r\n").encode(),
    "cr": ("\r".join([_HEADER] + _ROWS) + "\r").encode(),
    "bom": ("\ufeff" + "\n".join([_HEADER] + _ROWS) + "\n").encode(),
    "utf16": ("\n".join([_HEADER] + _ROWS) + "\n").encode("utf-16"),
    "no_final_newline": "\n".join([_HEADER] + _ROWS).encode(),
    "trailing_blank_lines": ("\n".join([_HEADER] + _ROWS) + "\n\n\n").encode(),
    "blank_line_inside": ("\n".join([_HEADER] + _ROWS[:10] + [""] + _ROWS[10:]) + "\n").encode(),
    "quoted_numbers": ("\n".join([_HEADER] + ['"' + r.replace(",", '","') + '"' for r in _ROWS]) + "\n").encode(),
}


@pytest.mark.parametrize("variant", PHYPHOX_VARIANTS)
def test_line_endings_encodings_and_blank_lines_read_alike(variant, write):
    log, rep = ingest_file(write(f"{variant}.csv", PHYPHOX_VARIANTS[variant]))
    assert rep["format"] == "phyphox" and rep["rows_read"] == 50 and rep["gaps"]["count"] == 0
    np.testing.assert_allclose(log["acc_lat"], 0.25 * (np.arange(50) % 5), atol=1e-12)  # lateral = -x exactly


LOGGER_VARIANTS = {
    "comma_space": "millis, ax (g), ay (g), az (g)\n" + "".join(f"{k * 10}, 0.01, 0.02, 1.0\n" for k in range(50)),
    "semicolon_decimal_comma_german": "zeit_ms;ax_g;ay_g;az_g\n" + "".join(f"{k * 10};0,01;0,02;1,0\n" for k in range(50)),
    "tab_trailing_delimiter": "t_ms\tax_g\tay_g\taz_g\t\n" + "".join(f"{k * 10}\t0.01\t0.02\t1.0\t\n" for k in range(50)),
    "units_row": "time,accX,accY,accZ\ns,g,g,g\n" + "".join(f"{k * 0.01:.2f},0.01,0.02,1.0\n" for k in range(50)),
    "german_header_cp1252": ("Zeit (s);Beschl. x (g);Beschl. y (g);Beschl. z (g)\n"
                             + "".join(f"{k / 100:.3f};0.01;0.02;1.0\n" for k in range(50))),
}


@pytest.mark.parametrize("variant", LOGGER_VARIANTS)
def test_logger_layouts_read_alike(variant, write):
    text = LOGGER_VARIANTS[variant]
    path = write(f"{variant}.csv", text.encode("cp1252") if "cp1252" in variant else text)
    log, rep = ingest_file(path)
    assert rep["format"] == "arduino" and rep["rows_read"] == 50
    assert rep["rate_hz"]["input"] == pytest.approx(100.0, rel=1e-9)
    np.testing.assert_allclose(log["acc_lat"], 0.02 * 9.80665, rtol=1e-12)  # ay in g, lateral = y


def test_zip_archive_is_told_to_be_unzipped(tmp_path):
    import zipfile

    z = tmp_path / "2024-05-01_12-20-00.zip"
    with zipfile.ZipFile(z, "w") as f:
        f.writestr("Accelerometer.csv", "time,seconds_elapsed,z,y,x\n")
        f.writestr("Metadata.csv", "version\n")
        f.writestr("evil\nname.csv", "")
    res = run("ingest", z, "--out", tmp_path / "o")
    assert res.exit_code == 2 and "unzip it" in res.stderr
    assert "is a zip archive holding Accelerometer.csv, Metadata.csv, evil?name.csv, not a CSV" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 2  # the error and the summary line


def test_cli_format_choices_are_the_registered_readers():
    from feedmix.cli import main as cli_main
    from feedmix.sensors.detect import FORMATS

    ingest = cli_main.commands["ingest"]
    fmt = next(p for p in ingest.params if p.name == "fmt")
    assert tuple(fmt.type.choices) == FORMATS
