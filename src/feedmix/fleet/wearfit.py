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
        ``machine``, ``wheel`` (1 or 3), ``hours`` [h], ``km`` [km] (NaN: not read), ``depth_mm`` [mm];
        optionally ``auger_hours`` [h], the cumulative auger hours at the reading (NaN: not known), which
        replaces auger share x hours in the slip exposure (:func:`feedmix.fleet.tables.usage_at_readings`).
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
    aug = readings["auger_hours"].to_numpy(float) if "auger_hours" in readings else np.full(len(readings), np.nan)
    aug = np.where(np.isfinite(aug), aug, share * hours)
    x = {}
    for v in order:
        per = np.array([slip[m][v][w] for m, w in zip(readings["machine"], wheel_ix)], dtype=float)
        x[v] = per * aug
    if mode == "hours":
        y = hours
    else:
        km = readings["km"].to_numpy(float)
        rate = readings["machine"].map(km_per_hour).to_numpy(float)
        y = np.where(np.isfinite(km), km, rate * hours)
    return Exposures(tyre, readings["depth_mm"].to_numpy(float) * 1e-3, x, y, keys)


def demean(v: np.ndarray, tyre: np.ndarray, n: int) -> np.ndarray:
    """``v`` less its mean over each tyre's readings (the per-tyre intercepts profiled out) [v's unit]."""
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
    sig = math.log1p(c_std) if c_std > 0 else 0.0
    if sig > 0:
        z = np.linspace(-2.5, 2.5, nc)
        cs, logpc = np.exp(sig * z), -0.5 * z**2
    else:
        cs, logpc = np.ones(1), np.zeros(1)
    yt = demean(exp.depth, exp.tyre, n_tyres)
    Yt = demean(exp.background, exp.tyre, n_tyres)
    # the sufficient statistics per tyre (the within-tyre sums of products), so a resample of the tyres is a sum
    per_tyre = {}
    for v, x in exp.slip.items():
        Xt = demean(x, exp.tyre, n_tyres)
        per_tyre[v] = np.stack([np.bincount(exp.tyre, a * b, n_tyres)
                                for a, b in ((Xt, Xt), (Yt, Yt), (Xt, Yt), (yt, Xt), (yt, Yt), (yt, yt))], axis=1)
    stats = {v: tuple(t.sum(axis=0)) for v, t in per_tyre.items()}

    def posterior(ks, ls, st=stats, d=dof):
        """Log posterior per variant on the grid k_a x L_bg x c (the least squares' RSS profile)."""
        a_axis = slip_depth(ks[:, None, None] * cs[None, None, :], 1.0, area)   # [m per J]
        b_axis = background_depth(1.0, ls, usable)[None, :, None]             # [m per km or per h]
        out = {}
        for v, (sxx, sYY, sxY, sxy, syY, syy) in st.items():
            rss = (syy + a_axis**2 * sxx + b_axis**2 * sYY + 2 * a_axis * sxy + 2 * b_axis * syY
                   + 2 * a_axis * b_axis * sxY)
            out[v] = -0.5 * d * np.log(np.maximum(rss, 1e-300)) + logpc[None, None, :]
        top = max(float(np.max(lp)) for lp in out.values())
        joint = sum(np.exp(lp - top).sum(axis=2) for lp in out.values())
        return out, top, joint / joint.sum()

    axes = (_log_uniform_axis(*k_band, nk), _log_uniform_axis(*l_band, nl) if l_log else np.linspace(*l_band, nl))
    band_axes = axes
    logpost, top, joint = posterior(*axes)
    # the band's ends bound the posterior: said from the whole band's grid
    for name, axis, p, band, unit in (("k_a", axes[0], joint.sum(axis=1), k_band, "mm^3/J"),
                                      ("L_bg", axes[1], joint.sum(axis=0), l_band, "")):
        if p[0] > 2.0 / len(axis) or p[-1] > 2.0 / len(axis):
            edge = "lower" if p[0] > p[-1] else "upper"
            warnings.append(f"{name}: the posterior presses on the {edge} end of its band "
                            f"[{band[0]:g}, {band[1]:g}] {unit}: the band, not the tread readings, bounds it")
    # a posterior narrower than a few cells of the band's grid is resolved on a grid of its own (the cells
    # with mass, one cell of margin): sampled on the band's grid, a 1 % wide L_bg posterior on 1.7 % cells
    # gave an interval that missed the truth by a fraction of a cell
    for _ in range(REFINE_PASSES):
        new = (_refined(axes[0], joint.sum(axis=1), True, nk), _refined(axes[1], joint.sum(axis=0), l_log, nl))
        if all(len(a) == len(b) and np.allclose(a, b) for a, b in zip(new, axes)):
            break
        axes = new
        logpost, top, joint = posterior(*axes)
    ks, ls = axes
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
    vi, rest = np.divmod(pick, len(ks) * len(ls) * len(cs))
    ki, rest = np.divmod(rest, len(ls) * len(cs))
    li, ci = np.divmod(rest, len(cs))
    k = _jitter(ks, ki, True, k_band, rng)
    L = _jitter(ls, li, l_log, l_band, rng)
    samples = pd.DataFrame({"k_a": k, "L_bg": L, "c": cs[ci], "variant": pd.array([variants[i] for i in vi],
                                                                                   dtype="string")})
    prior_width = 0.9 * math.log(k_band[1] / k_band[0])  # the 5-95 % width of the log-uniform prior
    k05, k95 = np.percentile(samples["k_a"], [5, 95])
    if separated and math.log(k95 / k05) > UNCONSTRAINED * prior_width:
        warnings.append(f"{K_A_UNCONSTRAINED} (its 5-95 % interval {k05:.2g}..{k95:.2g} "
                        f"mm^3/J spans {math.log(k95 / k05) / prior_width:.0%} of its prior band's): the slip wear "
                        "is small against the readings' error, so the answer is the band's more than the data's")
    if not separated:
        warnings.append(f"{NOT_SEPARATED} from the background wear (their exposures "
                        f"correlate at {corr:.3f}: one design or one duty cycle); only the line of k_a against "
                        "L_bg is measured, and the interval is the band's, not the data's")
    # on the band's grid: a resample's posterior may lie off the grid refined around the whole data's
    stability = _weight_stability(per_tyre, np.bincount(exp.tyre, minlength=n_tyres), posterior, band_axes,
                                  weights, rng) if len(weights) > 1 else {"stable": True, "resamples": 0, "ranges": {}}
    if not stability["stable"]:
        spread = ", ".join(f"{v} {lo:.2f} to {hi:.2f}" for v, (lo, hi) in stability["ranges"].items())
        warnings.append(f"{WEIGHTS_UNDETERMINED}: over {stability['resamples']} resamples of the tyres the "
                        f"variants' weights range {spread} (the preferred one, {best}, stays preferred in "
                        f"{stability['kept_preferred']:.0%}): the tread readings do not tell the variants apart; "
                        "read the weights as undetermined, not as evidence for a model variant")
    rss_min = _rss_min(stats[best])
    resid_std = math.sqrt(rss_min / max(dof - 2, 1))
    summary = {"readings": n, "tyres": n_tyres, "separated": bool(separated), "exposure_corr": float(corr),
               "variant_weights": weights, "preferred_variant": best, "residual_std_m": resid_std,
               "degenerate_line": line,
               "k_a": interval_stats(samples["k_a"]) if separated else None,
               "L_bg": interval_stats(samples["L_bg"]) if separated else None,
               "k_a_posterior": interval_stats(samples["k_a"]), "L_bg_posterior": interval_stats(samples["L_bg"]),
               "k_a_band": list(k_band), "L_bg_band": list(l_band), "c_std": c_std,
               "variant_weights_stable": bool(stability["stable"]),
               "variant_weight_ranges": {v: list(r) for v, r in stability["ranges"].items()}}
    return WearFit(samples, summary, {"k_a": ks, "L_bg": ls, "density": joint}, warnings)


