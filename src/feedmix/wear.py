"""Slip energy -> tread wear, tyre life and the durability gain, as pure functions.

Wear model (energy or Archard-type wear: Archard 1953; Schallamach 1958;
Grosch & Schallamach 1961; docs/model.md, section 9): the tread depth of a
tyre falls at

    dh/dt = k_a p_ref (P_slip / p_ref)^n / A_tread  +  w_bg

with ``k_a`` the abradability [mm^3 J^-1], ``P_slip`` the lateral slip
power of the tyre [W], ``A_tread`` = tread width x rolling circumference
[m^2] (the worn tread band), ``n`` an optional wear-law exponent (1 =
energy wear) and ``w_bg`` = usable tread depth / L_bg the background wear
of rolling, turning and road crown, L_bg the tyre's life in operating
hours without auger excitation.

Durability gain.  With baseline wear ``W_bg + W_mix`` and the improved
design's ``W_bg + r W_mix``, the life ratio is (W_bg + W_mix) / (W_bg + r W_mix)
and the gain is

    G = 1 / (1 - s (1 - r)) - 1,    s = W_mix / (W_bg + W_mix),

``s`` the mixer's share of baseline wear.

Examples
--------
>>> round(float(gain_from_share(0.2, 0.25)), 4)
0.1765
>>> round(float(share_for_gain(0.1765, 0.25)), 3)
0.2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ParamSet, param_field

MM3 = 1e-9  # [m^3] per mm^3
HOUR = 3600.0  # [s]


@dataclass(frozen=True)
class WearParams(ParamSet):
    """Tyre and wear-law parameters.  ``k_a`` is kept in mm^3 J^-1, the unit abrasion tests report."""

    table = "wear"

    k_a: float = param_field(
        1e-4, "mm^3 J^-1",
        "assumed: log-midpoint of a road-wear band 1e-5 to 1e-3 mm^3/J, set two to four decades below the "
        "ISO 4649 abradability of order 0.4 mm^3/J, a severe-abrasion upper bound far above road wear "
        "(Schallamach, Wear 1 (1958) 384; docs/model.md, section 13); calibrate it on measured tread "
        "depths (feedmix calibrate)",
        lo=0.0, lo_open=True, assumed=True, plausible=(1e-5, 1e-3),
        description="abradability of the tread (wear per slip energy; 0 would leave no wear to compare)")
    L_bg: float = param_field(
        3000.0, "h",
        "agricultural tractor tyres last about 2000-3500 operating hours in service (a practitioners' band, "
        "no standard gives it; docs/model.md, section 13); middle of the band",
        lo=0.0, lo_open=True, plausible=(2000.0, 3500.0),
        description="tyre life in operating hours without auger excitation (background wear)")
    L_bg_km: float = param_field(
        13500.0, "km",
        "assumed: the per-hour background life L_bg = 3000 h expressed per distance at the default working "
        "day's 4.5 km per operating hour (no standard or measurement gives a trailer tyre's life on a feed "
        "yard); the band spans the tractor-tyre band (2000-3500 h) at 2.5-11 km/h, log-uniform because its "
        "ends differ eightfold (docs/fleet.md)",
        lo=0.0, lo_open=True, assumed=True, plausible=(5000.0, 40000.0),
        description="tyre life in km driven without auger excitation (background wear per distance)")
    tread_depth: float = param_field(
        0.016, "m", "assumed: new tread depth of a 385/65 R22.5 trailer tyre, common on mixer wagons (14-18 mm)",
        lo=0.0, lo_open=True, assumed=True, plausible=(0.012, 0.020), description="new tread (lug) depth")
    replacement_wear: float = param_field(
        0.75, "1", "practice: tyres are replaced at about 75 % lug wear, above the 1.6 mm legal minimum of "
        "Directive 89/459/EEC (docs/model.md, section 13)", lo=0.0, hi=1.0, lo_open=True,
        plausible=(0.6, 0.85), description="fraction of the tread depth worn at replacement")
    tread_width: float = param_field(
        0.30, "m", "assumed: tread band of a 385/65 R22.5 tyre (385 mm section width)", lo=0.0, lo_open=True,
        assumed=True, plausible=(0.25, 0.40), description="width of the worn tread band")
    rolling_circumference: float = param_field(
        3.30, "m", "assumed: 0.98 pi x 1.072 m, the ETRTO overall diameter of a 385/65 R22.5 tyre",
        lo=0.0, lo_open=True, assumed=True, plausible=(2.8, 3.8), description="rolling circumference of the tyre")
    exponent: float = param_field(
        1.0, "1", "energy (Archard-type) wear: n = 1; other values only for the sensitivity study (assumed band)",
        lo=0.1, hi=3.0, plausible=(0.8, 1.5), description="wear-law exponent n, rate proportional to P^n")
    p_ref: float = param_field(
        0.0, "W", "0 = from the data: the baseline design's mean slip power per tyre on the studied day, so that "
        "k_a keeps its meaning at the baseline's power and the gain does not hang on a normalisation (no effect "
        "when n = 1); a power > 0 fixes it", lo=0.0,
        description="reference slip power of the wear law (0: the baseline's mean slip power)")


def tread_area(w: WearParams) -> float:
    """Area of the worn tread band A_tread = tread width x rolling circumference [m^2]."""
    return w.tread_width * w.rolling_circumference


def usable_depth(w: WearParams) -> float:
    """Tread depth that may be worn before replacement [m]."""
    return w.tread_depth * w.replacement_wear


def slip_depth(k_a, wear_work, area: float):
    """Tread depth worn by slip, k_a W / A_tread [m] (of a wear work W [J]; of a rate [W]: [m s^-1]).

    The one slip-wear formula (module docstring): the study's tyres, the calibration and the
    fleet's samples (k_a an array) all take it from here.

    Parameters
    ----------
    k_a : array_like
        Abradability [mm^3 J^-1].
    wear_work : array_like
        Wear work [J], or its rate [W] (the slip energy for n = 1).
    area : float
        Worn tread band A_tread [m^2] (:func:`tread_area`).
    """
    return np.asarray(k_a, dtype=float) * MM3 * np.asarray(wear_work, dtype=float) / area


def background_depth(exposure, L_bg, usable: float):
    """Tread depth worn by the background, usable x exposure / L_bg [m].

    Parameters
    ----------
    exposure : array_like
        Operating hours [h], or km driven [km] for a life per distance.
    L_bg : array_like
        Background life in the same unit [h] or [km].
    usable : float
        Usable tread depth [m] (:func:`usable_depth`).
    """
    return usable * np.asarray(exposure, dtype=float) / np.asarray(L_bg, dtype=float)


def background_rate(w: WearParams) -> float:
    """Background tread wear rate w_bg = usable depth / L_bg [m per operating second]."""
    return usable_depth(w) / (w.L_bg * HOUR)


def slip_wear_rate(wear_work_rate, w: WearParams):
    """Tread depth rate from slip, k_a W / A_tread [m s^-1] (:func:`slip_depth`).

    Parameters
    ----------
    wear_work_rate : array_like
        Mean of ``p_ref (P / p_ref)^n`` over operating time [W] (the mean slip power for n = 1).
    w : WearParams
    """
    return slip_depth(w.k_a, wear_work_rate, tread_area(w))


def tyre_life_hours(wear_work_rate, w: WearParams):
    """Operating hours until the replacement depth is reached [h].

    Parameters
    ----------
    wear_work_rate : array_like
        Mean wear work rate over operating time [W] (:func:`slip_wear_rate`).
    w : WearParams
    """
    return usable_depth(w) / (background_rate(w) + slip_wear_rate(wear_work_rate, w)) / HOUR


def calendar_days(life_hours, operating_hours_per_day: float, operating_days_per_year: float):
    """Calendar days to replacement [d], for the given use per day and operating days per year."""
    return np.asarray(life_hours) / operating_hours_per_day * 365.0 / operating_days_per_year


def durability_gain(life_improved, life_baseline):
    """Durability gain G = life(improved) / life(baseline) - 1 [-]."""
    return np.asarray(life_improved, dtype=float) / np.asarray(life_baseline, dtype=float) - 1.0


def mixer_share(wear_work_rate, w: WearParams):
    """Share s of the tread wear caused by the mixer's slip, W_mix / (W_bg + W_mix) [-]."""
    mix = slip_wear_rate(wear_work_rate, w)
    return mix / (background_rate(w) + mix)


