"""feedmix export and diff: a run's tables with units in the headers, two runs side by side."""

from __future__ import annotations

import datetime as dt
import json

import pandas as pd
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.pipeline.catalog import CATALOG


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two small study runs that differ in k_a only."""
    root = tmp_path_factory.mktemp("export")
    for name, k_a in (("a", "1e-4"), ("b", "2e-4")):
        res = CliRunner().invoke(main, ["wear", "--config", "pipelines/default.toml", "--samples", "4", "--jobs", "1",
                                        "-S", f"wear.k_a={k_a}", "--out", str(root / name), "--json"])
        assert res.exit_code == 0, res.output
        (root / f"{name}.stdout").write_text(res.stdout)
    return root


@pytest.mark.slow
def test_wear_json_is_the_run_folders_summaries(runs):
    doc = json.loads((runs / "a.stdout").read_text())  # standard output holds the JSON object only
    assert doc["feedmix_version"] and doc["gain_summary"]["n"] == 4
    assert doc["wear_summary"] == json.loads((runs / "a" / "wear_summary.json").read_text())
    assert {t["design"] for t in doc["tyres"]} == {"baseline", "two-way"}


@pytest.mark.slow
def test_export_csv_has_units_in_the_headers_and_dates_as_dates(runs, tmp_path):
    run = tmp_path / "run"
    import shutil

    shutil.copytree(runs / "a", run)
    tyres = pd.DataFrame({"machine": ["M01"], "tyre": ["left"], "remaining_hours": [812.5],
                          "replacement_date": [dt.date(2027, 3, 1)]})
    CATALOG["fleet_tyres"].save(run, tyres, {})  # a fleet table beside the study's (the fleet stage's layout)
    res = cli("export", run, "--out", tmp_path / "x")
    assert res.exit_code == 0, res.output
    head = (tmp_path / "x" / "tyres.csv").read_text().splitlines()[0].split(",")
    assert "life_hours [h]" in head and "slip_energy_day [J]" in head and "gain [-]" in head and "design" in head
    fleet = pd.read_csv(tmp_path / "x" / "fleet_tyres.csv")
    assert list(fleet.columns) == ["machine", "tyre", "remaining_hours [h]", "replacement_date"]
    assert fleet["replacement_date"].iloc[0] == "2027-03-01"
    assert not (tmp_path / "x" / "fleet_machines.csv").exists()  # not written by this run: not exported


@pytest.mark.slow
def test_export_xlsx_without_openpyxl_says_how_to_get_it(runs, tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_openpyxl(name, *a, **k):
        if name == "openpyxl":
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_openpyxl)
    res = cli("export", runs / "a", "--format", "xlsx", "--out", tmp_path / "x")
    assert res.exit_code == 2 and 'pip install "feedmix[xlsx]"' in res.output
    assert not (tmp_path / "x").exists()


def test_export_refuses_a_folder_that_is_no_run(tmp_path):
    res = cli("export", tmp_path, "--out", tmp_path / "x")
    assert res.exit_code == 2 and "not a finished run folder" in res.output


@pytest.mark.slow
def test_diff_shows_the_definition_change_beside_the_headline(runs):
    res = cli("diff", runs / "a", runs / "b", "--json")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["definition"] == {"wear.k_a": [1e-4, 2e-4]}
    a, b = d["headline"]["gain at the defaults"]
    assert b > a  # a higher abradability: a larger mixer share of the wear, a larger gain
    text = cli("diff", runs / "a", runs / "b").output
    assert "wear.k_a" in text and "gain at the defaults" in text
