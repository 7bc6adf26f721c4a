"""Per-tyre answers: the remaining life carries the tyre's own fitted-depth error (issue 23)."""

import datetime as dt
import math

import numpy as np
import pandas as pd

from feedmix import wear as wm
from feedmix.fleet.answer import MachineInputs, tyre_answers

W = wm.WearParams()
AREA, USABLE = wm.tread_area(W), wm.usable_depth(W)
REPL = W.tread_depth * (1.0 - W.replacement_wear)


def _one_tyre(n_readings=6):
    m = MachineInputs("M1", "baseline", {"v": [1e7, 1e7]}, {"v": {"baseline": 1.0, "two-way": 0.25}}, 0.6, 5.0, 4.0)
    hours = np.linspace(0.0, 2000.0, n_readings)
    depth = 16.0 - 0.002 * hours  # [mm]
    rd = pd.DataFrame({"machine": "M1", "wheel": 1, "tyre": "left", "hours": hours, "depth_mm": depth,
                       "date": [dt.date(2026, 1, 1) + dt.timedelta(days=int(h / 4)) for h in hours]})
    samples = pd.DataFrame({"k_a": np.full(4000, 1e-4), "L_bg": 15000.0, "c": 1.0,
                            "variant": pd.array(["v"] * 4000, dtype="string")})
    slip = {"v": 1e7 * 0.6 * hours}
    return m, rd, samples, slip, 5.0 * hours


def test_the_intercepts_error_widens_the_remaining_life():
    m, rd, samples, slip, bg = _one_tyre()
    exact = tyre_answers([m], rd, samples, slip, bg, AREA, USABLE, REPL, "distance").iloc[0]
    # one wear law in every sample: without the reading error the interval has no width at all
    assert exact["remaining_hours_p95"] - exact["remaining_hours_p05"] < 1e-6 * exact["remaining_hours"]
    sd = 0.3e-3
    noisy = tyre_answers([m], rd, samples, slip, bg, AREA, USABLE, REPL, "distance", reading_std=sd,
                         seed=3).iloc[0]
    # the fitted depth's 5-95 % interval is that of a normal of sd 0.3 mm / sqrt(6): 2 x 1.645 x sd / sqrt(n),
    # so the remaining hours' interval is that depth interval over the wear rate (to the 4000 samples' error)
    rate = (exact["depth_fitted_mm"] - REPL * 1e3) / exact["remaining_hours"]   # [mm per h]
    width = noisy["remaining_hours_p95"] - noisy["remaining_hours_p05"]
    expect = 2 * 1.645 * sd * 1e3 / math.sqrt(6) / rate
    assert abs(width / expect - 1) < 0.06
    assert abs(noisy["remaining_hours"] / exact["remaining_hours"] - 1) < 0.01
