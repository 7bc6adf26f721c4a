"""Breakaway analysis: closed-form demand against mu N, thresholds, margins, gain map."""

import numpy as np
import pandas as pd
import pytest

from feedmix import breakaway as bk
from feedmix.config import load_config
from feedmix.iotools import load_cycle
from feedmix.params import MixerParams, friction_limit, wheel_load
from feedmix.study import Study

STANDSTILL = MixerParams().replace(V=0.0)


@pytest.mark.parametrize("V", [0.0, 1.4, 4.2])
@pytest.mark.parametrize("design", ["baseline", "two-way"])
def test_closed_form_demand_is_the_linear_solve(design, V):
    # the explicit formula of the paper model and the general solve of the linearised equations
    # (a different route: forward-difference Jacobian of the right-hand side, step 1e-7, whose
    # truncation error on the rolling brush curve is ~1e-7) agree to 1e-6
    closed = bk.demand_closed_form(MixerParams(), design, V=V)
    solved = bk.lateral_demand(MixerParams(), design, "paper", V=V)
    np.testing.assert_allclose(solved, closed, rtol=1e-6)


def test_demand_of_rigid_tyres_is_the_issues_estimate():
    # issue 12: with rigid wheels the demand is F0 / 2 amplified by the hopper on 2 C2:
    # (m omega^2 R / 2) / (1 - m2 omega^2 / (2 C2)) = 13.9 kN; the real tyre's compliance adds
    p = STANDSTILL.replace(tyre_relaxation_length=1e-4, tyre_contact_half_length=1e-5, C1=1e-6)
    rigid = 0.5 * p.m * p.omega**2 * 0.6 / (1 - p.m2 * p.omega**2 / (2 * p.C2))
    assert rigid == pytest.approx(13.9e3, rel=5e-3)
    assert bk.demand_closed_form(p, "baseline") == pytest.approx(rigid, rel=1e-3)
    assert bk.demand_closed_form(STANDSTILL, "baseline") > rigid  # 14.8 kN on 0.64 MN/m tyres


def test_thresholds_put_the_demand_on_mu_n():
    for design in ("baseline", "two-way"):
        f_star = bk.breakaway_friction(STANDSTILL, design)
        p = STANDSTILL.replace(f=f_star)
        # 1e-8: the demand does not depend on f but for the forward-difference Jacobian's ~1e-10 noise
        assert float(np.max(bk.lateral_demand(p, design))) == pytest.approx(friction_limit(p), rel=1e-8)
        w_star = bk.breakaway_speed(STANDSTILL, design)
        p = STANDSTILL.replace(omega=w_star)
        assert float(np.max(bk.lateral_demand(p, design))) == pytest.approx(friction_limit(p), rel=1e-8)
    # the baseline breaks loose first: lower speed, higher friction than the two-way
    assert bk.breakaway_speed(STANDSTILL, "baseline") < bk.breakaway_speed(STANDSTILL, "two-way")
    assert bk.breakaway_friction(STANDSTILL, "baseline") == pytest.approx(
        2 * bk.breakaway_friction(STANDSTILL, "two-way"), rel=1e-8)  # the demand is linear in R


def test_breakaway_mass_moves_the_hopper_and_the_load():
    m_star = bk.breakaway_mass(STANDSTILL, "baseline")
    p = STANDSTILL.replace(m=m_star, m2=STANDSTILL.m2 - STANDSTILL.m + m_star)
    assert float(np.max(bk.lateral_demand(p, "baseline"))) == pytest.approx(friction_limit(p), rel=1e-8)
    assert m_star > STANDSTILL.m  # the default mixer sticks
    assert np.isnan(bk.breakaway_mass(STANDSTILL, "two-way", m_max=12000.0))  # not below 12 t


def test_margins_table():
    cycle = load_cycle("pipelines/default.toml")
    table = bk.margins(MixerParams(), cycle)
    assert set(table["design"]) == {"baseline", "two-way"}
    assert "return" not in set(table["phase"])  # the auger is off
    assert set(bk.MARGIN_UNITS) <= set(table.columns)
    np.testing.assert_allclose(table["margin"], table["mu_N"] - table["demand"])
    # both designs stick at the defaults, the two-way with twice the baseline's margin ratio
    assert table["sticks"].all()
    base = table[table.design == "baseline"].set_index("phase")
    two = table[table.design == "two-way"].set_index("phase")
    np.testing.assert_allclose(two["margin_ratio"] / base["margin_ratio"], 2.0, rtol=1e-8)
    assert base.loc["mixing", "f_breakaway"] == pytest.approx(0.399, abs=1e-3)
    # the ramped phases report their worst mass: the full mixer
    assert base.loc["loading", "mass"] == pytest.approx(4000.0)


