"""Calibration of the abradability k_a on measured tread depths.

Reads a CSV of tread-depth measurements of one design's tyres::

    # comment lines start with '#'
    tyre,hours,depth_mm
    left,0,16.1
    left,410,15.2

and fits the straight wear lines of the wear model (:mod:`feedmix.wear`)

    depth_ij = d0_j - (w_bg + k_a W / A_tread) hours_ij

by linear least squares: one intercept d0_j per tyre (new tyres differ by
a few tenths of a millimetre) and one common slope, from which k_a follows
with the design's simulated wear work rate W.  The standard error of k_a
comes from the slope's, sigma^2 (X^T X)^-1 with the residual variance.

Only the total slope is observable from one design: k_a is fitted with the
background life L_bg held at its set value, and a different L_bg moves
the fitted k_a (reported in the result as ``dk_a_dL_bg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import wear as wm
from .errors import InputFileError

REQUIRED = ("tyre", "hours", "depth_mm")
#: Words in a comment line that mark a file as not measured data.
EXAMPLE_WORDS = ("example", "invented", "synthetic")


@dataclass
class TreadData:
    """Measured tread depths: tyre labels, operating hours [h], depths [m] and CSV line numbers."""

    tyre: list[str]
    hours: np.ndarray
    depth: np.ndarray
    lines: list[int]
    path: str
    #: True when a comment line of the file says it is an example, invented or synthetic (not a measurement).
    example: bool = False


@dataclass
class Calibration:
    """Result of :func:`fit_k_a`.

    Attributes
    ----------
    k_a, k_a_std : float
        Fitted abradability and its standard error [mm^3 J^-1].
    slope, slope_std : float
        Fitted tread wear rate and its standard error [m h^-1].
    intercepts : dict
        Fitted new-tread depth per tyre [m].
    residual_std : float
        Standard deviation of the residuals [m].
    dk_a_dL_bg : float
        Change of the fitted k_a per hour of background life [mm^3 J^-1 h^-1].
    n : int
        Number of measurements.
    L_bg_hours : float
        The background life the fit held fixed [h] (with background per distance: L_bg_km over the
        day's km per operating hour).
    contact : str or None
        Contact law of the day simulation whose wear work rate the fit used (None: not said;
        :meth:`feedmix.study.Study.calibrate` sets it).
    background : str or None
        Background wear mode of the study, ``hours`` or ``distance`` (None: not said).
    """

    k_a: float
    k_a_std: float
    slope: float
    slope_std: float
    intercepts: dict
    residual_std: float
    dk_a_dL_bg: float
    n: int
    L_bg_hours: float = math.nan
    contact: str | None = None
    background: str | None = None

    def to_dict(self) -> dict:
        return dict(vars(self))


def fit_k_a(data: TreadData, wear_work_rate: float, w: wm.WearParams) -> Calibration:
    """Least-squares fit of k_a to measured tread depths of one design.

    Parameters
    ----------
    data : TreadData
        Measurements (:func:`read_tread_csv`).
    wear_work_rate : float
        Mean wear work rate of the measured design's tyres over operating
        time [W], from the day simulation (for n = 1 the mean slip power).
    w : WearParams
        Tread geometry and background life (its k_a is not used).
    """
    names = sorted(set(data.tyre))
    n, k = len(data.hours), len(names) + 1
    x = np.zeros((n, k))
    for i, t in enumerate(data.tyre):
        x[i, names.index(t)] = 1.0
    x[:, -1] = -data.hours
    if n <= k:
        raise InputFileError(data.path, f"{n} measurements cannot fit {k} unknowns (one depth per tyre and "
                             "the wear rate); add measurements")
    coef, *_ = np.linalg.lstsq(x, data.depth, rcond=None)
    resid = data.depth - x @ coef
    sigma2 = float(resid @ resid) / (n - k)
    cov = sigma2 * np.linalg.inv(x.T @ x)
    slope, slope_std = float(coef[-1]), float(math.sqrt(cov[-1, -1]))
    bg = wm.background_rate(w) * wm.HOUR  # [m h^-1]
    per_k = float(wm.slip_wear_rate(wear_work_rate, w.replace(k_a=1.0))) * wm.HOUR  # [m h^-1 per mm^3/J]
    if per_k <= 0:
        raise InputFileError(data.path, "the measured design has no simulated slip: k_a cannot be fitted")
    # d(k_a)/d(L_bg) = usable / (L_bg^2 per_k), from k_a = (slope - usable / L_bg) / per_k
    dk_dl = wm.usable_depth(w) / w.L_bg**2 / per_k
    return Calibration(k_a=(slope - bg) / per_k, k_a_std=slope_std / per_k, slope=slope, slope_std=slope_std,
                       intercepts={t: float(coef[i]) for i, t in enumerate(names)},
                       residual_std=math.sqrt(sigma2), dk_a_dL_bg=dk_dl, n=n, L_bg_hours=w.L_bg)
