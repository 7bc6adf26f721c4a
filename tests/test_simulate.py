"""Simulator accuracy against a tight reference solve and the closed-form angle."""

import numpy as np
import pytest

from feedmix import dynamics as dyn
from feedmix.errors import ParameterError
from feedmix.params import MixerParams
from feedmix.simulate import COLUMNS, simulate, simulate_reference

# (design, model, contact, duration [s]): durations beyond ~60 s let the periodic
# steady state take over, so the shortcut is tested as well as the transient
CASES = [
    ("baseline", "paper", "sine", 90.0),
    ("two-way", "paper", "sine", 90.0),
    ("baseline", "coupled", "sine", 90.0),
    ("baseline", "paper", "rolling", 60.0),
    ("two-way", "coupled", "coulomb", 20.0),
    ("baseline", "paper", "tyre", 20.0),
]


@pytest.mark.slow
@pytest.mark.parametrize("design, model, contact, duration", CASES)
def test_against_tight_reference(design, model, contact, duration):
    p = MixerParams()
    res = simulate(p, design, model=model, contact=contact, duration=duration, rate=20.0)
    # issue 2: reference with solve_ivp, rtol <= 1e-9
    t_ref, y_ref = simulate_reference(p, design, model=model, contact=contact, duration=duration, rate=20.0,
                                      method="LSODA", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.t, t_ref)
    assert np.max(np.abs(res.states[:, :3] - y_ref[:, :3])) < 1e-4  # [m]
    np.testing.assert_allclose(res.states[-1, 8:10], y_ref[-1, 8:10], rtol=1e-4)  # slip energy [J]
    np.testing.assert_allclose(res.slip_energy, y_ref[-1, 8:10], rtol=1e-4)
    if contact == "tyre":  # the patch positions [m] and damper energies [J] too
        assert np.max(np.abs(res.states[:, dyn.IP1:dyn.IP3 + 1] - y_ref[:, dyn.IP1:dyn.IP3 + 1])) < 1e-6
        np.testing.assert_allclose(res.states[-1, dyn.ID1:], y_ref[-1, dyn.ID1:], rtol=1e-4)


def test_periodic_shortcut_is_used_and_agrees_with_transient():
    p = MixerParams()
    fast = simulate(p, "baseline", duration=600.0, rate=10.0)
    slow = simulate(p, "baseline", duration=600.0, rate=10.0, method="transient")
    assert fast.meta["periodic_from"] is not None and fast.meta["periodic_from"] < 120.0
    assert slow.meta["periodic_from"] is None
    # the shortcut's error is of the order of periodic_tol = 1e-10 relative
    np.testing.assert_allclose(fast.slip_energy, slow.slip_energy, rtol=1e-8)
    assert np.max(np.abs(fast.states[:, :3] - slow.states[:, :3])) < 1e-8


@pytest.mark.parametrize("design", ["baseline", "two-way"])
def test_phi_matches_closed_form(design):
    p = MixerParams()
    res = simulate(p, design, duration=60.0, rate=200.0, method="transient")
    from feedmix.designs import DESIGNS, net_unbalance

    r, ph = net_unbalance(DESIGNS[design])
    packed = dyn.pack(p, r, ph)
    phi, dphi = dyn.phi_closed_form(res.t, packed)
    assert np.max(np.abs(res.states[:, 3] - phi)) < 1e-6  # [rad], issue 2


def test_closed_form_from_rest_is_the_beat_formula():
    # docs/model.md, section 3: phi = A (cos wt - cos wn t), A = -m w^2 R d / (C_K - I2 w^2)
    p = MixerParams()
    t = np.linspace(0, 10, 1001)
    a = -p.m * p.omega**2 * 0.6 * p.d / (p.C_K - p.I2 * p.omega**2)
    wn = np.sqrt(p.C_K / p.I2)
    phi, _ = dyn.phi_closed_form(t, dyn.pack(p, 0.6))
    np.testing.assert_allclose(phi, a * (np.cos(p.omega * t) - np.cos(wn * t)), atol=1e-14)


def test_slip_power_is_nonnegative_and_integrates_to_energy():
    res = simulate(MixerParams(), "baseline", duration=30.0, rate=500.0, method="transient")
    assert np.all(res.slip_power >= 0)
    # trapezoid of the sampled power against the integrated energy: 500 Hz resolves the
    # 0.5 Hz forcing well, so 1e-4 relative is the sampling error, not the integrator's
    trap = np.trapezoid(res.slip_power[:, 0], res.t)
    assert trap == pytest.approx(res.slip_energy[0], rel=1e-4)


def test_chained_simulations_equal_one():
    p = MixerParams()
    whole = simulate(p, "baseline", duration=10.0, rate=10.0, method="transient")
    first = simulate(p, "baseline", duration=4.0, rate=10.0, method="transient")
    second = simulate(p, "baseline", duration=6.0, rate=10.0, method="transient", y0=first.final_state[:8],
                      t0=4.0)
    assert second.states[-1, 0] == pytest.approx(whole.states[-1, 0], abs=1e-9)
    assert first.slip_energy[0] + second.slip_energy[0] == pytest.approx(whole.slip_energy[0], rel=1e-9)


def test_starts_from_given_state():
    y0 = [0.1, 0.0, -0.1, 0.05, 0, 0, 0, 0]
    res = simulate(MixerParams(), "baseline", duration=1.0, rate=100.0, y0=y0)
    np.testing.assert_allclose(res.states[0, :8], y0)


