"""A small, quick version of the default pipeline for the runner's tests."""

import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# small Monte Carlo and short example series: the wiring is tested here, the numbers elsewhere
SMALL = ["study.monte_carlo_samples=16", "study.timeseries_seconds=4.0",
         # a 2 x 2 gain map: the contact stage's wiring, not its 81 days (tests/test_study.py has the numbers)
         "study.gain_map_points=2",
         # the fusion's model-form and parameter variants cost 3/4 of a fused log (8 of 10 s): tests/fusion has them
         "fusion.model_uncertainty=false",
         # the calibration path: the default itself names no tread readings
         'calibration.tread_csv="../data/tread_depths_example.csv"']


@pytest.fixture
def project(tmp_path):
    """A copy of pipelines/ and data/ in a temporary folder (so inputs can be changed)."""
    for name in ("pipelines", "data"):
        shutil.copytree(ROOT / name, tmp_path / name)
    return tmp_path


def quick(project, out, *sets, **kw):
    """The small definition run on one process, quietly."""
    from feedmix.pipeline import run

    return run(project / "pipelines" / "default.toml", out, [*SMALL, *sets], jobs=1, verbosity=-1, **kw)


@pytest.fixture(scope="session")
def _done_once(tmp_path_factory):
    """One run of the small definition, made once for every test that starts from a finished run."""
    base = tmp_path_factory.mktemp("done")
    for name in ("pipelines", "data"):
        shutil.copytree(ROOT / name, base / name)
    return base, quick(base, base / "run")


@pytest.fixture
def done(_done_once, tmp_path):
    """``(project, run folder, the run's result)``: a copy of the finished run in the test's own folder.

    A copy, since the tests change inputs and outputs; the run's cache does not depend on where the
    project lies (tests/pipeline/test_safety.py checks that), so the copy is as up to date as the run.
    """
    base, first = _done_once
    shutil.copytree(base, tmp_path, dirs_exist_ok=True, symlinks=True)
    return tmp_path, tmp_path / "run", first
