"""The wear study: one object that puts the model, the duty cycle and the wear law together.

:class:`Study` is feedmix's only orchestrator of the physics (like pvlib's
``ModelChain``): it holds the parameter sets, the duty cycle, the two designs
compared and the model choices, and each of its methods is a short list of
calls to the pure model functions that returns a documented result object:

* :meth:`Study.days` -- slip energy of each design over the working day
  (:func:`feedmix.dutycycle.day_slip_energy`);
* :meth:`Study.compare` -- the paired comparison: tread loss, tyre life, the
  durability gain G, the mixer's share s of the baseline wear, the slip-work
  ratio r and the abradability at which G meets the paper's claim
  (:class:`Comparison`);
* :meth:`Study.monte_carlo` -- G under the uncertain parameters, paired,
  seeded, on any mapper (:class:`MonteCarlo`);
* :meth:`Study.sensitivity` -- one-at-a-time sensitivity for a tornado chart
  (:class:`Sensitivity`);
* :meth:`Study.calibrate` -- k_a fitted to measured tread depths, and the
  comparison re-run with it (:class:`CalibrationResult`);
* :meth:`Study.example_series` -- the paper's run from rest and a window on
  each phase's steady state (:class:`ExampleSeries`);
* :meth:`Study.reproduction` -- the paper reproduction table;
* :meth:`Study.contact_comparison` -- G, s and r under several contact laws side by
  side, and the tyres' breakaway margins (:class:`ContactComparison`);
* :meth:`Study.gain_map` -- G over (f, omega) with the breakaway lines (:class:`GainMap`);
* :meth:`Study.assumptions` -- every parameter with its value, source and band.

One private rule (:func:`_gain_rule`) turns the two designs' wear-work rates
into lives and the gain, for the comparison and for every Monte Carlo sample.
The study writes nothing; the pipeline (:mod:`feedmix.pipeline`) stores what
it returns.
"""

from __future__ import annotations

import contextlib
import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
import pandas as pd

from . import wear as wm
from .bands import DURATION_SPREAD  # relative spread of each phase duration (assumed: +-30 %)
from .designs import DESIGNS, Design, get_design, net_unbalance
from .dutycycle import (DayResult, DutyCycle, day_slip_energy, phase_contact, phase_mean_power, phase_params,
                        standing_demand_ratio)
from .errors import SimulationError
from .laws import PAPER_LAW, get_law
from .params import MixerParams
from .settings import StudySettings
from .wear import WearParams

#: The study's defaults: the one registry (:class:`feedmix.settings.StudySettings`).
_DEFAULTS = StudySettings()

#: Mixer parameters the phases carry: a sample of one moves every phase's value (:meth:`DutyCycle.with_mixer`).
PHASE_VALUES = ("m", "omega", "f")

#: The paper's claim: the two-way auger makes the tyres last 16-20 % longer (Abstract, Conclusions 3).
PAPER_CLAIM = (0.16, 0.20)


#: Window of the paper's simulation from rest [s] and its sample rate [Hz] (the time axis of Fig. 3, 4, 6, 7).
PAPER_SERIES = (20.0, 100.0)

#: Partition name of the paper's run from rest among the example series.
PAPER_PHASE = "paper"

#: Units of the study tables' columns.
#: The unit of a column whose rows carry their own unit in the column ``unit`` (the sensitivity table).
ROW_UNIT = "per row: column unit"

#: Units of the study tables' columns; a sampled parameter's column ``<table>_<name>`` has its parameter's.
UNITS = {
    "design": "", "phase": "", "parameter": "", "unit": "", "failure": "",
    "duration": "s", "slip_energy": "J", "tread_loss": "m", "repeats": "1", "tyre": "1",
    "slip_energy_1": "J", "slip_energy_3": "J", "wear_work_1": "J", "wear_work_3": "J",
    "slip_energy_day": "J", "mean_slip_power": "W", "tread_loss_day": "m", "slip_tread_loss_day": "m",
    "life_hours": "h", "life_days": "d", "mixer_share": "1", "gain": "1",
    "life_baseline": "h", "life_improved": "h", "share": "1", "ratio": "1",
    "default": ROW_UNIT, "low": ROW_UNIT, "high": ROW_UNIT, "gain_default": "1", "gain_low": "1", "gain_high": "1", "swing": "1",
    "mass": "kg", "omega": "rad s^-1", "V": "m s^-1", "f": "1", "seconds": "s", "rate": "Hz",
    "peak_x2": "m", "peak_phi": "rad", "peak_a2": "m s^-2", "window_slip_power": "W",
    "phase_slip_power": "W", "max_wheel_asymmetry": "m",
    "contact": "", "study_law": "", "warnings": "", "slip_energy_baseline": "J", "slip_energy_improved": "J",
    "standstill_share": "1", "f_breakaway": "1",
    "standing_demand_baseline": "1", "standing_demand_improved": "1",
}

#: Time a design ratio integrates a standing phase of a law without a standstill steady state from rest [s]
#: (the regularised Coulomb law: the stuck wheels' free oscillation, of the ~3 s modes, has settled into
#: its slip pattern long before; assumed).
RATIO_WINDOW = 120.0

#: The roles of the two designs compared, as the Monte Carlo's columns name them.
ROLES = ("baseline", "improved")


def _param_unit(column: str) -> str:
    """The unit of a sampled parameter's column ``<table>_<name>`` (``wear_L_bg_km`` -> ``km``); '' if none."""
    table, _, name = column.partition("_")
    cls = {"mixer": MixerParams, "wear": WearParams}.get(table)
    return cls.spec(name)["unit"] if cls is not None and name in cls.names() else ""


def units_for(df: pd.DataFrame) -> dict:
    """Units of a study table's columns (durations of phases in s, sampled parameters in their own unit)."""
    return {c: ("s" if c.startswith("duration_") else UNITS.get(c) or _param_unit(c)) for c in df.columns}


def with_units(df: pd.DataFrame, units: Mapping | None = None) -> pd.DataFrame:
    """``df`` with its columns' units in ``df.attrs["units"]`` (as a Parquet file read back has them); returns ``df``."""
    df.attrs["units"] = {c: u for c, u in (units_for(df) if units is None else units).items() if c in df.columns}
    return df


# ------------------------------------------------------------------------------------------- results

@dataclass
class Comparison:
    """Result of :meth:`Study.compare`: both designs on the same working day.

    Attributes
    ----------
    phases : DataFrame
        Per design, phase and tyre: slip energy per day [J], tread loss per day [m].
    tyres : DataFrame
        Per design and tyre: slip energy per day [J], tread loss per day [m], mean slip
        power [W], life in operating hours [h] and calendar days [d], mixer share [-], gain [-].
    gain : float
        Durability gain G of the improved design, on the tyre that wears first [-].
    ratio : float
        Slip-work ratio r = improved / baseline on that tyre [-].
    share : float
        Mixer's share s of the baseline tread wear [-].
    k_a_for_claim : dict
        Abradability [mm^3 J^-1] at which G equals each value of the claim.
    share_for_claim : list of float
        Mixer share s [-] at which G equals each value of the claim, at this r
        (G = 1 / (1 - s (1 - r)) - 1 solved for s).
    claim : tuple of float
        The claim checked (:data:`PAPER_CLAIM`) [-].
    meta : dict
        baseline, improved, model, contact, method, operating_hours_per_day [h],
        operating_days_per_year [d], duration_spread [-], angular_frequency [rad s^-1]
        (the free angular mode sqrt(C_K / I2) of the paper's model), radius_ratio [-]
        (net unbalance radius improved / baseline).
    """

    phases: pd.DataFrame
    tyres: pd.DataFrame
    gain: float
    ratio: float
    share: float
    k_a_for_claim: dict
    share_for_claim: list = field(default_factory=list)
    claim: tuple = PAPER_CLAIM
    meta: dict = field(default_factory=dict)

    def __post_init__(self):  # units in memory, as a Parquet file read back has them (df.attrs["units"])
        with_units(self.phases)
        with_units(self.tyres)

    def summary(self) -> dict:
        """The headline numbers as a plain dictionary (the ``comparison`` of ``wear_summary.json``)."""
        return {"gain": self.gain, "ratio": self.ratio, "share": self.share,
                "k_a_for_claim": {f"{g:.2f}": v for g, v in self.k_a_for_claim.items()},
                "share_for_claim": list(self.share_for_claim), "claim": list(self.claim), **self.meta}