def test_auger_off_settles_to_rest():
    # 0.01 m keeps the suspension force (2.5 kN) below F_k: a larger offset drives the sine
    # law past v = pi/2, where its friction falls off (the law is not monotonic)
    p = MixerParams().replace(omega=0.0)
    res = simulate(p, "baseline", model="coupled", duration=100.0, rate=1.0, y0=[0.01, 0, 0, 0, 0, 0, 0, 0])
    assert np.max(np.abs(res.final_state[:8])) < 1e-9
    assert res.meta["periodic_from"] is not None


def test_output_frame_has_the_documented_columns():
    df = simulate(MixerParams(), "two-way", duration=2.0, rate=10.0).to_pandas()
    assert list(df.columns[:15]) == ["t", "x1", "x2", "x3", "phi", "v1", "v2", "v3", "dphi", "a1", "a2", "a3",
                                     "ddphi", "slip_power_1", "slip_power_3"]
    assert len(df) == 21


@pytest.mark.parametrize("kwargs, pattern", [
    ({"duration": -1.0}, "duration must be"),
    ({"rate": 0.0}, "rate must be"),
    ({"method": "magic"}, "unknown method"),
    ({"y0": [1, 2]}, "8 or 10 finite numbers"),
    ({"y0": [0.0] * 12, "contact": "tyre"}, "8 or 10 or 14 finite numbers"),
    ({"contact": "slick"}, "unknown contact law 'slick'"),
])
def test_bad_arguments(kwargs, pattern):
    with pytest.raises(ParameterError, match=pattern):
        simulate(MixerParams(), "baseline", **kwargs)


def test_tyre_law_outputs_its_states_and_forces():
    res = simulate(MixerParams(), "baseline", contact="tyre", duration=4.0, rate=50.0)
    assert res.states.shape == (201, dyn.N_STATE_TYRE)
    df = res.to_pandas()
    extra = ["tyre_force_1", "tyre_force_3", "patch_position_1", "patch_position_3", "patch_slip_velocity_1",
             "patch_slip_velocity_3", "tyre_damping_energy_1", "tyre_damping_energy_3"]
    assert list(df.columns[17:]) == extra and all(c in COLUMNS for c in extra)
    # the slip power is the patch force times the patch slip velocity, not the hub's velocity
    np.testing.assert_allclose(res.slip_power[:, 0], -df["tyre_force_1"] * df["patch_slip_velocity_1"],
                               rtol=1e-9, atol=1e-9)
    assert not np.allclose(res.slip_power[:, 0], -df["tyre_force_1"] * df["v1"])
    # and the memoryless laws keep their 17 columns
    assert simulate(MixerParams(), "baseline", duration=1.0, rate=10.0).to_pandas().shape[1] == 17


def test_chained_tyre_simulations_equal_one():
    p = MixerParams()
    whole = simulate(p, "baseline", contact="tyre", duration=6.0, rate=10.0, method="transient")
    first = simulate(p, "baseline", contact="tyre", duration=2.5, rate=10.0, method="transient")
    y0 = first.final_state.copy()
    y0[dyn.energy_states("tyre")] = 0.0  # carry the motion and the patch positions
    second = simulate(p, "baseline", contact="tyre", duration=3.5, rate=10.0, method="transient", y0=y0, t0=2.5)
    # 2.5 s is no whole number of periods, so the two runs step on different grids after it: they
    # agree to the integrator's error, which the tyre's stick-slip switches raise to ~1e-8 m
    assert second.final_state[dyn.IP1] == pytest.approx(whole.final_state[dyn.IP1], abs=1e-7)
    assert second.final_state[0] == pytest.approx(whole.final_state[0], abs=1e-7)
    assert first.slip_energy[0] + second.slip_energy[0] == pytest.approx(whole.slip_energy[0], rel=1e-6)
    # without the patch positions the tyre starts deflected by the patches' slip so far: not the same
    cut = simulate(p, "baseline", contact="tyre", duration=3.5, rate=10.0, method="transient", y0=y0[:8], t0=2.5)
    assert abs(cut.final_state[0] - whole.final_state[0]) > 1e-4


def test_warnings_mark_a_response_outside_the_law():
    # issue 12: eq. (7) as printed drives the sine law past its range: negative slip power and energy
    res = simulate(MixerParams(), "baseline", model="paper-eq7", duration=20.0, rate=100.0)
    assert res.slip_energy[0] < 0
    assert any("slip power goes negative" in w for w in res.warnings)
    assert any("slip energy of wheel 1 is negative" in w for w in res.warnings)
    assert any("monotonic range" in w for w in res.warnings)
    assert simulate(MixerParams(), "baseline", duration=20.0, rate=100.0).warnings == []


def test_tyre_periodic_orbit_is_half_wave_symmetric_and_closes():
    from feedmix.simulate import periodic_orbit

    orbit = periodic_orbit(MixerParams(), "baseline", contact="tyre")
    idx = dyn.dynamic_states("tyre")
    amp = np.max(np.abs(orbit.states[:, idx]), axis=0)
    # the orbit closes over a full period to its tolerance (1e-10 of each state's amplitude)
    assert np.all(np.abs(orbit.states[-1, idx] - orbit.states[0, idx]) <= 1e-10 * amp + 1e-13)
    # and continuing it with the simulator keeps it (the patch positions included)
    res = simulate(MixerParams(), "baseline", contact="tyre", duration=2 * orbit.period, rate=50.0,
                   y0=orbit.initial_state, method="transient")
    np.testing.assert_allclose(res.final_state[idx], orbit.states[0, idx], atol=1e-7 * amp.max())
    assert res.slip_energy[0] == pytest.approx(2 * orbit.mean_slip_power[0] * orbit.period, rel=1e-6)
