"""Joint calibration of the wear law on a fleet's tread readings: abradability and background together.

Each tyre's tread depth falls with the slip energy its machine's auger makes
and with the background wear of driving (the wear law of
:mod:`feedmix.wear`, docs/model.md, section 9):

    depth_i = d0_j - k_a c X_i / A_tread - b Y_i + e_i,

with ``X_i`` the tyre's slip energy up to reading ``i`` (measured slip
energy per auger hour x the machine's auger share x its operating hours),
``Y_i`` the distance driven [km] (or the operating hours, ``background =
"hours"``), ``b = usable depth / L_bg`` the background wear per km (or per
hour), ``d0_j`` one new-tread depth per tyre, ``c`` the factor of the
parameters the filter takes as known (f, C2, sensor height), and ``e`` the
reading error.  Within one machine ``X`` and ``Y`` both grow with the hours,
so k_a and b separate only across machines, designs and duty cycles with
different ratios of slip energy to distance.

The fit is Bayesian on a grid (Gelman et al., *Bayesian Data Analysis*, 3rd
ed. 2013, sections 3.2 and 14.2): the intercepts ``d0_j`` (flat priors) and
the reading error (Jeffreys prior) are integrated out analytically, leaving

    p(k_a, L_bg, c | data, v) ∝ p(k_a) p(L_bg) p(c) RSS(k_a, L_bg, c, v)^(-(N - J) / 2),

RSS the residual sum of squares with the intercepts at their least-squares
values, N readings, J tyres; priors from the definition's study bands
(k_a log-uniform, L_bg uniform or log-uniform, c log-normal).  Every model variant ``v`` the
fusion tried gives its own slip energies; the variants are averaged with
weights proportional to their marginal likelihoods (Bayesian model
averaging, Hoeting et al., Statistical Science 14 (1999) 382), so tread
readings across designs also test which variant's slip pattern fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..wear import MM3, background_depth, slip_depth

#: Grid points per axis (k_a, L_bg) and for the parameter factor c.
GRID = (121, 121, 15)

#: |correlation| of the demeaned exposures X and Y above which the data cannot separate k_a from the
#: background: at 0.98 the least-squares variances are inflated 25-fold over uncorrelated exposures
#: (the variance inflation factor 1 / (1 - rho^2), Belsley, Kuh & Welsch 1980).
SEPARATION_CORR = 0.98


@dataclass
class Exposures:
    """Per reading: tyre index, depth [m], slip-energy exposure per variant [J], background exposure [km or h]."""

    tyre: np.ndarray
    depth: np.ndarray
    slip: dict          # {variant: ndarray [J]}
    background: np.ndarray
    tyre_keys: list     # (machine, wheel) per tyre index


@dataclass
class WearFit:
    """Result of :func:`fit_wear_law`.

    Attributes
    ----------
    samples : DataFrame
        Posterior samples: ``k_a`` [mm^3 J^-1], ``L_bg`` [km or h], ``c`` [-], ``variant``.
    summary : dict
        Medians and 5-95 % intervals, the variants' weights, separation, the degenerate line.
    grid : dict
        ``k_a``, ``L_bg`` axes and the marginal posterior density on them (for the map).
    warnings : list of str
    """

    samples: pd.DataFrame
    summary: dict
    grid: dict
    warnings: list = field(default_factory=list)


def exposures(readings: pd.DataFrame, slip: dict, auger_share: dict, km_per_hour: dict, mode: str) -> Exposures:
    """Exposures of every reading.

    Parameters
    ----------
    readings : DataFrame
        ``machine``, ``wheel`` (1 or 3), ``hours`` [h], ``km`` [km] (NaN: not read), ``depth_mm`` [mm].
    slip : dict
        ``{machine: {variant: [wheel 1, wheel 3] slip energy per auger hour [J h^-1]}}``.
    auger_share : dict
        ``{machine: auger hours per operating hour}`` [-].
    km_per_hour : dict
        ``{machine: km driven per operating hour}`` [km h^-1], used where a reading has no odometer value.
    mode : str
        ``distance`` (background per km) or ``hours`` (per operating hour).
    """
    keys = list(dict.fromkeys(zip(readings["machine"], readings["wheel"])))
    index = {k: i for i, k in enumerate(keys)}
    tyre = np.array([index[k] for k in zip(readings["machine"], readings["wheel"])])
    hours = readings["hours"].to_numpy(float)
    variants = None
    for m in readings["machine"].unique():
        have = set(slip[m])
        variants = have if variants is None else variants & have
    order = [v for v in next(iter(slip.values())) if v in variants]
    share = readings["machine"].map(auger_share).to_numpy(float)
    wheel_ix = (readings["wheel"].to_numpy() == 3).astype(int)
    x = {}
    for v in order:
        per = np.array([slip[m][v][w] for m, w in zip(readings["machine"], wheel_ix)], dtype=float)
        x[v] = per * share * hours
    if mode == "hours":
        y = hours
    else:
        km = readings["km"].to_numpy(float)
        rate = readings["machine"].map(km_per_hour).to_numpy(float)
        y = np.where(np.isfinite(km), km, rate * hours)
    return Exposures(tyre, readings["depth_mm"].to_numpy(float) * 1e-3, x, y, keys)


def _demean(v: np.ndarray, tyre: np.ndarray, n: int) -> np.ndarray:
    mean = np.bincount(tyre, v, n) / np.bincount(tyre, minlength=n)
    return v - mean[tyre]


def _log_uniform_axis(lo, hi, n):
    return np.exp(np.linspace(math.log(lo), math.log(hi), n))


def fit_wear_law(exp: Exposures, area: float, usable: float, k_band: tuple, l_band: tuple, c_std: float,
                 n_samples: int = 1000, seed: int = 1, grid: tuple = GRID, l_log: bool = False) -> WearFit:
    """Posterior of k_a, L_bg and the parameter factor c given the tread readings (module docstring).

    Parameters
    ----------
    exp : Exposures
    area : float
        Worn tread area A_tread [m^2].
    usable : float
        Tread depth worn before replacement [m].
    k_band : (float, float)
        Prior band of k_a [mm^3 J^-1] (log-uniform).
    l_band : (float, float)
        Prior band of L_bg [km, or h in hours mode] (uniform, or log-uniform with ``l_log``).
    c_std : float
        Relative standard deviation of the slip energies from the filter's fixed parameters [-] (log-normal).
    n_samples, seed : int
        Posterior samples drawn, and the seed.
    """
    n_tyres = len(exp.tyre_keys)
    n, dof = len(exp.depth), len(exp.depth) - n_tyres
    warnings = []
    if dof < 3:
        raise ValueError(f"{n} readings of {n_tyres} tyres leave {dof} degrees of freedom; at least 3 are needed")
    nk, nl, nc = grid
    ks = _log_uniform_axis(*k_band, nk)
    ls = _log_uniform_axis(*l_band, nl) if l_log else np.linspace(*l_band, nl)
    sig = math.log1p(c_std) if c_std > 0 else 0.0
    if sig > 0:
        z = np.linspace(-2.5, 2.5, nc)
        cs, logpc = np.exp(sig * z), -0.5 * z**2
    else:
        cs, logpc = np.ones(1), np.zeros(1)
    yt = _demean(exp.depth, exp.tyre, n_tyres)
    Yt = _demean(exp.background, exp.tyre, n_tyres)
    a_axis = slip_depth(ks[:, None, None] * cs[None, None, :], 1.0, area)   # [m per J]
    b_axis = background_depth(1.0, ls, usable)[None, :, None]             # [m per km or per h]
    logpost, stats = {}, {}
    for v, x in exp.slip.items():
        Xt = _demean(x, exp.tyre, n_tyres)
        sxx, syy, sYY = Xt @ Xt, yt @ yt, Yt @ Yt
        sxy, syY, sxY = yt @ Xt, yt @ Yt, Xt @ Yt
        rss = (syy + a_axis**2 * sxx + b_axis**2 * sYY + 2 * a_axis * sxy + 2 * b_axis * syY
               + 2 * a_axis * b_axis * sxY)
        logpost[v] = -0.5 * dof * np.log(np.maximum(rss, 1e-300)) + logpc[None, None, :]
        stats[v] = (sxx, sYY, sxY, sxy, syY, syy)
    top = max(float(np.max(lp)) for lp in logpost.values())
    weights = {v: float(np.exp(lp - top).sum()) for v, lp in logpost.items()}
    total = sum(weights.values())
    weights = {v: w / total for v, w in weights.items()}
    variants = list(logpost)
    # ------------------------------------------------------------------ separation and the degenerate line
    best = max(weights, key=weights.get)
    sxx, sYY, sxY, sxy, syY, syy = stats[best]
    corr = sxY / math.sqrt(sxx * sYY) if sxx > 0 and sYY > 0 else 1.0
    separated = abs(corr) < SEPARATION_CORR
    # k_a (at c = 1) on the least-squares ridge at each end of the L_bg band: a(b) = -(sxy + b sxY) / sxx
    line = {}
    for end, L in (("L_bg_low", l_band[0]), ("L_bg_high", l_band[1])):
        a = -(sxy + usable / L * sxY) / sxx if sxx > 0 else math.nan
        line[end] = {"L_bg": float(L), "k_a": float(a * area / MM3)}
    # ------------------------------------------------------------------------------------ samples
    rng = np.random.default_rng(seed)
    probs = np.concatenate([np.exp(logpost[v] - top).ravel() for v in variants])
    probs /= probs.sum()
    pick = rng.choice(len(probs), size=n_samples, p=probs)
    vi, rest = np.divmod(pick, nk * nl * len(cs))
    ki, rest = np.divmod(rest, nl * len(cs))
    li, ci = np.divmod(rest, len(cs))
    dlog = (math.log(k_band[1]) - math.log(k_band[0])) / (nk - 1)
    k = np.clip(np.exp(np.log(ks[ki]) + rng.uniform(-0.5, 0.5, n_samples) * dlog), *k_band)
    if l_log:
        dl = (math.log(l_band[1]) - math.log(l_band[0])) / (nl - 1)
        L = np.clip(np.exp(np.log(ls[li]) + rng.uniform(-0.5, 0.5, n_samples) * dl), *l_band)
    else:
        dl = (l_band[1] - l_band[0]) / (nl - 1)
        L = np.clip(ls[li] + rng.uniform(-0.5, 0.5, n_samples) * dl, *l_band)
    samples = pd.DataFrame({"k_a": k, "L_bg": L, "c": cs[ci], "variant": pd.array([variants[i] for i in vi],
                                                                                   dtype="string")})
    # ------------------------------------------------------------------------------------ marginals
    joint = sum(np.exp(logpost[v] - top).sum(axis=2) for v in variants)
    joint /= joint.sum()
    pk, pl = joint.sum(axis=1), joint.sum(axis=0)
    for name, axis, p, band, unit in (("k_a", ks, pk, k_band, "mm^3/J"), ("L_bg", ls, pl, l_band, "")):
        if p[0] > 2.0 / len(axis) or p[-1] > 2.0 / len(axis):
            edge = "lower" if p[0] > p[-1] else "upper"
            warnings.append(f"{name}: the posterior presses on the {edge} end of its band "
                            f"[{band[0]:g}, {band[1]:g}] {unit}: the band, not the tread readings, bounds it")
    if not separated:
        warnings.append(f"the tread readings cannot separate k_a from the background wear (their exposures "
                        f"correlate at {corr:.3f}: one design or one duty cycle); only the line of k_a against "
                        "L_bg is measured, and the interval is the band's, not the data's")
    rss_min = _rss_min(stats[best])
    resid_std = math.sqrt(rss_min / max(dof - 2, 1))
    summary = {"readings": n, "tyres": n_tyres, "separated": bool(separated), "exposure_corr": float(corr),
               "variant_weights": weights, "preferred_variant": best, "residual_std_m": resid_std,
               "degenerate_line": line,
               "k_a": interval_stats(samples["k_a"]) if separated else None,
               "L_bg": interval_stats(samples["L_bg"]) if separated else None,
               "k_a_posterior": interval_stats(samples["k_a"]), "L_bg_posterior": interval_stats(samples["L_bg"]),
               "k_a_band": list(k_band), "L_bg_band": list(l_band), "c_std": c_std}
    return WearFit(samples, summary, {"k_a": ks, "L_bg": ls, "density": joint}, warnings)


def _rss_min(st) -> float:
    """Least residual sum of squares over unconstrained (a, b) [m^2]."""
    sxx, sYY, sxY, sxy, syY, syy = st
    m = np.array([[sxx, sxY], [sxY, sYY]])
    rhs = -np.array([sxy, syY])
    try:
        ab = np.linalg.lstsq(m, rhs, rcond=None)[0]
    except np.linalg.LinAlgError:  # pragma: no cover
        return syy
    return float(max(syy + ab @ m @ ab - 2 * ab @ rhs, 0.0))


def interval_stats(x) -> dict:
    """Median and 5-95 % interval of the finite values of ``x`` (NaN when there are none)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return {"median": math.nan, "p05": math.nan, "p95": math.nan}
    lo, med, hi = np.percentile(x, [5, 50, 95])
    return {"median": float(med), "p05": float(lo), "p95": float(hi)}
