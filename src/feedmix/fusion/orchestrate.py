"""Fusion of an accelerometer log with the mixer model: the orchestration of the stages.

Stages, in order (each a function of data and parameters, in its own module):

1. :func:`~feedmix.fusion.inputs.prepare` -- schema, uniform rate, channels,
   measurement noise, auger speed and phase (:mod:`~feedmix.fusion.speed`), motion.
2. Optionally :func:`~feedmix.fusion.likelihood.fit_parameters` -- C2 and f by
   maximum likelihood (used only when identified).
3. The sensor height: required (it cannot be estimated from the lateral channel).
4. Segments (:mod:`~feedmix.fusion.segments`): auger off/on, standstill/driving,
   steady/changing load.  Each run of equal auger state and motion is fused by its
   own filter; inside a run each load segment gets its own contact
   linearisation (:func:`~feedmix.fusion.smoothing.contact_linearisation`).
5. :func:`~feedmix.fusion.smoothing.run_pass` -- Kalman filter and RTS smoother
   over each run, the auger speed in the transition (a bank of models).
6. Slip power under the posterior (:mod:`~feedmix.fusion.slip_power`), unbalance
   amplitude and mixture mass, innovation diagnostics
   (:mod:`~feedmix.fusion.diagnostics`), the checks that turn into warnings,
   assembled into a :class:`~feedmix.fusion.result.FusionResult`.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pandas as pd

from .. import __version__
from .. import dynamics as dyn
from ..designs import Design, get_design
from ..errors import ParameterError
from ..params import MixerParams
from . import segments as sg
from . import uncertainty as unc
from . import statespace as ss
from .diagnostics import divergence_warning, innovation_diagnostics
from .inputs import FusionInputError, PreparedLog, prepare
from .likelihood import fit_parameters
from .result import FusionResult
from .settings import FusionSettings
from .slip_power import expected_patch_power, expected_slip_power, patch_demand
from .smoothing import (HARMONIC_PAIRS, STD_BIAS, STD_STATES, WHEEL_PAIRS, RunSchedule, contact_linearisation,
                        describing_slope, run_pass, segment_functional, stateful_pairs, wheel_covariance, with_load)

__all__ = ["FusionInputError", "fuse", "prepare", "plan_segments", "fuse_prepared"]


def plan_segments(prep: PreparedLog, settings: FusionSettings):
    """Segments of a prepared log and the relative unbalance and load-change mask they were cut from."""
    tr = prep.track
    changing, rel = sg.load_changing(tr.envelope, tr.omega, tr.on, prep.rate, settings.load_window,
                                     settings.load_rate)
    segs = sg.segment_log(tr.on, prep.driving, changing, prep.rate, settings.min_segment)
    return segs, rel, changing


def _run_schedule(sub: PreparedLog, segs, rel, changing, settings, height, start=None, iterations=1):
    """Model schedule of one run and the contact linearisation of each of its segments.

    ``start``: a fusion of the same log (:class:`_Fused`) whose posterior gives each
    segment's starting slope (its describing slope under this law); then ``iterations``
    (one for another model or law, none for a moved parameter) suffice instead of
    ``settings.statlin_iterations`` from the slope at rest.
    """
    n = len(sub.z)
    law = sub.contact_law
    a0 = sub.offset
    if not segs[0].auger_on:
        return (RunSchedule.constant(n, sub.omega, law.damping(), 0.0, auger_on=False),
                [(law.damping(), [], sub.params.m)])
    f_scale = sub.params.m * sub.omega**2 * sub.r_net
    q = sg.unbalance_noise(rel, changing, sub.rate, max(f_scale, 1e3), settings.unbalance, settings.load_window)
    sched = RunSchedule(sub.omega_t, np.full(n, law.damping()), q)
    slopes = np.empty(n)
    masses = np.empty(n)
    lin = []
    for s in segs:
        c0, its, m0 = None, None, None
        if start is not None:
            sl = slice(s.start, s.end)
            i = start.seg_index(s.start)
            m0 = start.seg_slope[i][2] if i is not None else None
            c0 = describing_slope(start.xs[sl], start.sd[sl], law if m0 is None else with_load(sub, m0).contact_law)
            its = iterations
        c, hist, m = contact_linearisation(sub, sched, settings, s.start - a0, s.end - a0, sensor_height=height,
                                           slope0=c0, iterations=its, mass0=m0, steady_load=s.kind == "steady_load")
        slopes[s.start - a0:s.end - a0] = c
        masses[s.start - a0:s.end - a0] = m
        lin.append((c, hist, m))
    return RunSchedule(sub.omega_t, slopes, q, mass=masses if settings.hopper_follows_load else None), lin


@dataclasses.dataclass
class _Fused:
    """Per-sample outputs over the whole log and per-segment energies of one fusion (internal)."""

    xs: np.ndarray
    sd: np.ndarray
    pairs: np.ndarray
    innov: np.ndarray
    power: np.ndarray
    power_sd: np.ndarray
    seg_energy: np.ndarray      # (S, 2) [J]
    seg_cov: list               # per run: covariance of its segments' energies (2 S_run, 2 S_run)
    seg_slope: list
    run_diag: list
    loglik: float
    steady: list
    model: object
    sliding: np.ndarray | None = None    # (N, 2) bool: the stuck patch's demand + 2 sd reaches mu N (tyre law)
    demand_ratio: np.ndarray | None = None  # (N, 2): (|F| + 2 sd) / mu N of the stuck patch (tyre law; NaN elsewhere)
    run_laws: list = dataclasses.field(default_factory=list)  # per run: the law its filter used
    undetermined: np.ndarray | None = None  # (N, 2) bool: the force's 2 sd exceed UNDETERMINED mu N (tyre law)
    seg_starts: list = dataclasses.field(default_factory=list)  # first sample of each segment

    def seg_index(self, first: int):
        """Index of the segment that starts at sample ``first`` (None when there is none)."""
        return self.seg_starts.index(first) if first in self.seg_starts else None


#: A sample's stuck-patch force is undetermined (neither stick nor slide can be told) when 2 sd exceed this
#: fraction of mu N.
UNDETERMINED = 0.25


def run_law(sub: PreparedLog, settings: FusionSettings, driving: bool) -> tuple[PreparedLog, str]:
    """The run's log under the law its filter linearises, and that law's name.

    The ``tyre`` law enters the filter with its patch stuck (:mod:`feedmix.fusion.statespace`), which
    holds at standstill (V = 0).  Rolling, the patch relaxes over its relaxation length (states the
    filter does not carry): a driving run is fused with ``rolling``, the tyre law's limit of a short
    relaxation length (Pacejka 2012, sec. 7.1), and the summary says so.
    """
    if settings.contact not in dyn.STATEFUL_LAWS:
        return sub, settings.contact
    if driving:
        return unc.repack(sub, sub.params, settings.model, "rolling"), "rolling"
    return unc.repack(sub, sub.params.replace(V=0.0), settings.model, settings.contact), settings.contact


def fuse_prepared(prep: PreparedLog, settings: FusionSettings, height: float, segs, rel, changing,
                  start: _Fused | None = None, iterations: int = 1) -> _Fused:
    """Filter and smoother over every run of a prepared log (no assembly); ``start`` as in :func:`_run_schedule`.

    With ``start`` (a variant of a fusion already made) the passes are coarse
    (:data:`feedmix.fusion.smoothing.COARSE_TOL`): only their slip energies are used.
    """
    N = len(prep.z)
    n_ch = prep.z.shape[1]
    one_run = len({s.run for s in segs}) == 1
    if not one_run:
        xs = np.empty((N, ss.N_X))
        sd = np.empty((N, len(STD_STATES)))
        pairs = np.empty((N, len(HARMONIC_PAIRS) + (len(WHEEL_PAIRS) if stateful_pairs(settings) else 0)))
        innov = np.empty((N, n_ch))
    power = np.empty((N, 2))
    power_sd = np.empty((N, 2))
    seg_energy = np.zeros((len(segs), 2))
    seg_cov, seg_slope, run_diag, steady, run_laws = [], [None] * len(segs), [], [], []
    loglik = 0.0
    model = None
    dt = 1.0 / prep.rate
    stateful = stateful_pairs(settings)
    sliding = np.zeros((N, 2), dtype=bool) if stateful else None
    demand_ratio = np.full((N, 2), np.nan) if stateful else None
    undetermined = np.zeros((N, 2), dtype=bool) if stateful else None
    for run in sorted({s.run for s in segs}):
        idx = [i for i, s in enumerate(segs) if s.run == run]
        a, b = segs[idx[0]].start, segs[idx[-1]].end
        sub, law_used = run_law(prep.stretch(a, b, settings), settings, segs[idx[0]].driving)
        law = sub.contact_law
        run_laws.append(law_used)
        sched, lin = _run_schedule(sub, [segs[i] for i in idx], rel[a:b], changing[a:b], settings, height, start,
                                   iterations)
        # each segment's law carries its hopper load (F_k = (m1 + m2/2) g f, eq. (5))
        seg_laws = [with_load(sub, lin[k][2]).contact_law if sched.mass is not None else law
                    for k in range(len(idx))]
        rows, weights = segment_functional([(segs[i].start - a, segs[i].end - a) for i in idx], b - a, dt,
                                           law.stateful)
        m, out, _ = run_pass(sub, sched, settings, rows=rows, weights=weights, sensor_height=height,
                             coarse=start is not None, laws=seg_laws)
        model = model or m
        if one_run:  # the run is the log: keep the filter's arrays (an 8 h log's copies would cost 0.5 GB)
            xs, sd, pairs, innov = out.x_smooth, out.std_smooth, out.cov_pairs, out.innov
        else:
            xs[a:b], sd[a:b], pairs[a:b], innov[a:b] = out.x_smooth, out.std_smooth, out.cov_pairs, out.innov
        for k, i in enumerate(idx):
            _slip_power(out, slice(segs[i].start - a, segs[i].end - a), a, seg_laws[k], power, power_sd,
                        (sliding, demand_ratio, undetermined))
        for k, i in enumerate(idx):
            seg_energy[i] = [np.dot(weights[2 * k], power[a:b, 0]), np.dot(weights[2 * k + 1], power[a:b, 1])]
            seg_slope[i] = lin[k] if k < len(lin) else lin[0]
        seg_cov.append((idx, wheel_covariance(out.functional_cov, law.stateful)))
        if not one_run:  # one run: its diagnostics are the log's (made once, in the assembly)
            run_diag.append(innovation_diagnostics(out.innov, settings.nis_confidence,
                                                   divergence_fraction=settings.divergence_fraction))
        loglik += out.loglik
        steady.append((out.steady_forward, out.steady_backward))
    return _Fused(xs, sd, pairs, innov, power, power_sd, seg_energy, seg_cov, seg_slope, run_diag, loglik, steady,
                  model, sliding, demand_ratio, run_laws, undetermined, [s.start for s in segs])


def _slip_power(out, sl, a, law, power, power_sd, patch):
    """Expected slip power of both wheels over ``sl`` of a run (starting at sample ``a``), in place.

    With a stateful law also the stuck patch's demand ratio, sliding and undetermined flags
    (``patch``: the three (N, 2) arrays of :class:`_Fused`).
    """
    g = slice(a + sl.start, a + sl.stop)
    for j, (ix, iv) in enumerate(WHEEL_PAIRS):
        if law.stateful:
            sliding, demand_ratio, undetermined = patch
            moments = (out.x_smooth[sl, ix], out.x_smooth[sl, iv], out.std_smooth[sl, ix] ** 2,
                       out.std_smooth[sl, iv] ** 2, out.cov_pairs[sl, len(HARMONIC_PAIRS) + j])
            power[g, j], power_sd[g, j] = expected_patch_power(*moments, law)
            force, force_sd = patch_demand(*moments, law)
            demand_ratio[g, j] = (np.abs(force) + 2.0 * force_sd) / law.fk
            # where 2 sd of the force exceed a quarter of the friction limit (the smoother's first samples; the
            # steady filter's are ~1 % of mu N) the filter cannot tell stick from slide: undetermined, not sliding
            undetermined[g, j] = 2.0 * force_sd >= UNDETERMINED * law.fk
            sliding[g, j] = (demand_ratio[g, j] >= 1.0) & ~undetermined[g, j]
        else:
            power[g, j], power_sd[g, j] = expected_slip_power(out.x_smooth[sl, iv], out.std_smooth[sl, iv] ** 2,
                                                              law)


def energy_totals(f: _Fused) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Slip energy per wheel over the log [J], its statistical std [J], the wheels' correlation, segment stds."""
    total = f.seg_energy.sum(axis=0)
    cov = np.zeros((2, 2))
    seg_sd = np.zeros_like(f.seg_energy)
    for idx, c in f.seg_cov:
        S = len(idx)
        for w1 in range(2):
            for w2 in range(2):
                cov[w1, w2] += sum(c[2 * i + w1, 2 * j + w2] for i in range(S) for j in range(S))
        for k, i in enumerate(idx):
            seg_sd[i] = np.sqrt(np.maximum([c[2 * k, 2 * k], c[2 * k + 1, 2 * k + 1]], 0.0))
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = float(cov[0, 1] / max(sd[0] * sd[1], 1e-300))
    return total, sd, corr, seg_sd


