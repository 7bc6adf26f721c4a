"""The default run against its stored reference: the restructuring keeps every number.

The reference (tests/data/reference/default, made by make_reference.py there) was written
by the default pipeline before the study object and the run-folder catalog replaced the
stage bodies.  It is run from a frozen copy of that definition
(tests/data/reference/default/definition.toml: pipelines/default.toml as it was, the paper's
sine law, with its relative paths pointing to the same data, and, marked "[frozen copy]", the
settings whose defaults moved since: the background wear per operating hour, the uncertainty
study's parameters and the wear law's reference power; the example tread file and field log as frozen copies
beside it, since the examples were regenerated in the default study's physics), so the test follows the code, not
the default definition,
which moves on (its contact law, its tables).  Every summary
value and table cell must agree to 1e-9 relative: the same computation in another order may
differ in the last bits, nothing more.  The fused log is
compared to 1 %: the fusion is being reworked for non-stationary working days, and its
accuracy against the known truth is tested in tests/fusion.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from feedmix.pipeline import run

REF = Path(__file__).resolve().parents[1] / "data" / "reference" / "default"
RTOL = 1e-9


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("default")
    run(REF / "definition.toml", out, verbosity=-1)
    return out


def _close(ref, new, where, rtol=RTOL):
    """Every value of ``ref`` (recursively) is in ``new`` and equal (numbers to ``rtol``)."""
    if isinstance(ref, dict):
        assert isinstance(new, dict), where
        for k, v in ref.items():
            assert k in new, f"{where}.{k} missing"
            _close(v, new[k], f"{where}.{k}", rtol)
    elif isinstance(ref, list):
        assert isinstance(new, list) and len(new) == len(ref), where
        for i, (a, b) in enumerate(zip(ref, new)):
            _close(a, b, f"{where}[{i}]", rtol)
    elif isinstance(ref, bool) or ref is None or isinstance(ref, str):
        assert new == ref, f"{where}: {new!r} != {ref!r}"
    elif isinstance(ref, (int, float)):
        assert isinstance(new, (int, float)), where
        if math.isnan(ref):
            assert math.isnan(new), where
        else:
            assert new == pytest.approx(ref, rel=rtol, abs=1e-300), where
    else:  # pragma: no cover
        raise AssertionError(f"{where}: unexpected {type(ref)}")


def test_frozen_definition_is_the_papers_study():
    """The frozen copy keeps what the reference was made with: the sine law, the example tread file and field log."""
    import tomllib

    d = tomllib.loads((REF / "definition.toml").read_text())
    assert d["study"]["contact"] == "sine" and d["study"]["model"] == "paper" and d["study"]["background"] == "hours"
    assert (REF / d["calibration"]["tread_csv"]).is_file()
    assert all((REF / p).is_file() for p in d["sensors"]["logs"])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["wear_summary.json", "gain_summary.json"])
def test_summaries_equal_the_reference(default_run, name):
    ref = json.loads((REF / name).read_text())
    _close(ref, json.loads((default_run / name).read_text()), name)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["slip", "wear", "tyres", "gain", "sensitivity", "reproduction"])
def test_tables_equal_the_reference(default_run, name):
    ref = pd.read_parquet(REF / f"{name}.parquet")
    new = pd.read_parquet(default_run / "datasets" / name)
    if name == "gain":  # the one intended change: dotted columns renamed (wear.k_a -> wear_k_a), '' -> null
        ref = ref.rename(columns=lambda c: c.replace(".", "_"))
        assert (new["failure"].isna() == (ref["failure"] == "")).all()
        ref, new = ref.drop(columns="failure"), new.drop(columns="failure")
    assert list(ref.columns) == [c for c in new.columns if c in ref.columns]
    pd.testing.assert_frame_equal(new[list(ref.columns)], ref, check_dtype=False, check_categorical=False,
                                  rtol=RTOL)


@pytest.mark.slow
def test_series_equal_the_reference(default_run):
    import importlib.util

    # one definition of the statistics: the script that made the reference
    spec = importlib.util.spec_from_file_location("make_reference", REF.parent / "make_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    series_stats = mod.series_stats
    ref = json.loads((REF / "series_stats.json").read_text())
    _close(ref["timeseries"], series_stats(default_run, "timeseries"), "timeseries")
    _close(ref["fusion_summaries"], {p.stem: json.loads(p.read_text())["slip_energy_J"]
                                     for p in sorted((default_run / "fusion").glob("*.json"))}, "fusion", 1e-2)
