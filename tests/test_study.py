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


def test_sensitivity_tornado_sorted(study):
    sens = study.sensitivity()
    t = sens.table
    assert list(t["swing"]) == sorted(t["swing"], reverse=True)
    # the default world (tyre law): at the top of omega's band the baseline's standing tyres break loose and
    # the two-way's do not (docs/contact.md), so omega swings G more than k_a does
    assert sens.largest()["parameter"] == t.iloc[0]["parameter"] == "mixer.omega"
    assert set(t["parameter"][:3]) >= {"mixer.omega", "wear.k_a"}
    assert (t["gain_low"] < t["gain_high"]).sum() >= 1
    # every parameter with a study band (nine, and the tyre law's four) plus the five phase durations
    assert len(t) == len(study.study_bands()) + 5 == 9 + 4 + 5


def test_sensitivity_under_the_sine_law_has_k_a_dominant():
    """The sine law slides standing on every turn: no threshold, the mixer's share (k_a) leads."""
    sine = Study(MixerParams(), WearParams(), load_cycle("pipelines/default.toml"), contact="sine")
    t = sine.sensitivity().table
    assert t.iloc[0]["parameter"] == "wear.k_a"
    assert len(t) == len(sine.study_bands()) + 5 == 9 + 5


def test_example_series_record_the_mass_they_were_computed_at(study):
    ex = study.example_series(seconds=2.0, rate=20.0)
    w = ex.windows.set_index(["design", "phase"])
    assert w.loc[("baseline", "loading"), "mass"] == pytest.approx(2000.0)  # middle of the 0 -> 4000 kg ramp
    assert w.loc[("baseline", "mixing"), "mass"] == pytest.approx(4000.0)
    assert ("baseline", "return") not in w.index  # auger off: no window
    assert ex.settings["paper_rate"] >= 100.0


def _short_day():
    from feedmix.dutycycle import DutyCycle, Phase

    # a standing mixing phase and a driving one: the standstill share is the first's part of the total
    # (short, so the coulomb law's standing phase, integrated from rest, stays quick)
    return DutyCycle((Phase("mixing", 60.0, 3.14, 4000.0, 4000.0, 0.0, 0.5, 1),
                      Phase("transport", 30.0, 3.14, 4000.0, 4000.0, 4.2, 0.5, 1)))


def test_contact_comparison_is_the_comparison_under_each_law():
    import dataclasses

    from feedmix import breakaway as bk

    st = Study(MixerParams(), WearParams(), _short_day(), contact="sine")
    calls = []

    def mapper(fn, items):
        items = list(items)
        calls.append([(t.study.contact, t.design) for t in items])
        out = [fn(it) for it in items]
        out[-1].meta["warnings"] = ["a phase without a steady state"]  # what a day's fall-back says
        return out

    cc = st.contact_comparison(("tyre",), mapper=mapper)
    # the study's own law joins the laws asked for, and each row is that law's own comparison
    assert list(cc.table["contact"]) == ["tyre", "sine"]
    assert list(cc.table["study_law"]) == [False, True]
    assert calls == [[("tyre", "baseline"), ("tyre", "two-way"), ("sine", "baseline"), ("sine", "two-way")]]
    for _, row in cc.table.iterrows():
        c = dataclasses.replace(st, contact=row["contact"]).compare()
        assert (row["gain"], row["share"], row["ratio"]) == (c.gain, c.share, c.ratio)
        t = c.tyres.set_index(["design", "tyre"])
        assert row["slip_energy_baseline"] == t.loc[("baseline", 1), "slip_energy_day"]
        assert row["slip_energy_improved"] == t.loc[("two-way", 1), "slip_energy_day"]
        ph = c.phases[(c.phases["design"] == "baseline") & (c.phases["tyre"] == 1)].set_index("phase")
        assert row["standstill_share"] == pytest.approx(
            ph.loc["mixing", "slip_energy"] / ph["slip_energy"].sum(), rel=1e-12)
    by_law = cc.table.set_index("contact")
    # the sine law slides while standing; the stuck tyre only micro-slips: below 1 % of the sine law's
    # standing slip energy (docs/contact.md: 0.26 % for the baseline)
    standing = by_law["standstill_share"] * by_law["slip_energy_baseline"]
    assert by_law.loc["sine", "standstill_share"] > 0.3
    assert standing["tyre"] < 0.01 * standing["sine"]
    # a day's warnings are carried into its law's row, not dropped
    assert by_law.loc["sine", "warnings"] == "a phase without a steady state" and by_law.loc["tyre", "warnings"] == ""
    pd.testing.assert_frame_equal(cc.margins, bk.margins(st.params, st.cycle, ("baseline", "two-way"), "paper",
                                                         st.designs))
    s = cc.summary()
    assert set(s["laws"]) == {"sine", "tyre"}
    assert s["smallest_margin"]["baseline"]["margin_ratio"] == pytest.approx(1.2535, rel=1e-3)  # docs/contact.md


def test_contact_comparison_reuses_the_study_laws_days():
    st = Study(MixerParams(), WearParams(), _short_day(), contact="tyre")
    days = st.days()
    asked = []
    cc = st.contact_comparison(("sine",), mapper=lambda fn, items: (asked.extend(items), map(fn, items))[1],
                               days=days)
    assert [(t.study.contact, t.design) for t in asked] == [("sine", "baseline"), ("sine", "two-way")]
    assert cc.table.set_index("contact").loc["tyre", "gain"] == st.compare(days).gain


