"""The fleet through the pipeline and the CLI: a small twin end to end, and bad fleets refused before any write."""

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from feedmix.cli import main

#: every test runs the pipeline on the module's 4-machine twin, whose writing alone takes 10 s
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["-S", "study.monte_carlo_samples=8", "-S", "study.timeseries_seconds=2.0", "-S", "fleet.samples=400"]


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """A copy of the repository's pipelines with a 4-machine twin written by the committed script."""
    import importlib.util

    root = tmp_path_factory.mktemp("fleetproj")
    shutil.copytree(ROOT / "pipelines", root / "pipelines")
    (root / "data").mkdir()
    shutil.copy(ROOT / "data" / "field_log_synthetic.csv", root / "data")
    spec = importlib.util.spec_from_file_location("make_fleet_example", ROOT / "data" / "make_fleet_example.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(root, n_machines=4)
    return root


def cli(*args):
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, res.output


def test_fleet_example_runs_end_to_end(project, tmp_path):
    out = tmp_path / "run"
    code, text = cli("pipeline", "run", "--config", project / "pipelines" / "fleet-example.toml", "--out", out,
                     "--jobs", "1", *SMALL)
    assert code == 0, text
    assert "fleet of 4 machines (measured duty cycles and tread readings): median" in text
    s = json.loads((out / "fleet_summary.json").read_text())
    assert s["machines"] == 4 and s["fit"]["readings"] == 4 * 2 * 19 and "tread" in s["rungs"]
    for name in ("fleet_machines", "fleet_tyres", "fleet_posterior", "fleet_prior", "fleet_segments",
                 "fleet_gain_map"):
        assert (out / "datasets" / name / "part-0.parquet").is_file(), name
    html = (out / "report.html").read_text()
    assert "Gain G, + tread readings" in html and "Field evidence: the fleet" in html
    assert "Synthetic fleet twin, not measured data" in html
    # every key the fleet stages wrote is declared (feedmix.outputs), and read back through the catalog's check
    from feedmix.outputs import check
    from feedmix.pipeline.catalog import CATALOG

    assert check("fleet_summary", s) == []
    fused = CATALOG["fleet_fusion"].load(out)
    assert [p for logs in fused.values() for doc in logs.values() for p in check("fusion", doc)] == []
    # warm: nothing re-runs
    code, text = cli("pipeline", "run", "--config", project / "pipelines" / "fleet-example.toml", "--out", out,
                     "--jobs", "1", *SMALL)
    assert code == 0 and "0 stage(s) ran" in text


@pytest.mark.parametrize("edit, words", [
    (("machines.csv", "M02,two-way", "M02,three-way"), "machines.csv, line 4, column 'design'"),
    (("tread.csv", "M01,left,2025-01-31", "M01,left,2025-13-31"), "tread.csv, line 3, column 'date'"),
    (("usage.csv", "M01,2025-02-28,", "M09,2025-02-28,"), "usage.csv, line 3, column 'machine'"),
])
def test_bad_fleet_file_refused_before_anything_is_written(project, tmp_path, edit, words):
    bad = tmp_path / "proj"
    shutil.copytree(project, bad)
    name, old, new = edit
    f = bad / "data" / "fleet-example" / name
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    out = tmp_path / "run"
    code, msg = cli("pipeline", "run", "--config", bad / "pipelines" / "fleet-example.toml", "--out", out, *SMALL)
    assert code == 2 and words in msg, msg
    lines = [ln for ln in msg.splitlines() if ln.startswith("feedmix: error")]
    assert len(lines) == 1 and "Traceback" not in msg
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("sets, words", [
    (["-S", 'fleet.machines="nope.csv"'], "fleet.machines = 'nope.csv': file not found"),
    (["-S", "fleet.samples=5"], "fleet.samples = 5 must lie in [10, 1,000,000]"),
    (["-S", "fleet.colour=1"], "unknown key fleet.colour"),
    (["-S", 'study.background="weekly"'], "study.background = 'weekly'"),
    (["-S", "bands.wear.k_a=[1e-3, 1e-5]"], "low must be below high"),
    (["-S", "bands.wear.exponent=[1, 2]"], "model-form choice"),
    (["-S", "wear.k_a=5e-3", "-S", "bands.wear.k_a=[1e-5, 1e-3]"], "lies outside its band"),
])
def test_bad_definition_refused(project, tmp_path, sets, words):
    code, msg = cli("pipeline", "run", "--config", project / "pipelines" / "fleet-example.toml", "--out",
                    tmp_path / "run", *sets)
    assert code == 2 and words in msg, msg


def test_fleet_on_dask_equals_local(project, tmp_path):
    """The per-machine fusion runs on Dask workers; the fleet's answer does not depend on the executor."""
    pytest.importorskip("dask.distributed")
    import pandas as pd
    from dask.distributed import LocalCluster

    from feedmix.pipeline import run

    definition = project / "pipelines" / "fleet-example.toml"
    sets = [s for s in SMALL if s != "-S"]
    run(definition, tmp_path / "local", sets, jobs=1, verbosity=-1)
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        run(definition, tmp_path / "dask", sets, verbosity=-1, executor="dask", scheduler=cluster.scheduler_address)
    for name in ("fleet_machines", "fleet_tyres", "fleet_posterior"):
        a, b = (pd.read_parquet(tmp_path / w / "datasets" / name) for w in ("local", "dask"))
        pd.testing.assert_frame_equal(a, b, obj=name)