@dataclass
class MonteCarlo:
    """Result of :meth:`Study.monte_carlo`.

    Attributes
    ----------
    samples : DataFrame
        One row per sample: the sampled parameters (columns ``wear_k_a``, ``mixer_f``,
        ``duration_<phase>``...), then gain [-], life_baseline, life_improved [h],
        share [-], ratio [-] and ``failure`` (null, or why the sample has no result).
    """

    samples: pd.DataFrame
    claim: tuple = PAPER_CLAIM

    def __post_init__(self):  # units in memory, as a Parquet file read back has them (df.attrs["units"])
        with_units(self.samples)

    def summary(self) -> dict:
        """Median and 5-95 % interval of G and the claim check (``gain_summary.json``)."""
        return summarize(self.samples, self.claim)


@dataclass
class Sensitivity:
    """Result of :meth:`Study.sensitivity`: one row per parameter, largest swing first.

    ``table`` columns: parameter, unit, default, low, high, gain_default, gain_low,
    gain_high, swing = |gain_high - gain_low| [-].
    """

    table: pd.DataFrame

    def __post_init__(self):  # units in memory, as a Parquet file read back has them (df.attrs["units"])
        with_units(self.table)

    def largest(self) -> dict:
        """The parameter that moves G most: name, low and high gain [-]."""
        top = self.table.iloc[0]
        return {"parameter": str(top["parameter"]), "gain_low": float(top["gain_low"]),
                "gain_high": float(top["gain_high"]), "swing": float(top["swing"])}


@dataclass
class CalibrationResult:
    """Result of :meth:`Study.calibrate`.

    Attributes
    ----------
    fit : feedmix.calibration.Calibration
        k_a and its standard error from the tread depths.
    comparison : Comparison or None
        The comparison with the fitted k_a (None when the fit is negative).
    design : str
        Design the tyres were measured on.
    source : dict
        ``file`` (name of the tread CSV) and ``example`` (True when the file says
        it is an invented example, not a measurement).
    k_a_by_law : dict
        k_a fitted to the same readings under each contact law refitted (the study's own
        included) [mm^3 J^-1], by law name.
    k_a_band : tuple of float or None
        The study band of k_a (low, high) [mm^3 J^-1]; None when the study does not vary k_a.
    warnings : list of str
        What the numbers need said beside them: the laws disagree by more than the
        statistical interval, the fitted k_a lies outside its study band, a law had no result.
    """

    fit: object
    comparison: Comparison | None
    design: str
    source: dict
    k_a_by_law: dict = field(default_factory=dict)
    k_a_band: tuple | None = None
    warnings: list = field(default_factory=list)

    @property
    def gain(self) -> float | None:
        return self.comparison.gain if self.comparison else None

    @property
    def law_spread(self) -> float:
        """Largest minus smallest k_a over the contact laws refitted [mm^3 J^-1] (0 with one law)."""
        k = [v for v in self.k_a_by_law.values() if math.isfinite(v)]
        return float(max(k) - min(k)) if k else 0.0

    @property
    def law_spread_exceeds_sigma(self) -> bool:
        """True when the laws' k_a spread exceeds the fit's statistical 1-sigma interval."""
        return self.law_spread > self.fit.k_a_std

    @property
    def outside_band(self) -> bool:
        """True when the fitted k_a lies outside its study band (False without a band)."""
        return self.k_a_band is not None and not (self.k_a_band[0] <= self.fit.k_a <= self.k_a_band[1])

    def to_dict(self) -> dict:
        """The fit's numbers (:meth:`feedmix.calibration.Calibration.to_dict`) and the laws' spread and band check
        (the ``calibration`` of ``wear_summary.json``)."""
        return {**self.fit.to_dict(), "k_a_by_law": dict(self.k_a_by_law), "law_spread": self.law_spread,
                "law_spread_exceeds_sigma": self.law_spread_exceeds_sigma,
                "k_a_band": list(self.k_a_band) if self.k_a_band is not None else None,
                "outside_band": self.outside_band, "warnings": list(self.warnings)}


@dataclass
class ExampleSeries:
    """Result of :meth:`Study.example_series`.

    Attributes
    ----------
    series : dict
        ``{(design, phase): SimulationResult}``; phase :data:`PAPER_PHASE` is the paper's run from
        rest, the others a window on each auger-on phase's periodic steady state.
    windows : DataFrame
        One row per series: design, phase, mass [kg] (the mixture mass it was computed at: the
        middle of a ramp), omega [rad s^-1], V [m s^-1], f [-], seconds [s], rate [Hz],
        contact, peak_x2 [m], peak_phi [rad], peak_a2 [m s^-2], window_slip_power [W] (mean
        per wheel over the window), phase_slip_power [W] (mean per wheel over the whole
        phase, ramp included; NaN for the paper's run), max_wheel_asymmetry [m] (max |x1 - x3|).
    settings : dict
        Lengths [s] and rates [Hz] of the paper's run and the windows, the mass rule, and
        the free angular mode sqrt(C_K / I2) [rad s^-1].
    """

    series: dict
    windows: pd.DataFrame
    settings: dict = field(default_factory=dict)


@dataclass
class ContactComparison:
    """Result of :meth:`Study.contact_comparison`: the same study under several contact laws.

    Attributes
    ----------
    table : DataFrame
        One row per contact law: contact, study_law (True for the study's own law), gain G [-],
        share s [-], ratio r [-], slip_energy_baseline and slip_energy_improved [J] (per tyre and
        day, the baseline's first-worn tyre), standstill_share [-] (share of that baseline
        tyre's slip energy made in the phases with V = 0), life_baseline, life_improved [h],
        warnings (the days' warnings, e.g. phases integrated for want of a steady state; "" if none).
    margins : DataFrame
        Breakaway margins per design and phase (:func:`feedmix.breakaway.margins`; the
        ``tyre`` law linearised below breakaway, whatever the study's law).
    """

    table: pd.DataFrame
    margins: pd.DataFrame

    def __post_init__(self):  # units in memory, as a Parquet file read back has them (df.attrs["units"])
        with_units(self.table)

    def summary(self) -> dict:
        """G, s, r per law and the smallest margin per design (plain numbers)."""
        laws = {str(r["contact"]): {k: (bool(r[k]) if k == "study_law" else float(r[k]))
                                    for k in ("study_law", "gain", "share", "ratio", "standstill_share")}
                for _, r in self.table.iterrows()}
        worst = {}
        for design, grp in self.margins.groupby("design", sort=False):
            row = grp.loc[grp["margin_ratio"].idxmin()]
            worst[str(design)] = {"phase": str(row["phase"]), "demand": float(row["demand"]),
                                  "mu_N": float(row["mu_N"]), "margin_ratio": float(row["margin_ratio"]),
                                  "sticks": bool(row["sticks"]), "f_breakaway": float(row["f_breakaway"])}
        return {"laws": laws, "smallest_margin": worst}


