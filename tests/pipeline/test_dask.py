"""The Dask executor: the same datasets as the local one, and a run that survives a killed worker."""

import builtins
import os
import signal
import threading
import time

import pandas as pd
import pytest

from feedmix.errors import FeedmixError
from feedmix.fusion.synthetic import synthetic_log, write_phyphox_csv
from feedmix.params import MixerParams
from feedmix.pipeline import run
from feedmix.pipeline.executors import ExecutorError, make_executor
from feedmix.pipeline.store import LockFile, hash_path

distributed = pytest.importorskip("distributed")

DATASETS = ("gain", "sensitivity", "logs", "fusion", "slip", "wear", "tyres")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """20 small synthetic logs (20 s at 50 Hz, different seeds)."""
    d = tmp_path_factory.mktemp("logs")
    paths = []
    for i in range(20):
        log, _ = synthetic_log(MixerParams(), "baseline", 20.0, 50.0, sensor_height=0.5, seed=i)
        write_phyphox_csv(log, d / f"log{i:02d}.csv", seed=100 + i)
        paths.append(d / f"log{i:02d}.csv")
    return paths


def sets(n=200):
    return [f"study.monte_carlo_samples={n}", "study.timeseries_seconds=2.0", "sensors.logs=[]"]


def frames(out):
    return {n: pd.read_parquet(out / "datasets" / n) for n in DATASETS}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory, logs):
    out = tmp_path_factory.mktemp("local")
    run("pipelines/default.toml", out, sets(), logs, jobs=2, verbosity=-1)
    return out


@pytest.mark.slow
def test_dask_equals_local(tmp_path, logs, local_run):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        run("pipelines/default.toml", tmp_path, sets(), logs, verbosity=-1, executor="dask",
            scheduler=cluster.scheduler_address)
    a, b = frames(local_run), frames(tmp_path)
    assert len(b["logs"]) == 20 * 1001 and len(b["gain"]) == 200
    for name in DATASETS:
        pd.testing.assert_frame_equal(a[name], b[name], obj=name)


@pytest.mark.slow
def test_killed_worker_run_completes_with_same_results(tmp_path, logs, local_run):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        pids = [w.process.pid for w in cluster.workers.values()]
        killed = []

        def kill_one():
            # wait until the Monte Carlo chunks are running on the workers, then kill one hard
            deadline = time.time() + 120
            while time.time() < deadline:
                if any(ts.state == "processing" for ts in cluster.scheduler.tasks.values()):
                    time.sleep(0.3)
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
                    return
                time.sleep(0.05)

        t = threading.Thread(target=kill_one)
        t.start()
        run("pipelines/default.toml", tmp_path, sets(), logs, verbosity=-1, executor="dask",
            scheduler=cluster.scheduler_address)
        t.join()
    assert killed, "no worker was killed: the test did not exercise a failure"
    a, b = frames(local_run), frames(tmp_path)
    for name in DATASETS:
        pd.testing.assert_frame_equal(a[name], b[name], obj=name)
    lock = LockFile(tmp_path)  # only finished work is recorded, and what is recorded is there
    for stage, rec in lock.stages.items():
        for rel, h in rec["outputs"].items():
            assert hash_path(tmp_path / rel) == h, (stage, rel)


def test_missing_dask_is_a_clear_error(monkeypatch):
    real = builtins.__import__

    def no_dask(name, *args, **kw):
        if name.startswith("dask"):
            raise ImportError(name)
        return real(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(ExecutorError, match=r"pip install 'feedmix\[dask\]'"):
        make_executor("dask")
    assert issubclass(ExecutorError, FeedmixError)


def test_unreachable_scheduler_is_a_clear_error():
    ex = make_executor("dask", scheduler="tcp://127.0.0.1:9")
    with pytest.raises(ExecutorError, match="cannot reach the Dask scheduler"):
        list(ex.map(abs, [1]))