def test_simulated_speed_and_mass_thresholds_match_the_closed_form():
    closed_w = bk.breakaway_speed(STANDSTILL, "baseline")
    sim_w = bk.simulated_breakaway(STANDSTILL, "baseline", "omega", 3.0, 4.0, rtol=2e-3)
    # issue 12: within 5 % (measured +0.9 % for the speed, +3.0 % for the mass)
    assert sim_w == pytest.approx(closed_w, rel=0.05)
    closed_m = bk.breakaway_mass(STANDSTILL, "baseline")
    sim_m = bk.simulated_breakaway(STANDSTILL, "baseline", "m", 4500.0, 8000.0, rtol=2e-3)
    assert sim_m == pytest.approx(closed_m, rel=0.05)


def test_simulated_breakaway_refuses_a_bracket_without_it():
    with pytest.raises(ValueError, match="stick at both ends"):
        bk.simulated_breakaway(STANDSTILL, "two-way", "f", 0.4, 0.6)


def test_orbit_force_ratio_saturates_when_sliding():
    assert bk.orbit_force_ratio(STANDSTILL.replace(f=0.3), "baseline") >= 1 - bk.SLIDING_TOLERANCE
    assert bk.orbit_force_ratio(STANDSTILL, "baseline") < 0.9


def test_tyre_impedance():
    z0 = bk.tyre_impedance(MixerParams(), 3.14, V=0.0)
    k = MixerParams().tyre_cornering_coefficient * wheel_load(MixerParams()) / MixerParams().tyre_relaxation_length
    assert z0 == pytest.approx(complex(k, 3.14 * MixerParams().tyre_damping))
    # rolling fast, the tyre is a viscous C_alpha / V (its relaxation negligible): z -> i omega C_alpha / V
    p = MixerParams().replace(tyre_relaxation_length=1e-6, tyre_contact_half_length=1e-7)
    c_alpha = p.tyre_cornering_coefficient * wheel_load(p)
    assert bk.tyre_impedance(p, 3.14, V=4.2) == pytest.approx(1j * 3.14 * c_alpha / 4.2, rel=1e-4)


def test_gain_map_and_breakaway_lines():
    cfg = load_config("pipelines/default.toml")
    grid = Study.from_config(cfg).gain_map([0.3, 0.5], [3.14]).table
    assert list(grid.columns) == ["f", "omega", "gain", "ratio", "share", "contact"]
    assert len(grid) == 2 and np.all(np.isfinite(grid["gain"]))
    # at f = 0.3 the baseline slides at standstill (f* = 0.40), the two-way does not (0.20): the gain jumps
    g = grid.set_index("f")["gain"]
    assert g[0.3] > 5 * g[0.5]
    lines = bk.breakaway_lines(cfg.params, cfg.cycle, [2.5, 3.14, 4.0])
    assert set(lines["phase"]) == {"loading", "mixing"}  # standstill, auger on
    row = lines[(lines.design == "baseline") & (lines.phase == "mixing") & (lines.omega == 3.14)]
    assert float(row["f_breakaway"].iloc[0]) == pytest.approx(bk.breakaway_friction(STANDSTILL, "baseline"))
    assert lines.groupby(["design", "phase"])["f_breakaway"].apply(lambda s: s.is_monotonic_increasing).all()


def test_gain_map_rows_go_through_the_mapper():
    cfg = load_config("pipelines/default.toml", ['study.contact="sine"'])
    study = Study.from_config(cfg)
    seen = []

    def mapper(fn, items):  # a pool's map: results in order, computed wherever
        items = list(items)
        seen.extend(it.f for it in items)
        return [fn(it) for it in reversed(items)][::-1]

    grid = study.gain_map([0.3, 0.5], [3.0, 3.14], mapper=mapper).table
    assert seen == [0.3, 0.5]  # one task per friction coefficient
    pd.testing.assert_frame_equal(grid, study.gain_map([0.3, 0.5], [3.0, 3.14]).table)
    assert list(grid[["f", "omega"]].itertuples(index=False, name=None)) == [(0.3, 3.0), (0.3, 3.14), (0.5, 3.0),
                                                                           (0.5, 3.14)]