def fuse(log: pd.DataFrame, params: MixerParams, design: Design | str, settings: FusionSettings | None = None,
         calibrate: bool = False) -> FusionResult:
    """Fuse an accelerometer log with the mixer model.

    Parameters
    ----------
    log : DataFrame
        Field log: ``t`` [s, uniform], ``acc_lat`` [m s^-2] (NaN where missing),
        optional ``valid`` (bool), ``omega`` [rad s^-1], ``V`` [m s^-1],
        ``acc_long``, ``acc_vert``, ``acc_hub_1``, ``acc_hub_3`` [m s^-2].
        Not modified.
    params : MixerParams
        Model parameters; ``omega`` is the nominal speed (search centre) when
        the log has no ``omega`` channel.
    design : Design or str
        Declared auger design: sets the prior scale of the unbalance and its nominal value.
    settings : FusionSettings, optional
    calibrate : bool
        First fit C2 and the contact coefficient f by maximum likelihood
        (:func:`feedmix.fusion.likelihood.fit_parameters`) and fuse with the
        fitted values when they are identified.

    Returns
    -------
    FusionResult
    """
    started = time.perf_counter()
    settings = settings or FusionSettings()
    if isinstance(design, str):
        design = get_design(design)
    prep = prepare(log, params, design, settings)
    if settings.sensor_height is None or not np.isfinite(settings.sensor_height):
        raise FusionInputError("the sensor height is not set: give --sensor-height H (fusion.sensor_height in a "
                               "pipeline definition), the height of the accelerometer above the mixer's centre of "
                               "mass [m]; it cannot be estimated from the lateral channel")
    warnings = []
    fit = None
    if calibrate:
        fit = fit_parameters(prep, settings)
        if fit["success"]:
            prep = dataclasses.replace(prep, params=fit["params_object"],
                                       packed=dyn.pack(fit["params_object"], prep.r_net, prep.phase_net,
                                                       settings.model, settings.contact))
        else:
            warnings.append(("fit_not_identified",
                             f"the likelihood fit of C2 and f is not identified ({fit['message']}); "
                             f"its values are not used, the fusion uses the configured C2 = {prep.params.C2:.6g} N/m "
                             f"and f = {prep.params.f:.6g}"))
        fit["used"] = bool(fit["success"])
        fit["params_used"] = {"C2": prep.params.C2, "f": prep.params.f}
    height = settings.sensor_height
    segs, rel, changing = plan_segments(prep, settings)
    # the envelope and phase have done their work (speed, on/off, load): free them for long logs
    prep = dataclasses.replace(prep, track=dataclasses.replace(prep.track, envelope=np.empty(0), phase=np.empty(0)))
    t_filter = time.perf_counter()
    fused = fuse_prepared(prep, settings, height, segs, rel, changing)
    t_filter = time.perf_counter() - t_filter
    unc = uncertainty(prep, settings, height, segs, rel, changing, fused) if settings.model_uncertainty else None
    return _assemble(log, prep, settings, design, fused, segs, height, fit, warnings, started, t_filter, unc)


