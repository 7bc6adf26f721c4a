"""Values a user can type, checked before anything runs (issue 26): attack, then promise (one line, exit 2).

Numbers on the command line and in the definition are finite and in range; names hold no invisible
characters, are in Unicode NFC and fit a file name; nesting is bounded; an error that is not the input's
says it is feedmix's (exit 3); a full disk is one line; a user's file named as an output stays.
"""

import errno
import random
import string
from pathlib import Path

import pytest
from click.testing import CliRunner

from feedmix.cli import INTERNAL_ERROR, main

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "pipelines" / "default.toml"


def cli(*args):
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, [ln for ln in res.output.strip().splitlines() if not ln.startswith(("feedmix: warning:",
                                                                                             "feedmix: note:"))]


@pytest.mark.parametrize("args, message", [
    (["simulate", "--rate", "1e-300"], "is fewer than 2 samples"),
    (["simulate", "--duration", "nan"], "'nan' must be a finite number <= 1e+09 [s]"),
    (["simulate", "--rate", "inf"], "'inf' must be a finite number <= 1e+06 [Hz]"),
    (["paper", "--duration", "1e308"], "'1e308' must be a finite number > 0 and <= 604800 [s]"),
    (["ingest", "x.csv", "--max-size", "nan"], "'nan' must be a finite number > 0"),
    (["ingest", "x.csv", "--max-size", "1e308"], "must be a finite number > 0 and <= 1.04858e+06 [MiB]"),
    (["fuse", "x.parquet", "--design", "baseline", "--sensor-height", "-inf"], "'-inf' must be a finite number"),
])
def test_command_line_numbers_are_finite_and_in_range(tmp_path, args, message):
    out = ["--out", tmp_path / "o"] if args[0] in ("ingest", "fuse") else (
        ["--out", tmp_path / "o.parquet"] if args[0] == "simulate" else [])
    code, lines = cli(*args, *out)
    assert code == 2 and len(lines) == 1 and message in lines[0], lines
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.parquet").exists()


@pytest.mark.parametrize("override, message", [
    ("mixer.m2=1e308", "parameter 'm2': value 1e+308 is out of range; expected a number in kg, > 0 and <= 7.5e+09"),
    ("wear.k_a=0", "parameter 'k_a': value 0.0 is out of range; expected a number in mm^3 J^-1, > 0"),
    ("wear.L_bg_km=1e308", "parameter 'L_bg_km': value 1e+308 is out of range"),
    ("study.seed=" + "[" * 5000 + "]" * 5000, "arrays or tables nested more than 32 deep"),
    (".".join(["a"] * 3000) + "=1", "a key path of 3000 parts; at most 32"),
])
def test_definition_values_are_bounded_before_any_stage(tmp_path, override, message):
    """Each was a LinAlgError, a NaN result or a RecursionError after the first stages had run."""
    out = tmp_path / "run"
    code, lines = cli("pipeline", "run", "--config", DEFAULT, "--out", out, "-S", override)
    assert code == 2 and len(lines) == 1 and message in lines[0], lines
    assert not out.exists()


