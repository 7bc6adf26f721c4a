"""Model checks of the fleet's wear-law fit: do the tread readings say that one of its assumptions is wrong?

The fit of :mod:`feedmix.fleet.wearfit` assumes one abradability k_a for every
machine, the background wear charged per the definition's unit (km driven or
operating hours) and Gaussian reading errors of one size.  Its interval is
honest only while these hold; each check here tests one of them against the
same readings and says so, under a stable kind, when the data contradict it:

* :func:`background_mode` -- background per km against per operating hour, two
  competing models of the same size weighed by their likelihoods
  (kind ``background_mode``);
* :func:`between_machines` -- one wear rate per machine against the common law, a
  nested F test (kind ``k_a_varies_between_machines``);
* :func:`reading_outliers` -- readings far outside the others' scatter, judged by a
  robust scale (kind ``reading_outliers``; the fit is repeated without them).

All functions are pure: exposures in (:class:`feedmix.fleet.wearfit.Exposures`), a
record and its warnings out.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as sps

from .wearfit import Exposures, demean

#: Warning kinds of the checks (fleet_summary.json ``warning_kinds``).
BACKGROUND_MODE = "background_mode"
BETWEEN_MACHINES = "k_a_varies_between_machines"
OUTLIERS = "reading_outliers"

#: The other background model is preferred when its likelihood ratio exceeds this (a Bayes factor of 20,
#: "strong" on the scale of Kass & Raftery, J. Am. Stat. Assoc. 90 (1995) 773, Table; the two models have
#: the same parameters, so the ratio of maximised likelihoods is the ratio of their BIC approximations).
BAYES_FACTOR = 20.0

#: Significance level of the F test of one wear rate per machine: at 0.001 a fleet whose assumptions hold
#: is flagged once in a thousand, so the replicated-fleet coverage tests see no false alarm.
BETWEEN_ALPHA = 1e-3

#: A reading is an outlier when its residual exceeds this many robust standard deviations (1.4826 x the
#: median absolute residual, the normal's consistency factor; Huber & Ronchetti, Robust Statistics, 2009,
#: sec. 5.1).  For Gaussian errors P(|z| > 5) = 6e-7: one false alarm in about 2 million readings.
OUTLIER_Z = 5.0

#: Readings named in the warning at most.
MAX_NAMED = 8


def _within(exp: Exposures, variant: str):
    n = len(exp.tyre_keys)
    return (demean(exp.depth, exp.tyre, n), demean(exp.slip[variant], exp.tyre, n),
            demean(exp.background, exp.tyre, n))


def _lstsq_rss(columns, y) -> tuple[float, np.ndarray, int]:
    """Residual sum of squares [m^2], the residuals [m] and the rank of a least-squares fit of y on columns."""
    a = np.column_stack(columns)
    coef, _, rank, _ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    return float(resid @ resid), resid, int(rank)


def background_mode(exp: Exposures, alt: Exposures, variant: str, mode: str) -> tuple[dict, list]:
    """Background wear per the configured unit against the other, on the same readings.

    Both models are ``depth = d0_tyre - a X - b Y`` with Y the km driven or the operating hours; with
    the same number of parameters, their likelihood ratio (Gaussian errors, variance profiled out) is
    ``(RSS_alt / RSS_conf)^(-(N - J) / 2)``.

    Parameters
    ----------
    exp, alt : Exposures
        The readings' exposures with the configured background unit and with the other one.
    variant : str
        The model variant whose slip energies are used (the fit's preferred one).
    mode : str
        The configured unit, ``distance`` or ``hours``.
    """
    other = "hours" if mode == "distance" else "distance"
    dof = len(exp.depth) - len(exp.tyre_keys) - 2
    out = {}
    for name, e in ((mode, exp), (other, alt)):
        y, x, yb = _within(e, variant)
        rss, _, _ = _lstsq_rss([x, yb], y)
        out[name] = {"residual_std_m": math.sqrt(rss / max(dof, 1)), "rss_m2": rss}
    log_bf = -0.5 * (dof + 2) * (math.log(max(out[other]["rss_m2"], 1e-300))
                                 - math.log(max(out[mode]["rss_m2"], 1e-300)))
    record = {"configured": mode, "other": other, "log_bayes_factor_other": float(log_bf),
              "residual_std_m": {k: v["residual_std_m"] for k, v in out.items()},
              "prefers_other": bool(log_bf > math.log(BAYES_FACTOR))}
    warnings = []
    if record["prefers_other"]:
        unit = {"distance": "per km driven", "hours": "per operating hour"}
        warnings.append((BACKGROUND_MODE, (
            f"the tread readings prefer the background wear {unit[other]} to the configured {unit[mode]} "
            f"(residual {out[other]['residual_std_m'] * 1e3:.2f} mm against {out[mode]['residual_std_m'] * 1e3:.2f} "
            f"mm, likelihood ratio e^{log_bf:.0f}): the fleet's gain and lives assume the wrong background; set "
            f"study.background = \"{other}\" and rerun")))
    return record, warnings


def between_machines(exp: Exposures, variant: str) -> tuple[dict, list]:
    """One wear rate per machine against the common wear law: a nested F test.

    The common law fits ``a X + b Y`` for the whole fleet; the alternative gives each machine its own
    slip coefficient ``a_m`` (k_a varying between machines; within a machine the slip exposure and the
    background grow together, so this also absorbs a machine-specific background or a mislabelled design).
    ``F = ((RSS_0 - RSS_1) / q) / (RSS_1 / (N - J - p_1))`` with q the extra parameters (Seber & Lee,
    Linear Regression Analysis, 2nd ed. 2003, sec. 4.3).
    """
    y, x, yb = _within(exp, variant)
    machines = [k[0] for k in exp.tyre_keys]
    names = list(dict.fromkeys(machines))
    of_reading = np.array([names.index(machines[t]) for t in exp.tyre])
    rss0, _, p0 = _lstsq_rss([x, yb], y)
    cols = [np.where(of_reading == j, x, 0.0) for j in range(len(names))]
    rss1, _, p1 = _lstsq_rss([*cols, yb], y)
    n_free = len(exp.depth) - len(exp.tyre_keys)
    q, d2 = p1 - p0, n_free - p1
    record = {"machines": len(names), "f_statistic": None, "p_value": None, "extra_parameters": int(q)}
    if q <= 0 or d2 <= 0 or rss1 <= 0:
        return record, []
    f = ((rss0 - rss1) / q) / (rss1 / d2)
    p = float(sps.f.sf(f, q, d2))
    record.update({"f_statistic": float(f), "p_value": p,
                   "residual_std_m": {"common": math.sqrt(rss0 / max(n_free - p0, 1)),
                                      "per_machine": math.sqrt(rss1 / d2)}})
    warnings = []
    if p < BETWEEN_ALPHA:
        warnings.append((BETWEEN_MACHINES, (
            f"the machines' wear rates differ more than the reading error allows (F = {f:.1f} on {q} and {d2} "
            f"degrees of freedom, p = {p:.1g}; residual {record['residual_std_m']['common'] * 1e3:.2f} mm with one "
            f"law, {record['residual_std_m']['per_machine'] * 1e3:.2f} mm with one slope per machine): k_a (or the "
            "background, or a design label) varies between machines, which the fit's one k_a does not allow, so "
            "its intervals are too narrow")))
    return record, warnings


def reading_outliers(exp: Exposures, variant: str, labels) -> tuple[np.ndarray, list]:
    """Readings whose residual from the common law exceeds :data:`OUTLIER_Z` robust standard deviations.

    Parameters
    ----------
    exp : Exposures
    variant : str
    labels : sequence of str
        One label per reading (machine, wheel and date or hours) for the warning.

    Returns
    -------
    ndarray of bool, list
        Which readings are outliers; the warning naming them (none when there are none).
    """
    y, x, yb = _within(exp, variant)
    _, resid, _ = _lstsq_rss([x, yb], y)
    n_tyres = len(exp.tyre_keys)
    # the within-tyre residuals shrink by sqrt(1 - 1/n_i) for a tyre of n_i readings: scale them back
    counts = np.bincount(exp.tyre, minlength=n_tyres)[exp.tyre].astype(float)
    r = resid / np.sqrt(np.maximum(1.0 - 1.0 / counts, 1e-12))
    scale = 1.4826 * float(np.median(np.abs(r - np.median(r))))
    if not scale > 0:
        return np.zeros(len(r), dtype=bool), []
    bad = np.abs(r) > OUTLIER_Z * scale
    if not bad.any():
        return bad, []
    named = [f"{labels[i]} ({r[i] * 1e3:+.1f} mm)" for i in np.flatnonzero(bad)[:MAX_NAMED]]
    more = f" and {int(bad.sum()) - MAX_NAMED} more" if bad.sum() > MAX_NAMED else ""
    return bad, [(OUTLIERS, (
        f"{int(bad.sum())} tread reading(s) lie more than {OUTLIER_Z:g} robust standard deviations "
        f"({OUTLIER_Z * scale * 1e3:.2f} mm) from the fleet's wear law and were left out of the fit: "
        + ", ".join(named) + more + "; check them against the gauge sheets"))]


#: Warning kind of a machine whose fused unbalance fits another design than its label.
DESIGN_LABEL = "design_label"

#: A design fits the fused unbalance when the two agree to this relative tolerance [-] (the fusion's own
#: ``fusion.unbalance_tolerance`` default, :class:`feedmix.fusion.settings.FusionSettings`).
LABEL_TOLERANCE = 0.3


def design_label(machine: str, declared: str, logs: dict, designs: dict) -> tuple[dict, list]:
    """Does the machine's fused unbalance fit its declared design, or another one?

    In each log the most loaded auger-on segment's fused unbalance force is compared with the force each
    design gives at the log's declared mixture mass and the segment's auger speed, m omega^2 R_net
    (:func:`feedmix.designs.net_unbalance`).  When the declared design is off by more than
    :data:`LABEL_TOLERANCE` and another design is within it, the label (or the declared load) is wrong, and
    the machine's retrofit gain is that of the wrong pair.

    Parameters
    ----------
    machine, declared : str
        The machine and its declared design.
    logs : dict
        ``{log name: fusion summary}`` (``segments``, ``mixture_mass_kg.declared``).
    designs : dict
        The study's designs by name (:class:`feedmix.designs.Design`).
    """
    from ..designs import net_unbalance

    radius = {name: net_unbalance(d)[0] for name, d in designs.items()}
    ratios = []
    for s in logs.values():
        on = [g for g in s.get("segments", []) if g.get("auger_on") and g.get("mean_unbalance_force_N")]
        m = (s.get("mixture_mass_kg") or {}).get("declared")
        if not on or not m or declared not in radius:
            continue
        top = max(on, key=lambda g: g.get("mean_mixture_mass_kg") or 0.0)
        w = top.get("mean_omega_rad_s") or 0.0
        if w > 0:
            ratios.append(top["mean_unbalance_force_N"] / (m * w**2))  # the fused R_net [m]
    if not ratios:
        return {"fused_radius_m": None, "fits": []}, []
    r = float(np.median(ratios))
    fits = [d for d, rad in radius.items() if rad > 0 and abs(r / rad - 1.0) <= LABEL_TOLERANCE]
    record = {"fused_radius_m": r, "declared_radius_m": radius[declared], "fits": fits}
    own_off = radius[declared] <= 0 or abs(r / radius[declared] - 1.0) > LABEL_TOLERANCE
    if own_off and fits:
        return record, [(DESIGN_LABEL, (
            f"machine {machine}: its fused unbalance (net radius {r * 1e3:.0f} mm at the declared load) fits the "
            f"design {' or '.join(repr(d) for d in fits)}, not its label {declared!r} ({radius[declared] * 1e3:.0f} "
            "mm): check the machine's design label (or its declared load); its retrofit gain is that of the "
            "labelled design"))]
    return record, []


#: Warning kind of a machine whose design ratio depends on the unknown friction of its yard.
YARD_FRICTION = "yard_friction"

#: The design ratio depends on the yard when it moves by more than this share over the friction band [-].
YARD_RATIO_TOL = 0.25


def yard_friction(machine: str, ratio: float, ends: dict, band, f_used: float, improved: str) -> list:
    """A warning when a machine's design ratio moves over the friction band and its yard's friction is unknown.

    Parameters
    ----------
    machine : str
    ratio : float
        The improved design's slip ratio at the friction used, ``f_used`` [-].
    ends : dict
        The ratio at the band's ``low`` and ``high`` ends [-].
    band : (float, float)
        The friction band [-].
    improved : str
        The improved design's name.
    """
    vals = [v for v in ends.values() if math.isfinite(v)]
    if not vals or not ratio > 0:
        return []
    lo, hi = min(vals + [ratio]), max(vals + [ratio])
    if hi / max(lo, 1e-300) - 1.0 <= YARD_RATIO_TOL:
        return []
    return [(YARD_FRICTION, (
        f"machine {machine}: its slip ratio {improved}/own design ranges {lo:.3g} to {hi:.3g} over the friction "
        f"band {band[0]:g}-{band[1]:g} (the answer takes {ratio:.3g}, at f = {f_used:g}): the tyres break loose on "
        "a slippery yard, and its retrofit gain depends on the yard's friction, which nothing here measures; give "
        "it in the machines table (yard_friction) or decide it with a standstill log of the baseline"))]