def _clip(segs, n):
    return [dataclasses.replace(s, end=min(s.end, n)) for s in segs if s.start < n]


def uncertainty(prep: PreparedLog, settings, height, segs, rel, changing, fused) -> dict:
    """Model-form and parameter deviations of the slip energy per segment and wheel (:mod:`feedmix.fusion.uncertainty`)."""
    N = len(prep.z)
    n_w = min(N, max(1, int(settings.variant_window * prep.rate)))
    whole = n_w == N
    if whole:
        prep_w, segs_w, rel_w, ch_w, main_w = prep, segs, rel, changing, fused
    else:
        prep_w, segs_w, rel_w, ch_w = prep.stretch(0, n_w, settings), _clip(segs, n_w), rel[:n_w], changing[:n_w]
        main_w = fuse_prepared(prep_w, settings, height, segs_w, rel_w, ch_w)
    e_main = main_w.seg_energy

    def deviation(e_v):
        if whole:
            return e_v - e_main
        ratio = e_v.sum(axis=0) / np.maximum(e_main.sum(axis=0), 1e-300) - 1.0
        return ratio[None, :] * fused.seg_energy

    on_w = prep_w.track.on
    nominal = prep.params.m * prep.omega**2 * prep.r_net

    def unbalance_ratio(fv):
        """Mean fused unbalance over the window's auger-on samples, relative to the declared design's."""
        if not np.any(on_w) or nominal <= 0:
            return float("nan")
        return float(np.mean(np.hypot(fv.xs[on_w, ss.IFC], fv.xs[on_w, ss.IFS])) / nominal)

    main_ratio = unbalance_ratio(main_w)
    anchored = bool(abs(main_ratio - 1.0) <= settings.unbalance_tolerance)
    rows, model_dev = [], []
    for model, contact in unc.variants(settings, bool(np.any(prep.driving))):
        sv = settings.replace(model=model, contact=contact)
        try:
            fv = fuse_prepared(unc.repack(prep_w, prep.params, model, contact), sv, height, segs_w, rel_w, ch_w,
                               main_w)
        except (ParameterError, np.linalg.LinAlgError) as exc:  # a law that does not apply (rolling at V = 0)
            rows.append({"model": model, "contact": contact, "skipped": str(exc)})
            continue
        ratio = unbalance_ratio(fv)
        # slip energy and likelihood over the variant window (the first window_s of the log)
        row = {"model": model, "contact": contact, "slip_energy_J": fv.seg_energy.sum(axis=0).tolist(),
               "log_likelihood": fv.loglik, "unbalance_vs_design": ratio,
               # over the whole log: the window's ratio to the main fusion applied to the main's whole-log energy
               "slip_energy_J_log": (fused.seg_energy.sum(axis=0) + deviation(fv.seg_energy).sum(axis=0)).tolist()}
        if anchored and abs(ratio - 1.0) > settings.unbalance_tolerance:
            # the free unbalance absorbs a wrong model's gain error; the declared design and load say how much
            # unbalance there is, so a variant that needs a very different one is contradicted by them
            row["excluded"] = (f"its fused unbalance is {ratio:.0%} of the declared design's (the main fusion's "
                               f"{main_ratio:.0%}; tolerance {settings.unbalance_tolerance:.0%}): contradicted by "
                               "the declared design and load")
        else:
            model_dev.append(deviation(fv.seg_energy))
        rows.append(row)
    params_out, param_dev = {}, []
    for name, (rel_sd, source) in unc.parameter_std(prep.params, settings).items():
        if rel_sd <= 0:
            continue
        p2 = prep.params.replace(**{name: getattr(prep.params, name) * (1.0 + rel_sd)})
        fv = fuse_prepared(unc.repack(prep_w, p2, settings.model, settings.contact), settings, height, segs_w,
                           rel_w, ch_w, main_w, iterations=0)
        param_dev.append(deviation(fv.seg_energy))
        params_out[name] = {"relative_std": rel_sd, "source": source,
                            "slip_energy_J_at_plus_1_std": fv.seg_energy.sum(axis=0).tolist()}
    if settings.sensor_height_std > 0:
        dh = float(settings.sensor_height_std)
        fv = fuse_prepared(prep_w, settings, height + dh, segs_w, rel_w, ch_w, main_w, iterations=0)
        param_dev.append(deviation(fv.seg_energy))
        params_out["sensor_height"] = {"std_m": dh, "source": "settings",
                                       "slip_energy_J_at_plus_1_std": fv.seg_energy.sum(axis=0).tolist()}
    # preference: the variants' likelihoods of the same data (comparable: same measurements and noise)
    lls = [(settings.model, settings.contact, main_w.loglik)] + [(r["model"], r["contact"], r["log_likelihood"])
                                                                 for r in rows if "log_likelihood" in r]
    best = max(lls, key=lambda x: x[2])
    second = max((x for x in lls if x is not best), key=lambda x: x[2], default=None)
    on = prep.track.on
    spread = float(np.ptp(prep.omega_t[on]) / prep.omega) if np.any(on) else 0.0
    margin = best[2] - second[2] if second else float("inf")
    # log-likelihood differences of a few units are noise of the linearisation; 10 is decisive (Kass & Raftery 1995)
    discriminated = bool(spread > 0.05 and margin > 10.0)
    tol = settings.unbalance_tolerance
    fits = ([{"model": settings.model, "contact": settings.contact}] if anchored else []) + [
        {"model": r["model"], "contact": r["contact"]} for r in rows
        if np.isfinite(r.get("unbalance_vs_design", np.nan)) and abs(r["unbalance_vs_design"] - 1.0) <= tol]
    return {"model_dev": np.array(model_dev), "param_dev": np.array(param_dev), "variants": rows,
            "unbalance_vs_design": main_ratio, "anchored_by_design": anchored,
            "consistent_with_declared_unbalance": fits,
            "parameters": params_out, "window_s": n_w / prep.rate, "whole_log": whole,
            "preference": {"preferred": {"model": best[0], "contact": best[1]} if discriminated else None,
                           "best_log_likelihood": {"model": best[0], "contact": best[1]},
                           "log_likelihood_margin": margin, "speed_spread": spread, "discriminated": discriminated,
                           "note": ("the log holds several auger speeds and one variant fits decisively better"
                                    if discriminated else
                                    "not discriminated: the variants' likelihoods do not differ decisively "
                                    "(one auger speed, or a margin under 10)")}}


