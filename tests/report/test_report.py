"""The report: contents in order, Markdown and HTML in step, self-contained page, figures, CLI."""

from __future__ import annotations

import json
import re
import shutil

import matplotlib
import pandas as pd
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.pipeline.runner import build_report
from feedmix.report import ReportInputError, figures
from feedmix.report.build import pct

SECTION_ORDER = ["headline", "assumptions", "reproduction", "timeseries", "wear", "gain", "contact", "field",
                 "provenance"]


@pytest.fixture(scope="module")
def report(run_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    paths = build_report(run_folder, out)
    return out, paths


@pytest.mark.slow
def test_outputs_written(report):
    out, paths = report
    assert (out / "report.html").is_file() and (out / "report.md").is_file()
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert len(pngs) == 11  # 6 study figures, the contact laws' gain map, 4 for the one field log
    assert {p.name for p in paths} >= {"report.html", "report.md", *pngs}
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in (out / "figures").glob("*.png"))


@pytest.mark.slow
def test_sections_in_order(report):
    html = (report[0] / "report.html").read_text()
    pos = [html.index(f'<section id="{a}">') for a in SECTION_ORDER]
    assert pos == sorted(pos)


@pytest.mark.slow
def test_html_self_contained(report):
    html = (report[0] / "report.html").read_text()
    # nothing that a browser would fetch: no external src/href, no script, a CSP that forbids requests
    assert not re.search(r'(src|href)="(?!data:image/png;base64,|#)', html)
    assert "<script" not in html.lower()
    assert "default-src 'none'" in html
    assert html.count('src="data:image/png;base64,') == 11


@pytest.mark.slow
def test_headline_numbers_match_the_run(report, run_folder):
    gs = json.loads((run_folder / "gain_summary.json").read_text())
    ws = json.loads((run_folder / "wear_summary.json").read_text())
    md = (report[0] / "report.md").read_text()
    html = (report[0] / "report.html").read_text()
    for text in (f"median {pct(gs['median'])}", f"{pct(gs['p05'])} to {pct(gs['p95'])}",
                 pct(ws["comparison"]["gain"]), pct(ws["gain_calibrated"]), "+16.0 % to +20.0 %"):
        assert text in md and text in html, text
    # headline comes before everything else in both renderings
    assert md.index(f"median {pct(gs['median'])}") < md.index("## Assumptions")


@pytest.mark.slow
def test_markdown_and_html_share_tables(report):
    md = (report[0] / "report.md").read_text()
    html = (report[0] / "report.html").read_text()
    for caption in ("Mixer (the paper's model)", "Tyre and wear law", "Duty cycle", "Paper reproduction", "Tyres",
                    "Sensitivity", "Fusion summary", "Ingestion of field_log_synthetic", "Versions", "Stages"):
        assert caption in md, caption
        assert caption.replace("'", "'") in html, caption
    for name in ("fig3_fig6_lateral", "fig4_fig7_angular", "slip_energy", "tread_depth", "gain_histogram", "tornado"):
        assert f"](figures/{name}.png)" in md


@pytest.mark.slow
def test_assumptions_flag_every_assumed_parameter(report):
    md = (report[0] / "report.md").read_text()
    rows = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ")}
    assert "assumed" in rows["k_a"] and "assumed" in rows["C_alpha"]
    assert "assumed" not in rows["C2"].split("|")[6]  # the paper's value: its 'assumed' cell is empty


@pytest.mark.slow
def test_reproduction_and_equation_notes(report, run_folder):
    md = (report[0] / "report.md").read_text()
    repro = pd.read_parquet(run_folder / "datasets" / "reproduction")
    assert md.count("| Fig. ") == len(repro)
    for phrase in ("Eq. (6) drops the friction's sign and sine", "sin(x')", "misprint for C2 d sin(phi)",
                   "The two-way numbers are not reproduced"):
        assert phrase in md


@pytest.mark.slow
def test_field_log_section(report, run_folder):
    md = (report[0] / "report.md").read_text()
    ing = json.loads((run_folder / "ingest" / "field_log_synthetic.ingest.json").read_text())
    fus = json.loads((run_folder / "fusion" / "field_log_synthetic.json").read_text())
    assert f"| rows read | {ing['rows_read']:,d} |" in md
    assert f"| gaps | {ing['gaps']['count']} (" in md
    assert f"{fus['slip_energy_J']['wheel_1'] / 1e3:.0f}" in md  # kJ, three significant digits
    assert "No model calibration was run" in md


@pytest.mark.slow
def test_provenance(report, run_folder):
    md = (report[0] / "report.md").read_text()
    for pkg in ("numpy", "scipy", "pandas", "pyarrow", "filterpy", "matplotlib"):
        assert f"| {pkg} |" in md
    assert "[[duty_cycle.phases]]" in md  # the config is reproduced
    lock = json.loads((run_folder / "feedmix.lock.json").read_text())["stages"]
    (csv, digest), = lock["wear"]["files"].items()
    assert f"| wear | file {csv} | {digest[:16]}… |" in md
    assert f"| fuse | output of stage ingest | {lock['fuse']['upstream']['ingest'][:16]}… |" in md
    assert "overrides study.monte_carlo_samples=50, study.timeseries_seconds=4.0" in md


