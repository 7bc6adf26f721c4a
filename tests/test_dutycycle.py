"""Duty cycles: TOML rules, the day's slip energy, the fast shortcut against the full transient day."""

import numpy as np
import pytest

from feedmix.designs import DESIGNS
from feedmix.dutycycle import DutyCycle, DutyCycleError, Phase, cycle_from_mapping, day_slip_energy, phase_mean_power
from feedmix.iotools import load_cycle
from feedmix.params import MixerParams

DEFAULT = "pipelines/default.toml"


@pytest.fixture(scope="module")
def cycle():
    return load_cycle(DEFAULT)


def phase(**kw):
    row = dict(name="mix", duration=60.0, omega=3.14, mass_start=4000.0, V=0.0, f=0.5)
    row.update(kw)
    return row


def test_default_day_is_documented_and_complete(cycle):
    names = [p.name for p in cycle.phases]
    assert names == ["loading", "mixing", "transport", "distribution", "return"]
    assert all(p.source for p in cycle.phases)
    assert cycle.operating_seconds_per_day == pytest.approx(3 * 2700.0)
    ret = cycle.phases[-1]
    assert ret.omega == 0.0 and ret.mass_start == 0.0


def test_rounds_play_phases_in_order_by_repeats():
    c = DutyCycle((Phase("a", 1, 1, 0, 0, 0, 0.5, 2), Phase("b", 1, 1, 0, 0, 0, 0.5, 1),
                   Phase("c", 1, 1, 0, 0, 0, 0.5, 3)))
    assert [p.name for p in c.rounds()] == ["a", "b", "c", "a", "c", "c"]


@pytest.mark.parametrize("rows, pattern", [
    ([], "phase list is empty"),
    ([phase(duration=-5.0)], r"cfg.toml: phase 1 \('mix'\): duration = -5 s must be > 0"),
    ([phase(mass_end=-10.0)], r"phase 1 \('mix'\): mass_end = -10 kg must be >= 0 \(a mass ramp below zero\)"),
    ([phase(), phase(name="b", mass_start=-1.0)], r"phase 2 \('b'\): mass_start = -1 kg"),
    ([phase(omega="fast")], r"omega = 'fast' is not a finite number"),
    ([phase(repeats=0)], "repeats = 0 must be a whole number >= 1"),
    ([phase(), phase()], "the name 'mix' is used twice"),
    ([phase(spin=1)], "unknown key 'spin'"),
    ([{"name": "x", "omega": 3.0}], r"missing 'duration' \[s\]"),
])
def test_bad_duty_cycles_are_refused(rows, pattern):
    with pytest.raises(DutyCycleError, match=pattern):
        cycle_from_mapping({"phases": rows}, "cfg.toml")


def test_load_cycle_from_file_names_file(tmp_path):
    f = tmp_path / "day.toml"
    f.write_text("[duty_cycle]\nphases = []\n")
    with pytest.raises(DutyCycleError, match="day.toml: the phase list is empty"):
        load_cycle(f)


@pytest.mark.slow
@pytest.mark.parametrize("design", ["baseline", "two-way"])
def test_fast_day_agrees_with_full_transient_day(cycle, design):
    p = MixerParams()
    fast = day_slip_energy(p, DESIGNS[design], cycle, method="fast", contact="sine")
    full = day_slip_energy(p, DESIGNS[design], cycle, method="transient", contact="sine")
    # issue 3: the shortcut agrees with the full transient simulation of the day within 0.5 %
    np.testing.assert_allclose(fast.slip_energy, full.slip_energy, rtol=5e-3)
    # per phase too, where a phase has slip energy worth mentioning (the auger-off return
    # phase only dissipates the leftover of a free decay, ~1e-3 J)
    big = full.table["slip_energy_1"] > 1e3
    np.testing.assert_allclose(fast.table.loc[big, "slip_energy_1"], full.table.loc[big, "slip_energy_1"],
                               rtol=5e-3)


def test_transient_day_is_converged_in_step(cycle):
    # a shorter day (durations / 10) keeps the halved-step run quick; the transient share is larger
    # there, so this is the harder case for convergence
    short = cycle.scaled(durations=[ph.duration / 10 for ph in cycle.phases])
    p = MixerParams()
    e1 = day_slip_energy(p, DESIGNS["baseline"], short, method="transient", max_step=1e-3, contact="sine").slip_energy
    e2 = day_slip_energy(p, DESIGNS["baseline"], short, method="transient", max_step=5e-4, contact="sine").slip_energy
    # issue 3: halving the step changes the day's slip energy by < 0.1 %
    assert abs(e2[0] / e1[0] - 1) < 1e-3


