"""The joint wear-law fit: recovers a known k_a and background, narrows with machines, says when it cannot."""

import numpy as np
import pandas as pd
import pytest

from feedmix import wear as wm
from feedmix.fleet.wearfit import MM3, exposures, fit_wear_law

W = wm.WearParams()
AREA, USABLE = wm.tread_area(W), wm.usable_depth(W)
K_TRUE, L_TRUE = 1.2e-4, 15000.0  # [mm^3/J], [km]: inside the bands 1e-5..1e-3 and 5 000..40 000 km


def _fleet(n, seed, same_duty=False, months=18, error=0.3e-3, slip_scale=1.0):
    """Readings of ``n`` machines with known slip per auger hour, auger share and km per hour (module truth)."""
    rng = np.random.default_rng(seed)
    rows, slip, share, kmh = [], {}, {}, {}
    for i in range(n):
        m = f"M{i}"
        # slip per auger hour [J/h]: baseline-like 8-18 MJ/h, two-way-like a quarter of it
        s = (13e6 if same_duty else rng.uniform(8e6, 18e6) * (0.25 if i % 2 else 1.0)) * slip_scale
        a, v, per_day = (0.6, 5.0, 3.5) if same_duty else (rng.uniform(0.4, 0.8), rng.uniform(2, 8),
                                                             rng.uniform(2, 5))
        slip[m], share[m], kmh[m] = {"truth": [s, s]}, a, v
        d0 = 16e-3 + rng.normal(0, 0.2e-3, 2)
        for month in range(months + 1):
            h = per_day * 30.4 * month
            for w in (1, 3):
                depth = d0[w // 3] - K_TRUE * MM3 * s * a * h / AREA - USABLE / L_TRUE * v * h
                rows.append({"machine": m, "wheel": w, "tyre": "left" if w == 1 else "right", "hours": h,
                             "km": np.nan, "depth_mm": (depth + rng.normal(0, error)) * 1e3})
    return exposures(pd.DataFrame(rows), slip, share, kmh, "distance")


def _fit(exp, c_std=0.0, seed=1):
    return fit_wear_law(exp, AREA, USABLE, (1e-5, 1e-3), (5000.0, 40000.0), c_std, 2000, seed, l_log=True)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_truth_inside_the_90_percent_intervals(seed):
    fit = _fit(_fleet(12, seed))
    s = fit.summary
    assert s["separated"]
    assert s["k_a"]["p05"] <= K_TRUE <= s["k_a"]["p95"]
    assert s["L_bg"]["p05"] <= L_TRUE <= s["L_bg"]["p95"]
    # the readings' error is recovered (0.3 mm; 15 %: 456 residuals estimate it to a few per cent)
    assert s["residual_std_m"] == pytest.approx(0.3e-3, rel=0.15)


def test_intervals_narrow_as_machines_are_added():
    width = {}
    for n in (4, 12):
        s = _fit(_fleet(n, 5)).summary
        width[n] = (np.log(s["k_a"]["p95"] / s["k_a"]["p05"]), s["L_bg"]["p95"] - s["L_bg"]["p05"])
    assert width[12][0] < width[4][0] and width[12][1] < width[4][1]


def test_one_duty_cycle_cannot_separate_and_says_so():
    fit = _fit(_fleet(6, 4, same_duty=True))
    s = fit.summary
    assert not s["separated"] and s["k_a"] is None and s["L_bg"] is None
    assert any("cannot separate" in w for w in fit.warnings)
    # the measured line still passes through the truth: k_a on the ridge at L_TRUE, between the ends
    lo, hi = s["degenerate_line"]["L_bg_low"], s["degenerate_line"]["L_bg_high"]
    k_at_truth = np.interp(1 / L_TRUE, [1 / hi["L_bg"], 1 / lo["L_bg"]], [hi["k_a"], lo["k_a"]])
    assert k_at_truth == pytest.approx(K_TRUE, rel=0.2)  # 20 %: the line's slope error from 0.3 mm readings


def test_parameter_factor_widens_k_a_but_not_the_product():
    exp = _fleet(12, 6)
    a, b = _fit(exp).samples, _fit(exp, c_std=0.3).samples
    assert np.std(np.log(b["k_a"])) > 1.5 * np.std(np.log(a["k_a"]))
    # k_a c is what the readings measure: its spread stays (within sampling noise, 25 %)
    assert np.std(np.log(b["k_a"] * b["c"])) == pytest.approx(np.std(np.log(a["k_a"])), rel=0.25)


def test_too_few_readings_refused():
    exp = _fleet(1, 1, months=1)
    with pytest.raises(ValueError, match="degrees of freedom"):
        _fit(exp)


def test_the_90_percent_intervals_cover_the_truth_nine_times_in_ten():
    """Calibration, not luck: over 40 seeded fleets the 90 % intervals of L_bg and k_a cover the truth about
    90 % of the time (a binomial 90 % of 40 lies in 31..39 with 99.6 % probability)."""
    hits = np.array([[s["L_bg"]["p05"] <= L_TRUE <= s["L_bg"]["p95"], s["k_a"]["p05"] <= K_TRUE <= s["k_a"]["p95"]]
                     for s in (_fit(_fleet(12, 100 + i), seed=i).summary for i in range(40))])
    assert 31 <= hits[:, 0].sum() <= 39 and 31 <= hits[:, 1].sum() <= 39, hits.sum(axis=0)


def test_slip_wear_below_the_readings_error_is_said():
    """A fleet whose slip makes micro-wear (the tyre law's stuck patch, tens of kJ per auger hour) cannot fix k_a."""
    fit = _fit(_fleet(12, 7, slip_scale=1 / 500))  # 16-36 kJ/h instead of 8-18 MJ/h
    assert any(w.startswith("k_a: the tread readings hardly constrain it") for w in fit.warnings)
    assert not any(w.startswith("k_a: the tread readings hardly constrain it") for w in _fit(_fleet(12, 7)).warnings)
