"""Fusion with the tyre contact law: the stuck-patch filter model, its micro-slip loss, sliding stretches."""

import numpy as np
import pytest

from feedmix import dynamics as dyn
from feedmix.fusion import FusionSettings, fuse
from feedmix.fusion.slip_power import expected_patch_power
from feedmix.fusion.synthetic import AccelNoise, synthetic_log
from feedmix.params import MixerParams

from .conftest import H

#: every test fuses a tyre-law log (about 5 s each)
pytestmark = pytest.mark.slow

#: A standing mixer (the tyre law's stuck patch holds at V = 0).
STANDING = MixerParams().replace(V=0.0)


def _law(p=STANDING):
    return dyn.ContactLaw.from_params(p, "tyre")


def test_stuck_patch_power_is_the_tyre_laws_loss():
    """From (e, de/dt) the stuck-patch power equals F u of the implicit tyre law at (e, v), below breakaway."""
    law = _law()
    rng = np.random.default_rng(3)
    e = rng.uniform(-0.025, 0.025, 400)          # up to ~0.85 mu N of deflection force
    v = rng.uniform(-0.08, 0.08, 400)
    force, u = law.patch(e, v)
    keep = np.abs(force) < 0.95 * law.fk          # the cap on rho q / (1 - q) acts only at breakaway
    edot = v - u
    p, _, _ = law.stuck_power(e[keep], edot[keep])
    # both are closed forms of the same relations; 1e-9 relative is rounding of the implicit solve
    np.testing.assert_allclose(p, (force * u)[keep], rtol=1e-9, atol=1e-9 * law.fk * 0.08)
    assert np.all(p >= 0.0)


def test_stuck_patch_power_slopes_match_finite_differences():
    law = _law()
    e = np.array([0.004, 0.012, -0.02, 0.022, -0.006])
    edot = np.array([0.03, 0.05, -0.02, 0.01, -0.07])
    _, pe, pv = law.stuck_power(e, edot)
    h = 1e-8
    # central differences of a smooth function: error ~ h^2 P''' ~ 1e-7 relative
    fe = (law.stuck_power(e + h, edot)[0] - law.stuck_power(e - h, edot)[0]) / (2 * h)
    fv = (law.stuck_power(e, edot + h)[0] - law.stuck_power(e, edot - h)[0]) / (2 * h)
    np.testing.assert_allclose(pe, fe, rtol=1e-5)
    np.testing.assert_allclose(pv, fv, rtol=1e-5)


def test_expected_patch_power_tends_to_the_power_at_the_mean():
    law = _law()
    e, edot = np.array([0.01, -0.015]), np.array([0.04, -0.03])
    p, _, _ = law.stuck_power(e, edot)
    mean, sd = expected_patch_power(e, edot, np.zeros(2), np.zeros(2), np.zeros(2), law)
    np.testing.assert_allclose(mean, p, rtol=1e-12)
    np.testing.assert_allclose(sd, 0.0, atol=1e-9)


@pytest.fixture(scope="module", params=["baseline", "two-way"])
def standing_tyre_log(request):
    """120 s of a standing mixer simulated with the tyre law, f = 0.5: both designs stick (margins 1.25, 2.5)."""
    log, truth = synthetic_log(STANDING, request.param, 120.0, rate=100.0, sensor_height=H, noise=AccelNoise(),
                               seed=5, contact="tyre")
    res = fuse(log, STANDING, request.param, FusionSettings(sensor_height=H, contact="tyre"))
    return request.param, res, truth


def test_tyre_fusion_recovers_the_micro_slip_energy(standing_tyre_log):
    design, res, truth = standing_tyre_log
    s = res.summary
    true = truth["slip_energy"]
    est = np.array([s["slip_energy_J"]["wheel_1"], s["slip_energy_J"]["wheel_3"]])
    sd = np.array([s["slip_energy_std_J"]["wheel_1"], s["slip_energy_std_J"]["wheel_3"]])
    # issue's bar: within 5 % over the log, the truth inside 3 reported sigma
    # (measured +0.7 % baseline, +1.5 % two-way at seed 5: the posterior's spread of de/dt over the stuck model)
    assert np.all(np.abs(est / true - 1.0) < 0.05), (design, est, true)
    assert np.all(np.abs(est - true) <= 3.0 * sd), (design, est, true, sd)
    assert abs(s["unbalance_force_N"]["mean"] / truth["unbalance_force"] - 1.0) < 0.02


