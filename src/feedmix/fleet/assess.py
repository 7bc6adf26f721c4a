"""The fleet assessment: measured duty cycles, the joint wear-law fit and the answer, in one call.

:func:`assess_fleet` is the fleet's orchestrator (like :class:`feedmix.study.Study`
for one working day): it takes the fleet's tables, each machine's fusion
summaries and the study (for the model ratios between designs and the wear
parameters), and calls, in order,

1. :func:`feedmix.fleet.duty.measured_cycle` per machine;
2. :meth:`feedmix.study.Study.slip_ratios` at each machine's measured duty cycle,
   for every model variant the fusion tried;
3. :func:`feedmix.fleet.wearfit.fit_wear_law` on the tread readings (when there are any);
4. :mod:`feedmix.fleet.answer` for the lives, the remaining lives, the gain per
   machine and for the fleet, and the evidence ladder's two measured rungs:
   "+ measured duty cycles" (the study bands as priors) and "+ tread readings"
   (the posterior).

It writes nothing; the pipeline's ``fleet`` stage stores what it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import wear as wm
from ..dutycycle import DutyCycle, Phase
from . import answer as ans
from .duty import MeasuredCycle, measured_cycle
from .tables import usage_at_readings
from . import checks
from .units import UNITS
from .wearfit import K_A_UNCONSTRAINED, NOT_SEPARATED, exposures, fit_wear_law

#: Length of the stand-in day the model ratios are computed on [s] (phases weighted by their measured shares;
#: a phase without a steady state is integrated from rest over its share of it).
RATIO_DAY = 120.0


@dataclass
class FleetResult:
    """Result of :func:`assess_fleet`.

    Attributes
    ----------
    machines : DataFrame
        Per machine: measured duty cycle, rates, life and gain (:func:`feedmix.fleet.answer.machine_answers`).
    tyres : DataFrame
        Per tyre: remaining life (empty without tread readings).
    posterior, prior : DataFrame
        Samples of the wear law (k_a, L_bg, c, variant) with the fleet gain of each.
    segments : DataFrame
        Every fused segment of every machine's logs.
    gain_map : DataFrame
        The fleet gain over k_a x L_bg (c = 1, preferred variant) with the posterior density.
    summary : dict
        Ladder rungs, fit, variants, warnings (``fleet_summary.json``).
    """

    machines: pd.DataFrame
    tyres: pd.DataFrame
    posterior: pd.DataFrame
    prior: pd.DataFrame
    segments: pd.DataFrame
    gain_map: pd.DataFrame
    summary: dict = field(default_factory=dict)

    def __post_init__(self):
        """Units in memory (``df.attrs["units"]``), L_bg's by the run's background mode (km or h)."""
        units = {**UNITS, "L_bg": self.summary.get("L_bg_unit", UNITS["L_bg"])}
        for df in (self.machines, self.tyres, self.posterior, self.prior, self.segments, self.gain_map):
            df.attrs["units"] = {c: units.get(c, "") for c in df.columns}


def measured_day(mc: MeasuredCycle, f: float, mass: float, drive_speed: float) -> DutyCycle:
    """The stand-in working day of a measured cycle: auger-on standstill and driving, by their shares.

    Parameters
    ----------
    mc : MeasuredCycle
    f : float
        Friction coefficient [-].
    mass : float
        Mixture mass where the logs did not measure it [kg].
    drive_speed : float
        Forward speed while driving [m s^-1] (the logs give the motion, not the speed).
    """
    m = mc.mass if math.isfinite(mc.mass) else mass
    share = mc.standstill_share if math.isfinite(mc.standstill_share) else 1.0
    phases = []
    for name, sh, V in (("auger on, standstill", share, 0.0), ("auger on, driving", 1.0 - share, drive_speed)):
        if sh > 0:
            phases.append(Phase(name, RATIO_DAY * sh, mc.omega, m, m, V, f, 1, "measured"))
    return DutyCycle(tuple(phases), name=f"measured, machine {mc.machine}", source="fused logs")


#: Kinds of the fleet's warnings that do not begin with their kind, by how their text begins.
_KIND_BY_START = {K_A_UNCONSTRAINED: "k_a_unconstrained", NOT_SEPARATED: "not_separated",
                  "k_a: the posterior presses": "k_a_at_band_end", "L_bg: the posterior presses": "L_bg_at_band_end"}


def warning_kind(text: str) -> str:
    """The stable kind of one of the fleet's warnings (fleet_summary.json ``warning_kinds``, in order).

    A warning that begins ``kind: `` is of that kind; a machine's is ``machine``; the others by
    how they begin (:data:`_KIND_BY_START`), else ``other``.
    """
    for start, kind in _KIND_BY_START.items():
        if text.startswith(start):
            return kind
    head = text.split(":", 1)[0]
    if head.startswith("machine "):
        return "machine"
    return head if head.isidentifier() and head.islower() else "other"


def _rates_from_usage(machine, usage, tread, cycle_default, warnings):
    """Auger share, km per operating hour and operating hours per day of a machine, and where they came from."""
    src = {}
    u = usage[usage["machine"] == machine] if usage is not None else None
    t = tread[tread["machine"] == machine] if tread is not None else None
    if u is not None and len(u) and u["operating_hours"].sum() > 0:
        op = float(u["operating_hours"].sum())
        share, kmh = float(u["auger_hours"].sum()) / op, float(u["km"].sum()) / op
        days = (u["date"].max() - u["date"].min()).days
        per_day = op * (len(u) - 1) / len(u) / days if days > 0 and len(u) > 1 else math.nan
        src = {"auger_share": "usage", "km_per_hour": "usage", "hours_per_day": "usage"}
    else:
        share, kmh, per_day = math.nan, math.nan, math.nan
    if not math.isfinite(per_day) and t is not None and len(t) > 1:
        days = (t["date"].max() - t["date"].min()).days
        if days > 0:
            per_day = float(t["hours"].max() - t["hours"].min()) / days
            src["hours_per_day"] = "tread readings"
    if not math.isfinite(kmh) and t is not None and t["km"].notna().sum() > 1:
        g = t[t["km"].notna()]
        dh = float(g["hours"].max() - g["hours"].min())
        if dh > 0:
            kmh = float(g["km"].max() - g["km"].min()) / dh
            src["km_per_hour"] = "tread odometer"
    op_s = cycle_default.operating_seconds_per_day
    if not math.isfinite(kmh):
        kmh = sum(p.V * p.duration * p.repeats for p in cycle_default.phases) / 1000 / (op_s / 3600)
        src["km_per_hour"] = "definition's duty cycle (assumed)"
        warnings.append(f"machine {machine}: no usage or odometer readings; the distance per hour "
                        f"({kmh:.2f} km/h) is the definition's duty cycle's, an assumption")
    if not math.isfinite(per_day):
        per_day = op_s / 3600
        src["hours_per_day"] = "definition's duty cycle (assumed)"
    return share, kmh, per_day, src


def assess_fleet(study, machines: pd.DataFrame, fused: dict, tread: pd.DataFrame | None = None,
                 usage: pd.DataFrame | None = None, mode: str = "distance", k_band=None, l_band=None,
                 n_samples: int = 1000, seed: int = 1, drive_speed: float | None = None,
                 l_log: bool | None = None) -> FleetResult:
    """Measured duty cycles, the joint fit and the answer for a fleet (module docstring).

    Parameters
    ----------
    study : feedmix.study.Study
        Wear parameters, designs, the baseline and improved design, the model.
    machines : DataFrame
        :func:`feedmix.fleet.tables.read_machines`.
    fused : dict
        ``{machine: {log name: fusion summary}}``; machines without logs are left out (warned).
    tread, usage : DataFrame, optional
        :func:`feedmix.fleet.tables.read_tread`, :func:`~feedmix.fleet.tables.read_usage`.
    mode : str
        Background wear per ``distance`` (km) or per operating ``hours``.
    k_band, l_band : (float, float), optional
        Prior bands of k_a [mm^3 J^-1] and L_bg [km or h]; the parameters' study bands by default.
    n_samples, seed : int
        Samples of the wear law, and the seed.
    drive_speed : float, optional
        Forward speed while driving [m s^-1]; the mean of the definition's driving phases by default.
    l_log : bool, optional
        L_bg's prior log-uniform (True) or uniform; by default log-uniform per distance, uniform per hour.
    """
    w = study.wear
    warnings: list[str] = []
    fusion_warnings: list[str] = []
    notes: list[str] = []
    if not wm.WearLaw(w).linear_in_energy:
        warnings.append(f"wear_law_not_energy: the study's wear law has exponent n = {w.exponent:g}, but the fleet "
                        "fit takes tread loss as k_a x slip energy (n = 1): its k_a, lives and gain are those of "
                        "energy wear, not of the study's law")
    k_band = tuple(k_band or w.spec("k_a")["plausible"])
    l_name = "L_bg_km" if mode == "distance" else "L_bg"
    l_band = tuple(l_band or w.spec(l_name)["plausible"])
    l_log = (mode == "distance") if l_log is None else l_log
    if drive_speed is None:
        drv = [p for p in study.cycle.phases if p.V > 0]
        drive_speed = (sum(p.V * p.duration * p.repeats for p in drv) / sum(p.duration * p.repeats for p in drv)
                       if drv else 1.4)
    f_band = next(((b.low, b.high) for b in study.study_bands() if b.key == "mixer.f"),
                  study.params.spec("f")["plausible"])
    area, usable = wm.tread_area(w), wm.usable_depth(w)
    repl = w.tread_depth * (1.0 - w.replacement_wear)
    base, impr = study.baseline, study.improved
    inputs: list[ans.MachineInputs] = []
    rows, seg_rows, c_std = [], [], []
    for _, mrow in machines.iterrows():
        name, design = mrow["machine"], mrow["design"]
        logs = fused.get(name) or {}
        if not logs:
            warnings.append(f"machine {name}: no fused logs; its slip energy is not measured and its tread "
                            "readings are left out")
            continue
        mc = measured_cycle(name, design, logs)
        fusion_warnings += [f"machine {name}: {x}" for x in mc.warnings]
        _, said = checks.design_label(name, design, logs, dict(study.designs))
        warnings += [f"{kind}: {text}" for kind, text in said]
        for log, s in logs.items():
            for seg in s.get("segments", []):
                seg_rows.append({"machine": name, "log": log, "start_s": seg["start_s"], "end_s": seg["end_s"],
                                 "kind": seg["kind"], "motion": seg.get("motion", ""),
                                 "mean_omega": seg.get("mean_omega_rad_s"),
                                 "mean_mixture_mass": seg.get("mean_mixture_mass_kg"),
                                 "slip_energy": float(np.mean(list(seg["slip_energy_J"].values()))),
                                 "slip_energy_std": float(np.mean(list(seg["slip_energy_std_J"].values())))})
        if mc.auger_seconds <= 0:
            warnings.append(f"machine {name}: its logs hold no auger-on time; left out")
            continue
        yard = mrow.get("yard_friction", math.nan)
        known_f = yard is not None and math.isfinite(yard)
        f_used = float(yard) if known_f else study.params.f
        day = measured_day(mc, f_used, study.params.m, drive_speed)
        ratios, ratio_notes = study.slip_ratios(day, design, [base, impr], list(mc.slip_per_auger_hour))
        notes += [f"machine {name}: {n}" for n in ratio_notes]
        spread = {}
        if not known_f and mc.nominal in ratios:
            # the yard's friction is not known: how much does the design ratio move over the friction band?
            for end, f_end in zip(("low", "high"), f_band):
                r_end, _ = study.slip_ratios(measured_day(mc, f_end, study.params.m, drive_speed), design,
                                             [base, impr], [mc.nominal])
                spread[end] = r_end.get(mc.nominal, {}).get(impr, math.nan)
            said_f = checks.yard_friction(name, ratios[mc.nominal][impr], spread, f_band, f_used, impr)
            warnings += [f"{kind}: {text}" for kind, text in said_f]
        slip = {v: mc.slip_per_auger_hour[v] for v in ratios}
        share, kmh, per_day, src = _rates_from_usage(name, usage, tread, study.cycle, warnings)
        if not math.isfinite(share):
            share = mc.auger_share
            src["auger_share"] = "logs (the logged stretch, not the whole day: assumed representative)"
        inputs.append(ans.MachineInputs(name, design, slip, ratios, share, kmh, per_day))
        c_std.append(mc.parameter_rel_std)
        nominal = mc.nominal if mc.nominal in slip else next(iter(slip))
        rows.append({"machine": name, "design": design, "logs": mc.logs,
                     "auger_on_standstill_s": mc.seconds["auger_on_standstill"],
                     "auger_on_driving_s": mc.seconds["auger_on_driving"], "auger_off_s": mc.seconds["auger_off"],
                     "mean_omega": mc.omega, "mean_mixture_mass": mc.mass,
                     "slip_per_auger_hour": float(np.mean(slip[nominal])),
                     "slip_per_auger_hour_spread": float(np.std([np.mean(v) for v in slip.values()])),
                     "ratio_improved": ratios[nominal][impr] if nominal in ratios else math.nan,
                     "yard_friction": f_used, "yard_friction_source": "machines table" if known_f else "definition",
                     "ratio_improved_f_low": spread.get("low", math.nan),
                     "ratio_improved_f_high": spread.get("high", math.nan),
                     "sources": "; ".join(f"{k}: {v}" for k, v in src.items())})
    if not inputs:
        raise ValueError("no machine of the fleet has fused logs with the auger on: nothing is measured")
    variants = [v for v in inputs[0].slip if all(v in m.slip for m in inputs)]
    for m in inputs:
        m.slip = {v: m.slip[v] for v in variants}
        m.ratio = {v: m.ratio[v] for v in variants}
    cs = float(np.mean(c_std)) if c_std else 0.0
    cs = cs if math.isfinite(cs) else 0.0
    prior = ans.prior_samples(k_band, l_band, cs, variants, n_samples, seed, l_log)
    prior["gain"] = ans.fleet_gain_samples(inputs, prior, base, impr, area, usable, mode)
    fit, tyres, posterior = None, pd.DataFrame(), None
    used = {m.machine for m in inputs}
    if tread is not None:
        rd = tread[tread["machine"].isin(used)].reset_index(drop=True)
        if len(rd):
            rd = usage_at_readings(rd, usage)  # the distance and auger hours each reading had run up
            exp = exposures(rd, {m.machine: m.slip for m in inputs}, {m.machine: m.auger_share for m in inputs},
                            {m.machine: m.km_per_hour for m in inputs}, mode)
            fit = fit_wear_law(exp, area, usable, k_band, l_band, cs, n_samples, seed, l_log=l_log)
            # the fit's assumptions checked against the same readings (:mod:`feedmix.fleet.checks`)
            variant = fit.summary["preferred_variant"]
            labels = [f"machine {m} tyre {t} on {d}" for m, t, d in zip(rd["machine"], rd["tyre"], rd["date"])]
            bad, said = checks.reading_outliers(exp, variant, labels)
            if bad.any() and len(rd) - int(bad.sum()) - len(exp.tyre_keys) >= 3:
                rd = rd[~bad].reset_index(drop=True)
                exp = exposures(rd, {m.machine: m.slip for m in inputs}, {m.machine: m.auger_share for m in inputs},
                                {m.machine: m.km_per_hour for m in inputs}, mode)
                fit = fit_wear_law(exp, area, usable, k_band, l_band, cs, n_samples, seed, l_log=l_log)
                variant = fit.summary["preferred_variant"]
            alt = exposures(rd, {m.machine: m.slip for m in inputs}, {m.machine: m.auger_share for m in inputs},
                            {m.machine: m.km_per_hour for m in inputs}, "hours" if mode == "distance" else "distance")
            bg, said_bg = checks.background_mode(exp, alt, variant, mode)
            between, said_between = checks.between_machines(exp, variant)
            fit.summary["checks"] = {"background_mode": bg, "between_machines": between,
                                     "reading_outliers": int(bad.sum())}
            warnings += fit.warnings + [f"{kind}: {text}" for kind, text in said + said_bg + said_between]
            posterior = fit.samples.copy()
            posterior["gain"] = ans.fleet_gain_samples(inputs, posterior, base, impr, area, usable, mode)
            tyres = ans.tyre_answers(inputs, rd, fit.samples, exp.slip, exp.background, area, usable, repl, mode,
                                     reading_std=fit.summary["residual_std_m"], seed=seed)
    best = posterior if posterior is not None else prior
    mtab = pd.DataFrame(rows).merge(ans.machine_answers(inputs, best, base, impr, area, usable, mode),
                                    on=["machine", "design"])
    variant = fit.summary["preferred_variant"] if fit else variants[0]
    ks = fit.grid["k_a"] if fit else np.exp(np.linspace(math.log(k_band[0]), math.log(k_band[1]), 61))
    ls = fit.grid["L_bg"] if fit else (np.exp(np.linspace(math.log(l_band[0]), math.log(l_band[1]), 61))
                                      if l_log else np.linspace(*l_band, 61))
    g = ans.gain_map(inputs, base, impr, ks, ls, variant, area, usable, mode)
    kk, ll = np.meshgrid(ks, ls, indexing="ij")
    gmap = pd.DataFrame({"k_a": kk.ravel(), "L_bg": ll.ravel(), "gain": g.ravel(),
                         "density": fit.grid["density"].ravel() if fit else np.nan})
    rungs = {"duty_cycles": {**ans.summarize_gain(prior["gain"]), "n": len(prior),
                             "what": "measured duty cycles, wear law from the study bands"}}
    if posterior is not None:
        rungs["tread"] = {**ans.summarize_gain(posterior["gain"]), "n": len(posterior),
                          "what": "measured duty cycles and tread readings (posterior of the wear law)"}
    summary = {"machines": len(inputs), "machines_listed": int(len(machines)), "background": mode,
               "L_bg_unit": "km" if mode == "distance" else "h", "k_a_band": list(k_band), "L_bg_band": list(l_band),
               "variants": variants, "gain_map_variant": variant, "parameter_rel_std": cs,
               "baseline": base, "improved": impr, "drive_speed": drive_speed, "rungs": rungs,
               "fit": fit.summary if fit else None, "warnings": warnings,
               "warning_kinds": [warning_kind(w) for w in warnings],
               "fusion_warnings": fusion_warnings, "notes": notes,
               "example": bool(machines.attrs.get("example") or (tread is not None and tread.attrs.get("example")))}
    seg = pd.DataFrame(seg_rows)
    return FleetResult(mtab, tyres, posterior if posterior is not None else prior.iloc[:0], prior, seg, gmap,
                       summary)