def gain_from_share(s, r):
    """G = 1 / (1 - s (1 - r)) - 1, with s the mixer's share of baseline wear and r the slip-work ratio."""
    return 1.0 / (1.0 - np.asarray(s) * (1.0 - np.asarray(r))) - 1.0


def share_for_gain(gain, r):
    """The mixer share s that gives the gain G for slip-work ratio r (inverse of :func:`gain_from_share`)."""
    gain = np.asarray(gain, dtype=float)
    return gain / ((1.0 + gain) * (1.0 - np.asarray(r)))


def k_a_for_gain(gain, baseline_work_rate, improved_work_rate, w: WearParams):
    """Abradability [mm^3 J^-1] at which the durability gain equals ``gain`` (closed form).

    From s = G / ((1 + G)(1 - r)) and s = W_mix / (W_bg + W_mix),
    W_mix = s W_bg / (1 - s) = k_a W_base / A_tread, so
    k_a = s / (1 - s) w_bg A_tread / W_base.  Returns inf when no k_a can
    give that gain (s >= 1: the gain exceeds 1/r - 1).

    Parameters
    ----------
    gain : float
        Target durability gain [-], e.g. 0.16.
    baseline_work_rate, improved_work_rate : float
        Mean wear work rate of the baseline and improved design [W].
    w : WearParams
        Background wear and tread geometry (its k_a is ignored).
    """
    r = improved_work_rate / baseline_work_rate
    s = share_for_gain(gain, r)
    with np.errstate(divide="ignore"):
        return np.where(s < 1, s / (1 - s) * background_rate(w) * tread_area(w) / (baseline_work_rate * MM3),
                        np.inf)