@dataclass
class GainMap:
    """Result of :meth:`Study.gain_map`: G over (f, omega) and the breakaway lines to draw on it.

    Attributes
    ----------
    table : DataFrame
        f [-], omega [rad s^-1], gain [-], ratio [-], share [-], contact
        (:func:`feedmix.breakaway.gain_map`).
    lines : DataFrame
        design, phase, omega [rad s^-1], f_breakaway [-] (:func:`feedmix.breakaway.breakaway_lines`):
        below its line a design's standing tyres slide.
    contact : str
        The contact law of the map.
    """

    table: pd.DataFrame
    lines: pd.DataFrame
    contact: str

    def __post_init__(self):  # units in memory, as a Parquet file read back has them (df.attrs["units"])
        with_units(self.table)
        with_units(self.lines)


#: The laws :meth:`Study.contact_comparison` sets side by side (the study's own law is added).
COMPARED_LAWS = ("sine", "physical", "tyre")


# ------------------------------------------------------------------------------------------ the rule

def _gain_rule(rate_base, rate_impr, wear: WearParams) -> dict:
    """Lives, gain, share and ratio from both designs' wear-work rates per tyre [W].

    The tyre of the baseline that wears first sets the replacement; G compares
    the shortest lives (:func:`feedmix.wear.durability_gain`), s and r are taken
    on that tyre.
    """
    rate_base, rate_impr = np.asarray(rate_base, float), np.asarray(rate_impr, float)
    life_b, life_i = wm.tyre_life_hours(rate_base, wear), wm.tyre_life_hours(rate_impr, wear)
    first = int(np.argmin(life_b))
    return {"gain": float(wm.durability_gain(np.min(life_i), np.min(life_b))),
            "life_baseline": float(np.min(life_b)), "life_improved": float(np.min(life_i)),
            "share": float(wm.mixer_share(rate_base[first], wear)),
            "ratio": float(rate_impr[first] / rate_base[first]) if rate_base[first] > 0 else float("nan"),
            "first": first, "lives": (np.asarray(life_b), np.asarray(life_i))}


def _failed(reason: str) -> dict:
    nan = float("nan")
    return {"gain": nan, "life_baseline": nan, "life_improved": nan, "share": nan, "ratio": nan,
            "failure": reason}


# ------------------------------------------------------------------------------------------- the study

