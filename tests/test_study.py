"""The study object: paired, seeded Monte Carlo independent of the worker count; one gain rule; sensitivity."""

import numpy as np
import pandas as pd
import pytest

from feedmix.config import load_config
from feedmix.iotools import load_cycle
from feedmix.params import MixerParams
from feedmix.study import Study, summarize
from feedmix.wear import WearParams


@pytest.fixture(scope="module")
def study():
    return Study(MixerParams(), WearParams(), load_cycle("pipelines/default.toml"))


def test_from_config_takes_the_definition():
    cfg = load_config("pipelines/default.toml", ["study.model=\"coupled\"", "wear.k_a=2e-4"])
    s = Study.from_config(cfg)
    assert (s.model, s.wear.k_a, s.baseline, s.improved) == ("coupled", 2e-4, "baseline", "two-way")
    assert s.cycle == cfg.cycle


def test_samples_are_seeded_and_within_ranges(study):
    a = study.draw_samples(n=50, seed=7)
    pd.testing.assert_frame_equal(a, study.draw_samples(n=50, seed=7))
    for p in study.uncertain_parameters():
        assert a[p["column"]].between(p["low"], p["high"]).all(), p["name"]
    assert "wear_k_a" in a and not any("." in c for c in a.columns)  # selectable in SQL and DataFrame.query
    assert not a.equals(study.draw_samples(n=50, seed=8))


def test_monte_carlo_is_independent_of_jobs(study):
    one = study.monte_carlo(n=16, seed=3, jobs=1).samples
    two = study.monte_carlo(n=16, seed=3, jobs=2).samples
    pd.testing.assert_frame_equal(one, two)


def test_monte_carlo_at_defaults_equals_compare(study):
    """One gain rule: a sample at the defaults gives the comparison's G (to rounding)."""
    row = {x["column"]: x["default"] for x in study.uncertain_parameters()}
    assert study.evaluate(row)["gain"] == pytest.approx(study.compare().gain, rel=1e-12)


def test_comparison_carries_what_the_report_shows(study):
    c = study.compare()
    # G = 1/(1 - s(1 - r)) - 1 holds at the defaults (background wear and slip wear add up)
    assert c.gain == pytest.approx(1 / (1 - c.share * (1 - c.ratio)) - 1, rel=1e-9)
    for g, s in zip(c.claim, c.share_for_claim):
        assert 1 / (1 - s * (1 - c.ratio)) - 1 == pytest.approx(g, rel=1e-12)
    assert c.meta["angular_frequency"] == pytest.approx(np.sqrt(MixerParams().C_K / MixerParams().I2))
    assert c.meta["radius_ratio"] == pytest.approx(0.5)  # two-way R_net 0.3 m against 0.6 m (paper)
    assert c.meta["operating_hours_per_day"] == pytest.approx(3 * 2700 / 3600)


def test_summary_percentiles():
    s = summarize(pd.DataFrame({"gain": np.linspace(0, 1, 101)}))
    assert (s["p05"], s["median"], s["p95"]) == pytest.approx((0.05, 0.5, 0.95))
    assert s["claim_inside_interval"] and s["fraction_in_claim"] == pytest.approx(0.05, abs=0.011)


def test_summary_counts_failures_by_reason():
    s = summarize(pd.DataFrame({"gain": [0.1, np.nan, np.nan], "failure": ["", "no orbit", "no orbit"]}))
    assert s["n_failed"] == 2 and s["failures"] == {"no orbit": 2}


def test_sensitivity_tornado_sorted_with_k_a_dominant(study):
    sens = study.sensitivity()
    t = sens.table
    assert list(t["swing"]) == sorted(t["swing"], reverse=True)
    assert sens.largest()["parameter"] == t.iloc[0]["parameter"] == "wear.k_a"
    assert (t["gain_low"] < t["gain_high"]).sum() >= 1
    # every parameter with a study band (nine by default with the sine law) plus the five phase durations
    assert len(t) == len(study.study_bands()) + 5 == 9 + 5


def test_example_series_record_the_mass_they_were_computed_at(study):
    ex = study.example_series(seconds=2.0, rate=20.0)
    w = ex.windows.set_index(["design", "phase"])
    assert w.loc[("baseline", "loading"), "mass"] == pytest.approx(2000.0)  # middle of the 0 -> 4000 kg ramp
    assert w.loc[("baseline", "mixing"), "mass"] == pytest.approx(4000.0)
    assert ("baseline", "return") not in w.index  # auger off: no window
    assert ex.settings["paper_rate"] >= 100.0


@pytest.mark.parametrize("background", ["hours", "distance"])
def test_sample_at_defaults_equals_compare_with_exponent_and_background(background):
    """n = 1.5 with p_ref from the data, background per hour or per km: the Monte Carlo's rule is the comparison's."""
    s = Study(MixerParams(), WearParams(exponent=1.5), load_cycle("pipelines/default.toml"), background=background)
    row = {x["column"]: x["default"] for x in s.uncertain_parameters()}
    assert s.evaluate(row)["gain"] == pytest.approx(s.compare().gain, rel=1e-9)  # 1e-9: the same sums reordered


def test_gain_does_not_hang_on_a_normalisation():
    """p_ref from the data equals p_ref set to the baseline's mean slip power; an arbitrary p_ref moves G."""
    cycle = load_cycle("pipelines/default.toml")
    data = Study(MixerParams(), WearParams(exponent=1.5), cycle)
    days = data.days()
    p_bar = float(np.mean(days["baseline"].slip_energy)) / cycle.operating_seconds_per_day
    fixed = Study(MixerParams(), WearParams(exponent=1.5, p_ref=p_bar), cycle)
    assert data.compare(days).gain == pytest.approx(fixed.compare().gain, rel=1e-9)
    # an arbitrary normalisation would move the gain by more than a percentage point
    other = Study(MixerParams(), WearParams(exponent=1.5, p_ref=300.0), cycle).compare().gain
    assert abs(other - data.compare(days).gain) > 0.01


def test_background_per_distance_follows_the_driving():
    """Per km, a day that drives twice as far has twice the background wear per hour; per hour it does not move."""
    cycle = load_cycle("pipelines/default.toml")
    fast = type(cycle)(tuple(type(ph)(ph.name, ph.duration, ph.omega, ph.mass_start, ph.mass_end, 2 * ph.V, ph.f,
                                      ph.repeats, ph.source) for ph in cycle.phases), cycle.operating_days_per_year,
                       cycle.hopper_includes_mixture)
    a = Study(MixerParams(), WearParams(), cycle, background="distance")
    b = Study(MixerParams(), WearParams(), fast, background="distance")
    assert b.km_per_hour() == pytest.approx(2 * a.km_per_hour())
    assert b.effective_wear().L_bg == pytest.approx(a.effective_wear().L_bg / 2)
    assert Study(MixerParams(), WearParams(), fast).effective_wear().L_bg == WearParams().L_bg