def test_fast_day_is_converged_in_ramp_nodes(cycle):
    p = MixerParams()
    three = phase_mean_power(p, DESIGNS["baseline"], cycle, nodes=3, contact="sine")
    six = phase_mean_power(p, DESIGNS["baseline"], cycle, nodes=6, contact="sine")
    np.testing.assert_allclose(three, six, rtol=1e-3)


def test_auger_off_phase_has_no_steady_slip(cycle):
    powers = phase_mean_power(MixerParams(), DESIGNS["baseline"], cycle, contact="sine")
    assert np.all(powers[-1] == 0.0) and np.all(powers[:-1] > 0)


def test_two_way_dissipates_about_a_quarter(cycle):
    # docs/model.md, section 9: with the sine law the slip power scales about as R^2, so the two-way design
    # dissipates about a quarter of the baseline's slip energy (R 0.3 m against 0.6 m)
    p = MixerParams()
    base = day_slip_energy(p, DESIGNS["baseline"], cycle, contact="sine").slip_energy[0]
    two = day_slip_energy(p, DESIGNS["two-way"], cycle, contact="sine").slip_energy[0]
    assert two / base == pytest.approx(0.25, abs=0.02)


def test_physical_contact_uses_rolling_when_driving():
    c = DutyCycle((Phase("drive", 60, 3.14, 4000, 4000, 1.4, 0.5), Phase("stand", 60, 3.14, 4000, 4000, 0, 0.5)))
    powers = phase_mean_power(MixerParams(), DESIGNS["two-way"], c, contact="physical")
    # at standstill the regularised Coulomb law sticks: far less slip than the rolling tyre
    assert powers[1, 0] < 0.1 * powers[0, 0]


def test_fast_day_integrates_a_phase_without_steady_state(cycle, monkeypatch):
    from feedmix import dutycycle as dc
    from feedmix.errors import SimulationError

    short = DutyCycle((Phase("mix", 30.0, 3.14, 4000, 4000, 0.0, 0.5),))

    def no_orbit(*args, **kwargs):
        raise SimulationError("no periodic steady state found (test)")

    monkeypatch.setattr(dc, "steady_power", no_orbit)
    day = day_slip_energy(MixerParams(), DESIGNS["two-way"], short, contact="sine")
    # the reason is stated and the phase is integrated instead (30 s from rest)
    assert len(day.meta["warnings"]) == 1 and "no periodic steady state found (test)" in day.meta["warnings"][0]
    ref = dc.transient_phase_power(MixerParams().replace(V=0.0, f=0.5), DESIGNS["two-way"], "paper", "sine", 30.0)
    assert day.slip_energy[0] == pytest.approx(30.0 * ref[0], rel=1e-12)
    # the Monte Carlo's path (phase_mean_power) keeps failing for the memoryless laws
    with pytest.raises(SimulationError):
        phase_mean_power(MixerParams(), DESIGNS["two-way"], short, contact="sine")


def test_tyre_law_keeps_each_phases_forward_speed(cycle):
    powers = phase_mean_power(MixerParams(), DESIGNS["baseline"], cycle, contact="tyre")
    mixing, transport = powers[1, 0], powers[2, 0]  # same mass and auger speed, 0 and 15 km/h
    # standing, the tyres stick (micro-slip, W); rolling, the brush patch slips (kW)
    assert mixing < 0.01 * transport
    assert np.all(powers[:-1] > 0) and np.all(powers[-1] == 0)


def test_a_phase_inherits_the_mixer_values_it_does_not_set():
    """One value, one place: omega, f, V and the mass a phase leaves out are the mixer's."""
    p = MixerParams().replace(f=0.3, omega=2.9, V=2.0, m=3500.0)
    own = {"name": "own", "duration": 10.0, "omega": 0.0, "f": 0.6, "V": 0.0, "mass_start": 1.0}
    c = cycle_from_mapping({"phases": [{"name": "bare", "duration": 10.0}, own]}, "cfg.toml", p)
    bare, kept = c.phases
    assert (bare.omega, bare.f, bare.V, bare.mass_start, bare.mass_end) == (2.9, 0.3, 2.0, 3500.0, 3500.0)
    assert (kept.omega, kept.f, kept.V, kept.mass_start) == (0.0, 0.6, 0.0, 1.0)
    # a study moving the mixer's f moves each phase's own by the same factor (a band follows its value)
    moved = c.with_mixer(p, {"f": 0.45})
    assert [ph.f for ph in moved.phases] == pytest.approx([0.45, 0.9])


# ------------------------------------------------------------------ ramps across breakaway (issue 23)