def test_tyre_fusion_reports_no_sliding_below_breakaway(standing_tyre_log):
    design, res, _ = standing_tyre_log
    patch = res.summary["tyre_patch"]
    assert patch["sliding_fraction"] == 0.0
    assert "patch_sliding" not in res.summary["warning_kinds"]
    # the stuck patch's demand: 0.82 mu N (baseline) and 0.41 mu N (two-way) in the simulator
    assert patch["peak_demand_ratio"] < 1.0
    assert {r["filter_contact"] for r in res.summary["segments"]} == {"tyre"}


def test_sine_variant_is_contradicted_by_the_declared_unbalance(standing_tyre_log):
    """The sine law takes the tyre's log with ~64 % of the declared unbalance: listed, not in the spread."""
    _, res, _ = standing_tyre_log
    rows = {(v["model"], v["contact"]): v for v in res.summary["uncertainty"]["variants"]}
    sine = rows[("paper", "sine")]
    assert sine["unbalance_vs_design"] < 0.7
    assert "contradicted by the declared design" in sine["excluded"]
    assert res.summary["uncertainty"]["anchored_by_design"]


def test_sliding_above_breakaway_is_flagged():
    """Baseline at f = 0.3 breaks loose (breakaway below f = 0.375): flagged, exit-1 kind, never silent."""
    p = STANDING.replace(f=0.3)
    log, truth = synthetic_log(p, "baseline", 60.0, rate=100.0, sensor_height=H, noise=AccelNoise(), seed=6,
                               contact="tyre")
    res = fuse(log, p, "baseline", FusionSettings(sensor_height=H, contact="tyre", model_uncertainty=False))
    patch = res.summary["tyre_patch"]
    assert patch["sliding_fraction"] > 0.2
    assert patch["n_sliding_stretches"] > 10           # once or twice per auger turn (0.5 Hz)
    assert "patch_sliding" in res.summary["checks_failed"]


def test_driving_runs_take_the_rolling_law():
    """The stuck patch holds at standstill only: a driving log is fused with rolling and says so."""
    p = MixerParams()                                   # V = 1.4 m/s
    log, _ = synthetic_log(p, "baseline", 60.0, rate=100.0, sensor_height=H, noise=AccelNoise(), seed=7)
    log["V"] = p.V
    res = fuse(log, p, "baseline", FusionSettings(sensor_height=H, contact="tyre", model_uncertainty=False))
    assert {r["filter_contact"] for r in res.summary["segments"] if r["motion"] == "driving"} == {"rolling"}
    assert "tyre_driving" in res.summary["warning_kinds"]
    assert res.summary["tyre_patch"]["driving_runs_law"] == "rolling"


def test_a_sine_fusion_of_a_tyre_log_names_the_law_the_declared_unbalance_fits(standing_tyre_log):
    design, _, _ = standing_tyre_log
    log, truth = synthetic_log(STANDING, design, 120.0, rate=100.0, sensor_height=H, noise=AccelNoise(), seed=5,
                               contact="tyre")
    res = fuse(log, STANDING, design, FusionSettings(sensor_height=H))      # the default: the paper's sine law
    s = res.summary
    assert "unbalance_vs_design" in s["checks_failed"]                       # 63 % of the declared unbalance
    assert "variant_fits_design" in s["warning_kinds"]
    assert {"model": "paper", "contact": "tyre"} in s["uncertainty"]["consistent_with_declared_unbalance"]
    # the sine law's estimate is ~150-450x the truth; its total interval must still reach it
    est, sd = s["slip_energy_J"]["wheel_1"], s["slip_energy_std_J"]["wheel_1"]
    assert abs(est - truth["slip_energy"][0]) <= 3.0 * sd


def test_a_driving_tyre_log_is_flagged_not_silent():
    """The filter cannot carry the rolling patch's relaxation: such a log is flagged (exit-1 kinds), never quiet."""
    p = MixerParams()                                   # V = 1.4 m/s
    log, truth = synthetic_log(p, "baseline", 60.0, rate=100.0, sensor_height=H, noise=AccelNoise(), seed=8,
                               contact="tyre")
    log["V"] = p.V
    res = fuse(log, p, "baseline", FusionSettings(sensor_height=H, contact="tyre"))
    s = res.summary
    # measured: slip energy +124 % with the unbalance at 64 % of the declared design's
    assert "unbalance_vs_design" in s["checks_failed"]
    assert "tyre_driving" in s["warning_kinds"]
