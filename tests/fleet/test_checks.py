"""The fleet fit's model checks: each broken assumption is caught, and a fleet whose assumptions hold is not flagged.

Replicated synthetic fleets (seeded): 12 machines over 18 months, readings monthly with a 0.3 mm gauge
error, the truth inside the study bands (as tests/fleet/test_wearfit.py).
"""

import numpy as np
import pandas as pd
import pytest

from feedmix import wear as wm
from feedmix.fleet import checks
from feedmix.fleet.wearfit import MM3, WEIGHTS_UNDETERMINED, exposures, fit_wear_law

W = wm.WearParams()
AREA, USABLE = wm.tread_area(W), wm.usable_depth(W)
K_TRUE = 1.2e-4        # [mm^3/J]
L_KM, L_H = 15000.0, 3000.0  # background life per km [km] and per operating hour [h]


def _readings(seed, n=12, months=18, error=0.3e-3, per_hour=False, k_sd=0.0, gross=0.0):
    """Readings, slip per auger hour, auger share and km per hour of a fleet whose truth is set here.

    ``per_hour``: the background wear is charged per operating hour in the truth; ``k_sd``: each machine's
    k_a is the truth times a log-normal factor of this sd; ``gross``: this share of readings is off by
    +-3 mm (a misread gauge).
    """
    rng = np.random.default_rng(seed)
    misread = np.random.default_rng(seed + 10_000)  # its own stream: the fleet is the same with or without
    rows, slip, share, kmh = [], {}, {}, {}
    for i in range(n):
        m = f"M{i}"
        s = rng.uniform(8e6, 18e6) * (0.25 if i % 2 else 1.0)     # slip per auger hour [J/h]
        a, v, per_day = rng.uniform(0.4, 0.8), rng.uniform(2, 8), rng.uniform(2, 5)
        k = K_TRUE * float(np.exp(rng.normal(0.0, k_sd))) if k_sd else K_TRUE
        slip[m], share[m], kmh[m] = {"truth": [s, s]}, a, v
        d0 = 16e-3 + rng.normal(0, 0.2e-3, 2)
        for month in range(months + 1):
            h = per_day * 30.4 * month
            bg = USABLE / L_H * h if per_hour else USABLE / L_KM * v * h
            for w in (1, 3):
                depth = d0[w // 3] - k * MM3 * s * a * h / AREA - bg + rng.normal(0, error)
                if misread.uniform() < gross:
                    depth += misread.choice([-3e-3, 3e-3])
                rows.append({"machine": m, "wheel": w, "tyre": "left" if w == 1 else "right", "hours": h,
                             "km": np.nan, "depth_mm": depth * 1e3, "date": f"2026-{1 + month % 12:02d}-01"})
    return pd.DataFrame(rows), slip, share, kmh


def _exp(data, mode="distance"):
    rd, slip, share, kmh = data
    return exposures(rd, slip, share, kmh, mode)


def test_background_per_hour_in_the_truth_is_named():
    data = _readings(3, per_hour=True)
    rec, said = checks.background_mode(_exp(data), _exp(data, "hours"), "truth", "distance")
    assert rec["prefers_other"] and [k for k, _ in said] == [checks.BACKGROUND_MODE]
    assert "per operating hour" in said[0][1]
    # and the right unit is not flagged the other way
    rec2, said2 = checks.background_mode(_exp(data, "hours"), _exp(data), "truth", "hours")
    assert not rec2["prefers_other"] and said2 == []


def test_k_a_varying_between_machines_is_named():
    data = _readings(4, k_sd=0.3)
    rec, said = checks.between_machines(_exp(data), "truth")
    assert rec["p_value"] < checks.BETWEEN_ALPHA
    assert [k for k, _ in said] == [checks.BETWEEN_MACHINES]


def test_gross_reading_errors_are_named_and_only_they():
    rd, slip, share, kmh = _readings(5, gross=0.03)
    clean = _readings(5)[0]
    truly_off = np.abs(rd["depth_mm"].to_numpy() - clean["depth_mm"].to_numpy()) > 1.0
    assert truly_off.sum() >= 5  # 3 % of 456 readings
    labels = [f"{m}/{w}/{h:.0f}" for m, w, h in zip(rd["machine"], rd["wheel"], rd["hours"])]
    bad, said = checks.reading_outliers(exposures(rd, slip, share, kmh, "distance"), "truth", labels)
    # every misread of 3 mm (10 gauge sd) is found, and no correct reading is taken for one
    assert np.array_equal(bad, truly_off)
    assert said[0][0] == checks.OUTLIERS and labels[int(np.flatnonzero(truly_off)[0])] in said[0][1]


@pytest.mark.parametrize("seed", range(10, 40))
def test_a_fleet_whose_assumptions_hold_is_not_flagged(seed):
    """30 replicates: at alpha = 0.001 and z = 5 none should be flagged (expected false alarms ~0.03 and ~0)."""
    data = _readings(seed)
    e = _exp(data)
    assert checks.background_mode(e, _exp(data, "hours"), "truth", "distance")[1] == []
    assert checks.between_machines(e, "truth")[1] == []
    assert not checks.reading_outliers(e, "truth", list(range(len(e.depth))))[0].any()


def _two_variants(data, scale):
    """The fleet with a second variant whose slip energies are the truth's times ``scale`` per design."""
    rd, slip, share, kmh = data
    two = {m: {"truth": v["truth"], "other": [x * (scale if i % 2 else 1.0) for x in v["truth"]]}
           for i, (m, v) in enumerate(slip.items())}
    return exposures(rd, two, share, kmh, "distance")


def test_indistinguishable_variants_are_called_undetermined():
    # a variant that differs from the truth by 1 % in the two-way's slip cannot be told apart from it
    fit = fit_wear_law(_two_variants(_readings(6), 1.01), AREA, USABLE, (1e-5, 1e-3), (5000.0, 40000.0), 0.0,
                       500, 1, l_log=True)
    assert not fit.summary["variant_weights_stable"]
    assert any(w.startswith(WEIGHTS_UNDETERMINED) for w in fit.warnings)


def test_distinct_variants_are_weighed_stably():
    # a variant with 4x the two-way's slip energy is far off the readings: the truth wins in every resample
    fit = fit_wear_law(_two_variants(_readings(6), 4.0), AREA, USABLE, (1e-5, 1e-3), (5000.0, 40000.0), 0.0,
                       500, 1, l_log=True)
    assert fit.summary["variant_weights_stable"]
    assert fit.summary["preferred_variant"] == "truth"
    assert not any(w.startswith(WEIGHTS_UNDETERMINED) for w in fit.warnings)


def test_a_design_ratio_that_moves_with_the_yard_is_named():
    # a baseline that breaks loose on a wet yard: its two-way ratio falls from 0.25 (stuck) to 0.02
    said = checks.yard_friction("M1", 0.25, {"low": 0.02, "high": 0.25}, (0.3, 0.7), 0.5, "two-way")
    assert [k for k, _ in said] == [checks.YARD_FRICTION] and "M1" in said[0][1] and "yard_friction" in said[0][1]
    # stuck over the whole band: the ratio does not move, nothing to say
    assert checks.yard_friction("M2", 0.25, {"low": 0.24, "high": 0.25}, (0.3, 0.7), 0.5, "two-way") == []


def test_a_mislabelled_design_is_named_as_such():
    from feedmix.designs import DESIGNS, net_unbalance

    def logs(radius, m=4000.0, w=3.14):
        return {"log.csv": {"mixture_mass_kg": {"declared": m},
                            "segments": [{"auger_on": True, "mean_mixture_mass_kg": m, "mean_omega_rad_s": w,
                                          "mean_unbalance_force_N": m * w**2 * radius}]}}

    r_base, r_two = (net_unbalance(DESIGNS[d])[0] for d in ("baseline", "two-way"))
    designs = {d: DESIGNS[d] for d in ("baseline", "two-way")}
    rec, said = checks.design_label("M3", "baseline", logs(r_two), designs)
    assert [k for k, _ in said] == [checks.DESIGN_LABEL] and "'two-way'" in said[0][1] and "label" in said[0][1]
    assert rec["fits"] == ["two-way"]
    # the declared design's own unbalance (10 % off: the fusion's load error) is not a label problem
    assert checks.design_label("M3", "baseline", logs(1.1 * r_base), designs)[1] == []
