"""The run-folder catalog and the stages' config slices: one place for paths, no read escapes the cache."""

from __future__ import annotations

import pandas as pd
import pytest

from feedmix.config import load_config
from feedmix.pipeline.catalog import CATALOG, CatalogError, outputs_of
from feedmix.pipeline.stages import STAGES, ConfigSlice, UndeclaredConfigRead, get_stage


def test_every_output_belongs_to_one_stage_and_stage_outputs_come_from_the_catalog():
    names = [s.name for s in STAGES]
    assert {e.stage for e in CATALOG.values()} == set(names)
    paths = [p for s in STAGES for p in s.outputs()]
    assert len(paths) == len(set(paths))  # no path written by two stages
    assert get_stage("wear").outputs() == outputs_of("wear") == ["datasets/wear", "datasets/tyres",
                                                                 "wear_summary.json"]


def test_upstream_is_derived_from_what_a_stage_reads():
    assert get_stage("wear").upstream == ("simulate",)
    assert get_stage("fuse").upstream == ("ingest",)
    assert get_stage("fleet").upstream == ("fleet_fuse",)
    assert get_stage("contact").upstream == ("simulate",)
    assert set(get_stage("report").upstream) == {"simulate", "wear", "gain", "contact", "ingest", "fuse", "fleet"}
    order = [s.name for s in STAGES]
    for st in STAGES:  # every stage runs after the ones it reads
        assert all(order.index(u) < order.index(st.name) for u in st.upstream), st.name


def test_table_and_partitions_round_trip(tmp_path):
    df = pd.DataFrame({"design": ["a", "b"], "tyre": [1, 3], "life_hours": [10.0, 20.0]})
    CATALOG["tyres"].save(tmp_path, df, {"stage": "wear"})
    pd.testing.assert_frame_equal(CATALOG["tyres"].load(tmp_path), df)
    ts = CATALOG["timeseries"]
    part = pd.DataFrame({"t": [0.0, 0.1], "x1": [0.0, 1.0]})
    ts.save(tmp_path, {("baseline", "paper"): (part, {"mass": 4000.0})}, {"stage": "simulate"})
    assert (tmp_path / "datasets/timeseries/design=baseline/phase=paper/part-0.parquet").is_file()
    loaded = ts.load(tmp_path)
    assert list(loaded) == [("baseline", "paper")]
    pd.testing.assert_frame_equal(loaded[("baseline", "paper")], part)


def test_missing_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(CatalogError, match="wear_summary.json: missing"):
        CATALOG["wear_summary"].load(tmp_path)


def test_a_stage_reading_an_undeclared_key_fails():
    cfg = load_config("pipelines/default.toml")
    view = ConfigSlice(cfg, ("wear.exponent", "study.model"), "simulate")
    assert view.wear.exponent == cfg.wear.exponent and view.study["model"] == "paper"
    with pytest.raises(UndeclaredConfigRead, match="reads wear.k_a without declaring it"):
        view.wear.k_a
    with pytest.raises(UndeclaredConfigRead, match="reads study.seed"):
        view.study["seed"]
    with pytest.raises(UndeclaredConfigRead, match=r"reads \[mixer\]"):
        view.params
    assert ConfigSlice(cfg, ("mixer",), "x").params is cfg.params  # a declared table comes whole


@pytest.mark.slow
def test_each_stage_runs_on_its_declared_slice_only(tmp_path):
    """The default run passes although every stage sees only what it declares (runner uses ConfigSlice)."""
    from feedmix.pipeline import run

    res = run("pipelines/default.toml", tmp_path, ["study.monte_carlo_samples=8", "study.timeseries_seconds=2.0"],
              jobs=1, verbosity=-1)
    assert {name: what for name, what, _ in res.stages} == {
        "simulate": "ran", "wear": "ran", "gain": "ran", "contact": "ran", "ingest": "ran", "fuse": "ran",
        "fleet_fuse": "skipped", "fleet": "skipped", "report": "ran"}  # fleet: tests/fleet/test_fleet_pipeline.py
