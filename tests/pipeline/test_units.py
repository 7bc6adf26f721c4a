"""Every numeric column of every dataset a run writes carries one unit: in the file and in memory."""

from __future__ import annotations

import datetime as dt

import pandas as pd
import pyarrow.parquet as pq
import pytest

from feedmix.pipeline.catalog import CATALOG, PART
from fleet.test_fleet_pipeline import SMALL, cli, project  # noqa: F401  (the small fleet twin's project fixture)


@pytest.fixture(scope="module")
def fleet_run(project, tmp_path_factory):  # noqa: F811
    """A small fleet run with the default's field log as well: every table and partitioned entry written."""
    out = tmp_path_factory.mktemp("units") / "run"
    code, text = cli("pipeline", "run", "--config", project / "pipelines" / "fleet-example.toml", "--out", out,
                     "--jobs", "1", *SMALL, "-S", 'sensors.logs=["../data/field_log_synthetic.csv"]',
                     "-S", "fusion.sensor_height=0.5")
    assert code == 0, text
    return out


def _files(entry, root):
    if entry.kind == "table":
        return [entry.location(root) / PART]
    return [entry.partition_dir(root, key) / PART for key in entry.keys(root)]


@pytest.mark.slow
def test_every_numeric_column_of_every_dataset_has_one_unit(fleet_run):
    tables = [e for e in CATALOG.values() if e.kind in ("table", "partitioned")]
    problems = []
    for entry in tables:
        files = _files(entry, fleet_run)
        assert files, f"{entry.name}: not written by the run, so its units are not checked"
        for path in files[:2]:  # the partitions of one entry share their columns
            schema = pq.read_schema(path)
            df = pd.read_parquet(path)
            for f in schema:
                unit = (f.metadata or {}).get(b"unit", b"").decode()
                numeric = pd.api.types.is_numeric_dtype(df[f.name]) and not pd.api.types.is_bool_dtype(df[f.name])
                if numeric and not unit:
                    problems.append(f"{entry.name}.{f.name}: no unit")
                if " or " in unit or "(" in unit:
                    problems.append(f"{entry.name}.{f.name}: unit {unit!r} is not one unit")
                if df.attrs.get("units", {}).get(f.name, "") != unit:  # units in memory: the same as the field's
                    problems.append(f"{entry.name}.{f.name}: attrs unit differs from the file's")
    assert problems == []


@pytest.mark.slow
def test_fleet_dates_are_dates_and_L_bg_has_the_runs_unit(fleet_run):
    tyres = CATALOG["fleet_tyres"].location(fleet_run) / PART
    schema = pq.read_schema(tyres)
    for name in ("last_reading", "replacement_date"):
        assert str(schema.field(name).type) == "date32[day]", name
    df = pd.read_parquet(tyres)
    assert isinstance(df["last_reading"].iloc[0], dt.date)
    post = pq.read_schema(CATALOG["fleet_posterior"].location(fleet_run) / PART)
    # fleet-example.toml sets study.background = "distance": the background life per km
    assert post.field("L_bg").metadata[b"unit"] == b"km"