@dataclass(frozen=True)
class Study:
    """Two auger designs on one working day, with the wear law and the model choices.

    Parameters
    ----------
    params : MixerParams
        Mixer parameters (each phase of the cycle replaces omega, m, m2, f and V).
    wear : WearParams
        Tyre and wear-law parameters.
    cycle : DutyCycle
        The working day.
    designs : mapping
        Designs by name (the built-ins plus any from a definition's ``[designs]``).
    baseline, improved : str
        Names of the designs compared.
    model, contact, method : str
        Model variant, contact law and day method (:func:`feedmix.dutycycle.day_slip_energy`); their
        defaults, and ``background``'s, are the one registry's (:class:`feedmix.settings.StudySettings`:
        paper, tyre, fast, distance), the same as a definition that leaves them out.
    claim : (float, float)
        The gain band checked [-] (:data:`PAPER_CLAIM`).
    duration_spread : float
        Relative spread of each phase duration in the uncertainty study [-] (assumed).

    Examples
    --------
    >>> from feedmix.dutycycle import DutyCycle, Phase
    >>> day = DutyCycle((Phase("mixing", 600.0, 3.14, 4000.0, 4000.0, 0.0, 0.5, 1),
    ...                  Phase("drive", 600.0, 3.14, 4000.0, 4000.0, 1.4, 0.5, 1)))
    >>> c = Study(MixerParams(), WearParams(), day).compare()
    >>> round(c.ratio, 2), c.meta["contact"], c.meta["background"]
    (0.2, 'tyre', 'distance')
    """

    params: MixerParams
    wear: WearParams
    cycle: DutyCycle
    designs: Mapping = field(default_factory=lambda: dict(DESIGNS))
    baseline: str = _DEFAULTS.baseline
    improved: str = _DEFAULTS.improved
    model: str = _DEFAULTS.model
    contact: str = _DEFAULTS.contact
    method: str = _DEFAULTS.method
    claim: tuple = PAPER_CLAIM
    duration_spread: float = DURATION_SPREAD
    #: Background wear per operating ``hours`` (L_bg) or per ``distance`` driven (L_bg_km).
    background: str = _DEFAULTS.background
    #: The study bands (:func:`feedmix.bands.resolve_bands`); empty: the parameters' default bands.
    bands: tuple = ()

    @classmethod
    def from_config(cls, cfg, with_bands: bool = False) -> "Study":
        """The study of a pipeline definition (:class:`feedmix.config.Config` or a stage's slice of it).

        ``with_bands`` reads the definition's ``[bands]`` (the stages that sample declare it).
        """
        st = cfg.study
        extra = {"bands": cfg.bands, "duration_spread": cfg.duration_spread} if with_bands else {}
        return cls(cfg.params, cfg.wear, cfg.cycle, cfg.designs, st["baseline"], st["improved"], st["model"],
                   st["contact"], st["method"], background=st["background"], **extra)

    # ------------------------------------------------------------------------------ background
    def km_per_hour(self, durations=None) -> float:
        """Distance driven per operating hour of the day [km h^-1] (phase speeds x durations)."""
        dur = np.array([ph.duration if durations is None else durations[i] for i, ph in enumerate(self.cycle.phases)])
        rep = np.array([ph.repeats for ph in self.cycle.phases])
        v = np.array([ph.V for ph in self.cycle.phases])
        op = float((dur * rep).sum())
        return float((v * dur * rep).sum()) / 1000.0 / (op / wm.HOUR) if op > 0 else 0.0

    def effective_wear(self, wear: WearParams | None = None, durations=None) -> WearParams:
        """The wear parameters with the background per operating hour: with background per ``distance``,
        L_bg = L_bg_km / (km per operating hour) [h] (the wear law of :mod:`feedmix.wear` is per hour)."""
        w = wear or self.wear
        if self.background != "distance":
            return w
        kmh = self.km_per_hour(durations)
        if kmh <= 0:
            raise SimulationError("background wear per distance needs a duty cycle that drives (a phase with V > 0)")
        return w.replace(L_bg=w.L_bg_km / kmh)

    # ----------------------------------------------------------------------------------- basics
    @property
    def pair(self) -> tuple[Design, Design]:
        """The baseline and improved :class:`~feedmix.designs.Design`."""
        return get_design(self.baseline, self.designs), get_design(self.improved, self.designs)

    def day(self, design: str, progress: Callable | None = None) -> DayResult:
        """Slip energy of one design over the day (:func:`feedmix.dutycycle.day_slip_energy`).

        With ``wear.p_ref = 0`` (from the data) its wear work is normalised by 1 W; :meth:`days`
        rescales both designs to the baseline's mean slip power.
        """
        return day_slip_energy(self.params, get_design(design, self.designs), self.cycle, self.model, self.contact,
                               self.method, self.wear.exponent, self.wear.p_ref or 1.0, progress=progress)

    def days(self, progress: Callable | None = None) -> dict[str, DayResult]:
        """:meth:`day` of the baseline and the improved design, by name.

        With ``wear.p_ref = 0`` and n != 1 the wear work p_ref (P / p_ref)^n of both designs is taken
        at p_ref = the baseline's mean slip power per tyre over the operating time (wear work at
        1 W times p_ref^(1 - n)).
        """
        out = {name: self.day(name, progress) for name in (self.baseline, self.improved)}
        law = wm.WearLaw(self.wear)
        p_ref = law.p_ref_from(float(np.mean(out[self.baseline].slip_energy)) / self.cycle.operating_seconds_per_day)
        if p_ref is not None:
            for day in out.values():
                day.table[["wear_work_1", "wear_work_3"]] *= law.rescale(p_ref)
                day.meta["p_ref"] = p_ref
        return out

    @property
    def paper_contact(self) -> str:
        """Contact law of the paper reproduction and the runs from rest: the paper's sine law (eq. (5)).

        They set feedmix against the paper's Fig. 3, 4, 6 and 7, which the paper computed with
        that law, whatever law the study's day uses (its phase windows and the day do).
        """
        return PAPER_LAW

    # ------------------------------------------------------------------------------ comparison
    def compare(self, days: Mapping[str, DayResult] | None = None, wear: WearParams | None = None) -> Comparison:
        """Paired wear comparison of the two designs on the day.

        Parameters
        ----------
        days : mapping, optional
            Day results by design name (from :meth:`days`), simulated when omitted.
        wear : WearParams, optional
            Wear parameters to use instead of the study's (the calibration re-runs with its k_a).
        """
        w = self.effective_wear(wear)
        des = self.pair
        days = days if days is not None else self.days()
        day_b, day_i = days[des[0].name], days[des[1].name]
        op_s = self.cycle.operating_seconds_per_day
        op_h = op_s / wm.HOUR
        rates = (day_b.wear_work / op_s, day_i.wear_work / op_s)
        rule = _gain_rule(*rates, w)
        phase_rows, tyre_rows = [], []
        for d, day, rate, life in zip(des, (day_b, day_i), rates, rule["lives"]):
            for _, row in day.table.iterrows():
                for wheel in (1, 3):
                    phase_rows.append({
                        "design": d.name, "phase": row["phase"], "tyre": wheel, "repeats": row["repeats"],
                        "duration": row["duration"], "slip_energy": row[f"slip_energy_{wheel}"],
                        "tread_loss": float(wm.slip_wear_rate(row[f"wear_work_{wheel}"], w)),
                    })
            for k, wheel in enumerate((1, 3)):
                slip_rate = float(wm.slip_wear_rate(rate[k], w))
                tyre_rows.append({
                    "design": d.name, "tyre": wheel, "slip_energy_day": day.slip_energy[k],
                    "mean_slip_power": day.slip_energy[k] / op_s,
                    "tread_loss_day": (wm.background_rate(w) + slip_rate) * op_s,
                    "slip_tread_loss_day": slip_rate * op_s,
                    "life_hours": life[k],
                    "life_days": float(wm.calendar_days(life[k], op_h, self.cycle.operating_days_per_year)),
                    "mixer_share": float(wm.mixer_share(rate[k], w)),
                    # per-tyre gain of the improved design (0 on the baseline's own rows)
                    "gain": float(rule["lives"][1][k] / rule["lives"][0][k] - 1.0) if d is des[1] else 0.0,
                })
        first = rule["first"]
        k_claim = {g: float(wm.k_a_for_gain(g, rates[0][first], rates[1][first], w)) for g in self.claim}
        s_claim = [float(wm.share_for_gain(g, rule["ratio"])) if rule["ratio"] < 1 else float("nan")
                   for g in self.claim]
        r_b, r_i = (net_unbalance(d)[0] for d in des)
        return Comparison(
            phases=pd.DataFrame(phase_rows), tyres=pd.DataFrame(tyre_rows), gain=rule["gain"], ratio=rule["ratio"],
            share=rule["share"], k_a_for_claim=k_claim, share_for_claim=s_claim, claim=tuple(self.claim),
            meta={"baseline": des[0].name, "improved": des[1].name, "model": self.model, "contact": self.contact,
                  "method": self.method, "operating_hours_per_day": op_h, "background": self.background,
                  "km_per_hour": self.km_per_hour(), "L_bg_hours_equivalent": w.L_bg,
                  "operating_days_per_year": self.cycle.operating_days_per_year,
                  "duration_spread": self.duration_spread,
                  "angular_frequency": float(math.sqrt(self.params.C_K / self.params.I2)),
                  "radius_ratio": float(r_i / r_b) if r_b > 0 else float("nan")})

    # ------------------------------------------------------------------------ uncertainty study
    def study_bands(self) -> tuple:
        """The bands varied (:func:`feedmix.bands.resolve_bands`; the default bands when none were given)."""
        from .bands import resolve_bands

        return self.bands or resolve_bands(None, self.params, self.wear, self.contact, self.background)[0]

    def uncertain_parameters(self) -> list[dict]:
        """The parameters the uncertainty study varies: name, column, default, low, high, distribution, unit.

        ``name`` is the definition's key path (``wear.k_a``, ``duration.loading``);
        ``column`` the name of its column in the Monte Carlo samples (``wear_k_a``),
        which SQL and ``DataFrame.query`` can select.  The bands come from the
        definition's ``[bands]`` (:mod:`feedmix.bands`).
        """
        out = []
        objs = {"mixer": self.params, "wear": self.wear}
        for b in self.study_bands():
            obj = objs[b.table]
            out.append({"name": b.key, "column": f"{b.table}_{b.name}", "default": getattr(obj, b.name),
                        "low": b.low, "high": b.high, "distribution": b.distribution,
                        "unit": obj.spec(b.name)["unit"]})
        for ph in self.cycle.phases:
            out.append({"name": f"duration.{ph.name}", "column": f"duration_{ph.name}", "default": ph.duration,
                        "low": ph.duration * (1 - self.duration_spread),
                        "high": ph.duration * (1 + self.duration_spread), "distribution": "uniform", "unit": "s"})
        return out

    def draw_samples(self, n: int, seed: int) -> pd.DataFrame:
        """``n`` seeded samples of the uncertain parameters, one row each (the same for both designs)."""
        rng = np.random.default_rng(seed)
        cols = {}
        for p in self.uncertain_parameters():
            u = rng.uniform(size=n)
            if p["distribution"] == "log-uniform":
                cols[p["column"]] = np.exp(np.log(p["low"]) + u * (np.log(p["high"]) - np.log(p["low"])))
            else:
                cols[p["column"]] = p["low"] + u * (p["high"] - p["low"])
        return pd.DataFrame(cols)

    def evaluate(self, row: Mapping[str, float]) -> dict:
        """Gain, lives, share and ratio for one sample of the uncertain parameters (by column name).

        The mixer's m, omega and f act through the phases, each phase's own value
        scaled by sample / set value (:meth:`feedmix.dutycycle.DutyCycle.with_mixer`);
        a sample without a steady state returns NaN and its ``failure``.
        """
        durations = [row.get(f"duration_{ph.name}", ph.duration) for ph in self.cycle.phases]
        w = self.effective_wear(self.wear.replace(**{k[5:]: v for k, v in row.items() if k.startswith("wear_")}),
                                durations)
        p = self.params
        # m, omega and f act through the phases: each phase's own value moves with the mixer's (a phase that
        # sets its own f keeps its place in the band); the mixer's other sampled parameters act directly
        c = self.cycle.with_mixer(p, {k: row[f"mixer_{k}"] for k in PHASE_VALUES if f"mixer_{k}" in row})
        p = p.replace(**{k[6:]: v for k, v in row.items() if k.startswith("mixer_") and k[6:] not in PHASE_VALUES})
        dur = np.array([d * ph.repeats for d, ph in zip(durations, self.cycle.phases)])
        op_s = float(dur.sum())
        # the regime of the sample: do the standing tyres of each design break loose (D / mu N >= 1)?
        regime = {f"standing_demand_{role}": standing_demand_ratio(p, d, c, self.model)
                  for role, d in zip(ROLES, self.pair)}
        law, rates, scale = wm.WearLaw(w), [], 1.0
        for d in self.pair:
            try:
                powers = phase_mean_power(p, d, c, self.model, self.contact, w.exponent, w.p_ref or 1.0)
                if d is self.pair[0] and not law.linear_in_energy and w.p_ref == 0:  # p_ref from the data (:meth:`days`)
                    slip = phase_mean_power(p, d, c, self.model, self.contact, 1.0, 1.0)
                    scale = law.rescale(law.p_ref_from(float(np.mean((dur[:, None] * slip).sum(axis=0))) / op_s))
            except SimulationError as exc:  # e.g. the sine law driven past its monotonic range near resonance
                return _failed(str(exc)) | regime
            rates.append((dur[:, None] * powers).sum(axis=0) / op_s * scale)
        rule = _gain_rule(*rates, w)
        return ({k: rule[k] for k in ("gain", "life_baseline", "life_improved", "share", "ratio")} | regime
                | {"failure": None})

    def monte_carlo(self, n: int = 1000, seed: int = 1, jobs: int | None = None, mapper: Callable | None = None,
                    progress: Callable | None = None) -> MonteCarlo:
        """Paired Monte Carlo of the durability gain.

        Parameters
        ----------
        n : int
            Number of samples.
        seed : int
            Seed of :func:`numpy.random.default_rng`; samples are drawn before the
            work is split, so the result does not depend on ``jobs`` or the mapper.
        jobs : int, optional
            Worker processes of the local pool; all cores when omitted, 1 runs here.
        mapper : callable, optional
            ``mapper(function, chunks)`` yielding results in order, to run the chunks
            elsewhere (:mod:`feedmix.pipeline.executors`, e.g. on Dask).
        progress : callable, optional
            Called with (done, total) as chunks finish.
        """
        samples = self.draw_samples(n, seed)
        rows = samples.to_dict("records")
        jobs = jobs or os.cpu_count() or 1
        size = max(1, math.ceil(n / (jobs * 8)))
        chunks = [SampleChunk(self, rows[i:i + size]) for i in range(0, n, size)]
        results, done = [], 0
        with contextlib.ExitStack() as stack:
            if mapper is None:
                mapper = map if (jobs == 1 or n < 8) else stack.enter_context(ProcessPoolExecutor(jobs)).map
            for out in mapper(_evaluate_chunk, chunks):
                results.extend(out)
                done += len(out)
                if progress:
                    progress(done, n)
        out = pd.concat([samples, pd.DataFrame(results)], axis=1)
        out["failure"] = out["failure"].astype("string")  # text with nulls, also when every sample has a result
        return MonteCarlo(out, tuple(self.claim))

    def sensitivity(self) -> Sensitivity:
        """One-at-a-time sensitivity of G: each parameter at the low and high end of its band."""
        params = self.uncertain_parameters()
        base = {p["column"]: p["default"] for p in params}
        g0 = self.evaluate(base)["gain"]
        rows = []
        for p in params:
            g = {end: self.evaluate(dict(base, **{p["column"]: p[end]}))["gain"] for end in ("low", "high")}
            rows.append({"parameter": p["name"], "unit": p["unit"], "default": p["default"], "low": p["low"],
                         "high": p["high"], "gain_default": g0, "gain_low": g["low"], "gain_high": g["high"],
                         "swing": abs(g["high"] - g["low"])})
        return Sensitivity(pd.DataFrame(rows).sort_values("swing", ascending=False, ignore_index=True))

    # ------------------------------------------------------------------------------ contact laws
    def contact_comparison(self, laws=COMPARED_LAWS, mapper: Callable | None = None,
                           days: Mapping[str, DayResult] | None = None) -> ContactComparison:
        """The paired comparison under each contact law in ``laws`` (and the study's own), and the margins.

        Parameters
        ----------
        laws : sequence of str
            Contact laws (:data:`feedmix.dynamics.CONTACT_LAWS` or ``physical``); the study's
            law is appended when missing.
        mapper : callable, optional
            ``mapper(function, items)`` yielding results in order, to compute the days (one per
            law and design) elsewhere; the built-in ``map`` when omitted.
        days : mapping, optional
            The study's own law's day results by design name (from :meth:`days`), simulated
            when omitted.
        """
        import dataclasses

        from .breakaway import margins

        laws = list(dict.fromkeys([*laws, self.contact]))
        studies = {law: dataclasses.replace(self, contact=law) for law in laws}
        names = (self.baseline, self.improved)
        known = {(self.contact, n): days[n] for n in names} if days is not None else {}
        keys = [(law, n) for law in laws for n in names if (law, n) not in known]
        days = {**known, **dict(zip(keys, (mapper or map)(_day_task, [DayTask(studies[law], n) for law, n in keys])))}
        standing = {ph.name for ph in self.cycle.phases if ph.V == 0.0}
        rows = []
        for law in laws:
            pair = {name: days[(law, name)] for name in (self.baseline, self.improved)}
            cmp_ = studies[law].compare(pair)
            t = cmp_.tyres
            base = t[t["design"] == self.baseline]
            first = base.loc[base["life_hours"].idxmin()]
            tyre = int(first["tyre"])
            impr = t[(t["design"] == self.improved) & (t["tyre"] == tyre)].iloc[0]
            ph = cmp_.phases
            ph = ph[(ph["design"] == self.baseline) & (ph["tyre"] == tyre)]
            total = float(ph["slip_energy"].sum())
            still = float(ph.loc[ph["phase"].isin(standing), "slip_energy"].sum())
            said = [w for d in pair.values() for w in d.meta.get("warnings", [])]
            rows.append({"contact": law, "study_law": law == self.contact, "gain": cmp_.gain, "share": cmp_.share,
                         "ratio": cmp_.ratio, "slip_energy_baseline": float(first["slip_energy_day"]),
                         "slip_energy_improved": float(impr["slip_energy_day"]),
                         "standstill_share": still / total if total > 0 else float("nan"),
                         "life_baseline": float(first["life_hours"]), "life_improved": float(impr["life_hours"]),
                         "warnings": "; ".join(said)})
        table = pd.DataFrame(rows)
        table["warnings"] = table["warnings"].astype("string")
        return ContactComparison(table, margins(self.params, self.cycle, (self.baseline, self.improved), self.model,
                                                self.designs))

    def gain_map(self, f_values, omega_values, mapper: Callable | None = None) -> GainMap:
        """G over a grid of friction coefficient and auger speed, with the breakaway lines.

        Each grid point is this study (its wear, background, designs, model) on the cycle with
        the mixer's f and the fastest phase's auger speed moved to the point
        (:meth:`feedmix.dutycycle.DutyCycle.with_mixer`; the phases' speeds scaled together),
        by the fast day method.  The map is of the study's law, but for a law without a
        standstill steady state, whose every day integrates the standing phases: its map is of
        the law its registry entry names (:attr:`feedmix.laws.ContactModel.map_as`, the ``tyre``
        law; ``GainMap.contact`` says which).

        Parameters
        ----------
        f_values : sequence of float
            Friction coefficients [-] of the mixer (phases that set their own f move with it).
        omega_values : sequence of float
            Auger speeds [rad s^-1] of the fastest phase.
        mapper : callable, optional
            As in :meth:`contact_comparison` (one task per f).
        """
        import dataclasses

        from .breakaway import breakaway_lines

        law = get_law(self.contact).map_as
        study = dataclasses.replace(self, contact=law, method="fast")
        omegas = tuple(float(w) for w in np.asarray(omega_values, dtype=float))
        tasks = [GainMapTask(study, float(f), omegas) for f in np.asarray(f_values, dtype=float)]
        rows = [row for out in (mapper or map)(_gain_map_row, tasks) for row in out]
        table = pd.DataFrame(rows, columns=["f", "omega", "gain", "ratio", "share", "contact"])
        lines = breakaway_lines(self.params, self.cycle, omega_values, (self.baseline, self.improved), self.model,
                                self.designs)
        return GainMap(table, lines, law)

    def at_point(self, f: float, omega: float) -> "Study":
        """This study with the mixer's f [-] and the fastest phase's auger speed omega [rad s^-1] moved there."""
        import dataclasses

        w_ref = max(ph.omega for ph in self.cycle.phases)
        w_mixer = self.params.omega * omega / w_ref if w_ref > 0 else self.params.omega
        return dataclasses.replace(self, cycle=self.cycle.with_mixer(self.params, {"f": f, "omega": w_mixer}))

    # --------------------------------------------------------------------------- design ratios
    def slip_ratios(self, cycle: DutyCycle, own: str, designs, variants) -> tuple[dict, list]:
        """Ratio of each design's slip energy to ``own``'s on ``cycle``, per model variant [-].

        The retrofit question of a measured machine: its slip energy is measured
        on its own design; the model says what another design would make of the
        same working day (:func:`feedmix.dutycycle.phase_mean_power`, energy
        wear n = 1, mean of the two wheels), each variant under its own law:
        Coulomb friction without a periodic steady state at standstill is integrated
        from rest over :data:`RATIO_WINDOW` there (a note says so); a variant that
        fails otherwise is left out.

        Parameters
        ----------
        cycle : DutyCycle
            The (measured) working day.
        own : str
            Design the slip energy was measured on.
        designs : iterable of str
            Designs to compare with it.
        variants : iterable of str
            ``"model/contact"`` names (:mod:`feedmix.dynamics`).

        Returns
        -------
        (dict, list)
            ``{variant: {design: ratio}}`` (``own`` maps to 1) and the notes of the
            variants that took the tyre law's ratio or failed (left out).
        """
        dur = np.array([ph.duration * ph.repeats for ph in cycle.phases])
        out, notes = {}, []
        for v in variants:
            model, contact = v.split("/")
            # each variant's own law: Coulomb friction at standstill has no steady state without damping (the
            # stuck wheels' free oscillation never dies out), so its standing phases are integrated from rest
            # over RATIO_WINDOW (another law's ratio beside this variant's slip gave +2.8 % to +38 500 %)
            no_orbit = not get_law(contact).standstill_orbit and any(ph.V == 0 and ph.omega > 0
                                                                     for ph in cycle.phases)

            def energies(law):
                return {d: float((dur[:, None] * phase_mean_power(
                    self.params, get_design(d, self.designs), cycle, model, law, fallback=no_orbit,
                    window=RATIO_WINDOW)).sum() / 2) for d in dict.fromkeys([own, *designs])}
            law = contact
            if no_orbit:
                notes.append(f"variant {v}: Coulomb friction has no steady state at standstill; its design ratio "
                             f"integrates the standing phases from rest over {RATIO_WINDOW:g} s")
            try:
                energy = energies(law)
            except SimulationError as exc:
                notes.append(f"variant {v}: {exc}; left out")
                continue
            if energy[own] <= 0:
                notes.append(f"variant {v}: no slip on design {own!r} at this duty cycle; left out")
                continue
            out[v] = {d: e / energy[own] for d, e in energy.items()}
        return out, notes

    # ------------------------------------------------------------------------------ calibration
    def calibrate(self, tread, design: str | None = None, days: Mapping[str, DayResult] | None = None,
                  laws=()) -> CalibrationResult:
        """Fit k_a to measured tread depths of ``design`` and re-run the comparison with it.

        The fit divides the measured wear rate by the simulated wear work rate, which the
        contact law sets: the same readings give another k_a under another law.  They are
        refitted under each of ``laws`` (and the study's own); the result warns when the
        laws' k_a spread exceeds the fit's statistical 1-sigma interval, and when the
        fitted k_a lies outside its study band (:meth:`study_bands`).

        Parameters
        ----------
        tread : feedmix.calibration.TreadData
            Measured tread depths (:func:`feedmix.calibration.read_tread_csv`).
        design : str, optional
            Design the tyres were measured on (default: the baseline).
        days : mapping, optional
            Day results of the study's own law by design name, simulated when missing.
        laws : sequence of str, optional
            Contact laws to refit k_a under besides the study's (e.g. the definition's
            ``study.contact_laws``).
        """
        import dataclasses
        from pathlib import Path

        from .calibration import fit_k_a

        design = design or self.baseline
        days = dict(days or {})
        for name in {design, self.baseline, self.improved} - set(days):
            days[name] = self.day(name)
        w = self.effective_wear()
        op_s = self.cycle.operating_seconds_per_day

        def fit_under(law: str, day: DayResult):
            return dataclasses.replace(fit_k_a(tread, float(np.mean(day.wear_work)) / op_s, w), contact=law,
                                       background=self.background)

        fit = fit_under(self.contact, days[design])
        by_law, said = {self.contact: fit.k_a}, []
        for law in dict.fromkeys(laws):
            if law == self.contact:
                continue
            try:
                by_law[law] = fit_under(law, dataclasses.replace(self, contact=law).day(design)).k_a
            except SimulationError as exc:  # a law without a day here (no steady state): said, not fitted
                said.append(f"k_a not refitted under the {law} law: {exc}")
        by_law = {law: by_law[law] for law in dict.fromkeys([*laws, self.contact]) if law in by_law}
        band = next(((b.low, b.high) for b in self.study_bands() if b.key == "wear.k_a"), None)
        result = CalibrationResult(fit, None, design, {"file": Path(tread.path).name, "example": bool(tread.example)},
                                   by_law, band, said)
        if result.law_spread_exceeds_sigma:
            values = ", ".join(f"{law} {k:.3g}" for law, k in by_law.items())
            said.insert(0, f"the contact laws disagree on k_a by {result.law_spread:.2g} mm^3/J, more than the fit's "
                           f"1-sigma interval {fit.k_a_std:.2g} mm^3/J ({values} mm^3/J; this fit is the "
                           f"{self.contact} law's): the fitted k_a depends on the contact law more than on the readings")
        if result.outside_band:
            said.insert(0, f"the fitted k_a = {fit.k_a:.3g} mm^3/J lies outside its study band "
                           f"{band[0]:.3g}..{band[1]:.3g} mm^3/J (wear.k_a)")
        result.comparison = self.compare(days, self.wear.replace(k_a=fit.k_a)) if fit.k_a >= 0 else None
        return result

    # ---------------------------------------------------------------------------- example series
    def example_series(self, seconds: float = 20.0, rate: float = 50.0,
                       days: Mapping[str, DayResult] | None = None) -> ExampleSeries:
        """The paper's run from rest and a window on each auger-on phase's steady state, per design.

        Parameters
        ----------
        seconds : float
            Length of each phase's window [s].
        rate : float
            Sample rate of the windows [Hz]; the paper's run from rest uses at least
            :data:`PAPER_SERIES`'s rate, to resolve the 19 rad/s angular mode.
        days : mapping, optional
            Day results by design name (for the phase means), simulated when omitted.

        Each phase's window starts on its periodic orbit, at the middle of its mass
        ramp (the mass is in ``windows``); its mean slip power is set beside the
        phase's mean over the whole ramp.
        """
        from .simulate import periodic_orbit, simulate

        days = days if days is not None else self.days()
        series, rows = {}, []
        for design in self.pair:
            day = days[design.name].table.set_index("phase")
            res = simulate(self.params, design, self.model, self.paper_contact, duration=PAPER_SERIES[0],
                           rate=max(rate, PAPER_SERIES[1]))
            series[(design.name, PAPER_PHASE)] = res
            rows.append(_window_row(design.name, PAPER_PHASE, self.params, res, float("nan")))
            for ph in self.cycle.phases:
                if ph.omega == 0:
                    continue
                p = phase_params(self.params, ph, 0.5 * (ph.mass_start + ph.mass_end), self.cycle)
                law = phase_contact(self.contact, ph)
                orbit = periodic_orbit(p, design, self.model, law)
                res = simulate(p, design, self.model, law, duration=seconds, rate=rate, y0=orbit.initial_state)
                series[(design.name, ph.name)] = res
                occ = ph.duration * ph.repeats
                phase_power = float((day.loc[ph.name, "slip_energy_1"] + day.loc[ph.name, "slip_energy_3"])
                                    / (2 * occ)) if occ > 0 else float("nan")
                rows.append(_window_row(design.name, ph.name, p, res, phase_power))
        settings = {"paper_seconds": PAPER_SERIES[0], "paper_rate": max(rate, PAPER_SERIES[1]),
                    "window_seconds": seconds, "window_rate": rate,
                    "window_mass": "the middle of each phase's mixture-mass ramp",
                    "angular_frequency": float(math.sqrt(self.params.C_K / self.params.I2))}
        return ExampleSeries(series, pd.DataFrame(rows), settings)

    def reproduction(self) -> pd.DataFrame:
        """The paper reproduction table over the paper's window (:func:`feedmix.reproduction.reproduction_table`)."""
        from .reproduction import reproduction_table

        return reproduction_table(self.params, model=self.model, contact=self.paper_contact, duration=PAPER_SERIES[0])

    # ------------------------------------------------------------------------------ assumptions
    def assumptions(self) -> dict:
        """Every parameter behind the gain: value, default, unit, meaning, source, assumed, study band
        (the band the Monte Carlo varies, None for a parameter it holds fixed).

        Returns ``{"mixer": [...], "wear": [...]}``, one dict per parameter.
        """
        out = {}
        varied = {b.key: [b.low, b.high] for b in self.study_bands()}
        for table, obj in (("mixer", self.params), ("wear", self.wear)):
            rows = []
            for d in obj.describe():
                # the study band is the band the Monte Carlo varies (feedmix.bands), nothing else
                rows.append({"name": d["name"], "value": getattr(obj, d["name"]), "default": d["default"],
                             "unit": d["unit"], "description": d.get("description", ""), "source": d["source"],
                             "assumed": bool(d["assumed"]), "band": varied.get(f"{table}.{d['name']}")})
            out[table] = rows
        return out


