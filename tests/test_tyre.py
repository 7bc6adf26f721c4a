"""The tyre contact law end to end: energy balance, stick and slide at standstill, rolling limits, Monte Carlo."""

import numpy as np
import pytest
from scipy.integrate import quad, simpson, solve_ivp

from feedmix import dynamics as dyn
from feedmix.config import load_config
from feedmix.designs import DESIGNS, net_unbalance
from feedmix.dutycycle import day_slip_energy
from feedmix.iotools import load_cycle
from feedmix.params import MixerParams, friction_limit, tyre_stiffnesses, wheel_load
from feedmix.simulate import periodic_orbit, simulate, tyre_force
from feedmix.study import Study

STANDSTILL = MixerParams().replace(V=0.0)


def energy_balance(params, design, model):
    """(work of the unbalance force, patch + damper dissipation) over one steady period [J].

    0.5 ms steps: the balance then holds to ~5e-9 (1e-7 at 1 ms, 1e-5 at 2.7 ms in sliding,
    where the stick-slip switches cut RK4 to low order), so the test checks the law's
    bookkeeping, not the integrator.
    """
    orbit = periodic_orbit(params, design, model, "tyre", max_step=5e-4)
    r_net, phase = net_unbalance(DESIGNS[design])
    t = orbit.h * np.arange(len(orbit.states))
    force = params.m * r_net * params.omega**2 * np.cos(params.omega * t + phase)
    # the unbalance force acts on the hopper (x2 equation) and its moment -F d on the angle
    power_in = force * orbit.states[:, 5] - force * params.d * orbit.states[:, 7]
    work = simpson(power_in, x=t)
    dissipated = orbit.states[-1, [8, 9, dyn.ID1, dyn.ID3]].sum()
    return work, dissipated


@pytest.mark.parametrize("model, kw", [
    ("paper", {"V": 0.0}),               # stick with micro-slip
    ("paper", {"V": 0.0, "f": 0.2}),     # gross sliding at standstill
    ("paper", {"V": 1.4}),               # rolling
    ("coupled", {"V": 4.2, "f": 0.3}),   # rolling and saturating, coupled model
])
def test_energy_balance_over_a_steady_period(model, kw):
    work, dissipated = energy_balance(MixerParams().replace(**kw), "baseline", model)
    assert work > 100.0
    # issue 12: work of the unbalance force = energy dissipated in patches and dampers, 1e-6 relative
    assert dissipated == pytest.approx(work, rel=1e-6)


@pytest.mark.parametrize("design", ["baseline", "two-way"])
def test_tyres_stick_at_standstill_below_breakaway(design):
    tyre = periodic_orbit(STANDSTILL, design, "paper", "tyre").mean_slip_power
    sine = periodic_orbit(STANDSTILL, design, "paper", "sine").mean_slip_power
    # issue 12: below breakaway (f = 0.5) the sliding energy is below 1 % of the sine law's over the
    # same time (steady states: the same time is any whole number of periods); what is left is the
    # patch edges' micro-slip (measured 0.26 % baseline, 0.09 % two-way)
    assert np.all(tyre < 0.01 * sine)
    assert np.all(tyre > 0)  # micro-slip, not an exact zero: the brush patch's edges slip at any load


def test_baseline_slides_above_breakaway():
    p = STANDSTILL.replace(f=0.2)  # below the baseline's breakaway friction f* = 0.40
    tyre = periodic_orbit(p, "baseline", "paper", "tyre").mean_slip_power
    sine = periodic_orbit(p, "baseline", "paper", "sine").mean_slip_power
    # issue 12: above breakaway the sliding is of the sine law's order (measured 1.43 times)
    assert np.all((tyre > 0.3 * sine) & (tyre < 3.0 * sine))
    # the patch force saturates at mu N while it slides
    orbit = periodic_orbit(p, "baseline", "paper", "tyre")
    t = orbit.h * np.arange(len(orbit.states))
    force = tyre_force(orbit.states, t, dyn.pack(p, 0.6, 0.0, "paper", "tyre"))
    assert np.max(np.abs(force)) == pytest.approx(friction_limit(p), rel=1e-6)


