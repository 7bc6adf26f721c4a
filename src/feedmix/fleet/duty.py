"""Measured duty cycles: a machine's fused logs summed into time shares, auger speed, load and slip energy.

The fusion (:func:`feedmix.fusion.fuse`) splits each log into segments
(auger on/off, standstill/driving, steady/changing load) and gives the slip
energy of each wheel with its statistical, model-form and parameter parts,
and the slip energy each model variant would have made of the same log.
This module adds a machine's logs up (pure functions on the fusion
summaries, no I/O):

* time shares: auger on at standstill, auger on while driving, auger off;
* the auger speed and the mixture mass, averaged over the auger-on time
  (the mass from the fused unbalance, m = F / (omega^2 R), issue-13 fusion);
* the slip energy per auger-on hour of each wheel [J h^-1], for the
  filter's nominal model and for every model variant the fusion tried, and
  the relative standard deviation of the parameters the filter takes as
  known (f, C2, sensor height), summed over the logs as fully correlated.

References: the segments and the variants are those of docs/fusion.md; the
time-share description of a working day is that of docs/model.md, section 10.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

HOUR = 3600.0  # [s]


@dataclass
class MeasuredCycle:
    """What a machine's fused logs say about its working day.

    Attributes
    ----------
    machine, design : str
    logs : int
        Number of fused logs.
    seconds : dict
        Logged time [s] by ``auger_on_standstill``, ``auger_on_driving``, ``auger_off``.
    omega : float
        Mean auger speed over auger-on time [rad s^-1] (NaN without auger-on time).
    mass : float
        Mean mixture mass over steady auger-on segments [kg] (NaN when not measured).
    slip_per_auger_hour : dict
        ``{variant: [wheel 1, wheel 3]}`` slip energy per auger-on hour [J h^-1];
        variant ``"model/contact"``, the filter's own first.
    parameter_rel_std : float
        Relative standard deviation of the slip energy from the parameters the filter
        takes as known [-].
    statistical_rel_std : float
        Relative statistical standard deviation of the slip energy [-].
    warnings : list of str
        The logs' fusion warnings, prefixed by the log's name.
    """

    machine: str
    design: str
    logs: int
    seconds: dict
    omega: float
    mass: float
    slip_per_auger_hour: dict
    parameter_rel_std: float
    statistical_rel_std: float
    nominal: str
    warnings: list = field(default_factory=list)

    @property
    def auger_seconds(self) -> float:
        """Auger-on time in the logs [s]."""
        return self.seconds["auger_on_standstill"] + self.seconds["auger_on_driving"]

    @property
    def standstill_share(self) -> float:
        """Share of the auger-on time at standstill [-] (NaN without auger-on time)."""
        a = self.auger_seconds
        return self.seconds["auger_on_standstill"] / a if a > 0 else math.nan

    @property
    def auger_share(self) -> float:
        """Share of the logged time with the auger on [-]."""
        total = sum(self.seconds.values())
        return self.auger_seconds / total if total > 0 else math.nan

    def to_dict(self) -> dict:
        return {"machine": self.machine, "design": self.design, "logs": self.logs, "seconds": dict(self.seconds),
                "omega_rad_s": self.omega, "mixture_mass_kg": self.mass,
                "auger_share": self.auger_share, "standstill_share": self.standstill_share,
                "slip_per_auger_hour_J": {k: list(v) for k, v in self.slip_per_auger_hour.items()},
                "nominal_variant": self.nominal, "parameter_rel_std": self.parameter_rel_std,
                "statistical_rel_std": self.statistical_rel_std, "warnings": list(self.warnings)}


def _wheels(d) -> np.ndarray:
    return np.array([d["wheel_1"], d["wheel_3"]], dtype=float) if isinstance(d, dict) else np.asarray(d, float)


def measured_cycle(machine: str, design: str, summaries: dict) -> MeasuredCycle:
    """Sum a machine's fusion summaries (``{log name: fusion.json dict}``) into a :class:`MeasuredCycle`.

    Variants missing from a log (its fusion did not try them) make that variant
    unavailable for the machine: only variants every log has are kept.
    """
    secs = {"auger_on_standstill": 0.0, "auger_on_driving": 0.0, "auger_off": 0.0}
    w_omega = w_mass = 0.0
    sum_omega = sum_mass = 0.0
    energy: dict[str, np.ndarray] = {}
    counts: dict[str, int] = {}
    stat_var = 0.0
    par_std = np.zeros(2)
    nominal_total = np.zeros(2)
    nominal = None
    warnings = []
    for name, s in summaries.items():
        for seg in s.get("segments", []):
            dur = float(seg["end_s"]) - float(seg["start_s"])
            if not seg.get("auger_on"):
                secs["auger_off"] += dur
                continue
            secs["auger_on_driving" if seg.get("motion") == "driving" else "auger_on_standstill"] += dur
            sum_omega += dur * float(seg["mean_omega_rad_s"])
            w_omega += dur
            m = seg.get("mean_mixture_mass_kg")
            if m is not None and math.isfinite(float(m)) and seg.get("kind") == "steady_load":
                sum_mass += dur * float(m)
                w_mass += dur
        e = _wheels(s["slip_energy_J"])
        nom = f"{s['model']}/{s['contact']}"
        nominal = nominal or nom
        per_log = {nom: e}
        for v in (s.get("uncertainty") or {}).get("variants", []):
            if "slip_energy_J" not in v:  # skipped: the law does not apply to this log
                continue
            if v.get("excluded"):  # the fusion found it contradicted by the declared design and load
                continue
            # slip_energy_J is over the fusion's variant window; slip_energy_J_log over the whole log
            per_log[f"{v['model']}/{v['contact']}"] = _wheels(v.get("slip_energy_J_log", v["slip_energy_J"]))
        for k, val in per_log.items():
            energy[k] = energy.get(k, 0.0) + val
            counts[k] = counts.get(k, 0) + 1
        nominal_total += e
        stat_var += float(np.mean(_wheels(s["slip_energy_statistical_std_J"])) ** 2)
        par_std += _wheels(s["slip_energy_parameter_std_J"])  # fully correlated across logs (same parameters)
        warnings += [f"{name}: {w}" for w in s.get("warnings", [])]
    auger_h = (secs["auger_on_standstill"] + secs["auger_on_driving"]) / HOUR
    keep = [k for k in energy if counts[k] == len(summaries)]
    slip = {k: (energy[k] / auger_h if auger_h > 0 else np.zeros(2)).tolist() for k in keep}
    tot = float(np.mean(nominal_total))
    return MeasuredCycle(
        machine=machine, design=design, logs=len(summaries), seconds=secs,
        omega=sum_omega / w_omega if w_omega > 0 else math.nan, mass=sum_mass / w_mass if w_mass > 0 else math.nan,
        slip_per_auger_hour=slip, parameter_rel_std=float(np.mean(par_std)) / tot if tot > 0 else math.nan,
        statistical_rel_std=math.sqrt(stat_var) / tot if tot > 0 else math.nan, nominal=nominal or "",
        warnings=warnings)
