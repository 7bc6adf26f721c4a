"""Innovation diagnostics of a filter run: NIS against its chi-square band, whiteness, divergence."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats


def innovation_diagnostics(innov: np.ndarray, confidence: float = 0.95, lags: int = 20,
                           divergence_fraction: float = 0.8) -> dict:
    """NIS against its chi-square band and whiteness of the normalised innovations.

    Parameters
    ----------
    innov : ndarray, shape (N, m)
        Normalised innovations y / sqrt(S) per channel (NaN where missing).
    confidence : float
        Two-sided confidence of the per-sample band.
    lags : int
        Lags of the whiteness test.
    divergence_fraction : float
        Fewest in-band fraction for a filter that is not flagged as diverged.

    Returns
    -------
    dict
        ``nis_mean_per_dof`` (expected: 1), ``nis_band_1dof`` (per-sample chi-square
        interval for one channel), ``nis_fraction_in_band`` (expected:
        ``confidence``), ``nis_mean_band`` (interval of the mean over all
        samples), ``whiteness`` (autocorrelation of each channel's normalised
        innovations at lags 1..``lags``, its largest magnitude, the 95 % bound
        1.96 / sqrt(N) and the fraction of lags inside it), ``diverged``.

    Notes
    -----
    For a consistent filter the NIS of a step with d valid channels is
    chi-square with d degrees of freedom and the innovations are white
    (Bar-Shalom, Li, Kirubarajan, *Estimation with Applications to Tracking
    and Navigation*, 2001, sec. 5.4).
    """
    dof = np.sum(np.isfinite(innov), axis=1)
    nis = np.where(dof > 0, np.nansum(innov**2, axis=1), np.nan)
    ok = dof > 0
    a = (1 - confidence) / 2
    inside = np.zeros(len(nis), dtype=bool)
    for d in np.unique(dof[ok]):
        sel = dof == d
        lo, hi = stats.chi2.ppf(a, d), stats.chi2.ppf(1 - a, d)
        inside[sel] = (nis[sel] >= lo) & (nis[sel] <= hi)
    n_ok = int(np.count_nonzero(ok))
    total_dof = int(np.sum(dof))
    mean_nis = float(np.nanmean(nis[ok]) / max(np.mean(dof[ok]), 1)) if n_ok else float("nan")
    mlo, mhi = (stats.chi2.ppf(a, total_dof) / total_dof, stats.chi2.ppf(1 - a, total_dof) / total_dof) \
        if total_dof else (float("nan"), float("nan"))
    white = {}
    for c in range(innov.shape[1]):
        e = innov[:, c]
        e = np.where(np.isfinite(e), e, 0.0)
        n_c = int(np.count_nonzero(np.isfinite(innov[:, c])))
        if n_c < 3 * lags:
            continue
        e -= e.sum() / n_c * np.isfinite(innov[:, c])
        var = np.dot(e, e)
        # autocorrelation at lags 1..lags as dot products of shifted views: O(lags N) and no (N,) temporaries
        # (the FFT's spectra cost 0.15 GB on an 8 h log)
        rho = np.array([np.dot(e[:-lag], e[lag:]) for lag in range(1, lags + 1)]) / var
        bound = 1.96 / math.sqrt(n_c)
        white[str(c)] = {"autocorrelation": rho.tolist(), "max_abs": float(np.max(np.abs(rho))),
                         "bound_95": bound, "fraction_inside": float(np.mean(np.abs(rho) <= bound))}
    frac = float(np.mean(inside[ok])) if n_ok else float("nan")
    diverged = bool(n_ok == 0 or frac < divergence_fraction or not (1 / 3 <= mean_nis <= 3))
    return {"nis_mean_per_dof": mean_nis, "nis_band_1dof": [float(stats.chi2.ppf(a, 1)), float(stats.chi2.ppf(1 - a, 1))],
            "nis_fraction_in_band": frac, "nis_confidence": confidence,
            "nis_mean_band": [float(mlo), float(mhi)], "nis_mean_in_band": bool(mlo <= mean_nis <= mhi),
            "samples_updated": n_ok, "whiteness": white, "diverged": diverged}


def divergence_warning(diag: dict) -> str | None:
    """The warning for a diverged filter (None when it did not diverge)."""
    if not diag["diverged"]:
        return None
    return (f"filter diverged: {diag['nis_fraction_in_band']:.1%} of NIS values inside their "
            f"{diag['nis_confidence']:.0%} band, mean NIS per channel {diag['nis_mean_per_dof']:.3g} "
            "(expected 1); the estimates are not reliable")