def test_no_force_beyond_mu_n_and_slip_power_never_negative():
    res = simulate(MixerParams().replace(f=0.2), "baseline", contact="tyre", duration=10.0, rate=500.0)
    assert np.max(np.abs(res.tyre_force)) <= friction_limit(MixerParams().replace(f=0.2)) * (1 + 1e-9)
    # slip power = patch force x patch slip velocity >= 0 (1e-9 W: rounding of u = v - de/dt in stick)
    assert np.min(res.slip_power) > -1e-9
    assert res.warnings == []


def single_wheel_force(law, slip_angle, distance):
    """Tyre force [N] after rolling ``distance`` [m] at constant slip angle from an undeflected tyre.

    The hub moves sideways at v = V tan(alpha); the deflection follows de/dt = v - u(e, v)
    (:func:`feedmix.dynamics.tyre_patch`), integrated tightly with solve_ivp.
    """
    v = law.V * np.tan(slip_angle)
    rho = law.a / law.relaxation_length

    def rate(_t, e):
        f, u = dyn.tyre_patch(float(e[0]), v, law.fk, law.c_alpha, law.k, law.c, rho, law.V)
        return [v - u]

    sol = solve_ivp(rate, (0.0, distance / law.V), [0.0], rtol=1e-11, atol=1e-14, method="LSODA")
    f, _ = dyn.tyre_patch(float(sol.y[0, -1]), v, law.fk, law.c_alpha, law.k, law.c, rho, law.V)
    return f


@pytest.mark.parametrize("alpha_deg", [0.05, 0.5, 2.0, 5.0, 9.0, 15.0])
def test_steady_lateral_force_is_the_brush_models(alpha_deg):
    law = dyn.ContactLaw.from_params(MixerParams().replace(V=1.4), "tyre")
    alpha = np.radians(alpha_deg)
    steady = single_wheel_force(law, alpha, 40 * law.relaxation_length)
    # Pacejka 2012, ch. 3: F = mu F_z (3q - 3q^2 + q^3), q = C_alpha tan(alpha) / (3 mu F_z), mu F_z beyond
    q = min(law.c_alpha * np.tan(alpha) / (3 * law.fk), 1.0)
    closed = law.fk * q * (3 - 3 * q + q * q)
    assert steady == pytest.approx(closed, rel=1e-7)  # after 40 relaxation lengths e^-40 is left
    assert float(law.steady_force(alpha)) == pytest.approx(closed, rel=1e-12)
    # the sweep reaches full sliding: q = 1 from tan(alpha) = 3 mu F_z / C_alpha, 9.9 deg
    assert (q == 1.0) == (alpha_deg > 9.9)


def test_force_builds_up_over_the_relaxation_length():
    law = dyn.ContactLaw.from_params(MixerParams().replace(V=1.4), "tyre")
    alpha = np.radians(0.002)  # the linear range: q = C_alpha tan(alpha) / (3 mu N) = 2e-4
    # linearised: F (1 + g) = k e + c v with g = c V / C_alpha, so the deflection relaxes over
    # sigma' = sigma (1 + g) (Pacejka 2012, ch. 7, with the damper) and the force starts at the
    # damper's share g / (1 + g) of its steady value: F / F_ss = 1 - (1 - g / (1 + g)) e^(-s / sigma')
    g = law.c * law.V / law.c_alpha
    sigma_eff = law.relaxation_length * (1 + g)
    steady = float(law.steady_force(alpha))
    for s_over in (0.5, 1.0, 3.0):
        built = single_wheel_force(law, alpha, s_over * sigma_eff) / steady
        # 1e-3: the brush curve's curvature (relative q) and micro-slip (rho q) at q = 2e-4
        assert built == pytest.approx(1 - (1 - g / (1 + g)) * np.exp(-s_over), rel=1e-3)


