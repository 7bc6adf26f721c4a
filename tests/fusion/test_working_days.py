"""Fusion of simulated working days with known truth (issue 13): speed drift and ramp, auger off then on,
load halving by a step and by a ramp, the coupled model as truth, a two-way log declared baseline.

The logs are made by :data:`feedmix.fusion.synthetic.WORKING_DAYS` (seeded; 4-5 min at 50 Hz).  Each case:
slip energy over the log within 5 % of the truth and within 10 % per segment with the auger on, the truth
inside 3 reported (total) sigma; a case that cannot be got right is flagged and its interval is wide.
"""

import numpy as np
import pytest

from feedmix.fusion import FusionSettings, fuse
from feedmix.fusion.synthetic import WORKING_DAYS, slip_energy_between
from feedmix.params import MixerParams

from .conftest import H

#: every test reads the fused working days of the module's fixture (about 30 s)
pytestmark = pytest.mark.slow

#: Cases the fusion gets right; coupled_truth is fused with the wrong (paper) model and must be flagged instead.
RIGHT = ("speed_drift", "speed_ramp", "auger_off_first_third", "load_step", "load_ramp", "two_way_declared_baseline")


@pytest.fixture(scope="module")
def days():
    p = MixerParams()
    out = {}
    for name in WORKING_DAYS:
        log, truth = WORKING_DAYS[name][1](p, 13)
        # every log is declared as the baseline design, as a farmer who does not know better would
        out[name] = (log, truth, fuse(log, p, "baseline", FusionSettings(sensor_height=H)))
    return out


def _energy(d, key="slip_energy_J"):
    return np.array([d[key]["wheel_1"], d[key]["wheel_3"]])


@pytest.mark.parametrize("name", RIGHT)
def test_slip_energy_over_the_log(days, name):
    log, truth, res = days[name]
    s = res.summary
    est, sd = _energy(s), _energy(s, "slip_energy_std_J")
    # requirement: 5 % over the log; measured 0.04-0.7 %
    np.testing.assert_allclose(est, truth["slip_energy"], rtol=0.05)
    assert np.all(np.abs(est - truth["slip_energy"]) <= 3 * sd)


@pytest.mark.parametrize("name", RIGHT)
def test_slip_energy_per_segment(days, name):
    log, truth, res = days[name]
    s = res.summary
    total = truth["slip_energy"]
    for seg in s["segments"]:
        true = slip_energy_between(truth, seg["start_s"], seg["end_s"])
        est, sd = _energy(seg), _energy(seg, "slip_energy_std_J")
        if seg["auger_on"]:
            # requirement: 10 % per segment (segments of 20 s and more)
            np.testing.assert_allclose(est, true, rtol=0.10, err_msg=str(seg))
            assert np.all(np.abs(est - true) <= 3 * sd), seg
        else:
            # auger off: nothing dissipates; the posterior's velocity variance may add a trace
            assert np.all(est < 1e-3 * total) and np.all(true < 1e-3 * total), seg


def test_coupled_truth_fused_with_paper_model_is_flagged_not_tight(days):
    log, truth, res = days["coupled_truth"]
    s = res.summary
    est, sd = _energy(s), _energy(s, "slip_energy_std_J")
    assert "model_form" in s["warning_kinds"]
    # the paper model overstates by about 60 % here; that must not come with a tight interval
    assert np.all(sd > 0.2 * est)
    assert np.all(np.abs(est - truth["slip_energy"]) <= 3 * sd)
    # the coupled variant itself is right (within 5 %) over the stretch it was fused on: the spread is real
    u = s["uncertainty"]
    coupled = [v for v in u["variants"] if (v["model"], v["contact"]) == ("coupled", "sine")][0]
    np.testing.assert_allclose(coupled["slip_energy_J"], slip_energy_between(truth, 0.0, u["window_s"]), rtol=0.05)


def test_two_way_declared_baseline_is_flagged(days):
    log, truth, res = days["two_way_declared_baseline"]
    s = res.summary
    assert "unbalance_vs_design" in s["warning_kinds"] and "unbalance_vs_design" in s["checks_failed"]
    # the fused unbalance is the two-way's own (half the baseline's), within 5 %
    assert s["unbalance_force_N"]["mean"] == pytest.approx(truth["unbalance_force"][0], rel=0.05)


@pytest.mark.parametrize("name", ["speed_drift", "speed_ramp"])
def test_speed_track_follows_the_truth(days, name):
    log, truth, res = days[name]
    # the phase-derived speed: 0.3 % worst case (log ends, ramp corners), far below the ramp's 10 %
    err = np.abs(res.omega - truth["omega"]) / truth["omega"]
    assert np.max(err) < 5e-3 and np.median(err) < 5e-4


def test_several_speeds_discriminate_the_models(days):
    # the ramp holds speeds from -5 % to +5 %: the paper model (the truth) fits decisively better
    pref = days["speed_ramp"][2].summary["uncertainty"]["preference"]
    assert pref["discriminated"] and pref["preferred"] == {"model": "paper", "contact": "sine"}
    # one speed: not discriminated, and said so
    assert not days["load_step"][2].summary["uncertainty"]["preference"]["discriminated"]


def test_auger_off_then_on_segments_and_no_leakage(days):
    log, truth, res = days["auger_off_first_third"]
    segs = res.summary["segments"]
    assert [s["kind"] for s in segs] == ["auger_off", "steady_load"]
    # boundary within 2 s of the truth's 90 s (the envelope's window is 4 revolutions, 8 s)
    assert abs(segs[0]["end_s"] - 90.0) < 2.0
    off = res.t < segs[0]["end_s"]
    # no unbalance is fused while the auger is off (the leakage was 7 kN)
    assert np.max(res.unbalance_force[off]) < 0.01 * truth["unbalance_force"].max()
    assert not res.summary["diagnostics"]["diverged"]


@pytest.mark.parametrize("name, t_change", [("load_step", (120.0, 120.0)), ("load_ramp", (90.0, 210.0))])
def test_load_change_segments_and_mixture_mass(days, name, t_change):
    log, truth, res = days[name]
    segs = res.summary["segments"]
    kinds = [s["kind"] for s in segs]
    assert kinds == ["steady_load", "load_change", "steady_load"]
    change = segs[1]
    # the change segment covers the true change (its edges within the 10 s window either side)
    assert change["start_s"] <= t_change[0] + 1 and change["end_s"] >= t_change[1] - 1
    assert change["start_s"] >= t_change[0] - 15 and change["end_s"] <= t_change[1] + 15
    # mixture mass from the fused unbalance: steady segments within 3 % of the true mass
    for seg in (segs[0], segs[2]):
        sel = (res.t >= seg["start_s"] + 10) & (res.t < seg["end_s"] - 10)
        true_m = np.mean(truth["mass"][sel])
        assert seg["mean_mixture_mass_kg"] == pytest.approx(true_m, rel=0.03)
    # the mass series tracks the truth within 5 % away from the change (smoothing needs a few seconds)
    far = np.ones(len(res.t), dtype=bool)
    far[(res.t > t_change[0] - 10) & (res.t < t_change[1] + 10)] = False
    far &= (res.t > 10) & (res.t < res.t[-1] - 10)
    rel = np.abs(res.mixture_mass[far] / truth["mass"][far] - 1)
    assert np.percentile(rel, 95) < 0.05