def _window_row(design: str, phase: str, p: MixerParams, res, phase_power: float) -> dict:
    df = res.to_pandas()
    return {"design": design, "phase": phase, "mass": p.m, "omega": p.omega, "V": p.V, "f": p.f,
            "seconds": float(res.t[-1] - res.t[0]) if len(res.t) else 0.0,
            "rate": float(res.meta.get("rate", float("nan"))), "contact": res.meta["contact"],
            "peak_x2": float(df["x2"].abs().max()), "peak_phi": float(df["phi"].abs().max()),
            "peak_a2": float(df["a2"].abs().max()),
            "window_slip_power": float((df["slip_power_1"] + df["slip_power_3"]).mean() / 2),
            "phase_slip_power": phase_power,
            "max_wheel_asymmetry": float((df["x1"] - df["x3"]).abs().max())}


@dataclass(frozen=True)
class GainMapTask:
    """One row of the gain map, for a worker: the study (on the map's law) at one f [-], every omega [rad s^-1]."""

    study: Study
    f: float
    omegas: tuple


def _gain_map_row(task: GainMapTask) -> list[dict]:
    """The gain map's points at one friction coefficient (runs on a worker)."""
    rows = []
    for w in task.omegas:
        cmp_ = task.study.at_point(task.f, w).compare()
        rows.append({"f": task.f, "omega": w, "gain": cmp_.gain, "ratio": cmp_.ratio, "share": cmp_.share,
                     "contact": task.study.contact})
    return rows


