"""CLI: simulate writes Parquet with units and metadata; bad input gives one line and exit 2."""

import json

import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.datasets import read_metadata


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_simulate_writes_parquet_with_metadata(tmp_path):
    out = tmp_path / "sim.parquet"
    res = run("simulate", "--design", "two-way", "--duration", "3", "--rate", "20", "--set", "m=3500",
              "--out", str(out))
    assert res.exit_code == 0, res.output
    assert "two-way" in res.output and "slip energy" in res.output
    table = pq.read_table(out)
    assert table.num_rows == 61
    assert table.schema.field("x1").metadata[b"unit"] == b"m"
    assert table.schema.field("slip_power_1").metadata[b"unit"] == b"W"
    md = read_metadata(out)
    assert md["design"] == "two-way" and md["model"] == "paper" and md["contact"] == "tyre"  # the study's law
    assert md["params"]["m"] == 3500.0
    assert md["units"]["ddphi"] == "rad s^-2"
    assert md["feedmix_version"]


def test_simulate_with_config_and_custom_design(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[mixer]\nm = 3000\n[designs.balanced]\n"
                   "windings = [{mass_share = 0.5, radius = 0.3, phase = 0.0},"
                   " {mass_share = 0.5, radius = 0.3, phase = 3.141592653589793}]\n")
    out = tmp_path / "b.parquet"
    res = run("simulate", "--config", str(cfg), "--design", "balanced", "--duration", "2", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert read_metadata(out)["r_net"] < 1e-12


@pytest.mark.parametrize("args, pattern", [
    (["--set", "m2=-1"], "parameter 'm2': value -1.0 is out of range"),
    (["--set", "bogus=1"], "unknown parameter 'bogus'"),
    (["--design", "nope"], "unknown design 'nope'"),
    (["--duration", "-2"], "duration must be"),
    (["--contact", "rolling", "--set", "V=0"], "needs forward speed V > 0"),
    (["--config", "missing.toml"], "missing.toml: file not found"),
])
def test_simulate_bad_input_one_line_exit_2_no_file(tmp_path, args, pattern):
    out = tmp_path / "never.parquet"
    res = run("simulate", *args, "--out", str(out))
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and pattern in lines[0], res.output
    assert "Traceback" not in res.output
    assert not out.exists()
    assert not list(tmp_path.glob(".never*"))


def test_click_usage_error_is_exit_2():
    res = run("simulate", "--model", "wrong", "--out", "x.parquet")
    assert res.exit_code == 2


def test_paper_prints_table(tmp_path):
    res = run("paper", "--csv", str(tmp_path / "t.csv"))
    assert res.exit_code == 0, res.output
    assert "Fig. 4a" in res.output and "deviation" in res.output
    assert (tmp_path / "t.csv").read_text().count("\n") == 17


def test_wear_writes_tables_and_prints_claim_check(tmp_path):
    out = tmp_path / "w"
    res = run("wear", "--config", "pipelines/default.toml", "--samples", "12", "--jobs", "1", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert "durability gain" in res.output and "paper's +16-20 %" in res.output
    # the pipeline's layout: `feedmix report` can report on it once the report stage runs
    for name in ("wear", "tyres", "gain", "sensitivity"):
        assert pq.read_table(out / "datasets" / name / "part-0.parquet").num_rows > 0
    assert json.loads((out / "gain_summary.json").read_text())["n"] == 12
    assert "comparison" in json.loads((out / "wear_summary.json").read_text())
    assert pq.read_schema(out / "datasets" / "tyres" / "part-0.parquet").field("life_hours").metadata[b"unit"] == b"h"
    assert not (out / "report.html").exists()


@pytest.mark.parametrize("sets, pattern", [
    (["-S", "wear.k_a=-1"], "[wear]: parameter 'k_a': value -1.0 is out of range"),
    (["-S", "study.baseline=\"nope\""], "study.baseline = 'nope' is not a design"),
    (["-S", "duty_cycle.phases=[]"], "the phase list is empty"),
    (["-S", "bogus.x=1"], "unknown table 'bogus'"),
    (["-S", "study.seed=\"one\""], "study.seed = 'one' has the wrong type"),
    # 16 m for 0.016 m: refused as a unit slip, naming the unit the parameter is in
    (["-S", "wear.tread_depth=16"], "tread_depth: 16 m lies more than a factor 100 from 0.012-0.02 m: tread_depth is in m"),
])
def test_wear_bad_config_one_line_exit_2_nothing_written(tmp_path, sets, pattern):
    out = tmp_path / "w"
    res = run("wear", "--config", "pipelines/default.toml", *sets, "--samples", "4", "--out", str(out))
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and pattern in lines[0], res.output
    assert not out.exists()


def test_calibrate_command():
    res = run("calibrate", "data/tread_depths_example.csv", "--config", "pipelines/default.toml")
    assert res.exit_code == 0, res.output
    assert "k_a = " in res.output and "durability gain with the fitted k_a" in res.output


def test_calibrate_bad_file_names_line(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("tyre,hours,depth_mm\na,0,16\na,10,17\n")
    res = run("calibrate", str(f), "--config", "pipelines/default.toml")
    assert res.exit_code == 2
    assert "bad.csv, line 3, column 'depth_mm'" in res.output


def test_simulate_warns_and_exits_1_outside_the_law(tmp_path):
    # issue 12: eq. (7) as printed gives a negative slip energy; it is written, but said and marked
    out = tmp_path / "eq7.parquet"
    res = CliRunner().invoke(main, ["simulate", "--model", "paper-eq7", "--contact", "sine", "--out", str(out)])
    assert res.exit_code == 1
    assert "feedmix: warning: slip power goes negative" in res.output
    assert out.exists() and read_metadata(out)["warnings"]


def test_simulate_and_paper_take_the_tyre_law(tmp_path):
    out = tmp_path / "tyre.parquet"
    res = run("simulate", "--contact", "tyre", "--duration", "2", "--rate", "20", "--out", str(out))
    assert res.exit_code == 0, res.output
    md = read_metadata(out)
    assert md["contact"] == "tyre" and md["warnings"] == [] and md["units"]["tyre_force_1"] == "N"
    res = run("paper", "--contact", "tyre", "--duration", "5")
    assert res.exit_code == 0 and "Fig. 3a" in res.output


def test_fuse_contact_and_model_are_checked_choices(tmp_path):
    """An unknown law or model is a one-line usage error (exit 2) naming the option or the -S, nothing written."""
    log = tmp_path / "log.parquet"
    log.write_bytes(b"")                                  # never read: the arguments are refused first
    res = run("fuse", str(log), "--design", "baseline", "--sensor-height", "0.5", "--contact", "foo",
              "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and "'--contact'" in res.output
    res = run("fuse", str(log), "--design", "baseline", "--sensor-height", "0.5", "-S", "fusion.contact=foo",
              "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and "fusion.contact=foo" in res.output and "known laws" in res.output
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------ exit codes, --json, docs


def test_exit_codes_are_distinct_and_documented(monkeypatch):
    """0 done, 1 needs a look, 2 bad input, 3 internal error, 130 interrupted; README lists them all."""
    from pathlib import Path

    import feedmix.cli as cli

    assert cli.EXIT_CODES == {"ok": 0, "attention": 1, "bad_input": 2, "internal_error": 3, "interrupted": 130}
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    for code in cli.EXIT_CODES.values():
        assert f"| {code} |" in section, code

    def boom(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("feedmix.reproduction.reproduction_table", boom)
    res = run("paper", "--duration", "1")
    assert res.exit_code == 3, res.output
    assert "internal error" in res.output and "ZeroDivisionError" in res.output

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("feedmix.pipeline.run", interrupt)
    res = run("pipeline", "run", "--out", "unused")
    assert res.exit_code == 130 and "the next run resumes" in res.output


def test_pipeline_status_json_and_exit_1_when_out_of_date(tmp_path):
    res = CliRunner().invoke(main, ["pipeline", "status", "--config", "pipelines/default.toml", "--out",
                                    str(tmp_path / "none"), "--json"])
    assert res.exit_code == 1, res.output  # nothing ran yet: every stage out of date
    doc = json.loads(res.stdout)
    assert doc["feedmix_version"] and doc["up_to_date"] is False
    assert doc["definition"].endswith("default.toml")
    names = [s["name"] for s in doc["stages"]]
    assert names[:3] == ["simulate", "wear", "gain"] and all(not s["up_to_date"] for s in doc["stages"])


def test_calibrate_json():
    res = CliRunner().invoke(main, ["calibrate", "data/tread_depths_example.csv", "--config", "pipelines/default.toml",
                                    "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["calibration"]["k_a"] > 0 and doc["calibration"]["n"] > 0
    assert set(doc["comparison"]) >= {"gain", "share", "ratio"}


def test_docs_command_lists_and_prints_the_shipped_pages():
    res = run("docs")
    assert res.exit_code == 0 and "contact" in res.output and "fleet" in res.output
    res = run("docs", "docs/contact.md")  # the form the messages give
    assert res.exit_code == 0 and res.output.startswith("# The tyre contact law")
    res = run("docs", "nope")
    assert res.exit_code == 2 and "pages: contact" in res.output


def test_help_texts_name_no_docs_file():
    """An installed user has no docs/ folder: the help names `feedmix docs PAGE` instead."""
    import re

    from feedmix.cli import main as group

    def walk(cmd, path):
        yield path, cmd
        for name, sub in getattr(cmd, "commands", {}).items():
            yield from walk(sub, [*path, name])

    for path, _ in walk(group, []):
        if path == ["docs"]:  # its help explains that it takes the docs/NAME.md the messages name
            continue
        res = run(*path, "--help")
        assert res.exit_code == 0, path
        assert not re.search(r"docs/[a-z]+\.md", res.output.replace("docs/NAME.md", "")), (path, res.output)


def test_python_dash_m_feedmix(tmp_path):
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run([sys.executable, "-m", "feedmix", "--version"], capture_output=True, text=True, env=env,
                         cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.startswith("feedmix, version "), res.stderr


def test_config_name_prefers_the_local_pipelines_file(tmp_path, monkeypatch):
    (tmp_path / "pipelines").mkdir()
    (tmp_path / "pipelines" / "coupled.toml").write_text("[mixer]\nm = 3100\n")
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["paper", "--config", "coupled", "--duration", "0.5"])
    assert res.exit_code == 0, res.output
    assert "definition coupled -> pipelines/coupled.toml" in res.stderr


def test_pipeline_help_lists_every_stage_in_order():
    from feedmix.pipeline.stages import STAGE_NAMES

    res = run("pipeline", "--help")
    assert " -> ".join(STAGE_NAMES) in " ".join(res.output.split())


def test_help_of_every_command_imports_nothing_heavy():
    """``--help`` answers without importing numpy or feedmix beyond the CLI (issue 25: <= 0.3 s).

    A fresh interpreter, since this test process has imported everything already; the time itself depends on
    the machine's load, the imports do not.
    """
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from feedmix.cli import main\n"
        "cmds = [[], ['simulate'], ['paper'], ['ingest'], ['wear'], ['calibrate'], ['fuse'], ['report'],\n"
        "        ['pipeline'], ['pipeline', 'run'], ['pipeline', 'list'], ['pipeline', 'status']]\n"
        "for cmd in cmds:\n"
        "    try:\n"
        "        main(cmd + ['--help'])\n"
        "    except SystemExit as exc:\n"
        "        assert exc.code == 0, cmd\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'numba', 'scipy', 'pandas', 'pyarrow')\n"
        "               or (m.startswith('feedmix.') and m not in ('feedmix.cli', 'feedmix.errors')))\n"
        "print('HEAVY', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.splitlines()[-1] == "HEAVY []"
