"""Units of the fleet datasets' columns (``datasets/fleet_*``).

L_bg is in km with background wear per distance (``study.background = "distance"``, the default) and in
h per hour: :class:`feedmix.fleet.assess.FleetResult` puts the run's own in its tables' ``attrs["units"]``.
"""

UNITS = {
    "machine": "", "design": "", "tyre": "", "variant": "", "log": "", "kind": "", "motion": "", "sources": "",
    "logs": "1", "wheel": "1", "readings": "1", "last_reading": "", "replacement_date": "",
    "auger_on_standstill_s": "s", "auger_on_driving_s": "s", "auger_off_s": "s", "start_s": "s", "end_s": "s",
    "mean_omega": "rad s^-1", "mean_mixture_mass": "kg", "slip_per_auger_hour": "J h^-1",
    "slip_per_auger_hour_spread": "J h^-1", "ratio_improved": "1", "slip_energy": "J", "slip_energy_std": "J",
    "life_hours": "h", "life_hours_p05": "h", "life_hours_p95": "h", "life_baseline_hours": "h",
    "life_improved_hours": "h", "gain": "1", "gain_p05": "1", "gain_p95": "1", "hours_per_day": "h d^-1",
    "auger_share": "1", "km_per_hour": "km h^-1", "last_hours": "h", "depth_last_mm": "mm", "depth_fitted_mm": "mm",
    "remaining_hours": "h", "remaining_hours_p05": "h", "remaining_hours_p95": "h", "remaining_days": "d",
    "remaining_days_p05": "d", "remaining_days_p95": "d", "k_a": "mm^3 J^-1", "L_bg": "km", "c": "1",
    "density": "1", "yard_friction": "1", "yard_friction_source": "", "ratio_improved_f_low": "1",
    "ratio_improved_f_high": "1",
}
