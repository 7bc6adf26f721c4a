"""The pipeline runner: caching with reasons, forcing, datasets, bad config, concurrent runs."""

import json
import os
import subprocess
import sys

import pandas as pd
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.pipeline import plan, run
from feedmix.pipeline.store import LockFile, RunBusyError, RunLock, hash_path
from feedmix.config import load_config

from .conftest import SMALL, quick


def states(result):
    """What each stage did; the fleet stages (no [fleet] in the default) must have been skipped, and are left out."""
    out = {name: what for name, what, _ in result.stages}
    assert out.pop("fleet_fuse") == "skipped" and out.pop("fleet") == "skipped"
    return out


def test_cold_run_runs_every_stage_then_warm_run_skips_all(done):
    project, out, first = done
    assert set(states(first).values()) == {"ran"}
    second = quick(project, out)
    assert set(states(second).values()) == {"up to date"}
    for name in ("report.html", "report.md", "wear_summary.json", "gain_summary.json", "feedmix.lock.json",
                 "config.toml"):
        assert (out / name).is_file(), name


@pytest.mark.slow
def test_changed_parameter_reruns_only_dependent_stages(done):
    project, out, _ = done
    cfg = load_config(project / "pipelines" / "default.toml", [*SMALL, "wear.k_a=2e-4"])
    reasons = {p.name: p.reasons for p in plan(cfg, out)}
    assert reasons["simulate"] == [] and reasons["ingest"] == [] and reasons["fuse"] == []
    assert "parameter wear.k_a 0.0001 -> 0.0002" in reasons["wear"]
    assert "parameter wear.k_a 0.0001 -> 0.0002" in reasons["gain"]
    assert "parameter wear.k_a 0.0001 -> 0.0002" in reasons["contact"]  # its gains use k_a too
    again = states(quick(project, out, "wear.k_a=2e-4"))
    assert again == {"simulate": "up to date", "wear": "ran", "gain": "ran", "contact": "ran",
                     "ingest": "up to date", "fuse": "up to date", "report": "ran"}


def test_changed_input_file_and_missing_output_are_reasons(done):
    project, out, _ = done
    csv = project / "data" / "tread_depths_example.csv"
    csv.write_text(csv.read_text().replace("left,1500,", "left,1500,0"))
    cfg = load_config(project / "pipelines" / "default.toml", SMALL)
    reasons = {p.name: p.reasons for p in plan(cfg, out)}
    assert any(r.startswith("changed input:") and r.endswith("tread_depths_example.csv") for r in reasons["wear"])
    assert "stage wear re-runs first" in reasons["report"]
    import shutil

    shutil.rmtree(out / "datasets" / "gain")
    reasons = {p.name: p.reasons for p in plan(cfg, out)}
    assert "missing output: datasets/gain" in reasons["gain"]


@pytest.mark.slow
def test_force_and_from(done):
    project, out, _ = done
    assert set(states(quick(project, out, force=True)).values()) == {"ran"}
    r = states(quick(project, out, from_stage="fuse"))
    assert r == {"simulate": "up to date", "wear": "up to date", "gain": "up to date", "contact": "up to date",
                 "ingest": "up to date", "fuse": "ran", "report": "ran"}


def test_status_command_says_why(done):
    project, out, _ = done
    cfg = str(project / "pipelines" / "default.toml")
    res = CliRunner().invoke(main, ["pipeline", "status", "--config", cfg, "--out", str(out),
                                    *sum((["-S", s] for s in SMALL), []), "-S", "study.seed=5"])
    assert res.exit_code == 1, res.output  # something is out of date (as `make -q`, `dvc status`)
    assert "simulate   up to date" in res.output
    assert "gain       out of date: parameter study.seed 1 -> 5" in res.output
    assert "fleet_fuse skipped: no [fleet]" in res.output


def test_lock_records_hashes_of_outputs(done):
    _, out, _ = done
    lock = LockFile(out)
    rec = lock.get("wear")
    assert rec["outputs"]["datasets/wear"] == hash_path(out / "datasets" / "wear")
    assert rec["version"] and rec["params"]["wear.k_a"] == 1e-4


