"""The fleet assessment on the synthetic twin: logs fused, wear law fitted, the fleet's gain recovered."""

import numpy as np
import pytest

from feedmix.fleet import assess_fleet
from feedmix.fleet.synthetic import fleet_twin, true_fleet_gain
from feedmix.fusion import FusionSettings, fuse
from feedmix.study import Study
from feedmix.dutycycle import DutyCycle, Phase
from feedmix.params import MixerParams
from feedmix.wear import WearParams

#: every test reads the fused synthetic fleet of the module's fixtures (about 30 s)
pytestmark = pytest.mark.slow

DAY = DutyCycle((Phase("mixing", 600.0, 3.14, 4000.0, 4000.0, 0.0, 0.5, 1),
                 Phase("transport", 300.0, 3.14, 4000.0, 4000.0, 4.2, 0.5, 1)))


@pytest.fixture(scope="module")
def twin():
    return fleet_twin(12, seed=7)


@pytest.fixture(scope="module")
def study():
    return Study(MixerParams(), WearParams(), DAY)


@pytest.fixture(scope="module")
def fused(twin, study):
    out = {}
    for _, m in twin.machines.iterrows():
        # fused with the law the twin's logs were made with (the default study's; the fusion's own default may differ)
        settings = FusionSettings(sensor_height=0.5, model=twin.truth["model"], contact=twin.truth["contact"])
        res = fuse(twin.logs[m["machine"]], study.params, m["design"], settings)
        out[m["machine"]] = {"log": res.summary}
    return out


def _tread(twin, names):
    t = twin.tread[twin.tread["machine"].isin(names)].reset_index(drop=True)
    t["km"] = np.nan
    t["wheel"] = t["tyre"].map({"left": 1, "right": 3})
    t["line"] = np.arange(len(t)) + 2
    return t


def _assess(twin, study, fused, n):
    names = list(twin.machines["machine"][:n])
    machines = twin.machines[twin.machines["machine"].isin(names)].reset_index(drop=True)
    usage = twin.usage[twin.usage["machine"].isin(names)].reset_index(drop=True)
    return assess_fleet(study, machines, {k: fused[k] for k in names}, _tread(twin, names), usage, n_samples=2000)


@pytest.fixture(scope="module")
def result(twin, study, fused):
    return _assess(twin, study, fused, 12)


def test_truth_inside_the_intervals(twin, study, result):
    """One seeded twin is one realisation: a 90 % interval misses it one time in ten by design (the coverage
    itself is tested over 40 fleets in test_wearfit), so the truth is held to the 99 % interval (0.5-99.5 %)."""
    fit = result.summary["fit"]
    assert fit["separated"]
    post = result.posterior
    for name, truth in (("k_a", twin.truth["k_a"]), ("L_bg", twin.truth["L_bg_km"]),
                        ("gain", true_fleet_gain(twin, study))):
        lo, hi = np.percentile(post[name], [0.5, 99.5])
        assert lo <= truth <= hi, (name, lo, truth, hi)
    g = result.summary["rungs"]["tread"]
    assert g["p05"] <= true_fleet_gain(twin, study) <= g["p95"]


def test_micro_slip_wear_is_not_measured_and_the_fit_says_so(result):
    """The twin's logs are the auger at standstill under the tyre law: the stuck patch makes 1-130 kJ per auger
    hour, a slip wear of a few hundredths of a mm over 18 months against the gauge's 0.3 mm.  The readings fix
    the background (L_bg to about 2 %) but not k_a, and the fit says so next to the number; the readings never
    widen the answer.  (With slip wear the readings can see, test_wearfit holds the narrowing.)"""
    r = result.summary["rungs"]
    assert any(w.startswith("k_a: the tread readings hardly constrain it") for w in result.summary["warnings"])
    assert r["tread"]["p95"] - r["tread"]["p05"] <= r["duty_cycles"]["p95"] - r["duty_cycles"]["p05"]
    fit = result.summary["fit"]
    assert (fit["L_bg"]["p95"] - fit["L_bg"]["p05"]) / fit["L_bg"]["median"] < 0.05


def test_intervals_narrow_as_machines_are_added(twin, study, fused, result):
    """What the readings measure narrows with machines: k_a c (k_a alone keeps the spread of the parameter factor
    c, which more machines cannot remove), the background life and the fleet's gain."""
    few, many = _assess(twin, study, fused, 4), result

    def width(res):
        p = res.posterior
        kc = np.log(p["k_a"] * p["c"])
        return (np.percentile(kc, 95) - np.percentile(kc, 5), np.percentile(p["L_bg"], 95) - np.percentile(p["L_bg"], 5),
                np.percentile(p["gain"], 95) - np.percentile(p["gain"], 5))

    w4, w12 = width(few), width(many)
    assert all(b < a for a, b in zip(w4, w12)), (w4, w12)


def test_measured_duty_cycles_and_remaining_lives(twin, result):
    m = result.machines.set_index("machine")
    for name, t in twin.truth["machines"].items():
        # the fused mixture mass from the unbalance, m = F / (omega^2 R): within 15 %.  A known bias: the
        # filter keeps the nominal hopper mass m2 (7500 kg with 4000 kg of mixture) while the twin's hopper
        # holds the machine's load, so a 3100 kg load reads about 12 % heavy (docs/fleet.md, limits)
        assert m.loc[name, "mean_mixture_mass"] == pytest.approx(t["mass"], rel=0.15)
        assert m.loc[name, "mean_omega"] == pytest.approx(t["omega"], rel=0.01)
        assert m.loc[name, "auger_share"] == pytest.approx(t["auger_share"], rel=0.1)
    ty = result.tyres
    assert len(ty) == 24 and (ty["remaining_hours_p05"] <= ty["remaining_hours"]).all()
    assert (ty["remaining_hours"] <= ty["remaining_hours_p95"]).all() and (ty["remaining_days"] >= 0).all()
    # a tyre with no life left is one whose fitted depth has reached the replacement depth (16 mm x 25 %)
    due = ty["remaining_hours"] == 0
    assert (ty.loc[due, "depth_fitted_mm"] <= 4.0 + 0.3).all() and (ty.loc[~due, "depth_fitted_mm"] > 4.0).all()


def test_a_wear_law_that_is_not_energy_wear_is_said(twin, fused, result):
    """The fit's k_a x slip energy is the energy wear law (n = 1); another exponent is a named warning."""
    assert not any(w.startswith("wear_law_not_energy") for w in result.summary["warnings"])
    other = _assess(twin, Study(MixerParams(), WearParams(exponent=1.5), DAY), fused, 4)
    assert any(w.startswith("wear_law_not_energy: the study's wear law has exponent n = 1.5")
               for w in other.summary["warnings"])


def test_every_fleet_warning_has_a_stable_kind():
    from feedmix.fleet.assess import warning_kind
    from feedmix.fleet.wearfit import K_A_UNCONSTRAINED, NOT_SEPARATED

    assert warning_kind("background_mode: the tread readings prefer ...") == "background_mode"
    assert warning_kind("k_a_varies_between_machines: the machines' wear rates ...") == "k_a_varies_between_machines"
    assert warning_kind(f"{K_A_UNCONSTRAINED} (its 5-95 % interval ...") == "k_a_unconstrained"
    assert warning_kind(f"{NOT_SEPARATED} from the background wear ...") == "not_separated"
    assert warning_kind("machine M01: no fused logs; ...") == "machine"
    assert warning_kind("k_a: the posterior presses on the upper end of its band") == "k_a_at_band_end"
    assert warning_kind("Something else entirely") == "other"