def test_zero_relaxation_length_tends_to_the_rolling_law():
    # both laws with the same cornering stiffness; a small unbalance keeps the slip angles in the
    # linear range (q < 2e-3), where the brush curve and the rolling law's tanh agree to < 0.4 %
    base = MixerParams().replace(V=4.2, m=400.0)
    coef = base.C_alpha / wheel_load(base)
    rolling = periodic_orbit(base, "baseline", "paper", "rolling").mean_slip_power[0]
    gaps = []
    for sigma in (0.4, 0.1, 0.025, 0.00625):
        p = base.replace(tyre_cornering_coefficient=coef, tyre_relaxation_length=sigma,
                         tyre_contact_half_length=0.14 * sigma)
        tyre = periodic_orbit(p, "baseline", "paper", "tyre", max_step=2.5e-4).mean_slip_power[0]
        gaps.append(abs(tyre / rolling - 1))
    # the gap shrinks with sigma (first order in omega sigma / V) and is below 1 % at 6 mm
    assert all(b < a for a, b in zip(gaps, gaps[1:]))
    assert gaps[-1] < 1e-2
    assert gaps[0] > 4 * gaps[-1]


def test_micro_slip_loss_is_the_brush_models_at_standstill():
    # a slow (quasi-static) lateral hub oscillation of the stuck tyre: the patch's loss per cycle,
    # elastic unloading and the brush loading curve dF/dx_tread = k_tread (1 - F/mu N)^(1/3), is
    # 2 / k_tread * integral_0^Fa F ((1 - F/mu N)^(-1/3) - 1) dF (docs/contact.md)
    law = dyn.ContactLaw.from_params(STANDSTILL, "tyre")
    k_tread = tyre_stiffnesses(STANDSTILL)["k_tread"]
    rho = law.a / law.relaxation_length
    w = 1e-3  # rad/s: the damper force c w x is 3e-8 of the spring's
    for share in (0.3, 0.75):
        amp_force = share * law.fk
        # hub amplitude giving the force amplitude on the loading curve (elastic + tread micro-slip)
        x_amp = amp_force / law.k + quad(lambda f: ((1 - f / law.fk) ** (-1 / 3) - 1) / k_tread, 0, amp_force)[0]

        def rate(t, y):
            x, v = x_amp * np.sin(w * t), x_amp * w * np.cos(w * t)
            f, u = dyn.tyre_patch(x - y[0], v, law.fk, law.c_alpha, law.k, law.c, rho, 0.0)
            return [u, f * u]

        period = 2 * np.pi / w
        sol = solve_ivp(rate, (0, 3 * period), [0.0, 0.0], rtol=1e-10, atol=1e-15, dense_output=True,
                        max_step=period / 400)
        loss = sol.sol(3 * period)[1] - sol.sol(2 * period)[1]  # the third cycle: settled
        # each half cycle unloads elastically to F = 0 and loads along the brush curve to its extreme
        tt = np.linspace(2 * period, 3 * period, 20001)
        f_t = np.array([dyn.tyre_patch(x_amp * np.sin(w * t) - pp, x_amp * w * np.cos(w * t), law.fk, law.c_alpha,
                                       law.k, law.c, rho, 0.0)[0] for t, pp in zip(tt, sol.sol(tt)[0])])

        def loading_loss(f_end):
            return quad(lambda f: f * ((1 - f / law.fk) ** (-1 / 3) - 1), 0, f_end)[0] / k_tread

        assert f_t.max() == pytest.approx(amp_force, rel=0.02)  # the loop is about the intended size
        closed = loading_loss(f_t.max()) + loading_loss(-f_t.min())
        # 1e-3: the damper (3e-8 of the force), the sampled extremes (2e-5) and the loop's slow
        # drift towards symmetry (the first loading left the patch off-centre) within the cycle
        assert loss == pytest.approx(closed, rel=1e-3)
    # and it is cubic in the force amplitude at small loads (Cattaneo-Mindlin partial slip)
    small = [2 / k_tread * quad(lambda f: f * ((1 - f / law.fk) ** (-1 / 3) - 1), 0, s * law.fk)[0]
             for s in (0.01, 0.02)]
    assert small[1] / small[0] == pytest.approx(8.0, rel=2e-2)