def test_datasets_read_back_with_pandas_and_pyarrow_dataset(done):
    _, out, _ = done
    base = out / "datasets"
    for name in ("slip", "wear", "tyres", "gain", "sensitivity", "reproduction", "logs", "fusion", "timeseries"):
        frame = pd.read_parquet(base / name)
        assert len(frame) > 0, name
        table = ds.dataset(base / name, format="parquet", partitioning="hive").to_table()
        assert table.num_rows == len(frame), name
    ts = ds.dataset(base / "timeseries", format="parquet", partitioning="hive").to_table().to_pandas()
    assert set(ts["design"].astype(str)) == {"baseline", "two-way"}
    assert {"paper", "mixing", "loading"} <= set(ts["phase"].astype(str))
    f = next((base / "timeseries").rglob("*.parquet"))
    schema = pq.read_schema(f)
    assert schema.field("x1").metadata[b"unit"] == b"m"
    meta = json.loads(schema.metadata[b"feedmix"])
    assert meta["stage"] == "simulate" and meta["config_hash"] and meta["feedmix_version"]
    assert meta["units"]["slip_power_1"] == "W"
    assert pq.ParquetFile(f).metadata.row_group(0).column(0).compression == "ZSTD"


@pytest.mark.parametrize("sets, pattern", [
    (["wear.bogus=1"], "unknown parameter wear.'bogus'"),
    (["study.seed=\"x\""], "study.seed = 'x' has the wrong type"),
    (["calibration.tread_csv=\"nope.csv\""], "calibration.tread_csv = 'nope.csv': file not found"),
    (["duty_cycle.phases=[]"], "the phase list is empty"),
    (["zzz.a=1"], "unknown table 'zzz'"),
])
def test_bad_config_is_one_line_exit_2_nothing_written(project, sets, pattern):
    out = project / "never"
    args = ["pipeline", "run", "--config", str(project / "pipelines" / "default.toml"), "--out", str(out)]
    res = CliRunner().invoke(main, args + sum((["-S", s] for s in sets), []))
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and pattern in lines[0], res.output
    assert not out.exists()


def test_unknown_stage_and_missing_config(project):
    res = CliRunner().invoke(main, ["pipeline", "run", "--from", "nope"])
    assert res.exit_code == 2 and "nope" in res.output
    res = CliRunner().invoke(main, ["pipeline", "run", "--config", str(project / "missing.toml")])
    assert res.exit_code == 2 and "missing.toml: file not found" in res.output


def test_concurrent_run_is_refused(project):
    out = project / "busy"
    with RunLock(out):
        with pytest.raises(RunBusyError, match="another feedmix run is using this folder"):
            quick(project, out)


@pytest.mark.slow
def test_bundled_default_runs_outside_the_repository(tmp_path):
    # a folder without pipelines/: the copy shipped inside the package is used
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "feedmix.cli", "pipeline", "run", "-q", "--jobs", "1",
           *sum((["-S", s] for s in SMALL), [])]
    res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "reports" / "default" / "report.html").is_file()


def test_a_first_run_says_once_that_it_compiles(project, monkeypatch):
    """An empty numba cache (as right after ``pip install``): one note before the first computing stage."""
    import io

    from feedmix.compiled import FIRST_RUN_NOTE
    from feedmix.pipeline import runner
    from feedmix.terminal import Echo

    monkeypatch.setattr(runner, "kernels_cached", lambda: False)
    out = io.StringIO()
    run(project / "pipelines" / "default.toml", project / "run", SMALL, jobs=1, echo=Echo(0, out),
        only=("simulate", "ingest"))
    lines = out.getvalue().splitlines()
    assert lines.count(FIRST_RUN_NOTE) == 1
    assert lines.index(FIRST_RUN_NOTE) < next(i for i, line in enumerate(lines) if "simulate ..." in line)