def wear_work(power, exponent: float, p_ref: float):
    """Wear work rate p_ref (P / p_ref)^n [W] of slip power ``power`` [W] (negative power counts as 0).

    Parameters
    ----------
    power : array_like
        Slip power [W].
    exponent : float
        Wear-law exponent n [-] (1: energy wear, the power itself).
    p_ref : float
        Reference power [W] (docs/model.md, section 9).
    """
    power = np.maximum(np.asarray(power, dtype=float), 0.0)
    return power if exponent == 1.0 else p_ref * (power / p_ref) ** exponent


@dataclass(frozen=True)
class WearLaw:
    """The wear law as one object: the power term, its normalisation, tread rate, life and the claim's k_a.

    ``dh/dt = k_a p_ref (P / p_ref)^n / A_tread + w_bg`` (module docstring; docs/model.md, section 9).
    The simulation and the day integrate :meth:`work` of the slip power; the study takes
    :meth:`p_ref_from` the data when ``p_ref = 0``; the calibration and the fleet fit, which treat
    the tread loss as k_a times the *slip energy*, check :attr:`linear_in_energy`.

    Examples
    --------
    >>> law = WearLaw(WearParams(exponent=1.5, p_ref=100.0))
    >>> float(law.work(400.0)), law.linear_in_energy
    (800.0, False)
    >>> WearLaw(WearParams()).linear_in_energy
    True
    """

    params: WearParams

    @property
    def exponent(self) -> float:
        """Wear-law exponent n [-]."""
        return self.params.exponent

    @property
    def linear_in_energy(self) -> bool:
        """Tread loss is k_a x slip energy / A_tread (n = 1): the form the calibration and the fleet fit assume."""
        return self.params.exponent == 1.0

    def work(self, power, p_ref: float | None = None):
        """Wear work rate p_ref (P / p_ref)^n [W] of slip power ``power`` [W] (negative power counts as 0).

        ``p_ref`` [W] defaults to the parameters' (1 W where it is 0, "from the data", before
        :meth:`rescale`).
        """
        return wear_work(power, self.exponent, p_ref if p_ref is not None else (self.params.p_ref or 1.0))

    def p_ref_from(self, mean_slip_power: float) -> float | None:
        """The reference power [W]: the set p_ref, or with ``p_ref = 0`` and n != 1 the data's mean slip
        power (the baseline's per tyre over the operating time); None where no rescaling is due."""
        if self.params.p_ref == 0 and not self.linear_in_energy:
            return float(mean_slip_power)
        return None

    def rescale(self, p_ref: float) -> float:
        """Factor that turns wear work computed at 1 W into wear work at ``p_ref`` [W]: p_ref^(1 - n)."""
        return float(p_ref) ** (1.0 - self.exponent)

    def tread_rate(self, work_rate):
        """Tread depth rate [m s^-1] of slip and background at wear work rate ``work_rate`` [W]."""
        return background_rate(self.params) + slip_wear_rate(work_rate, self.params)

    def life_hours(self, work_rate):
        """Operating hours to the replacement depth [h] (:func:`tyre_life_hours`)."""
        return tyre_life_hours(work_rate, self.params)

    def k_a_for_gain(self, gain, baseline_work_rate, improved_work_rate):
        """Abradability [mm^3 J^-1] that gives ``gain`` (:func:`k_a_for_gain`)."""
        return k_a_for_gain(gain, baseline_work_rate, improved_work_rate, self.params)
