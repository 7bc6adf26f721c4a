"""Small run folders for the report's tests, written by the pipeline itself (one layout: the catalog's).

Sizes are cut down so the folders build in seconds: Monte Carlo n = 50 (20 without logs),
4 s windows on each phase; the default definition's synthetic field log is fused.  The gain map,
the fusion and the whole report are what these tests read, so the folders keep them; a test that
reads a folder is marked ``slow`` (building one costs about 40 s of CPU, more than the fast subset
``pytest -m "not slow"`` can spend on it).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from feedmix.pipeline import run

ROOT = Path(__file__).resolve().parents[2]
LOG_STEM = "field_log_synthetic"


def build_run(root: Path, with_logs: bool = True, mc_samples: int = 50) -> Path:
    """Run the default pipeline, cut down, into ``root``; return ``root``."""
    sets = [f"study.monte_carlo_samples={mc_samples}", "study.timeseries_seconds=4.0",
            'calibration.tread_csv="../data/tread_depths_example.csv"']  # the calibration path
    if not with_logs:
        sets.append("sensors.logs=[]")
    run(ROOT / "pipelines" / "default.toml", root, sets, jobs=1, verbosity=-1)
    return root


@pytest.fixture(scope="session")
def run_folder(tmp_path_factory) -> Path:
    """A finished run folder with a fused field log (read-only for the tests: copy it to write)."""
    return build_run(tmp_path_factory.mktemp("run"))


@pytest.fixture(scope="session")
def run_folder_nologs(tmp_path_factory) -> Path:
    """A run folder without field logs."""
    return build_run(tmp_path_factory.mktemp("run_nologs"), with_logs=False, mc_samples=20)
