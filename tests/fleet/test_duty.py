"""Measured duty cycles from fusion summaries (feedmix.fleet.duty)."""

import numpy as np

from feedmix.fleet.duty import measured_cycle

HOUR = 3600.0


def _summary(seconds, energy, variants):
    w = {"wheel_1": energy, "wheel_3": energy}
    zero = {"wheel_1": 0.0, "wheel_3": 0.0}
    return {"model": "paper", "contact": "sine", "slip_energy_J": w, "slip_energy_statistical_std_J": zero,
            "slip_energy_parameter_std_J": zero, "warnings": [],
            "segments": [{"start_s": 0.0, "end_s": seconds, "auger_on": True, "motion": "standstill",
                          "kind": "steady_load", "mean_omega_rad_s": 3.14, "mean_mixture_mass_kg": 4000.0}],
            "uncertainty": {"variants": variants}}


def test_variant_energy_is_the_whole_logs_not_the_windows():
    """A 1 h log whose variants ran on its first 180 s: the variant's slip per hour comes from slip_energy_J_log."""
    window = [5.0e3, 5.0e3]                 # the variant over the 180 s window
    whole = [1.0e5, 1.0e5]                  # the same variant scaled to the hour
    s = _summary(HOUR, 2.0e5, [{"model": "paper", "contact": "tyre", "slip_energy_J": window,
                                "slip_energy_J_log": whole, "log_likelihood": 0.0},
                               {"model": "coupled", "contact": "tyre", "skipped": "does not apply"}])
    cyc = measured_cycle("m1", "baseline", {"log": s})
    np.testing.assert_allclose(cyc.slip_per_auger_hour["paper/tyre"], whole)
    np.testing.assert_allclose(cyc.slip_per_auger_hour["paper/sine"], [2.0e5, 2.0e5])
    assert "coupled/tyre" not in cyc.slip_per_auger_hour   # skipped: no energy to sum


def test_older_summaries_without_the_log_energy_use_the_window_energy():
    s = _summary(HOUR, 2.0e5, [{"model": "paper", "contact": "tyre", "slip_energy_J": [7.0, 7.0],
                                "log_likelihood": 0.0}])
    cyc = measured_cycle("m1", "baseline", {"log": s})
    np.testing.assert_allclose(cyc.slip_per_auger_hour["paper/tyre"], [7.0, 7.0])


def test_a_variant_the_fusion_excluded_does_not_enter_the_fleet():
    """A variant whose fused unbalance the declared design and load contradict (``excluded`` by the fusion)
    would weigh the fleet's model average with a slip energy the fusion itself rejected."""
    s = _summary(HOUR, 2.0e5, [{"model": "paper", "contact": "tyre", "slip_energy_J": [7.0, 7.0],
                                "slip_energy_J_log": [7.0, 7.0], "log_likelihood": 0.0},
                               {"model": "coupled", "contact": "tyre", "slip_energy_J": [9.0, 9.0],
                                "slip_energy_J_log": [9.0e3, 9.0e3], "log_likelihood": 0.0,
                                "excluded": "its fused unbalance is 20% of the declared design's"}])
    cyc = measured_cycle("m1", "baseline", {"log": s})
    assert set(cyc.slip_per_auger_hour) == {"paper/sine", "paper/tyre"}
