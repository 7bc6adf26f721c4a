"""Tyre lives, remaining lives and the retrofit gain per machine and for the fleet, from wear-law samples.

Given samples of the wear law (k_a, L_bg, the parameter factor c and the
model variant: posterior samples of :func:`feedmix.fleet.wearfit.fit_wear_law`,
or prior samples from the study bands), each machine's measured slip energy
per auger hour and the model's ratio of another design's slip energy to its
own design's at the machine's measured duty cycle, the tread wear rate of a
tyre per operating hour is (docs/model.md, section 9; docs/fleet.md)

    w = k_a c S_v rho_v(D) a / A_tread + w_bg,    w_bg = (usable / L_bg) x (km per hour, or 1),

with ``S_v`` the measured slip energy per auger hour under variant v,
``rho_v(D)`` the model ratio for design D (1 for the machine's own), ``a``
the auger hours per operating hour.  Life = usable depth / w; the remaining
life runs from the fitted depth at the last reading to the replacement
depth.  The retrofit gain of a machine is w(baseline) / w(improved) - 1 on
its first-wearing tyre; the fleet's gain is the ratio of its tyre
consumption, sum_m h_m w_m(baseline) / sum_m h_m w_m(improved) - 1 with
h_m the machine's operating hours per day.  Pure functions, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import wear as wm
from .wearfit import interval_stats


@dataclass
class MachineInputs:
    """What the answer needs of one machine.

    Attributes
    ----------
    machine, design : str
    slip : dict
        ``{variant: [wheel 1, wheel 3]}`` measured slip energy per auger hour [J h^-1].
    ratio : dict
        ``{variant: {design: ratio}}`` model ratio of each design's slip energy to the machine's
        own design's at its measured duty cycle [-].
    auger_share : float
        Auger hours per operating hour [-].
    km_per_hour : float
        Distance per operating hour [km h^-1].
    hours_per_day : float
        Operating hours per calendar day [h d^-1].
    """

    machine: str
    design: str
    slip: dict
    ratio: dict
    auger_share: float
    km_per_hour: float
    hours_per_day: float


def prior_samples(k_band, l_band, c_std: float, variants: list, n: int, seed: int, l_log: bool = False
                  ) -> pd.DataFrame:
    """Samples of the wear law from the study bands alone (k_a log-uniform, L_bg uniform or log-uniform with
    ``l_log``, c log-normal)."""
    rng = np.random.default_rng(seed)
    k = np.exp(rng.uniform(math.log(k_band[0]), math.log(k_band[1]), n))
    L = (np.exp(rng.uniform(math.log(l_band[0]), math.log(l_band[1]), n)) if l_log
         else rng.uniform(l_band[0], l_band[1], n))
    c = np.exp(math.log1p(c_std) * rng.standard_normal(n)) if c_std > 0 else np.ones(n)
    v = pd.array([variants[i] for i in rng.integers(0, len(variants), n)], dtype="string")
    return pd.DataFrame({"k_a": k, "L_bg": L, "c": c, "variant": v})


def wear_rates(m: MachineInputs, design: str, samples: pd.DataFrame, area: float, usable: float,
               mode: str) -> np.ndarray:
    """Tread wear rate of each wheel per operating hour [m h^-1], shape (n_samples, 2), for ``design``."""
    v = samples["variant"].to_numpy(dtype=object)
    s = np.array([m.slip[x] for x in v], dtype=float)                       # (n, 2)
    rho = np.array([m.ratio[x][design] for x in v], dtype=float)[:, None]   # (n, 1)
    k = samples["k_a"].to_numpy(float)[:, None]
    c = samples["c"].to_numpy(float)[:, None]
    mix = wm.slip_depth(k * c, s * rho * m.auger_share, area)
    per = m.km_per_hour if mode == "distance" else 1.0
    bg = wm.background_depth(per, samples["L_bg"].to_numpy(float), usable)[:, None]
    return mix + bg


def fleet_gain_samples(machines: list[MachineInputs], samples: pd.DataFrame, baseline: str, improved: str,
                       area: float, usable: float, mode: str) -> np.ndarray:
    """The fleet's gain per sample: ratio of its tyre consumption with every machine on each design, minus 1."""
    num = np.zeros(len(samples))
    den = np.zeros(len(samples))
    for m in machines:
        num += m.hours_per_day * wear_rates(m, baseline, samples, area, usable, mode).max(axis=1)
        den += m.hours_per_day * wear_rates(m, improved, samples, area, usable, mode).max(axis=1)
    return num / den - 1.0