#: A k_a posterior whose 5-95 % interval spans more than this share of the prior's (in log) is said to be
#: hardly constrained by the readings: they then move it by less than a factor of about 3 in each direction.
UNCONSTRAINED = 0.5

#: How the fit's warnings that leave k_a open begin (the report keys on them).
K_A_UNCONSTRAINED = "k_a: the tread readings hardly constrain it"
NOT_SEPARATED = "the tread readings cannot separate k_a"

#: Resamples of the tyres (with replacement) that judge whether the variants' weights are determined.
WEIGHT_RESAMPLES = 40
#: The weights count as determined when the preferred variant stays preferred in at least this share of the
#: resamples, keeps at least half the weight in 95 % of them, and no variant's weight moves over more than
#: :data:`WEIGHT_RANGE` between their 5 and 95 % [-] (otherwise the readings do not tell the variants apart,
#: or tell them apart differently with every few tyres).
WEIGHT_KEEP = 0.8
WEIGHT_RANGE = 0.5
#: The warning kind of undetermined variant weights.
WEIGHTS_UNDETERMINED = "variant_weights_undetermined"


def _weight_stability(per_tyre: dict, counts: np.ndarray, posterior, axes, weights: dict, rng) -> dict:
    """The variants' weights over bootstrap resamples of the tyres (Efron & Tibshirani, An Introduction to the
    Bootstrap, 1993, ch. 6: the tyres are the independent units, their readings are not)."""
    n = len(counts)
    best = max(weights, key=weights.get)
    draws, kept = [], 0
    for _ in range(WEIGHT_RESAMPLES):
        pick = rng.integers(0, n, n)
        d = int(counts[pick].sum()) - n
        if d < 3:
            continue
        st = {v: tuple(t[pick].sum(axis=0)) for v, t in per_tyre.items()}
        lp, top, _ = posterior(*axes, st=st, d=d)
        w = {v: float(np.exp(x - top).sum()) for v, x in lp.items()}
        tot = sum(w.values())
        w = {v: x / tot for v, x in w.items()}
        draws.append(w)
        kept += max(w, key=w.get) == best
    if not draws:
        return {"stable": False, "resamples": 0, "ranges": {}, "kept_preferred": 0.0}
    ranges = {v: tuple(float(q) for q in np.percentile([w[v] for w in draws], [5, 95])) for v in weights}
    keep = kept / len(draws)
    stable = (keep >= WEIGHT_KEEP and all(hi - lo <= WEIGHT_RANGE for lo, hi in ranges.values())
              and ranges[best][0] >= 0.5)
    return {"stable": bool(stable), "resamples": len(draws), "ranges": ranges, "kept_preferred": keep}