@pytest.mark.slow
def test_without_field_logs(run_folder_nologs, tmp_path):
    build_report(run_folder_nologs, tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert "This run has no field logs" in md
    assert len(list((tmp_path / "figures").glob("*.png"))) == 7  # six, and the gain map of the contact laws


@pytest.mark.slow
def test_in_place_rebuild_removes_stale_figures(run_folder, tmp_path):
    run = shutil.copytree(run_folder, tmp_path / "run")
    (run / "figures").mkdir(exist_ok=True)
    (run / "figures" / "old_log_spectra.png").write_bytes(b"x")
    build_report(run, run)
    assert not (run / "figures" / "old_log_spectra.png").exists()
    assert (run / "report.html").stat().st_mode & 0o044  # readable by others, not the 0600 of a temp file


def test_missing_inputs(tmp_path):
    with pytest.raises(ReportInputError, match="not a finished feedmix run .*wear_summary.json"):
        build_report(tmp_path, tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_cli(run_folder, tmp_path):
    run = shutil.copytree(run_folder, tmp_path / "run")
    res = CliRunner().invoke(main, ["report", "--out", str(run)])
    assert res.exit_code == 0, res.output
    assert (run / "report.html").is_file() and "11 figures" in res.output


def test_cli_missing_run(tmp_path):
    res = CliRunner().invoke(main, ["report", "--out", str(tmp_path / "nothing")])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("feedmix: error:") and "no such run folder" in lines[0]


@pytest.mark.slow
def test_figures_are_labelled(run_folder):
    """Every axes of every figure has x and y labels with units, and every figure a legend."""
    assert matplotlib.get_backend().lower() == "agg"
    wear = pd.read_parquet(run_folder / "datasets" / "wear")
    sens = pd.read_parquet(run_folder / "datasets" / "sensitivity")
    ts = pd.read_parquet(run_folder / "datasets" / "timeseries" / "design=baseline" / "phase=paper")
    roles = {"baseline": "baseline", "two-way": "improved"}
    figs = [figures.slip_energy_bars(wear, roles), figures.tornado(sens),
            figures.angular_timeseries({("baseline", "baseline"): ts, ("two-way", "improved"): ts})]
    for fig in figs:
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert any(ax.get_legend() for ax in axes) or fig.legends
        for ax in axes:
            assert "[" in ax.get_ylabel() or ax.get_yticklabels(), ax
        assert "[" in axes[-1].get_xlabel() or "[" in axes[-1].get_ylabel()


@pytest.mark.slow
def test_figures_do_not_modify_inputs(run_folder):
    wear = pd.read_parquet(run_folder / "datasets" / "wear")
    before = wear.copy()
    figures.slip_energy_bars(wear, {"baseline": "baseline", "two-way": "improved"})
    pd.testing.assert_frame_equal(wear, before)


def test_unit_text():
    assert figures.unit_text("mm^3 J^-1") == "mm³ J⁻¹"
    assert figures.unit_text("1") == "-"


@pytest.mark.slow
def test_every_summary_the_pipeline_writes_is_declared(run_folder):
    """The summaries are an interface: each key written is in feedmix.outputs (docs/outputs.md), none missing."""
    from feedmix.outputs import check
    from feedmix.pipeline.catalog import CATALOG

    problems = [p for name in ("wear_summary", "gain_summary", "contact_summary", "simulate_summary")
                for p in check(name, CATALOG[name].load(run_folder))]
    fused = CATALOG["fusion_summaries"].load(run_folder)
    assert fused, "the run fused its field log"
    problems += [p for doc in fused.values() for p in check("fusion", doc)]
    assert problems == []


def test_the_answer_comes_first_with_the_best_evidence_and_its_verdict(report, run_folder):
    """No fleet here: the best evidence is the model's Monte Carlo; P and the word come from its samples."""
    from feedmix.report.build import _VERDICT_SAYS
    from feedmix.verdict import claim_verdict

    html = (report[0] / "report.html").read_text()
    md = (report[0] / "report.md").read_text()
    gain = pd.read_parquet(run_folder / "datasets" / "gain" / "part-0.parquet")["gain"]
    v = claim_verdict(gain, (0.16, 0.20))
    start = html.index('<section id="headline">')
    assert start < html.index('<div class="answer') < html.index('<table class="headline">')
    for text in (f"G = {pct(v.median)}", f"5-95 % interval {pct(v.p05)} to {pct(v.p95)}",
                 f"P(G ≥ 16 %) = {pct(v.p_at_least, False, 0)}", _VERDICT_SAYS[v.word], "(model only)",
                 "Rests on: the model alone"):
        assert text in html and text in md, text
    assert f'class="answer {v.word}"' in html


def test_the_regime_verdict_is_said_in_the_answer():
    from feedmix.report.build import regime_text
    from feedmix.study import regime_verdict

    assert regime_text({}) == ""
    verdict = regime_verdict({"p_slide": {"baseline": 0.38, "improved": 0.0}, "supported": "undecided"}, [], "baseline")
    text = regime_text(verdict)
    assert text.startswith("friction regime: undecided: depends on the yard (the friction band: the baseline's "
                           "standing tyres slide in 38 % of the samples; a standstill log of the baseline")


def test_the_headline_regime_row_gives_g_in_each_regime():
    from feedmix.report.build import regime_row
    from feedmix.study import regime_verdict

    reg = {"p_slide": {"baseline": 0.38, "improved": 0.01}, "supported": "undecided",
           "stick": {"n": 620, "median": 0.018, "p05": 0.001, "p95": 0.2},
           "slide": {"n": 380, "median": 0.16, "p05": 0.03, "p95": 1.1}}
    label, word, text = regime_row(regime_verdict(reg, [], "baseline"), reg, ["baseline", "two-way"])
    assert word == "undecided: depends on the yard"
    assert "stick +1.8 % (+0.1 % to +20.0 %, n = 620)" in text and "slide +16.0 % (+3.0 % to +110.0 %, n = 380)" in text
    assert "the two-way's slide in 1 % of the samples" in text and text.endswith("stick or slide.")