def machine_answers(machines: list[MachineInputs], samples: pd.DataFrame, baseline: str, improved: str,
                    area: float, usable: float, mode: str) -> pd.DataFrame:
    """Per machine: life on its own design, on the baseline and the improved design [h], and the gain [-].

    Columns: machine, design, life_hours{,_p05,_p95}, life_baseline_hours, life_improved_hours,
    gain{,_p05,_p95}.
    """
    rows = []
    for m in machines:
        own = usable / wear_rates(m, m.design, samples, area, usable, mode).max(axis=1)
        rb = wear_rates(m, baseline, samples, area, usable, mode).max(axis=1)
        ri = wear_rates(m, improved, samples, area, usable, mode).max(axis=1)
        g, lo = interval_stats(rb / ri - 1.0), interval_stats(own)
        rows.append({"machine": m.machine, "design": m.design, "life_hours": lo["median"],
                     "life_hours_p05": lo["p05"], "life_hours_p95": lo["p95"],
                     "life_baseline_hours": interval_stats(usable / rb)["median"],
                     "life_improved_hours": interval_stats(usable / ri)["median"],
                     "gain": g["median"], "gain_p05": g["p05"], "gain_p95": g["p95"],
                     "hours_per_day": m.hours_per_day, "auger_share": m.auger_share,
                     "km_per_hour": m.km_per_hour})
    return pd.DataFrame(rows)


def tyre_answers(machines: list[MachineInputs], readings: pd.DataFrame, samples: pd.DataFrame, slip_exposure: dict,
                 background: np.ndarray, area: float, usable: float, replacement_depth: float,
                 mode: str, reading_std: float = 0.0, seed: int = 1) -> pd.DataFrame:
    """Per tyre: fitted depth at its last reading [mm], remaining operating hours and days, and the date.

    ``slip_exposure`` is ``{variant: exposure per reading [J]}`` and ``background`` the background
    exposure per reading [km or h] (:class:`feedmix.fleet.wearfit.Exposures`); the tyre's new depth
    is the least-squares intercept for each sample, so the remaining life carries the fit's uncertainty,
    and the intercept's own error from the tyre's n readings, ``reading_std / sqrt(n)`` [m] (the
    reading error, the fit's residual standard deviation; drawn with ``seed``), is added to each sample.
    """
    rng = np.random.default_rng(seed)
    by_name = {m.machine: m for m in machines}
    v = samples["variant"].to_numpy(dtype=object)
    k = samples["k_a"].to_numpy(float)
    c = samples["c"].to_numpy(float)
    b = wm.background_depth(1.0, samples["L_bg"].to_numpy(float), usable)   # [m per km or per h]
    rows = []
    for (machine, wheel), g in readings.groupby(["machine", "wheel"], sort=False):
        m = by_name[machine]
        ix = g.index.to_numpy()
        last = ix[np.argmax(g["hours"].to_numpy())]
        a = wm.slip_depth(k * c, 1.0, area)                                  # [m per J]
        x_mean = {x: float(np.mean(slip_exposure[x][ix])) for x in set(v)}
        x_last = {x: float(slip_exposure[x][last]) for x in set(v)}
        xm = np.array([x_mean[x] for x in v])
        xl = np.array([x_last[x] for x in v])
        d0 = float(g["depth_mm"].mean()) * 1e-3 + a * xm + b * float(np.mean(background[ix]))
        d0 = d0 + rng.normal(0.0, reading_std / math.sqrt(len(g)), len(samples)) if reading_std > 0 else d0
        d_last = d0 - a * xl - b * float(background[last])
        rate = wear_rates(m, m.design, samples, area, usable, mode)[:, 0 if wheel == 1 else 1]
        remaining = np.maximum(d_last - replacement_depth, 0.0) / rate
        days = remaining / m.hours_per_day
        rh, rd, dl = interval_stats(remaining), interval_stats(days), interval_stats(d_last * 1e3)
        last_date = g.loc[last, "date"]
        rows.append({"machine": machine, "tyre": g["tyre"].iloc[0], "wheel": int(wheel), "readings": len(g),
                     "last_reading": last_date, "last_hours": float(g.loc[last, "hours"]),
                     "depth_last_mm": float(g.loc[last, "depth_mm"]), "depth_fitted_mm": dl["median"],
                     "remaining_hours": rh["median"], "remaining_hours_p05": rh["p05"],
                     "remaining_hours_p95": rh["p95"], "remaining_days": rd["median"],
                     "remaining_days_p05": rd["p05"], "remaining_days_p95": rd["p95"],
                     "replacement_date": _date_after(last_date, rd["median"])})
    return pd.DataFrame(rows)


def _date_after(date, days: float):
    """The date ``days`` [d] after ``date`` (a :class:`datetime.date`, stored as a Parquet date); None beyond a century."""
    import datetime as dt

    if not math.isfinite(days) or days > 365 * 100:
        return None
    return date + dt.timedelta(days=float(days))


def gain_map(machines: list[MachineInputs], baseline: str, improved: str, k_axis, l_axis, variant: str,
             area: float, usable: float, mode: str) -> np.ndarray:
    """The fleet's gain over a grid of k_a [mm^3 J^-1] x L_bg [km or h] at c = 1 and one variant, shape (K, L)."""
    kk, ll = np.meshgrid(np.asarray(k_axis, float), np.asarray(l_axis, float), indexing="ij")
    s = pd.DataFrame({"k_a": kk.ravel(), "L_bg": ll.ravel(), "c": 1.0,
                      "variant": pd.array([variant] * kk.size, dtype="string")})
    return fleet_gain_samples(machines, s, baseline, improved, area, usable, mode).reshape(kk.shape)


def summarize_gain(g) -> dict:
    """Median and 5-95 % interval of gain samples [-]."""
    return interval_stats(g)
