"""The one guard for reading a file (issue 26): a pipe, a device, a folder or an oversized file never hangs a
command or exhausts its memory; it is one line naming the file.  Attack, then promise, for every reader."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from feedmix.errors import InputFileError
from feedmix.userfiles import check_file, read_bytes, read_text

ROOT = Path(__file__).resolve().parents[1]
LINUX = sys.platform.startswith("linux")
pytestmark = pytest.mark.skipif(not LINUX, reason="named pipes and /dev/zero")


@pytest.fixture
def hostile(tmp_path):
    """{kind: path}: a FIFO with no writer, /dev/zero (endless), a folder, a file above a 1 KiB limit."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    (tmp_path / "folder.csv").mkdir()
    (tmp_path / "big.csv").write_bytes(b"x" * 2048)
    return {"fifo": fifo, "zero": Path("/dev/zero"), "folder": tmp_path / "folder.csv", "big": tmp_path / "big.csv",
            "missing": tmp_path / "missing.csv"}


MESSAGES = {"fifo": "is a named pipe (FIFO), not a regular file", "zero": "is a character device, not a regular file",
            "folder": "is a folder", "big": "file is 2 KiB, above the 1 KiB limit", "missing": "file not found"}


@pytest.mark.parametrize("kind", list(MESSAGES))
@pytest.mark.parametrize("reader", [check_file, read_bytes, read_text])
def test_guard_refuses_before_reading(hostile, kind, reader):
    with pytest.raises(InputFileError) as err:
        reader(hostile[kind], 1024)
    assert str(err.value).startswith(f"{hostile[kind]}: ") and MESSAGES[kind] in str(err.value)


def test_guard_reads_a_regular_file_and_a_link_to_one(tmp_path):
    (tmp_path / "a.txt").write_text("héllo")
    (tmp_path / "link.txt").symlink_to(tmp_path / "a.txt")
    assert read_text(tmp_path / "link.txt", 64) == "héllo"
    assert read_bytes(tmp_path / "a.txt", 64, limit=2) == b"h\xc3"
    with pytest.raises(InputFileError, match="symbolic link"):  # a run folder's record: links refused
        read_text(tmp_path / "link.txt", 64, follow_links=False)
    (tmp_path / "latin.txt").write_bytes(b"caf\xe9")
    with pytest.raises(InputFileError, match=r"latin.txt: not UTF-8 text \(byte 3"):
        read_text(tmp_path / "latin.txt", 64)


def cli(*args, timeout=120):
    """``feedmix ARGS`` in a child process with a deadline (a hang fails the test instead of stalling it)."""
    res = subprocess.run([sys.executable, "-m", "feedmix.cli", *map(str, args)], capture_output=True, text=True,
                         timeout=timeout, cwd=ROOT)
    return res.returncode, [ln for ln in res.stderr.strip().splitlines() if not ln.startswith("feedmix: warning")]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["fifo", "zero"])
def test_every_input_file_goes_through_the_guard(hostile, tmp_path, kind):
    """`feedmix calibrate FIFO` hung, `/dev/zero` exhausted memory; the same for --map, a log and a Parquet log."""
    bad = hostile[kind]
    message = MESSAGES[kind]
    log = ROOT / "data" / "field_log_synthetic.csv"
    for args in (["calibrate", bad],
                 ["ingest", log, "--map", bad, "--out", tmp_path / "o1"],
                 ["ingest", bad, "--out", tmp_path / "o2"],
                 ["fuse", bad, "--design", "baseline", "--out", tmp_path / "o3"],
                 ["pipeline", "status", "--config", bad]):
        code, lines = cli(*args)
        if args[0] == "ingest":  # ingest's report: a line per file, then its count of files not ingested
            assert lines[1:] == ["feedmix: 1 of 1 file(s) not ingested"], lines
            lines = lines[:1]
        assert code == 2 and len(lines) == 1, (args, lines)
        assert str(bad) in lines[0] and message in lines[0], (args, lines)
    assert not any((tmp_path / o).exists() for o in ("o1", "o2", "o3"))


@pytest.mark.slow
@pytest.mark.parametrize("key", ["sensors.mapping", "calibration.tread_csv", "sensors.logs"])
def test_definition_files_that_are_pipes_are_refused_before_the_first_stage(hostile, tmp_path, key):
    """sensors.mapping = a FIFO hung `pipeline run` in its ingest stage; a FIFO fleet table was 'file not found'."""
    value = f'["{hostile["fifo"]}"]' if key == "sensors.logs" else f'"{hostile["fifo"]}"'
    out = tmp_path / "run"
    code, lines = cli("pipeline", "run", "--out", out, "--config", ROOT / "pipelines" / "default.toml", "-S",
                      f"{key}={value}")
    assert code == 2 and len(lines) == 1, lines
    assert f"{key}" in lines[0] and "is a named pipe (FIFO), not a regular file" in lines[0], lines
    assert not out.exists()
    code, lines = cli("pipeline", "run", "--out", out, "--sensors", hostile["fifo"])
    assert code == 2 and lines == [f"feedmix: error: --sensors {hostile['fifo']}: is a named pipe (FIFO), not a "
                                   "regular file; give a file"]


@pytest.mark.slow
def test_a_large_tread_table_is_validated_in_linear_time(tmp_path):
    """A 70 MB tread table took 5.5 min: the per-tyre count was quadratic (here 50 000 tyres, ~2 MB)."""
    import time

    from feedmix.iotools import read_tread_csv

    path = tmp_path / "tread.csv"
    with open(path, "w") as fh:
        fh.write("tyre,hours,depth_mm\n")
        for i in range(50_000):
            fh.write(f"t{i},0,20\nt{i},100,19.5\n")
    t0 = time.perf_counter()
    data = read_tread_csv(path)
    took = time.perf_counter() - t0
    assert len(data.tyre) == 100_000
    # linear: 2-7 s on a 2-core machine at load 8; the quadratic count was 5e9 comparisons (minutes)
    assert took < 60, took