#: Passes of grid refinement around the posterior's mass (:func:`_refined`).
REFINE_PASSES = 2


def _refined(axis: np.ndarray, marginal: np.ndarray, log: bool, n: int) -> np.ndarray:
    """An axis of ``n`` points over the cells that hold the posterior's mass (above 1e-12 of its peak), one
    cell of margin each side; the axis as it is when the mass spreads over more than a third of it."""
    held = np.flatnonzero(marginal > 1e-12 * marginal.max())
    lo, hi = max(held[0] - 1, 0), min(held[-1] + 1, len(axis) - 1)
    if hi - lo + 1 > len(axis) // 3:
        return axis
    return _log_uniform_axis(axis[lo], axis[hi], n) if log else np.linspace(axis[lo], axis[hi], n)


def _jitter(axis: np.ndarray, index: np.ndarray, log: bool, band, rng) -> np.ndarray:
    """Samples spread uniformly over their grid cells (in log for a log axis), inside the band."""
    step = ((math.log(axis[-1]) - math.log(axis[0])) if log else (axis[-1] - axis[0])) / max(len(axis) - 1, 1)
    u = rng.uniform(-0.5, 0.5, len(index)) * step
    values = np.exp(np.log(axis[index]) + u) if log else axis[index] + u
    return np.clip(values, band[0], band[1])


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