def test_gain_map_of_the_study_law_with_lines():
    st = Study(MixerParams(), WearParams(), _short_day(), contact="sine")
    gm = st.gain_map([0.3, 0.5], [3.14])
    assert gm.contact == "sine" and set(gm.table["contact"]) == {"sine"}
    assert set(gm.lines["design"]) == {"baseline", "two-way"} and set(gm.lines["phase"]) == {"mixing"}
    # at the cycle's own f and omega the map's cell is the comparison
    cell = gm.table[(gm.table["f"] == 0.5)].iloc[0]
    assert cell["gain"] == pytest.approx(st.compare().gain, rel=1e-12)
    # a law without a standing steady state maps on the tyre law, and says so
    import dataclasses

    assert dataclasses.replace(st, contact="physical").gain_map([0.5], [3.14]).contact == "tyre"


def test_paper_reproduction_uses_the_papers_law():
    """The reproduction and the runs from rest set feedmix against the paper's figures: the sine law, any day law."""
    import dataclasses

    sine = Study(MixerParams(), WearParams(), _short_day(), contact="sine")
    tyre = dataclasses.replace(sine, contact="tyre")
    assert tyre.paper_contact == "sine"
    pd.testing.assert_frame_equal(tyre.reproduction(), sine.reproduction())
    ex = tyre.example_series(seconds=2.0, rate=20.0)
    laws = ex.windows.set_index("phase")["contact"]
    assert set(laws["paper"]) == {"sine"}
    assert set(laws[["mixing", "transport"]]) == {"tyre"}  # the phases' windows keep the day's law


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
    # (a tenth of the data's p_ref: with n = 1.5 the wear work of both designs moves by a different factor)
    other = Study(MixerParams(), WearParams(exponent=1.5, p_ref=p_bar / 10), cycle).compare().gain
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
    assert Study(MixerParams(), WearParams(), fast, background="hours").effective_wear().L_bg == WearParams().L_bg


# ------------------------------------------------------------------------- friction regimes (issue 23)

@pytest.mark.slow  # a 24-sample Monte Carlo
def test_monte_carlo_reports_the_regimes(study):
    from feedmix.breakaway import breakaway_friction
    from feedmix.study import REGIME_DECIDED, regimes

    mc = study.monte_carlo(n=24, seed=5, jobs=1)
    s = mc.samples
    assert {"standing_demand_baseline", "standing_demand_improved"} <= set(s.columns)
    # at the defaults the standing demand over the limit is f* / f of the full hopper (the worst standing point)
    row = {x["column"]: x["default"] for x in study.uncertain_parameters()}
    at = study.evaluate(row)
    p = MixerParams()
    assert at["standing_demand_baseline"] == pytest.approx(
        breakaway_friction(p.replace(V=0.0), "baseline") / p.f, rel=1e-9)
    r = regimes(s)
    slides = s["standing_demand_baseline"] >= 1
    assert r["p_slide"]["baseline"] == pytest.approx(slides.mean())
    # the two-way's half unbalance asks half the force: it slides in fewer samples than the baseline
    assert r["p_slide"]["improved"] <= r["p_slide"]["baseline"]
    assert r["stick"]["n"] + r["slide"]["n"] == s["gain"].notna().sum()
    assert r["slide"]["median"] == pytest.approx(s.loc[slides, "gain"].median())
    # where the baseline slides, its slip (and so the gain) is larger than where it sticks
    assert r["slide"]["median"] > r["stick"]["median"]
    expected = ("stick" if r["p_slide"]["baseline"] <= REGIME_DECIDED else "slide"
                if r["p_slide"]["baseline"] >= 1 - REGIME_DECIDED else "undecided")
    assert r["supported"] == expected
    assert mc.summary()["regimes"] == r


def test_regime_verdict_prefers_the_standstill_logs():
    from feedmix.study import regime_verdict

    band = {"p_slide": {"baseline": 0.38, "improved": 0.0}, "supported": "undecided"}
    none = regime_verdict(band, [], "baseline")
    assert none["supported"] == "undecided" and "friction band" in none["basis"] and "standstill log" in none["decides"]

    def log(design, frac, peak):
        return {"provenance": {"design": design, "log": f"{design}.csv"},
                "tyre_patch": {"stuck_time_s": 600.0, "sliding_fraction": frac, "peak_demand_ratio": peak}}

    stuck = regime_verdict(band, [log("baseline", 0.0, 0.8)], "baseline")
    assert stuck["supported"] == "stick" and len(stuck["logs"]) == 1
    slid = regime_verdict(band, [log("baseline", 0.0, 0.8), log("baseline", 0.2, 1.4)], "baseline")
    assert slid["supported"] == "slide" and "1 of 2" in slid["basis"]
    # the two-way's log says nothing of the baseline's tyres, nor does a log without standstill time
    other = regime_verdict(band, [log("two-way", 0.5, 1.2), {"provenance": {"design": "baseline"}}], "baseline")
    assert other["supported"] == "undecided" and other["logs"] == []