@dataclass(frozen=True)
class DayTask:
    """One design's day under one study (a worker's task of :meth:`Study.contact_comparison`)."""

    study: Study
    design: str


@dataclass(frozen=True)
class SampleChunk:
    """Monte Carlo samples for a worker: the study and the sampled parameters, one dict per sample."""

    study: Study
    rows: list


def _day_task(task: DayTask):
    return task.study.day(task.design)


def _evaluate_chunk(task: SampleChunk):
    return [task.study.evaluate(r) for r in task.rows]


def summarize(samples: pd.DataFrame, claim=PAPER_CLAIM) -> dict:
    """Median and 5-95 % interval of G, and whether the paper's claim lies inside the interval.

    Samples without a result (NaN gain) are counted as ``n_failed`` and left out;
    ``failures`` counts them by reason.
    """
    g_all = samples["gain"].to_numpy()
    ok = np.isfinite(g_all)
    g = g_all[ok]
    reasons = {}
    if "failure" in samples:
        for r in samples.loc[~ok, "failure"]:
            reasons[str(r)] = reasons.get(str(r), 0) + 1
    base = {"n": int(len(g_all)), "n_failed": int(len(g_all) - len(g)), "claim": list(claim), "failures": reasons}
    if len(g) == 0:
        nan = float("nan")
        return {**base, "median": nan, "p05": nan, "p95": nan, "claim_inside_interval": False,
                "claim_overlaps_interval": False, "fraction_in_claim": nan}
    lo, med, hi = np.percentile(g, [5, 50, 95])
    out = {**base, "median": float(med), "p05": float(lo), "p95": float(hi),
           "claim_inside_interval": bool(lo <= claim[0] and claim[1] <= hi),
           "claim_overlaps_interval": bool(lo <= claim[1] and claim[0] <= hi),
           "fraction_in_claim": float(np.mean((g >= claim[0]) & (g <= claim[1]))),
           "max": float(np.max(g)), "min": float(np.min(g))}
    if "standing_demand_baseline" in samples:
        out["regimes"] = regimes(samples)
    return out


