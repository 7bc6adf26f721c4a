"""Maximum-likelihood fit of model parameters (C2, f) to a log through the Kalman filter's likelihood.

:func:`fit_parameters` fits the suspension stiffness C2 and the tyre-road
friction coefficient f (which sets the contact law's F_k) by maximising the
filter's log-likelihood of the log (scipy.optimize, Nelder-Mead in
log-parameters), with standard deviations from the curvature (inverse
Hessian of the negative log-likelihood, central differences).  The
unbalance m R needs no separate fit: the harmonic states estimate it in
every run (``unbalance_mR_kg_m`` of the summary).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from .. import dynamics as dyn
from . import kalman
from . import statespace as ss
from .inputs import PreparedLog
from .settings import FusionSettings
from .smoothing import RunSchedule, contact_linearisation

#: Parameters the fit adjusts, with what they are.
FITTED = {"C2": "transverse stiffness of the suspension [N m^-1]",
          "f": "tyre-road friction coefficient, sets the contact law's F_k [-]"}
#: Largest relative standard deviation of an identified parameter [-]: a 1-sigma wider than half the value spans
#: most of the factor-2 search box, so the data do not fix the parameter.
MAX_REL_STD = 0.5
#: Largest |correlation| of the two fitted parameters [-]: beyond it the likelihood is a ridge (the data fix a
#: combination of C2 and f, e.g. the hopper's response at the one forcing frequency, not each).
MAX_CORR = 0.99


def identification(at_bound: bool, hessian: np.ndarray, converged: bool) -> tuple[bool, list[str], np.ndarray, float]:
    """Whether a maximum-likelihood fit identifies its parameters, and why not.

    Parameters
    ----------
    at_bound : bool
        The optimum lies on a search bound.
    hessian : ndarray, shape (p, p)
        Hessian of the negative log-likelihood in log-parameters at the optimum [-].
    converged : bool
        The optimiser reports convergence.

    Returns
    -------
    (identified, reasons, sd_log, corr)
        ``sd_log``: standard deviations of the log-parameters (relative standard deviations
        of the parameters, to first order; inf where the curvature is not positive);
        ``corr``: correlation of the first two (NaN when not defined).

    Notes
    -----
    The covariance of a maximum-likelihood estimate is the inverse of the observed
    information (the Hessian of the negative log-likelihood), valid for an interior
    optimum of positive curvature (e.g. Pawitan, *In All Likelihood*, 2001, sec. 3.3).
    """
    reasons = []
    if not converged:
        reasons.append("the optimiser did not converge")
    if at_bound:
        reasons.append("the optimum lies on a search bound")
    sd_log, corr = np.full(len(hessian), np.inf), float("nan")
    try:
        ok_curv = bool(np.all(np.isfinite(hessian)) and np.all(np.linalg.eigvalsh(hessian) > 0))
    except np.linalg.LinAlgError:
        ok_curv = False
    if ok_curv:
        cov = np.linalg.inv(hessian)
        sd_log = np.sqrt(np.diag(cov))
        if len(sd_log) > 1:
            corr = float(cov[0, 1] / (sd_log[0] * sd_log[1]))
        if np.any(sd_log > MAX_REL_STD):
            reasons.append(f"a parameter's relative standard deviation exceeds {MAX_REL_STD:g}")
        if abs(corr) > MAX_CORR:
            reasons.append(f"the parameters are correlated by {corr:+.3f} (a ridge: only a combination is fixed)")
    else:
        reasons.append("the likelihood is not curved (not identifiable)")
    return not reasons, reasons, sd_log, corr


def _nll(theta, prep, settings, ratio, z, x0, P0):
    p = prep.params.replace(C2=prep.params.C2 * float(np.exp(theta[0])), f=prep.params.f * float(np.exp(theta[1])))
    packed = dyn.pack(p, prep.r_net, prep.phase_net, settings.model, settings.contact)
    model = ss.build(packed, 1.0 / prep.rate, p.g, settings.sensor_height, prep.channels, settings.process_noise(),
                     contact_slope=ratio * dyn.ContactLaw.from_packed(packed).damping())
    P0 = ss.with_stationary_difference(P0, model.A, model.Qc)
    out = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, z, x0, P0, tol=settings.steady_tol,
                               smooth=False, transform=ss.filter_coordinates(P0), update_first=True)
    return -out.loglik


def fit_parameters(prep: PreparedLog, settings: FusionSettings, window: float = 60.0, bounds: float = 2.0) -> dict:
    """Maximum-likelihood fit of C2 and f on the first ``window`` seconds of a prepared log.

    The search is bounded to a factor ``bounds`` either side of the start
    values; an optimum on a bound is reported as not identified (one
    accelerometer at one forcing frequency constrains the hopper's response
    at that frequency, not C2 and f separately).

    Parameters
    ----------
    prep : PreparedLog
        Output of :func:`feedmix.fusion.inputs.prepare`.
    settings : FusionSettings
    window : float
        Stretch of the log used [s].
    bounds : float
        Largest factor between fitted and start values [-].

    Returns
    -------
    dict
        ``params`` (fitted values), ``std`` (from the curvature), ``start``
        (the values before), ``log_likelihood``, ``success`` (converged and
        identified), ``message``, ``identified`` and ``not_identified_because``
        (:func:`identification`), ``correlation`` of the two fitted parameters,
        ``window_s``, ``fitted_description`` and ``params_object`` (the fitted
        :class:`MixerParams`).  The caller decides whether to use the fit: only
        when ``success``.
    """
    n = min(len(prep.z), max(500, int(window * prep.rate)))
    z = prep.z[:n]
    base = RunSchedule.constant(len(prep.z), prep.omega, prep.contact_law.damping(), settings.unbalance)
    slope, _, _ = contact_linearisation(prep, base, settings.replace(statlin_iterations=1, statlin_window=window,
                                                                     hopper_follows_load=False))
    ratio = slope / prep.contact_law.damping()
    x0 = np.zeros(ss.N_X)
    P0 = np.diag(prep.spread**2)
    args = (prep, settings, ratio, z, x0, P0)
    bound = float(np.log(bounds))
    res = minimize(_nll, np.zeros(2), args=args, method="Nelder-Mead", bounds=[(-bound, bound)] * 2,
                   options={"xatol": 1e-5, "fatol": 1e-4, "maxiter": 200})
    at_bound = bool(np.any(np.abs(res.x) > 0.99 * bound))
    h = 1e-3
    th = res.x
    H = np.empty((2, 2))
    f0 = _nll(th, *args)
    for i in range(2):
        for j in range(i, 2):
            ei, ej = np.eye(2)[i] * h, np.eye(2)[j] * h
            H[i, j] = H[j, i] = (_nll(th + ei + ej, *args) - _nll(th + ei - ej, *args)
                                 - _nll(th - ei + ej, *args) + _nll(th - ei - ej, *args)) / (4 * h * h)
    identified, reasons, sd_log, corr = identification(at_bound, H, bool(res.success))
    fitted = prep.params.replace(C2=prep.params.C2 * float(np.exp(th[0])), f=prep.params.f * float(np.exp(th[1])))
    return {"params": {"C2": fitted.C2, "f": fitted.f},
            "std": {"C2": float(fitted.C2 * sd_log[0]), "f": float(fitted.f * sd_log[1])},
            "start": {"C2": prep.params.C2, "f": prep.params.f},
            "log_likelihood": float(-f0), "success": identified,
            "message": str(res.message) + "".join(f"; {r}" for r in reasons) + ("; not identified" if reasons else ""),
            "identified": identified, "not_identified_because": "; ".join(reasons),
            "correlation": corr if np.isfinite(corr) else None, "window_s": n / prep.rate, "fitted_description": FITTED, "params_object": fitted}

