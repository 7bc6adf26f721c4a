"""Runs that cannot hurt, round 2 (issue 26): a run folder's own records are untrusted input.

Each test plays the attack (a record in ``DIR/.feedmix/`` or ``DIR/feedmix.lock.json`` written by someone
else: a run folder received from a colleague, or one on a shared file system), then checks the promise:
one line, exit code 2, nothing outside the run folder touched, no hang.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

from feedmix.pipeline import store

from .conftest import ROOT
from .test_safety import LINUX, cli, pipeline_args, quick, snapshot


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A project with a finished small run (``run/``), copied per test."""
    base = tmp_path_factory.mktemp("finished")
    for name in ("pipelines", "data"):
        shutil.copytree(ROOT / name, base / name)
    quick(base, base / "run")
    return base


@pytest.fixture
def case(finished, tmp_path):
    """(project, run folder, a victim folder beside the project that nothing may touch)."""
    project = tmp_path / "p"
    shutil.copytree(finished, project, symlinks=True)
    victim = tmp_path / "victim"
    (victim / "sub").mkdir(parents=True)
    (victim / "thesis.tex").write_text("years of work")
    (victim / "sub" / "data.bin").write_bytes(b"\1" * 64)
    return project, project / "run", victim


def _journal(**kw):
    return {"stage_dir": "report-1-abcd", "backup": ".feedmix/old/report-1-abcd", "install": [], "displaced": [],
            "state": "install", **kw}


# the attack: each names a place outside the run folder in one of its records
HOSTILE = {
    "journal backup ..": ("commit", lambda v: _journal(backup="../../victim", state="done")),
    "journal backup absolute": ("commit", lambda v: _journal(backup=str(v))),
    "journal install ..": ("commit", lambda v: _journal(install=["../../victim/thesis.tex"])),
    "journal install absolute": ("commit", lambda v: _journal(install=[str(v / "thesis.tex")])),
    "journal displaced": ("commit", lambda v: _journal(displaced=["../../victim/sub/data.bin"], state="backup")),
    "journal stage_dir": ("commit", lambda v: _journal(stage_dir="../../../victim", backup=".feedmix/old/../../../victim")),
    "manifest ..": ("manifest", lambda v: {"files": ["figures/../../../victim/thesis.tex"]}),
    "manifest absolute": ("manifest", lambda v: {"files": [str(v / "thesis.tex")]}),
    "manifest in .feedmix": ("manifest", lambda v: {"files": [".feedmix/run.lock"]}),
    "lock output ..": ("lock", lambda v: {"stages": {"report": {"outputs": {"../../victim": None}}}}),
}


def _plant(out, victim, name):
    where, make = HOSTILE[name]
    path = {"commit": out / ".feedmix" / "commit.json", "manifest": out / ".feedmix" / "manifest.json",
            "lock": out / "feedmix.lock.json"}[where]
    doc = make(victim)
    if where == "lock":  # keep the real records, add the hostile entry
        real = json.loads(path.read_text())
        real["stages"]["report"]["outputs"].update(doc["stages"]["report"]["outputs"])
        doc = real
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.slow  # the finished run they share takes about a minute
@pytest.mark.parametrize("command", ["run", "report"])
@pytest.mark.parametrize("name", list(HOSTILE))
def test_records_naming_places_outside_the_run_folder_are_refused(case, name, command):
    project, out, victim = case
    record = _plant(out, victim, name)
    before = snapshot(victim)
    args = pipeline_args(project, out) if command == "run" else ["report", "--out", out]
    code, lines = cli(*args)
    # the promise: one line naming the record, exit 2, the victim untouched
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"feedmix: error: {record}: ") and "feedmix does not act on it" in lines[0] \
        or "not feedmix's" in lines[0], lines
    assert snapshot(victim) == before
    if command == "report":  # ... and removing the record, as the message says, lets the folder work again
        record.unlink()
        code, lines = cli(*args)
        assert code == 0, lines
        assert snapshot(victim) == before


@pytest.mark.slow  # the finished run they share takes about a minute
@pytest.mark.parametrize("doc", [[], {"stages": []}, {"stages": {"gain": 5}}, {"stages": {"gain": {"params": []}}},
                                 {"stages": {"gain": {"outputs": "datasets/gain"}}}, "stages", 3])
