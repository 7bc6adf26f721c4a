"""The fleet's CSV readers: good tables read, bad ones refused with file, line and column."""

import pytest

from feedmix.designs import DESIGNS
from feedmix.errors import InputFileError
from feedmix.fleet.tables import machine_logs, read_machines, read_tread, read_usage

MACHINES = "machine,design,sensor_height_m,notes\nA,baseline,0.5,x\nB,two-way,,y\n"
TREAD = ("# synthetic example\nmachine,tyre,date,hours,depth_mm\nA,left,2025-01-01,0,16.0\n"
         "A,left,2025-02-01,100,15.2\nA,left,2025-03-01,200,15.4\n")


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture
def machines(tmp_path):
    return read_machines(_write(tmp_path, "m.csv", MACHINES), DESIGNS)


def test_machines_read_with_optional_columns(machines):
    assert list(machines["machine"]) == ["A", "B"]
    assert machines["sensor_height_m"].iloc[0] == 0.5 and machines["sensor_height_m"].isna().iloc[1]


def test_tread_accepts_a_reading_deeper_than_the_last(tmp_path, machines):
    # a depth gauge reads to a few tenths of a millimetre: 15.2 -> 15.4 mm is noise, not an error
    t = read_tread(_write(tmp_path, "t.csv", TREAD), machines)
    assert list(t["wheel"]) == [1, 1, 1] and t.attrs["example"]


@pytest.mark.parametrize("text, where, words", [
    ("machine,design\nA,baseline\nA,two-way\n", "line 3, column 'machine'", "listed twice"),
    ("machine,design\nA,nodesign\n", "line 2, column 'design'", "is not a design"),
    ("machine,design\na/b,baseline\n", "line 2, column 'machine'", "folder"),
    ("machine\nA\n", "line 1", "missing column 'design'"),
    ("machine,design,sensor_height_m\nA,baseline,9\n", "line 2, column 'sensor_height_m'", "not on a mixer"),
])
def test_bad_machines_refused(tmp_path, text, where, words):
    with pytest.raises(InputFileError) as e:
        read_machines(_write(tmp_path, "m.csv", text), DESIGNS)
    assert where in str(e.value) and words in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("row, where, words", [
    ("C,left,2025-04-01,300,15.0", "column 'machine'", "not in the machines table"),
    ("A,middle,2025-04-01,300,15.0", "column 'tyre'", "expected left or right"),
    ("A,left,01.04.2025,300,15.0", "column 'date'", "not a date"),
    ("A,left,2025-04-01,abc,15.0", "column 'hours'", "not a number"),
    ("A,left,2025-04-01,300,-1", "column 'depth_mm'", ">= 0"),
    ("A,left,2025-04-01,300,95", "column 'depth_mm'", "deeper than any tyre"),
    ("A,left,2025-04-01,50,15.0", "column 'hours'", "counter runs forward"),
    ("A,left,2025-04-01,300", "line 6", "cells where the header has"),
])
def test_bad_tread_refused(tmp_path, machines, row, where, words):
    with pytest.raises(InputFileError) as e:
        read_tread(_write(tmp_path, "t.csv", TREAD + row + "\n"), machines)
    assert where in str(e.value) and words in str(e.value)


def test_tyre_read_once_refused(tmp_path, machines):
    with pytest.raises(InputFileError, match="read once"):
        read_tread(_write(tmp_path, "t.csv", TREAD + "A,right,2025-01-01,0,16\n"), machines)


def test_usage_auger_hours_above_operating_refused(tmp_path, machines):
    text = "machine,date,operating_hours,auger_hours,km\nA,2025-01-31,100,120,300\n"
    with pytest.raises(InputFileError, match="line 2, column 'auger_hours'"):
        read_usage(_write(tmp_path, "u.csv", text), machines)


def test_logs_folder_of_an_unknown_machine_refused(tmp_path, machines):
    (tmp_path / "logs" / "A").mkdir(parents=True)
    (tmp_path / "logs" / "A" / "x.csv").write_text("t\n")
    assert machine_logs(tmp_path / "logs", machines) == {"A": [tmp_path / "logs" / "A" / "x.csv"], "B": []}
    (tmp_path / "logs" / "Z").mkdir()
    with pytest.raises(InputFileError, match="no machine 'Z'"):
        machine_logs(tmp_path / "logs", machines)