def test_breakaway_found_by_simulation_matches_the_closed_form():
    from feedmix.breakaway import breakaway_friction, simulated_breakaway

    for design, bracket in (("baseline", (0.3, 0.5)), ("two-way", (0.12, 0.3))):
        closed = breakaway_friction(STANDSTILL, design)
        simulated = simulated_breakaway(STANDSTILL, design, "f", *bracket, rtol=2e-3)
        # issue 12: within 5 %; the micro-slip softens the patch near mu N (measured -2.4 %)
        assert simulated == pytest.approx(closed, rel=0.05)


def test_fast_day_agrees_with_the_transient_day():
    cycle = load_cycle("pipelines/default.toml")
    # a tenth of the day keeps the transient run short; its phase changes weigh 10x more there
    # (measured 0.16 % against 0.02 % on the full day)
    short = cycle.scaled(durations=[ph.duration / 10 for ph in cycle.phases])
    p = MixerParams()
    fast = day_slip_energy(p, DESIGNS["baseline"], short, contact="tyre")
    full = day_slip_energy(p, DESIGNS["baseline"], short, contact="tyre", method="transient")
    np.testing.assert_allclose(fast.slip_energy, full.slip_energy, rtol=5e-3)
    assert fast.meta["warnings"] == [] and full.meta["warnings"] == []


def test_fast_day_is_converged_in_step_and_tolerance():
    cycle = load_cycle("pipelines/default.toml")
    p = MixerParams()
    from feedmix import dutycycle as dc

    fast = dc.phase_mean_power(p, DESIGNS["baseline"], cycle, contact="tyre")
    fine = np.zeros_like(fast)
    for i, ph in enumerate(cycle.phases):  # each phase at its start mass on a 4x finer grid, tol 1e-10
        if ph.omega == 0 or ph.ramped:
            continue
        pp = dc.phase_params(p, ph, ph.mass_start, cycle)
        fine[i] = periodic_orbit(pp, DESIGNS["baseline"], "paper", "tyre", max_step=6.25e-4).mean_slip_power
        # the orbit step (2.5 ms) and tolerance (1e-6) of the fast day cost < 1e-4 relative
        assert fast[i] == pytest.approx(fine[i], rel=1e-4)


def test_coupled_model_has_a_finite_resonance_with_the_tyres():
    from feedmix.breakaway import lateral_demand

    # with the tyres' damping the stuck, linearised coupled model has no undamped mode: the
    # demand stays finite over the whole studied auger band (2.5-4 rad/s) and beyond
    demand = [float(np.max(lateral_demand(STANDSTILL.replace(omega=w), "baseline", "coupled")))
              for w in np.linspace(0.5, 8.0, 151)]
    assert np.all(np.isfinite(demand)) and max(demand) < 1e7


@pytest.mark.slow
def test_coupled_monte_carlo_on_the_tyre_law_has_no_failed_sample():
    cfg = load_config("pipelines/default.toml")
    mc = Study(cfg.params, cfg.wear, cfg.cycle, model="coupled", contact="tyre").monte_carlo(24, 7, jobs=2)
    assert mc.summary()["n_failed"] == 0
    assert mc.samples["failure"].isna().all()


@pytest.mark.slow
def test_paired_monte_carlo_of_1000_samples_on_the_tyre_law():
    cfg = load_config("pipelines/default.toml")
    result = Study(cfg.params, cfg.wear, cfg.cycle, contact="tyre").monte_carlo(1000, 1, jobs=2)
    s, mc = result.summary(), result.samples
    # issue 12: no failed sample
    assert s["n"] == 1000 and s["n_failed"] == 0 and mc["failure"].isna().all()
    assert np.all(np.isfinite(mc["gain"])) and np.all(mc["gain"] > 0)
    assert np.all((mc["ratio"] > 0) & (mc["ratio"] < 1))
