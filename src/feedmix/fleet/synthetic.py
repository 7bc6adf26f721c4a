"""A synthetic fleet twin with known truth: machines, short logs, usage and tread readings over months.

Not measurements: every number comes from feedmix's own model and a chosen
"true" wear law, so a test can check that the fleet assessment
(:func:`feedmix.fleet.assess_fleet`) recovers k_a, the background wear and the
fleet's gain inside their intervals.  Per machine (design alternating
baseline / two-way): a mixture mass and auger speed, the daily operating
hours, the auger's share of them and the km driven; a short log of the auger
at standstill made by :func:`feedmix.fusion.synthetic.working_day_log`
(in the model and contact law given, by default the default study's:
the paper model with the tyre law, :func:`default_study_law`; MEMS-like
noise); monthly usage with +-10 % scatter;
monthly tread readings of both tyres with a depth gauge's error (0.3 mm
standard deviation, assumed) from the wear law of :mod:`feedmix.wear`

    depth = d0 - k_a S A_auger / A_tread - (usable / L_bg_km) km,

S the true slip energy per auger hour, A_auger the cumulative auger hours.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import wear as wm
from ..params import MixerParams
from .wearfit import MM3

#: Header comment of every file the twin writes.
HEADER = "# SYNTHETIC fleet twin made by feedmix.fleet.synthetic (data/make_fleet_example.py): not measured data"


@dataclass
class FleetTwin:
    """The twin's tables, logs and truth.

    Attributes
    ----------
    machines, tread, usage : DataFrame
        In the layout of :mod:`feedmix.fleet.tables` (``date`` as :class:`datetime.date`).
    logs : dict
        ``{machine: accelerometer log DataFrame (t, acc_lat)}``.
    truth : dict
        ``k_a`` [mm^3 J^-1], ``L_bg_km`` [km], per machine ``slip_per_auger_hour`` [J h^-1],
        ``mass`` [kg], ``omega`` [rad s^-1], ``auger_share``, ``km_per_hour``, ``hours_per_day``;
        ``model`` and ``contact``, the law that made the logs.
    """

    machines: pd.DataFrame
    tread: pd.DataFrame
    usage: pd.DataFrame
    logs: dict
    truth: dict


def default_study_law() -> tuple[str, str]:
    """Model and contact law of the default study: the one registry's (:class:`feedmix.settings.StudySettings`,
    which the bundled ``pipelines/default.toml`` and a definition that leaves them out share)."""
    from ..settings import StudySettings

    st = StudySettings()
    return st.model, st.contact


def fleet_twin(n_machines: int = 12, months: int = 18, seed: int = 7, k_a: float = 1.2e-4,
               L_bg_km: float = 15000.0, log_seconds: float = 90.0, rate: float = 50.0,
               depth_error: float = 0.3e-3, sensor_height: float = 0.5, start=dt.date(2025, 1, 31),
               wear: wm.WearParams | None = None, params: MixerParams | None = None,
               model: str | None = None, contact: str | None = None, yard_friction=None) -> FleetTwin:
    """Make the twin (module docstring).

    Parameters
    ----------
    n_machines, months, seed : int
        Machines (designs alternate, baseline first), monthly readings, seed.
    k_a : float
        True abradability [mm^3 J^-1].
    L_bg_km : float
        True background life [km].
    log_seconds, rate : float
        Length [s] and sample rate [Hz] of each machine's log.
    depth_error : float
        Standard deviation of a tread reading [m].
    sensor_height : float
        Accelerometer height above the centre of mass [m].
    start : datetime.date
        Date of the first reading (new tyres).
    wear : WearParams, optional
        Tread geometry (the truth's k_a and L_bg_km are the arguments above).
    params : MixerParams, optional
        Mixer parameters (each machine replaces m, m2 and omega).
    model, contact : str, optional
        Model and contact law that make the logs' slip energy (recorded in ``truth``);
        the default study's when omitted (:func:`default_study_law`).
    yard_friction : sequence of float, optional
        Friction coefficient of each machine's yard [-], cycled over the machines (a wet or
        manured yard below the baseline's breakaway, 0.399 at the defaults, makes its standing
        tyres slide); ``params.f`` for every machine when omitted.  Recorded in ``truth``, not
        in the machines table (a fleet does not know its yards' friction).
    """
    from ..fusion.synthetic import working_day_log

    if model is None or contact is None:
        law = default_study_law()
        model, contact = model or law[0], contact or law[1]
    rng = np.random.default_rng(seed)
    wear = wear or wm.WearParams()
    params = params or MixerParams()
    area, usable = wm.tread_area(wear), wm.usable_depth(wear)
    mrows, trows, urows, logs, truth_m = [], [], [], {}, {}
    for i in range(n_machines):
        name = f"M{i + 1:02d}"
        design = "baseline" if i % 2 == 0 else "two-way"
        mass = float(rng.uniform(3000.0, 4400.0))
        omega = float(rng.uniform(2.8, 3.5))
        per_day = float(rng.uniform(2.0, 4.0))          # operating hours a day
        share = float(rng.uniform(0.4, 0.8))            # auger hours per operating hour
        kmh = float(rng.uniform(1.5, 5.0))              # km per operating hour (the default day: 4.5)
        f = float(yard_friction[i % len(yard_friction)]) if yard_friction is not None else params.f
        # the auger at standstill: V = 0 (the mixer's V, 1.4 m/s, would roll the tyre law's tyres)
        log, truth = working_day_log(params.replace(m=mass, omega=omega, m2=params.m2 + mass - params.m, V=0.0, f=f),
                                     design, log_seconds, rate, sensor_height=sensor_height, seed=seed * 100 + i,
                                     model=model, contact=contact)
        logs[name] = log
        slip = np.asarray(truth["slip_energy"], float) / log_seconds * 3600.0   # [J per auger hour] per wheel
        mrows.append({"machine": name, "design": design, "sensor_height_m": sensor_height,
                      "notes": f"synthetic: {mass:.0f} kg, {omega:.2f} rad/s"})
        d0 = 16e-3 + rng.normal(0.0, 0.2e-3, 2)
        hours = aug = km = 0.0
        date = start
        for month in range(months + 1):
            if month > 0:
                nxt = _month_end(start, month)
                days = (nxt - date).days
                op = per_day * days * (1 + 0.1 * rng.standard_normal())
                a = min(op, op * share * (1 + 0.05 * rng.standard_normal()))
                k = kmh * op * (1 + 0.1 * rng.standard_normal())
                hours, aug, km, date = hours + op, aug + a, km + k, nxt
                urows.append({"machine": name, "date": date, "operating_hours": round(op, 2),
                              "auger_hours": round(a, 2), "km": round(k, 1)})
            for wheel, tyre in ((0, "left"), (1, "right")):
                depth = d0[wheel] - k_a * MM3 * slip[wheel] * aug / area - usable / L_bg_km * km
                if depth < wear.tread_depth - usable:  # worn to the replacement depth: replaced, no more readings
                    continue
                trows.append({"machine": name, "tyre": tyre, "date": date, "hours": round(hours, 1),
                              "depth_mm": round((depth + rng.normal(0.0, depth_error)) * 1e3, 1)})
        truth_m[name] = {"design": design, "mass": mass, "omega": omega, "slip_per_auger_hour": slip.tolist(),
                         "auger_share": share, "km_per_hour": kmh, "hours_per_day": per_day, "yard_friction": f}
    return FleetTwin(pd.DataFrame(mrows), pd.DataFrame(trows), pd.DataFrame(urows), logs,
                     {"k_a": k_a, "L_bg_km": L_bg_km, "machines": truth_m, "depth_error": depth_error,
                      "model": model, "contact": contact})


def _month_end(start: dt.date, months: int) -> dt.date:
    y, m = divmod(start.month - 1 + months, 12)
    first_next = dt.date(start.year + y + (m + 1) // 12, (m + 1) % 12 + 1, 1)
    return first_next - dt.timedelta(days=1)


def true_fleet_gain(twin: FleetTwin, study, wear: wm.WearParams | None = None) -> float:
    """The fleet gain the twin's truth implies (true slip, true wear law, the truth model's design ratio at each
    machine's own yard friction) [-]."""
    from ..dutycycle import DutyCycle, Phase
    from .answer import MachineInputs, fleet_gain_samples

    wear = wear or study.wear
    variant = f"{twin.truth['model']}/{twin.truth['contact']}"
    inputs = []
    for name, t in twin.truth["machines"].items():
        f = t.get("yard_friction", study.params.f)  # each machine on its own yard
        day = DutyCycle((Phase("standstill", 60.0, t["omega"], t["mass"], t["mass"], 0.0, f, 1),))
        ratio, _ = study.slip_ratios(day, t["design"], [study.baseline, study.improved], [variant])
        inputs.append(MachineInputs(name, t["design"], {variant: t["slip_per_auger_hour"]}, ratio,
                                    t["auger_share"], t["km_per_hour"], t["hours_per_day"]))
    s = pd.DataFrame({"k_a": [twin.truth["k_a"]], "L_bg": [twin.truth["L_bg_km"]], "c": [1.0],
                      "variant": pd.array([variant], dtype="string")})
    return float(fleet_gain_samples(inputs, s, study.baseline, study.improved, wm.tread_area(wear),
                                    wm.usable_depth(wear), "distance")[0])
