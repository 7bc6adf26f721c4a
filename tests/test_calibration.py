"""Calibration of k_a on tread depths: recovers a known k_a; refuses bad files with line and column."""

import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from feedmix import wear as wm
from feedmix.calibration import fit_k_a
from feedmix.iotools import read_tread_csv
from feedmix.errors import InputFileError
from feedmix.wear import WearParams

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "data" / "tread_depths_example.csv"
K_A_EXAMPLE = 3e-4  # [mm^3/J] the k_a data/make_tread_example.py made the example with


def write(tmp_path, body, name="t.csv"):
    f = tmp_path / name
    f.write_text(body)
    return f


def test_fit_recovers_known_k_a(tmp_path):
    w = WearParams()
    rate, k_true = 1500.0, 3e-4
    slope = (wm.background_rate(w) + wm.slip_wear_rate(rate, w.replace(k_a=k_true))) * wm.HOUR
    rng = np.random.default_rng(11)
    lines = ["tyre,hours,depth_mm"]
    for tyre, d0 in (("a", 16.0), ("b", 15.8), ("c", 16.3)):
        for h in range(0, 2001, 200):
            lines.append(f"{tyre},{h},{(d0 * 1e-3 - slope * h) * 1e3 + rng.normal(0, 0.05):.3f}")
    fit = fit_k_a(read_tread_csv(write(tmp_path, "\n".join(lines))), rate, w)
    # 3 sigma: the noise is Gaussian with the residual level the fit estimates
    assert abs(fit.k_a - k_true) < 3 * fit.k_a_std
    assert fit.k_a_std < 0.1 * k_true
    assert fit.intercepts["b"] == pytest.approx(15.8e-3, abs=1e-4)


def test_shipped_example_is_marked_invented_and_fits():
    text = EXAMPLE.read_text()
    assert "INVENTED EXAMPLE" in text.splitlines()[0]
    assert "contact law tyre" in text  # made in the default study's physics (issue 22, item 4)
    data = read_tread_csv(EXAMPLE)
    assert len(data.hours) == 14


def test_calibrate_recovers_the_example_k_a_under_the_default_definition():
    """`feedmix calibrate` on the shipped example gives back the k_a it was made with (issue 22, item 4:
    the example was made with the sine law and gave 2.02e-3 +- 6.4e-5, 27 sigma off), names the law it
    fitted under, and warns that the contact laws disagree by more than its interval."""
    from feedmix.cli import main

    res = CliRunner().invoke(main, ["calibrate", str(EXAMPLE), "--config", str(ROOT / "pipelines" / "default.toml")])
    assert res.exit_code == 0, res.output
    k_a, sigma = map(float, re.search(r"k_a = (\S+) \+- (\S+) mm\^3/J \(1 sigma\)", res.output).groups())
    # 2 sigma: the file's depths are the wear model's line plus seeded Gaussian gauge noise (0.15 mm, rounded to
    # 0.1 mm: a further 0.03 mm uniform), and sigma is the fit's own standard error from the residuals, so an
    # unbiased fit lands inside 2 sigma for 95 % of seeds; the seed is fixed, so this is one fixed number
    # (0.43 sigma when written) and a law or background mismatch between generator and study (6.8x, 27 sigma
    # before) fails it
    assert abs(k_a - K_A_EXAMPLE) <= 2 * sigma, res.output
    assert "under the tyre contact law" in res.output and "background wear per distance" in res.output
    assert re.search(r"k_a by contact law: sine \S+, tyre \S+ \(the study's\)", res.output)
    assert "feedmix: warning: the contact laws disagree on k_a" in res.output
    assert "outside its study band" not in res.output


def _study():
    from feedmix.config import load_config
    from feedmix.study import Study

    return Study.from_config(load_config(ROOT / "pipelines" / "default.toml", ["sensors.logs=[]"]), with_bands=True)


def test_calibration_result_names_the_law_and_the_laws_spread():
    study = _study()
    cal = study.calibrate(read_tread_csv(EXAMPLE), laws=["sine", "tyre"])
    d = cal.to_dict()
    # the keys the pipeline's wear_summary.json had stay; the law, background and spread are added
    for key in ("k_a", "k_a_std", "slope", "slope_std", "intercepts", "residual_std", "dk_a_dL_bg", "n", "L_bg_hours"):
        assert key in d
    assert d["contact"] == "tyre" and d["background"] == "distance"
    assert set(d["k_a_by_law"]) == {"sine", "tyre"} and d["k_a_by_law"]["tyre"] == d["k_a"]
    # the sine law slides at standstill where the tyre law sticks: more wear work, so a smaller k_a
    assert d["k_a_by_law"]["sine"] < d["k_a"]
    assert d["law_spread"] == pytest.approx(d["k_a"] - d["k_a_by_law"]["sine"])
    assert d["law_spread_exceeds_sigma"] is True and d["law_spread"] > d["k_a_std"]
    assert d["k_a_band"] == [1e-5, 1e-3] and d["outside_band"] is False
    assert any("contact laws disagree" in w and "sine" in w and "tyre" in w for w in d["warnings"])


def test_calibrate_warns_when_k_a_is_outside_its_study_band(tmp_path):
    study = _study()
    lines = ["tyre,hours,depth_mm"]
    for tyre, d0 in (("a", 16.0), ("b", 15.9)):
        for h, wear_mm in ((0, 0.0), (300, 4.0), (600, 8.05), (900, 11.9)):  # about 1.3e-2 mm/h: far too fast
            lines.append(f"{tyre},{h},{d0 - wear_mm:.2f}")
    cal = study.calibrate(read_tread_csv(write(tmp_path, "\n".join(lines))))
    assert cal.fit.k_a > 1e-3 and cal.outside_band
    assert cal.k_a_by_law == {"tyre": cal.fit.k_a} and not cal.law_spread_exceeds_sigma  # no other law asked for
    assert [w for w in cal.warnings if "outside its study band 1e-05..0.001" in w]


@pytest.mark.parametrize("body, pattern", [
    ("tyre,hours\na,1\n", r"t.csv, line 1: missing column 'depth_mm'"),
    ("tyre,hours,depth_mm\n", r"t.csv, line 1: a header but no measurements"),
    ("tyre,hours,depth_mm\na,0,16\na,abc,15\n", r"t.csv, line 3, column 'hours': 'abc' is not a number"),
    ("tyre,hours,depth_mm\na,100,16\na,50,15\n", r"line 3, column 'hours': hours 50 do not increase for tyre 'a'"),
    ("tyre,hours,depth_mm\na,0,15\na,100,15.5\n", r"line 3, column 'depth_mm': depth 15.5 mm grows with use"),
    ("tyre,hours,depth_mm\na,0,15\nb,0,15\nb,100,14\n", r"tyre 'a' has one measurement"),
    ("", "no header and no data"),
])
def test_bad_tread_csv(tmp_path, body, pattern):
    with pytest.raises(InputFileError, match=pattern):
        read_tread_csv(write(tmp_path, body))


def test_missing_file():
    with pytest.raises(InputFileError, match="nope.csv: file not found"):
        read_tread_csv("nope.csv")