#: The friction band decides the regime when at most this share of its samples lies in the other one [-].
REGIME_DECIDED = 0.05


def _stats(g: np.ndarray) -> dict:
    if len(g) == 0:
        return {"n": 0, "median": None, "p05": None, "p95": None}
    lo, med, hi = np.percentile(g, [5, 50, 95])
    return {"n": int(len(g)), "median": float(med), "p05": float(lo), "p95": float(hi)}


def regimes(samples: pd.DataFrame) -> dict:
    """The friction regimes of a Monte Carlo: per design the probability that its standing tyres
    break loose, G within each regime of the baseline, and which regime the friction band supports.

    A sample's standing tyres slide where their largest demand over friction limit over the day
    reaches 1 (``standing_demand_<role>``, :func:`feedmix.dutycycle.standing_demand_ratio`).  The
    band decides the regime when at most :data:`REGIME_DECIDED` of its samples lie in the other;
    otherwise the answer depends on the yard's friction, which a standstill log decides (the
    fusion's stick/slide verdict, :func:`regime_verdict`).
    """
    ok = np.isfinite(samples["gain"].to_numpy())
    base = samples["standing_demand_baseline"].to_numpy()
    impr = samples["standing_demand_improved"].to_numpy()
    known = ok & np.isfinite(base) & np.isfinite(impr)
    g = samples["gain"].to_numpy()
    slides = base >= 1.0
    p_slide = {role: float(np.mean(col[known] >= 1.0)) if known.any() else None
               for role, col in zip(ROLES, (base, impr))}
    p = p_slide["baseline"]
    if p is None:
        verdict = "unknown"
    elif p <= REGIME_DECIDED:
        verdict = "stick"
    elif p >= 1.0 - REGIME_DECIDED:
        verdict = "slide"
    else:
        verdict = "undecided"
    return {"p_slide": p_slide, "stick": _stats(g[known & ~slides]), "slide": _stats(g[known & slides]),
            "supported": verdict, "basis": "friction band",
            "decided_at": REGIME_DECIDED}


