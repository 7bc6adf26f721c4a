"""Model against measurement (spectra, slip energy) and the likelihood fit of C2 and f (issue 5, item 8)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.datasets import write_parquet
from feedmix.fusion import FusionSettings, compare_with_model, fuse
from feedmix.fusion.likelihood import identification
from feedmix.fusion.synthetic import synthetic_log
from feedmix.params import MixerParams


@pytest.fixture(scope="module")
def case():
    p = MixerParams()
    log, truth = synthetic_log(p, "two-way", 60.0, sensor_height=0.5, seed=2)
    settings = FusionSettings(sensor_height=0.5)
    return p, log, truth, settings, fuse(log, p, "two-way", settings)


def test_compare_with_model_spectra_peak_at_auger_frequency(case):
    p, log, truth, settings, res = case
    cm = compare_with_model(log, res, p, "two-way", settings)
    f = cm["frequency"]
    low = f < 1.5  # below the angular mode (3.1 Hz)
    f_meas = f[low][np.argmax(cm["psd_measured"][low])]
    f_sim = f[low][np.argmax(cm["psd_simulated"][low])]
    # Welch bins of 1/20.48 Hz: both peaks in the auger's bin (0.4997 Hz)
    assert f_meas == f_sim
    assert abs(f_meas - p.omega / (2 * np.pi)) <= f[1] - f[0]
    assert cm["slip_energy_fused"].shape == (2,) and cm["slip_energy_simulated"].shape == (2,)
    assert np.all(cm["slip_energy_simulated"] > 0)


def test_identification_says_why_a_fit_is_not_identified():
    good = np.array([[400.0, 20.0], [20.0, 100.0]])          # covariance [[100, -20], [-20, 400]] / 39600
    ok, reasons, sd, corr = identification(False, good, True)
    assert ok and reasons == [] and corr == pytest.approx(-0.1)
    assert sd == pytest.approx(np.sqrt([100.0 / 39600.0, 400.0 / 39600.0]))
    assert identification(True, good, True)[1] == ["the optimum lies on a search bound"]
    assert identification(False, good, False)[1] == ["the optimiser did not converge"]
    # a ridge: the data fix a combination (C2 f, say), not each
    ridge = np.array([[100.0, 99.9], [99.9, 100.0]])
    ok, reasons, _, corr = identification(False, ridge, True)
    assert not ok and abs(corr) > 0.99 and any("correlated" in r for r in reasons)
    # a flat likelihood: relative std above MAX_REL_STD (1-sigma over half the value)
    ok, reasons, sd, _ = identification(False, np.diag([1.0, 400.0]), True)
    assert not ok and sd[0] == pytest.approx(1.0) and any("relative standard deviation" in r for r in reasons)
    ok, reasons, sd, _ = identification(False, np.diag([-1.0, 400.0]), True)
    assert not ok and np.all(np.isinf(sd)) and any("not curved" in r for r in reasons)


@pytest.mark.slow
def test_calibration_not_identified_is_not_applied(case, tmp_path):
    # On the simulator's logs the fit of C2 and f runs to a search bound (one accelerometer at one forcing
    # frequency fixes the hopper's response there, not C2 and f separately): it must not be used.
    p, log, truth, settings, plain = case
    res = fuse(log, p, "two-way", settings, calibrate=True)
    c = res.summary["calibration"]
    assert set(c["params"]) == {"C2", "f"} and set(c["std"]) == {"C2", "f"}
    assert c["success"] is False and c["identified"] is False and c["used"] is False
    assert "search bound" in c["not_identified_because"] and "not identif" in c["message"]
    assert c["params_used"] == {"C2": p.C2, "f": p.f} and c["params"] != c["params_used"]
    assert "fit_not_identified" in res.summary["warning_kinds"] and "fit_not_identified" in res.summary["checks_failed"]
    # the configured parameters are what was fused: the same result as without --calibrate
    assert res.summary["slip_energy_J"] == plain.summary["slip_energy_J"]
    assert np.isfinite(c["log_likelihood"])
    # the command: warning, exit 1, and fusion.json says so (the documented keys kept, new ones added)
    path = tmp_path / "log.parquet"
    write_parquet(log, path, {"t": "s", "acc_lat": "m s^-2"})
    out = tmp_path / "out"
    run = CliRunner().invoke(main, ["fuse", str(path), "--design", "two-way", "--sensor-height", "0.5", "--calibrate",
                                    "--contact", settings.contact, "--out", str(out)])
    assert run.exit_code == 1, run.output
    assert "feedmix: warning: the likelihood fit of C2 and f is not identified" in run.output
    assert f"uses the configured C2 = {p.C2:.6g} N/m and f = {p.f:.6g}" in run.output
    js = json.loads((out / "fusion.json").read_text())
    cal = js["calibration"]
    assert {"params", "std", "start", "log_likelihood", "success", "message", "used"} <= set(cal)
    assert cal["used"] is False and cal["identified"] is False and cal["params_used"] == {"C2": p.C2, "f": p.f}
    assert "fit_not_identified" in js["checks_failed"]
    assert js["slip_energy_J"] == plain.summary["slip_energy_J"]


def test_spectrum_bridges_dropped_samples_but_not_gaps():
    from feedmix.fusion.model_comparison import _fill_short_holes, _psd
    rate = 50.0
    t = np.arange(3000) / rate
    x = np.sin(2 * np.pi * 0.5 * t)
    holed = x.copy()
    holed[[400, 1500, 1501]] = np.nan               # dropped samples (not valid after ingest)
    filled = _fill_short_holes(holed)
    assert np.all(np.isfinite(filled))
    # linear interpolation over one or two samples of a 0.5 Hz line: error below (omega dt)^2 / 8 ~ 5e-4 of A
    assert np.max(np.abs(filled - x)) < 5e-4
    f, p = _psd(holed, rate, 1024)
    assert p is not None and f[np.argmax(p)] == pytest.approx(0.5, abs=rate / 1024)
    gap = x.copy()
    gap[1000:1010] = np.nan                          # a real gap stays a gap
    assert np.isnan(_fill_short_holes(gap)[1000:1010]).all()