def _assemble(log, prep: PreparedLog, settings, design, f: _Fused, segs, height, fit, warnings, started,
              t_filter, unc_res) -> FusionResult:
    law = prep.contact_law
    xs, sd = f.xs, f.sd
    energy, energy_sd, corr, seg_sd = energy_totals(f)
    if unc_res is not None:
        seg_total, seg_model, seg_param = unc.combine(seg_sd, unc_res["model_dev"], unc_res["param_dev"])
        tot_model = (np.max(np.abs(unc_res["model_dev"].sum(axis=1)), axis=0) / np.sqrt(3.0)
                     if len(unc_res["model_dev"]) else np.zeros(2))
        tot_param = (np.sqrt(np.sum(np.square(unc_res["param_dev"].sum(axis=1)), axis=0))
                     if len(unc_res["param_dev"]) else np.zeros(2))
        total_sd = np.sqrt(energy_sd**2 + tot_model**2 + tot_param**2)
    else:
        seg_total, seg_model, seg_param = seg_sd, np.zeros_like(seg_sd), np.zeros_like(seg_sd)
        tot_model = tot_param = np.zeros(2)
        total_sd = energy_sd
    on = np.zeros(len(xs), dtype=bool)
    for s in segs:
        on[s.start:s.end] = s.auger_on
    fc, fs = xs[:, ss.IFC], xs[:, ss.IFS]
    amp = np.hypot(fc, fs)
    amp_sd = _amplitude_std(fc, fs, f.pairs, amp)
    w_t = prep.omega_t
    scale = np.where(on, w_t**2 * prep.r_net, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        mass = amp / scale
        scale = np.divide(amp_sd, scale, out=scale)
    mass_sd = scale
    diag = innovation_diagnostics(f.innov, settings.nis_confidence, divergence_fraction=settings.divergence_fraction)
    diag["diverged"] = bool(diag["diverged"] or any(d["diverged"] for d in f.run_diag))
    w = prep.omega
    f_nom = prep.params.m * w**2 * prep.r_net
    amp_mean = float(np.mean(amp[on]))
    # the per-sample errors are correlated over the smoother's memory; the mean's
    # uncertainty is bounded by the typical per-sample one
    amp_sd_mean = float(np.sqrt(np.mean(amp_sd[on] ** 2)))
    seg_rows = []
    for i, s in enumerate(segs):
        sl = slice(s.start, s.end)
        c, hist, load = f.seg_slope[i]
        seg_rows.append({
            "start_s": float(prep.t[s.start]), "end_s": float(prep.t[s.end - 1] + 1.0 / prep.rate),
            "kind": s.kind, "auger_on": s.auger_on, "motion": "driving" if s.driving else "standstill", "run": s.run,
            "mean_omega_rad_s": float(np.mean(w_t[sl])) if s.auger_on else 0.0,
            "mean_mixture_mass_kg": float(np.nanmean(mass[sl])) if s.auger_on else float("nan"),
            "mixture_mass_std_kg": float(np.sqrt(np.nanmean(mass_sd[sl] ** 2))) if s.auger_on else float("nan"),
            "mean_unbalance_force_N": float(np.mean(amp[sl])) if s.auger_on else 0.0,
            "contact_slope_N_s_per_m": float(c),
            "slip_energy_J": {"wheel_1": float(f.seg_energy[i, 0]), "wheel_3": float(f.seg_energy[i, 1])},
            "slip_energy_statistical_std_J": {"wheel_1": float(seg_sd[i, 0]), "wheel_3": float(seg_sd[i, 1])},
            "slip_energy_model_form_std_J": {"wheel_1": float(seg_model[i, 0]), "wheel_3": float(seg_model[i, 1])},
            "slip_energy_parameter_std_J": {"wheel_1": float(seg_param[i, 0]), "wheel_3": float(seg_param[i, 1])},
            "slip_energy_std_J": {"wheel_1": float(seg_total[i, 0]), "wheel_3": float(seg_total[i, 1])},
            "filter_contact": f.run_laws[s.run],  # runs are numbered 0, 1, ... as fused
            "model_mixture_mass_kg": float(load) if s.auger_on else float("nan"),
        })
        if f.sliding is not None:
            seg_rows[-1]["patch_sliding_fraction"] = float(np.mean(f.sliding[sl].any(axis=1)))
    msg = divergence_warning(diag)
    if msg:
        warnings.append(("diverged", msg))
    warnings.extend(_checks(prep, settings, xs, seg_rows, design))
    patch = None
    if f.sliding is not None:
        patch, patch_warnings = _patch_summary(f, prep, segs)
        warnings.extend(patch_warnings)
    if unc_res is not None and np.any(tot_model > energy_sd):
        j = int(np.argmax(tot_model / np.maximum(energy_sd, 1e-300)))
        warnings.append(("model_form", f"the model variants disagree: their spread of the slip energy "
                         f"({tot_model[j] / max(energy[j], 1e-300):.1%} as a standard deviation) exceeds the "
                         f"statistical sigma ({energy_sd[j] / max(energy[j], 1e-300):.2%}); the reported "
                         "slip_energy_std_J includes it; " + unc_res["preference"]["note"]))
    if unc_res is not None and not unc_res["anchored_by_design"] and unc_res["consistent_with_declared_unbalance"]:
        names = ", ".join(f"{v['model']}/{v['contact']}" for v in unc_res["consistent_with_declared_unbalance"])
        warnings.append(("variant_fits_design", f"the declared design's unbalance fits the variant(s) {names} "
                         f"(within {settings.unbalance_tolerance:.0%}), not the main {settings.model}/"
                         f"{settings.contact} ({unc_res['unbalance_vs_design']:.0%}): if the design and load are "
                         "right, fuse with that model and contact law (-S fusion.model=..., -S fusion.contact=...)"))
    on_rows = [r for r in seg_rows if r["auger_on"]]
    slope_mean = float(np.average([r["contact_slope_N_s_per_m"] for r in on_rows],
                                  weights=[r["end_s"] - r["start_s"] for r in on_rows])) if on_rows else law.damping()
    first_on = next((i for i, s in enumerate(segs) if s.auger_on), 0)
    summary = {
        "stage": "fusion", "feedmix_version": __version__, "design": design.name,
        "n_samples": int(len(xs)), "rate_hz": prep.rate, "duration_s": float(len(xs) / prep.rate),
        "channels": list(prep.channels), "sensor_height_m": height,
        "model": settings.model, "contact": settings.contact,
        "measurement_noise_std": dict(zip(prep.channels, np.sqrt(prep.R).tolist())),
        "measurement_noise_source": dict(zip(prep.channels, prep.noise_source)),
        "process_noise": dataclasses.asdict(settings.process_noise()),
        "omega": {"value_rad_s": w, "source": prep.track.source, "min": float(np.min(w_t[on])),
                  "max": float(np.max(w_t[on])), "windows": prep.track.windows, "in_filter": "per-sample track"},
        "contact_linearisation": {"slope_N_s_per_m": slope_mean, "slope_at_rest_N_s_per_m": float(law.damping()),
                                  "iterates": f.seg_slope[first_on][1],
                                  "per_segment": [r["contact_slope_N_s_per_m"] for r in seg_rows]},
        "slip_energy_J": {"wheel_1": float(energy[0]), "wheel_3": float(energy[1])},
        "slip_energy_std_J": {"wheel_1": float(total_sd[0]), "wheel_3": float(total_sd[1])},
        "slip_energy_statistical_std_J": {"wheel_1": float(energy_sd[0]), "wheel_3": float(energy_sd[1])},
        "slip_energy_model_form_std_J": {"wheel_1": float(tot_model[0]), "wheel_3": float(tot_model[1])},
        "slip_energy_parameter_std_J": {"wheel_1": float(tot_param[0]), "wheel_3": float(tot_param[1])},
        "slip_energy_corr": corr,
        "slip_power_mean_W": {"wheel_1": float(np.mean(f.power[:, 0])), "wheel_3": float(np.mean(f.power[:, 1]))},
        "unbalance_force_N": {"mean": amp_mean, "std": amp_sd_mean, "design_nominal": f_nom},
        "unbalance_mR_kg_m": {"estimate": amp_mean / w**2, "std": amp_sd_mean / w**2,
                              "design_nominal": prep.params.m * prep.r_net},
        "mixture_mass_kg": {"mean": float(np.nanmean(mass)) if on.any() else float("nan"),
                            "declared": prep.params.m},
        "accelerometer_bias_m_s2": {"mean": float(np.mean(xs[:, ss.IB])), "std": float(np.mean(sd[:, STD_BIAS]))},
        "segments": seg_rows,
        "motion_source": prep.driving_source,
        "diagnostics": diag,
        "steady_state_steps": {"forward": int(sum(a for a, _ in f.steady)),
                               "backward": int(sum(b for _, b in f.steady))},
        "log_likelihood": f.loglik,
        "timing_s": {"total": time.perf_counter() - started, "filter_smoother": t_filter},
        "warnings": [m for _, m in warnings],
        "warning_kinds": [k for k, _ in warnings],
        "checks_failed": sorted({k for k, _ in warnings if k in FAILING}),
    }
    if patch is not None:
        summary["tyre_patch"] = patch
    if unc_res is not None:
        summary["uncertainty"] = {k: v for k, v in unc_res.items() if k not in ("model_dev", "param_dev")}
    if fit is not None:
        summary["calibration"] = {k: v for k, v in fit.items() if k != "params_object"}
    return FusionResult(t=prep.t, x=xs, std=sd, slip_power=f.power, slip_power_std=f.power_sd,
                        unbalance_force=amp, unbalance_force_std=amp_sd, omega=w_t,
                        nis=np.where(np.isfinite(f.innov).any(axis=1), np.nansum(f.innov**2, axis=1), np.nan),
                        summary=summary, model=f.model, innov=f.innov, mixture_mass=mass, mixture_mass_std=mass_sd,
                        segment=_segment_index(segs, len(xs)), auger_on=on)


#: Most sliding stretches listed in fusion.json (the fraction counts them all).
MAX_STRETCHES = 50


def _patch_summary(f: _Fused, prep: PreparedLog, segs) -> tuple[dict, list]:
    """Where the ``tyre`` law's stuck patch may slide (its demand + 2 sd reaches mu N), and the warnings."""
    rate = prep.rate
    stand = np.zeros(len(f.sliding), dtype=bool)
    for s in segs:
        if f.run_laws[s.run] in dyn.STATEFUL_LAWS:
            stand[s.start:s.end] = True
    slide = f.sliding.any(axis=1) & stand
    stretches = [[float(prep.t[a]), float(prep.t[b - 1] + 1.0 / rate)] for a, b, on in sg.runs_of(slide) if on]
    ratio = f.demand_ratio[stand & ~f.undetermined.any(axis=1)]
    peak = float(np.nanmax(ratio)) if ratio.size else float("nan")
    frac = float(slide[stand].mean()) if stand.any() else 0.0
    undet = float((f.undetermined.any(axis=1) & stand)[stand].mean()) if stand.any() else 0.0
    driving = sorted({f.run_laws[s.run] for s in segs if f.run_laws[s.run] not in dyn.STATEFUL_LAWS})
    out = {"stuck_time_s": float(stand.sum() / rate), "sliding_fraction": frac,
           "sliding_stretches_s": stretches[:MAX_STRETCHES], "n_sliding_stretches": len(stretches),
           "peak_demand_ratio": peak, "undetermined_fraction": undet, "driving_runs_law": driving[0] if driving else None,
           "note": ("demand ratio = (|k e + c v| + 2 sd) / (mu N) of the filter's stuck patch; at 1 it may slide, "
                    "where the stuck linearisation and its micro-slip loss do not hold")}
    warnings = []
    if frac > 0:
        warnings.append(("patch_sliding", f"the tyre patch may slide in {frac:.1%} of the standstill time "
                         f"({len(stretches)} stretch(es), first at {stretches[0][0]:.1f} s; peak demand "
                         f"{peak:.2f} x mu N): there the filter's stuck-patch model does not hold and the "
                         "slip energy is not reliable; fuse with a sliding law (-S fusion.contact=sine) "
                         "and compare"))
    if driving:
        warnings.append(("tyre_driving", "the filter holds the tyre patch stuck, which holds at "
                         f"standstill only: driving runs were fused with the {driving[0]!r} law (the tyre "
                         "law without its relaxation length)"))
    return out, warnings


def _amplitude_std(fc, fs, pairs, amp):
    """Std [N] of the amplitude sqrt(f_c^2 + f_s^2), linearised: (f' C f) / A^2 with C the pair covariance.

    Built in place (one temporary): on an 8 h log each (N,) array is 23 MB.
    """
    out = fc * fc * pairs[:, 0]
    tmp = fc * fs
    tmp *= 2.0 * pairs[:, 1]
    out += tmp
    np.multiply(fs, fs, out=tmp)
    tmp *= pairs[:, 2]
    out += tmp
    np.multiply(amp, amp, out=tmp)
    np.maximum(tmp, 1e-300, out=tmp)
    out /= tmp
    np.maximum(out, 0.0, out=out)
    return np.sqrt(out, out=out)


def _segment_index(segs, n):
    out = np.zeros(n, dtype=np.int32)
    for i, s in enumerate(segs):
        out[s.start:s.end] = i
    return out


#: Warning kinds that make ``feedmix fuse`` exit 1 (the result may be wrong beyond its interval).
FAILING = ("diverged", "phi_range", "gravity", "unbalance_vs_design", "fit_not_identified", "patch_sliding")


def _checks(prep: PreparedLog, settings: FusionSettings, xs, seg_rows, design) -> list[tuple[str, str]]:
    """The warnings (kind, message) of results that may be wrong in a way their intervals do not cover."""
    out = []
    phi_max = float(np.max(np.abs(xs[:, ss.IX["phi"]])))
    if phi_max > settings.phi_limit:
        out.append(("phi_range", f"the smoothed angle phi reaches {phi_max:.3g} rad ({np.degrees(phi_max):.0f} degrees), outside "
                   f"the linearisation sin(phi) ~ phi (limit {settings.phi_limit:g} rad): check the sensor height "
                   "and the mounting; the estimates are not reliable"))
    mean_lat = float(np.nanmean(prep.z[:, 0]))
    if abs(mean_lat) > settings.gravity_limit:
        out.append(("gravity", f"the lateral channel's mean is {mean_lat:.3g} m/s^2 ({np.degrees(np.arcsin(min(abs(mean_lat) / prep.params.g, 1.0))):.1f} "
                   "degrees of tilt): gravity sits in the lateral channel; check the axis mapping and the mounting"))
    on_rows = [r for r in seg_rows if r["auger_on"]]
    if on_rows:
        top = max(on_rows, key=lambda r: r["mean_mixture_mass_kg"])
        nominal = prep.params.m * top["mean_omega_rad_s"] ** 2 * prep.r_net
        ratio = top["mean_unbalance_force_N"] / nominal if nominal > 0 else float("inf")
        if abs(ratio - 1.0) > settings.unbalance_tolerance:
            out.append(("unbalance_vs_design", f"the fused unbalance of the most loaded segment is {ratio:.0%} of the declared design "
                       f"{design.name!r} at m = {prep.params.m:g} kg ({top['mean_unbalance_force_N'] / 1e3:.3g} kN "
                       f"against {nominal / 1e3:.3g} kN): a different design or load than declared"))
    return out
