"""Crash safety: a run killed with SIGKILL at any moment leaves the previous good outputs; the next run completes."""

import json
import signal
import subprocess
import sys
import time

import pytest

from feedmix.pipeline.store import LockFile, hash_path

from .conftest import SMALL


def cmd(project, out, *extra):
    return [sys.executable, "-m", "feedmix.cli", "pipeline", "run", "--config",
            str(project / "pipelines" / "default.toml"), "--out", str(out), "--jobs", "1", "-q",
            *sum((["-S", s] for s in SMALL), []), *extra]


def readable(path):
    """Every Parquet file under ``path`` reads and every JSON file parses."""
    import pyarrow.parquet as pq

    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
    for f in files:
        if f.suffix == ".parquet":
            pq.read_table(f)
        elif f.suffix == ".json":
            json.loads(f.read_text())
    return bool(files)


def intact(out, strict=True):
    """Every output recorded in the lock file has the recorded content.

    Not strict: an output may instead be the complete output of the killed run, when the
    kill fell between moving it into place and recording it (the next run re-runs it).
    """
    lock = LockFile(out)
    for stage, rec in lock.stages.items():
        for rel, h in rec["outputs"].items():
            if hash_path(out / rel) != h:
                assert not strict and readable(out / rel), (stage, rel)
    return lock


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.8, 2.0, 3.5, 5.0])
def test_sigkill_leaves_previous_outputs_and_next_run_completes(project, delay):
    out = project / "run"
    subprocess.run(cmd(project, out), check=True, timeout=600)
    before = {k: v["outputs"] for k, v in LockFile(out).stages.items()}
    # a forced re-run with another seed, killed part-way
    proc = subprocess.Popen(cmd(project, out, "--force", "-S", "study.seed=9"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    lock = intact(out, strict=False)  # whatever the moment: previous or complete new outputs, never half
    assert set(lock.stages) == set(before)
    # the next run repairs and completes
    res = subprocess.run(cmd(project, out, "-S", "study.seed=9"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    lock = intact(out)
    assert lock.get("gain")["params"]["study.seed"] == 9
    assert not any((out / ".feedmix" / "tmp").iterdir())
    assert not list(out.rglob("*.feedmix-old-*"))
    json.loads((out / "feedmix.lock.json").read_text())