def test_lock_file_of_the_wrong_shape_is_one_line(case, doc):
    """Valid JSON, but not a lock file: it was an AttributeError on every run."""
    project, out, _ = case
    (out / "feedmix.lock.json").write_text(json.dumps(doc))
    for args in (pipeline_args(project, out), ["report", "--out", out],
                 ["pipeline", "status", "--config", project / "pipelines" / "default.toml", "--out", out]):
        code, lines = cli(*args)
        assert code == 2 and len(lines) == 1, (args, lines)
        assert f"{out / 'feedmix.lock.json'}: not feedmix's lock file" in lines[0], lines


@pytest.mark.slow  # the finished run they share takes about a minute
def test_journal_of_the_wrong_shape_is_one_line(case):
    project, out, _ = case
    for doc in ([], {"state": "install"}, _journal(install="datasets"), _journal(state="whatever"),
                _journal(install=[3])):
        (out / ".feedmix" / "commit.json").write_text(json.dumps(doc))
        code, lines = cli("report", "--out", out)
        assert code == 2 and len(lines) == 1 and f"{out / '.feedmix' / 'commit.json'}: " in lines[0], (doc, lines)


@pytest.mark.slow  # the finished run they share takes about a minute
@pytest.mark.skipif(not LINUX, reason="named pipes and /dev/zero")
@pytest.mark.parametrize("record", [".feedmix/manifest.json", ".feedmix/commit.json", "feedmix.lock.json"])
@pytest.mark.parametrize("kind", ["fifo", "dev-zero link", "link"])
def test_records_that_are_not_regular_files_do_not_hang(case, record, kind):
    """A FIFO record hung every run (read_text waits for a writer); a link to /dev/zero exhausted memory."""
    project, out, victim = case
    path = out / record
    path.unlink(missing_ok=True)
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero" if kind == "dev-zero link" else victim / "thesis.tex")
    res = subprocess.run([sys.executable, "-m", "feedmix.cli", "report", "--out", str(out)], capture_output=True,
                         text=True, timeout=120)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert str(path) in lines[0] and ("named pipe" in lines[0] or "symbolic link" in lines[0]), lines
    assert (victim / "thesis.tex").read_text() == "years of work"


def test_feedmix_parquet_outside_the_manifest_is_replaced_by_content(tmp_path):
    """With the lock and the manifest lost, feedmix called its own Parquet 'a file feedmix did not write'."""
    import pandas as pd

    from feedmix.datasets import write_parquet

    root = tmp_path / "run"
    store.claim(root)
    write_parquet(pd.DataFrame({"x": [1.0]}), root / "datasets" / "a" / "part-0.parquet", {"x": "m"}, {})
    (root / "datasets" / "a" / "notes.parquet").write_bytes(b"PAR1 the user's")
    staged = tmp_path / "stage" / "datasets" / "a"
    write_parquet(pd.DataFrame({"x": [2.0]}), staged / "part-0.parquet", {"x": "m"}, {})
    store.commit(tmp_path / "stage", root, ["datasets/a"])  # no manifest lists it: adopted by its schema key
    assert pd.read_parquet(root / "datasets" / "a" / "part-0.parquet")["x"].tolist() == [2.0]
    assert (root / "datasets" / "a" / "notes.parquet").read_bytes() == b"PAR1 the user's"
    (staged / "notes.parquet").parent.mkdir(parents=True, exist_ok=True)
    (staged / "notes.parquet").write_bytes(b"feedmix's")
    with pytest.raises(store.RunFolderError, match="notes.parquet: is a file feedmix did not write"):
        store.commit(tmp_path / "stage", root, ["datasets/a"])


@pytest.mark.slow  # the finished run they share takes about a minute
def test_report_refuses_datasets_that_no_longer_match_their_records(case):
    """One flipped bit in datasets/tyres: the report showed a tyre life no run computed next to the others."""
    project, out, _ = case
    part = out / "datasets" / "tyres" / "part-0.parquet"
    blob = bytearray(part.read_bytes())
    blob[len(blob) // 2] ^= 0x01
    part.write_bytes(bytes(blob))
    before = (out / "report.md").read_bytes()
    code, lines = cli("report", "--out", out)
    assert code == 2 and len(lines) == 1, lines
    assert "datasets/tyres changed since stage wear wrote it" in lines[0], lines
    assert (out / "report.md").read_bytes() == before
    code, lines = cli(*pipeline_args(project, out))  # the promise: a run computes it again, and the report follows
    assert code == 0, lines
    assert cli("report", "--out", out)[0] == 0