def _loading_at(cycle, f):
    """The default day's loading ramp (0 -> 4000 kg, standing) alone, at friction coefficient f."""
    ph = cycle.phases[0]
    assert ph.ramped and ph.V == 0.0
    return DutyCycle((Phase(ph.name, ph.duration, ph.omega, ph.mass_start, ph.mass_end, 0.0, f, 1),))


@pytest.mark.slow  # 2 x 81 orbits of the tyre law
@pytest.mark.parametrize("f", [0.2, 0.3])
def test_ramp_across_breakaway_matches_a_dense_average(cycle, f):
    """Where the baseline breaks loose within the ramp (at 0.3: 2 513 kg of 4 000, then a steep rise to gross
    sliding near 3 200 kg), the split and refined quadrature matches the mean of 81 steady states over the ramp
    (the trapezoid of a curve whose rise spans ~150 kg, 3 points of that grid: to ~1 %)."""
    from feedmix.dutycycle import phase_params, steady_power

    day = _loading_at(cycle, f)
    p, d = MixerParams(), DESIGNS["baseline"]
    got = phase_mean_power(p, d, day, contact="tyre")[0]
    masses = np.linspace(0.0, 4000.0, 81)
    dense = np.trapezoid([steady_power(phase_params(p, day.phases[0], float(m), day), d, "paper", "tyre")
                          for m in masses], masses, axis=0) / 4000.0
    np.testing.assert_allclose(got, dense, rtol=0.015)
    # the plain 3-node Gauss mean (what the fast day did before) misses the regime change by several times more
    x, w = np.polynomial.legendre.leggauss(3)
    plain = sum(wt / 2 * steady_power(phase_params(p, day.phases[0], float(2000.0 * (xi + 1)), day), d, "paper",
                                      "tyre") for xi, wt in zip(x, w))
    print(f"f = {f}: refined {got[0] / dense[0] - 1:+.2%}, plain {plain[0] / dense[0] - 1:+.2%} against dense")
    assert abs(plain[0] / dense[0] - 1) > 3 * abs(got[0] / dense[0] - 1)


def test_regime_changes_are_where_the_demand_reaches_the_limit(cycle):
    from feedmix.breakaway import breakaway_mass
    from feedmix.dutycycle import regime_changes

    day = _loading_at(cycle, 0.3)
    p, d = MixerParams(), DESIGNS["baseline"]
    breaks, slides = regime_changes(p, day.phases[0], day, d, "paper", 0.0, 4000.0)
    pp = p.replace(f=0.3, V=0.0, omega=day.phases[0].omega)
    assert slides and len(breaks) == 1
    # the same threshold as the breakaway analysis's own search (a 200-point scan and Brent), to its tolerance
    assert breaks[0] == pytest.approx(breakaway_mass(pp, d, m_max=4000.0), abs=1e-3)
    # at the default friction the whole ramp sticks: nothing to split, nothing refined
    assert regime_changes(p, cycle.phases[0], cycle, d, "paper", 0.0, 4000.0) == ([], False)


def test_standing_demand_ratio_is_the_worst_standing_phase(cycle):
    from feedmix.breakaway import breakaway_friction
    from feedmix.dutycycle import standing_demand_ratio

    p = MixerParams()
    for name in ("baseline", "two-way"):
        r = standing_demand_ratio(p, DESIGNS[name], cycle)
        # the worst standing point is the full hopper (4 000 kg): D / (mu N) = f* / f there
        assert r == pytest.approx(breakaway_friction(p.replace(V=0.0), DESIGNS[name]) / p.f, rel=1e-9)
    # a day that never stands with the auger on has no standing demand
    drive = DutyCycle((Phase("drive", 60.0, 3.14, 4000.0, 4000.0, 1.4, 0.5, 1),))
    assert standing_demand_ratio(p, DESIGNS["baseline"], drive) == 0.0


@pytest.mark.slow
def test_fast_day_gain_matches_the_transient_day_across_breakaway(cycle):
    """G at f = 0.30, where the baseline breaks loose in the loading ramp: fast and transient within 1 % of G
    (measured: 13.338 % against 13.308 %; the 3-node mean gave 14.62 %).  The benchmark covers f 0.15-0.8 x
    omega 2.5-4 (tests/benchmarks/bench_tyre.py)."""
    import dataclasses

    from feedmix.config import load_config
    from feedmix.study import Study

    st = Study.from_config(load_config(DEFAULT)).at_point(0.3, 3.14)
    fast = st.compare().gain
    slow = dataclasses.replace(st, method="transient").compare().gain
    assert fast == pytest.approx(slow, rel=0.01)