#: A standstill log counts as sliding when the tyre law's stuck patch may slide in more than this share of its
#: standstill time [-] (a few isolated samples over the 2-sd limit are noise, not a sliding yard).
LOG_SLIDES = 0.01


def regime_verdict(regime: Mapping, fusions, baseline: str) -> dict:
    """The regime the evidence supports: the fusion's stick/slide verdict on the baseline's standstill logs
    when there are any, the friction band's (:func:`regimes`) otherwise.

    Parameters
    ----------
    regime : mapping
        ``gain_summary["regimes"]``.
    fusions : iterable of mapping
        Fusion summaries (``fusion/<log>.json``); those fused with the ``tyre`` law have a ``tyre_patch``
        (its ``sliding_fraction`` and ``peak_demand_ratio``, :mod:`feedmix.fusion.orchestrate`) and name
        their design in ``provenance.design``.
    baseline : str
        The baseline design's name.

    Returns
    -------
    dict
        ``supported`` (stick, slide, undecided, unknown), ``basis`` (a phrase), ``logs`` (the baseline's
        standstill logs used), ``decides`` (what would decide it, a sentence) and the band's ``p_slide``.
    """
    logs = []
    for fs in fusions:
        patch = fs.get("tyre_patch") or {}
        design = (fs.get("provenance") or {}).get("design")
        if design != baseline or not patch.get("stuck_time_s"):
            continue
        logs.append({"log": (fs.get("provenance") or {}).get("log"), "sliding_fraction": patch.get("sliding_fraction"),
                     "peak_demand_ratio": patch.get("peak_demand_ratio")})
    out = {"p_slide": regime.get("p_slide"), "logs": logs}
    if logs:
        slid = [x for x in logs if (x["sliding_fraction"] or 0.0) > LOG_SLIDES]
        out["supported"] = "slide" if slid else "stick"
        names = ", ".join(str(x["log"]) for x in (slid or logs)[:3]) + (", ..." if len(slid or logs) > 3 else "")
        peak = max((x["peak_demand_ratio"] for x in logs if x["peak_demand_ratio"] is not None), default=None)
        out["basis"] = (f"{len(slid)} of {len(logs)} standstill log(s) of the {baseline} show its tyres sliding "
                        f"({names})" if slid else
                        f"{len(logs)} standstill log(s) of the {baseline} ({names}): its tyres stick"
                        + (f", peak demand {peak:.2f} of µN" if peak is not None else ""))
        out["decides"] = "the standstill logs decided it (on the yards they were taken on)"
        return out
    out["supported"] = regime.get("supported", "unknown")
    p = (regime.get("p_slide") or {}).get("baseline")
    out["basis"] = ("the friction band alone" if p is None else
                    f"the friction band: the {baseline}'s standing tyres slide in {p * 100:.0f} % of the samples")
    out["decides"] = (f"a standstill log of the {baseline} with the auger on and a full hopper, fused with the "
                      "tyre law, decides it: stick or slide")
    return out


def reproduction_summary(table: pd.DataFrame, window: float = PAPER_SERIES[0]) -> dict:
    """Range of the baseline's deviations and of the two-way's feedmix / paper ratios [-], and the window [s]."""
    base = table[table["design"] == "baseline"]
    impr = table[table["design"] != "baseline"]
    ratio = (impr["feedmix"] / impr["paper"]).to_numpy(dtype=float)
    return {"window_seconds": window, "baseline_deviation_min": float(base["deviation"].min()) if len(base) else None,
            "baseline_deviation_max": float(base["deviation"].max()) if len(base) else None,
            "improved_ratio_min": float(np.nanmin(ratio)) if len(ratio) else None,
            "improved_ratio_max": float(np.nanmax(ratio)) if len(ratio) else None}


def cycle_summary(cycle: DutyCycle) -> dict:
    """The duty cycle as a plain dictionary (its phases with every field, defaults filled in)."""
    import dataclasses

    return {"name": cycle.name, "operating_days_per_year": cycle.operating_days_per_year,
            "hopper_includes_mixture": cycle.hopper_includes_mixture, "source": cycle.source,
            "operating_hours_per_day": cycle.operating_seconds_per_day / wm.HOUR,
            "phases": [dataclasses.asdict(ph) for ph in cycle.phases]}


def wear_summary(study: Study, comparison: Comparison, calibration: CalibrationResult | None) -> dict:
    """The ``wear_summary.json`` document: comparison, calibration, parameters, duty cycle, assumptions."""
    cal = calibration
    return {"comparison": comparison.summary(),
            "calibration": cal.to_dict() if cal else None,
            "calibration_design": cal.design if cal else None,
            "gain_calibrated": cal.gain if cal else None,
            "calibration_source": cal.source if cal else None,
            "calibration_comparison": cal.comparison.summary() if cal and cal.comparison else None,
            "params": {"mixer": study.params.to_dict(), "wear": study.wear.to_dict()},
            "duty_cycle": cycle_summary(study.cycle),
            "assumptions": study.assumptions()}