def test_deep_definitions_are_one_line(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text(f'[pipeline]\nbase = "{DEFAULT}"\n[' + ".".join(["t"] * 3000) + "]\nx = 1\n")
    code, lines = cli("pipeline", "status", "--config", deep)
    assert code == 2 and lines == [f"feedmix: error: {deep}: tables and arrays nested more than 32 deep; "
                                   "feedmix's go 4 deep"]
    for i in range(1500):  # a chain of 1500 bases
        base = f"c{i + 1}.toml" if i < 1499 else str(DEFAULT)
        (tmp_path / f"c{i}.toml").write_text(f'[pipeline]\nbase = "{base}"\n')
    code, lines = cli("pipeline", "status", "--config", tmp_path / "c0.toml")
    assert code == 2 and len(lines) == 1 and "pipeline.base chains more than 16 definitions" in lines[0], lines


@pytest.mark.parametrize("name, rule", [
    ("C1\u202e", "invisible formatting character U+202E RIGHT-TO-LEFT OVERRIDE"),
    ("C\u200b1", "invisible formatting character U+200B ZERO WIDTH SPACE"),
    ("Mu\u0308", "not in Unicode normal form NFC"),
    ("\u20ac" * 90, "the name has 270 bytes in UTF-8; at most 200"),
])
def test_names_that_look_alike_or_overflow_a_file_name_are_refused(tmp_path, name, rule):
    cfg = tmp_path / "hostile.toml"
    cfg.write_text(f'[pipeline]\nbase = "{DEFAULT}"\n[study]\nimproved = "{name}"\n'
                   f'[designs."{name}"]\nwindings = [{{mass_share = 1.0, radius = 0.3}}]\n', encoding="utf-8")
    code, lines = cli("pipeline", "status", "--config", cfg)
    assert code == 2 and len(lines) == 1 and rule in lines[0], lines


def test_an_internal_error_says_so_and_a_full_disk_is_one_line(monkeypatch):
    import feedmix.reproduction

    def broken(*a, **k):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(feedmix.reproduction, "reproduction_table", broken)
    code, lines = cli("paper", "--duration", "1")
    assert code == INTERNAL_ERROR == 3 and len(lines) == 1, lines
    assert lines[0].startswith("feedmix: internal error: ZeroDivisionError: float division by zero (a bug in feedmix")

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", "/data/run/x.parquet")

    monkeypatch.setattr(feedmix.reproduction, "reproduction_table", full)
    code, lines = cli("paper", "--duration", "1")
    assert code == 2 and lines == ["feedmix: error: /data/run/x.parquet: no space left on the device (No space left "
                                   "on device); nothing half-written is kept: free space or raise the limit and run "
                                   "again"]


@pytest.mark.parametrize("command", ["simulate", "paper"])
def test_a_users_file_named_as_an_output_stays(tmp_path, command):
    """`feedmix simulate --out notes.txt` and `feedmix paper --csv mytable.csv` replaced it silently (exit 0)."""
    mine = tmp_path / ("notes.txt" if command == "simulate" else "mytable.csv")
    mine.write_text("years of work")
    opt = "--out" if command == "simulate" else "--csv"
    code, lines = cli(command, "--duration", "1", opt, mine, "-q")
    assert code == 2 and lines == [f"feedmix: error: {mine}: exists and was not written by feedmix; feedmix does "
                                   f"not replace your files: move it away or give another {opt}"]
    assert mine.read_text() == "years of work"
    ours = tmp_path / ("sim.parquet" if command == "simulate" else "table.csv")
    for _ in range(2):  # feedmix's own output is replaced on the second run
        code, lines = cli(command, "--duration", "1", opt, ours, "-q")
        assert code == 0, lines


def _fuzz_value(rng: random.Random, depth: int = 0):
    kind = rng.randrange(9 if depth < 3 else 6)
    return [lambda: rng.choice([0, -1, 1, 2**63, -2**63, 10**400]),
            lambda: rng.choice([float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 5e-324, 0.0, -0.0]),
            lambda: rng.choice([True, False]),
            lambda: "".join(rng.choice(string.printable + "\u202e\u200b\u0308\xe9/..%") for _ in range(rng.randrange(8))),
            lambda: rng.choice(["baseline", "two-way", "..", "", "x" * 300]),
            lambda: rng.uniform(-1e6, 1e6),
            lambda: [_fuzz_value(rng, depth + 1) for _ in range(rng.randrange(3))],
            lambda: {rng.choice(["name", "m", "f", "omega", "duration", "x"]): _fuzz_value(rng, depth + 1)
                     for _ in range(rng.randrange(3))},
            lambda: [{"name": _fuzz_value(rng, depth + 1), "duration": _fuzz_value(rng, depth + 1)}]][kind]()


def _toml(v) -> str:
    from feedmix.config import dump_toml

    text = dump_toml({"v": v}).strip()
    if not text.startswith("v = ") or "\n" in text:  # a table or an array of tables: not one -S value
        raise ValueError(text)
    return text[4:]


@pytest.mark.slow
def test_fuzzed_overrides_end_in_one_line_or_a_definition(tmp_path):
    """Seeded fuzz of -S values over the definition's keys: each validates, or is one line naming the override.

    Only the validation runs (`pipeline status`): a traceback or exit code 3 is a failure.
    """
    from feedmix.config import load_config

    raw_keys = []
    for table, keys in load_config(DEFAULT).raw.items():
        if isinstance(keys, dict):
            raw_keys += [f"{table}.{k}" for k in keys]
    rng = random.Random(26)
    for i in range(150):
        key = rng.choice(raw_keys + ["mixer.zzz", "duty_cycle.phases", "designs.baseline.windings"])
        try:
            text = _toml(_fuzz_value(rng))
        except (TypeError, ValueError, OverflowError):
            continue  # not expressible in TOML
        res = CliRunner().invoke(main, ["pipeline", "status", "--config", str(DEFAULT), "--out",
                                        str(tmp_path / "r"), "-S", f"{key}={text}"])
        assert res.exit_code in (0, 1, 2), (key, text, res.output, res.exception)
        if res.exit_code == 2:
            errors = [ln for ln in res.output.splitlines() if ln.startswith("feedmix: error:")]
            assert len(errors) == 1, (key, text, res.output)
