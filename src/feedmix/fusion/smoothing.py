"""Filter-smoother passes of the linearised mixer model over a prepared stretch of log.

:func:`run_pass` builds the bank of state-space models a stretch needs (one
per auger-speed bin, contact slope and unbalance random-walk level, see
:class:`RunSchedule`), finds the prior from a first pass over the opening
seconds and runs the fast filter and smoother (:mod:`feedmix.fusion.kalman`).
:func:`contact_linearisation` is the statistical linearisation of the
contact law: the slope ``c`` of the linear damper that dissipates what the
real law dissipates under the posterior, ``c = sum E[P(v)] / sum E[v^2]``,
a fixed point over such passes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import dynamics as dyn
from ..params import MixerParams
from . import kalman
from . import statespace as ss
from .inputs import MIN_SAMPLES, PreparedLog
from .settings import FusionSettings
from .slip_power import expected_slip_power, patch_power_slopes, trapezoid_weights

#: State pairs whose smoothed covariance the unbalance amplitude needs.
HARMONIC_PAIRS = ((ss.IFC, ss.IFC), (ss.IFC, ss.IFS), (ss.IFS, ss.IFS))
#: States whose smoothed std a pass returns (columns of its ``std_smooth``): the mechanical ones and the
#: bias; the harmonic states' spread comes with HARMONIC_PAIRS.  On an 8 h log each column is 23 MB.
STD_STATES = tuple(range(8)) + (ss.IB,)
#: Column of the bias in ``std_smooth``.
STD_BIAS = 8
#: Rows reading the wheels' lateral velocities v1, v3 from the state.
WHEEL_ROWS = np.eye(ss.N_X)[[ss.IX["v1"], ss.IX["v3"]]]
#: Rows of a stateful law's functionals: per wheel its deflection and velocity (x1, v1, x3, v3), in pairs.
PATCH_ROWS = np.eye(ss.N_X)[[ss.IX["x1"], ss.IX["v1"], ss.IX["x3"], ss.IX["v3"]]]
#: State pairs (deflection, velocity) of each wheel whose smoothed covariance a stateful law's power needs;
#: they follow HARMONIC_PAIRS in ``cov_pairs``.
WHEEL_PAIRS = ((ss.IX["x1"], ss.IX["v1"]), (ss.IX["x3"], ss.IX["v3"]))


@dataclass(frozen=True)
class RunSchedule:
    """What the model of a stretch of log is at each sample.

    Attributes
    ----------
    omega : ndarray, shape (N,)
        Auger speed [rad s^-1] (the harmonic states rotate at it).
    slope : ndarray, shape (N,)
        Linearised contact slope [N s m^-1] (few distinct values: one per load segment).
    unbalance : ndarray, shape (N,)
        Random-walk density of the harmonic states [N^2 s^-1]; raised where the load changes.
    auger_on : bool
        False: no unbalance force (harmonic states held at zero).
    mass : ndarray, shape (N,), optional
        Mixture mass the model's hopper carries [kg] (few distinct values: one per
        load segment; :func:`with_load`); None: the prepared log's parameters.
    """

    omega: np.ndarray
    slope: np.ndarray
    unbalance: np.ndarray
    auger_on: bool = True
    mass: np.ndarray | None = None

    def sliced(self, sl) -> "RunSchedule":
        return RunSchedule(self.omega[sl], self.slope[sl], self.unbalance[sl], self.auger_on,
                           None if self.mass is None else self.mass[sl])

    @classmethod
    def constant(cls, n: int, omega: float, slope: float, unbalance: float, auger_on: bool = True):
        return cls(np.full(n, float(omega)), np.full(n, float(slope)), np.full(n, float(unbalance)), auger_on)


def _levels(q):
    """Unbalance random-walk densities quantised to half decades (a process noise needs no finer resolution)."""
    q = np.maximum(np.asarray(q, dtype=float), 1e-300)
    return 10.0 ** (np.round(2.0 * np.log10(q)) / 2.0)


def with_load(prep: PreparedLog, mass: float) -> PreparedLog:
    """``prep`` with its hopper carrying ``mass`` [kg] of mixture: ``m = mass``, ``m2 = m2 + (mass - m)``.

    The paper's m2 (7500 kg) is the mixer loaded with m = 4000 kg (the duty cycle's
    ``hopper_includes_mixture``), so the hopper's inertia and the wheel load, hence
    F_k = (m1 + m2/2) g f (eq. (5)), follow the load.
    """
    p = prep.params
    if mass == p.m:
        return prep
    q = p.replace(m=float(mass), m2=p.m2 + float(mass) - p.m)
    model = {v: k for k, v in dyn.MODELS.items()}[int(prep.packed[dyn.MODEL])]
    return dataclasses.replace(prep, params=q, packed=dyn.pack(q, prep.r_net, prep.phase_net, model,
                                                                dyn.law_name(prep.packed)))


def _unique_inverse(a):
    """``np.unique(a, return_inverse=True)``, without its sort when ``a`` holds one value (0.4 s on 8 h)."""
    a = np.asarray(a)
    if len(a) and np.all(a == a[0]):
        return a[:1].copy(), np.zeros(len(a), dtype=np.int64)
    return np.unique(a, return_inverse=True)


def model_bank(prep: PreparedLog, sched: RunSchedule, settings: FusionSettings, sensor_height: float):
    """The bank of discrete models of a stretch and the model index per sample: ``(F, Q, H, first, index)``."""
    if sched.mass is not None:
        # one sub-bank per hopper load (one per load segment)
        loads, l_idx = _unique_inverse(sched.mass)
        Fs, Qs, H, first, index = [], [], None, None, np.empty(len(sched.mass), dtype=np.int64)
        for j, m in enumerate(loads):
            sel = l_idx == j
            sub = RunSchedule(sched.omega[sel], sched.slope[sel], sched.unbalance[sel], sched.auger_on)
            F, Q, H, f0, idx = model_bank(with_load(prep, float(m)), sub, settings, sensor_height)
            index[sel] = idx + sum(len(x) for x in Fs)
            Fs.append(F)
            Qs.append(Q)
            first = first or f0
        return np.concatenate(Fs), np.concatenate(Qs), H, first, index
    dt = 1.0 / prep.rate
    noise = settings.process_noise()
    if not sched.auger_on or np.ptp(sched.omega) <= settings.speed_bin * np.median(sched.omega):
        bins, b_idx = np.array([float(np.mean(sched.omega))]), np.zeros(len(sched.omega), dtype=np.int64)
    else:
        bins, b_idx = ss.speed_bins(sched.omega, dt, settings.speed_bin)
    slopes, s_idx = _unique_inverse(sched.slope)
    q = _levels(sched.unbalance) if sched.auger_on else np.zeros(len(sched.omega))
    levels, q_idx = _unique_inverse(q)
    ns, nq = len(slopes), len(levels)
    key = (b_idx * ns + s_idx.astype(np.int64)) * nq + q_idx.astype(np.int64)
    used, index = _unique_inverse(key)
    values = [(bins[k // (ns * nq)], slopes[(k // nq) % ns], levels[k % nq]) for k in used]
    F, Q, H, first = ss.build_bank(prep.packed, dt, prep.params.g, sensor_height, prep.channels, noise, values)
    return F, Q, H, first, np.asarray(index, dtype=np.int64).ravel()


#: Steady-state switch of the approximate passes (contact linearisation, model variants): they need the
#: states to about 1e-4, and a switch at 1e-3 of the precomputed covariance costs 1e-7 in the states.
COARSE_TOL = 1e-3
#: Steady-state switch after gaps of a single-model pass: measured on a 10 min log, a switch at 1e-6
#: costs 5e-7 relative in the standard deviations and 3e-10 in the states.
GAP_TOL = 1e-6
#: A single-model pass of at least this many samples (1 h at 100 Hz) switches at GAP_TOL without gaps too:
#: converging by successive differences to STEADY_TOL runs the full recursion over about 25 000 forward and
#: 50 000 backward steps (0.3 s on an 8 h log at 100 Hz, and their stored covariances); measured there, the
#: switch costs 4e-7 relative in the standard deviations, 2e-7 of a std in the states and 1.4e-9 in the slip
#: energy's variance.  Shorter passes keep the exact path (where it costs little).
LONG_PASS = 360_000


def run_pass(prep: PreparedLog, sched: RunSchedule, settings: FusionSettings, sl=slice(None), rows=None,
             weights=None, smooth=True, prior=None, sensor_height=None, coarse=False, gap_cache=True, laws=None):
    """Filter (and smoother) over ``prep.z[sl]`` with the models of ``sched`` (per sample of ``prep``).

    Parameters
    ----------
    prep : PreparedLog
    sched : RunSchedule
        Per sample of ``prep``; sliced like ``z``.
    settings : FusionSettings
    sl : slice
        Stretch of ``prep`` to run on.
    rows, weights : ndarray, optional
        Rows (nw, 11) of wheel velocities and quadrature weights (nw, N) of the slip-energy
        functionals whose posterior covariance is wanted (none when omitted).
    smooth : bool
    prior : (x0, P0), optional
        Given, or from a first pass over the opening ``settings.init_window`` seconds.
    sensor_height : float, optional
        Overrides ``settings.sensor_height`` [m].
    coarse : bool
        Switch onto the precomputed steady state at :data:`COARSE_TOL` (for passes whose
        results are needed to about 1e-4: the contact linearisation, the model variants).
    gap_cache : bool
        Replay the covariances after repeated gaps (:class:`feedmix.fusion.kalman.GapCache`);
        False recomputes them (the reference of the cache).
    laws : list of ContactLaw, optional
        The contact law of each segment of ``rows`` (:func:`segment_functional`'s order; each
        carries its segment's hopper load); ``prep.contact_law`` for all when omitted.

    Returns
    -------
    (StateSpace, FilterOutput, prior)
        The first model of the bank, the filter output and the prior used.
    """
    height = settings.sensor_height if sensor_height is None else sensor_height
    sub = sched.sliced(sl)
    F, Q, H, model, index = model_bank(prep, sub, settings, height)
    z = prep.z[sl]
    spread = prep.spread.copy()
    if not sub.auger_on:
        spread[[ss.IFC, ss.IFS]] = 1e-3  # no unbalance force: the harmonic states stay at zero
    if prior is None:
        # first pass over the opening seconds from a broad zero-mean prior
        n0 = min(len(z), max(MIN_SAMPLES, int(settings.init_window * prep.rate)))
        P_broad = ss.with_stationary_difference(np.diag(spread**2), model.A, model.Qc)
        T0 = ss.filter_coordinates(P_broad)
        first = kalman.filter_smooth(F, Q, H, prep.R, z[:n0], np.zeros(ss.N_X), P_broad, tol=0.0, transform=T0,
                                     update_first=True, schedule=index[:n0])
        prior = (first.x_smooth[0],
                 ss.with_stationary_difference(settings.prior_inflation * first.P_first, model.A, model.Qc))
    x0, P0 = prior
    T = ss.filter_coordinates(P0)
    functional = None
    if rows is not None:
        functional = kalman.LinearFunctional(rows, weights, _functional_slope(laws or [prep.contact_law], len(rows)))
    pairs = HARMONIC_PAIRS + (WHEEL_PAIRS if stateful_pairs(settings) else ())
    # With missing samples every gap leaves the steady state, and re-converging to STEADY_TOL takes
    # minutes of log (time and stored covariances: 4.9 GB on an 8 h log with 16 gaps of 1 s); then the
    # steady state is precomputed and the filter switches back onto it within GAP_TOL.
    gaps = bool(np.isnan(z).any())
    precompute = True if (coarse or gaps or len(z) >= LONG_PASS) else None
    tol_known = COARSE_TOL if coarse else (GAP_TOL if len(F) == 1 else kalman.BANK_TOL)
    out = kalman.filter_smooth(F, Q, H, prep.R, z, x0, P0, tol=settings.steady_tol, pairs=pairs,
                               functional=functional, smooth=smooth, transform=T, update_first=True,
                               schedule=index, precompute=precompute, tol_known=tol_known,
                               std_states=STD_STATES, gap_cache=gap_cache)
    return model, out, prior


def stateful_pairs(settings: FusionSettings) -> bool:
    """Whether passes under ``settings`` return the wheels' (deflection, velocity) covariances (:data:`WHEEL_PAIRS`)."""
    return settings.contact in dyn.STATEFUL_LAWS


def _functional_slope(laws, n_rows: int):
    """The slope callable of :func:`segment_functional`'s rows, segment by segment with its own law."""
    per = n_rows // len(laws)

    def slope(u):
        out = np.empty_like(u)
        for k, law in enumerate(laws):
            r = slice(k * per, (k + 1) * per)
            out[r] = patch_power_slopes(u[r], law) if law.stateful else law.slip_power_slope(u[r])
        return out
    return slope


def segment_functional(bounds, n: int, dt: float, stateful: bool = False):
    """Rows and weights of the slip energies of wheels 1 and 3 over each ``(start, end)`` of ``bounds``.

    Rows are ordered (segment 0 wheel 1, segment 0 wheel 3, segment 1 wheel 1, ...);
    the weights are the trapezoid weights over the whole stretch, zero outside each segment.
    With ``stateful`` each wheel has two rows, its deflection and its velocity
    (:data:`PATCH_ROWS`); :func:`wheel_covariance` sums them back to one per wheel.
    """
    w = trapezoid_weights(n, dt)
    rows, weights = [], []
    for a, b in bounds:
        mask = np.zeros(n)
        mask[a:b] = 1.0
        for r in (PATCH_ROWS if stateful else WHEEL_ROWS):
            rows.append(r)
            weights.append(w * mask)
    return np.array(rows), np.array(weights)


def wheel_covariance(cov: np.ndarray, stateful: bool) -> np.ndarray:
    """Covariance of the segment-and-wheel energies from that of :func:`segment_functional`'s rows.

    A stateful law's energy is the sum of its (deflection, velocity) pair's linearised terms.
    """
    if not stateful:
        return cov
    n = cov.shape[0] // 2
    B = np.zeros((n, 2 * n))
    B[np.arange(n), 2 * np.arange(n)] = 1.0
    B[np.arange(n), 2 * np.arange(n) + 1] = 1.0
    return B @ cov @ B.T


def describing_slope(x_smooth, std_smooth, law) -> float:
    """The energy-matching slope sum E[P(v)] / sum E[v^2] [N s m^-1] of ``law`` under a smoothed posterior.

    A stateful law (``tyre``) keeps its slope at rest: the filter holds its patch stuck, the
    law's exact small-signal form (its loss is evaluated on the states, not linearised).
    """
    if law.stateful:
        return float(law.damping())
    num = den = 0.0
    for iv in (ss.IX["v1"], ss.IX["v3"]):
        mu, var = x_smooth[:, iv], std_smooth[:, iv] ** 2
        num += np.sum(expected_slip_power(mu, var, law)[0])
        den += np.sum(mu * mu + var)
    return float(num / den) if den > 0 else float("nan")


def contact_linearisation(prep: PreparedLog, sched: RunSchedule, settings: FusionSettings, start: int = 0,
                          stop: int | None = None, sensor_height=None, slope0: float | None = None,
                          iterations: int | None = None, mass0: float | None = None,
                          steady_load: bool = True) -> tuple[float, list, float]:
    """Statistically linearised contact slope c [N s m^-1] and the hopper's load [kg] of a segment.

    Iterated on the first ``settings.statlin_window`` seconds of samples
    ``start:stop``, from the law's slope at rest ``F_k kv`` and the declared
    mixture mass (or ``slope0``, ``mass0``).  Returns the slope, its iterates
    and the load.

    Notes
    -----
    The slope is the fixed point of ``c = sum E[P(v)] / sum E[v^2]``:
    energy-matching statistical linearisation (Gelb, *Applied Optimal
    Estimation*, 1974, sec. 6.2); for a sinusoidal velocity of amplitude V it
    is the describing function 2 F_k J1(kv V) / V.  A stateful law (``tyre``)
    keeps its slope at rest (:func:`describing_slope`).

    With ``settings.hopper_follows_load``, a steady load and the auger on, when the last
    slope pass's load ``A / (omega^2 R)`` (A the fused unbalance amplitude)
    leaves the declared one by more than :data:`LOAD_TOLERANCE`, the load is
    re-fitted as the fixed point of ``m = A(m) / (omega^2 R)`` with the hopper
    carrying m (:func:`with_load`): the model's inertia must be the loaded
    mixer's, or a gain error of the response goes into the free unbalance
    (3100 kg read as 3490 kg, slip +13 %).  The map contracts by about 0.45 per
    pass; secant steps after the first, the slope updated with each.  A load
    outside :data:`LOAD_BAND` is not followed (a wrong declared design).
    """
    slope = None if slope0 is None or not np.isfinite(slope0) else float(slope0)
    mass = float(prep.params.m if mass0 is None or not np.isfinite(mass0) else mass0)
    follow = bool(settings.hopper_follows_load and steady_load and sched.auger_on and prep.params.m > 0)
    law = with_load(prep, mass).contact_law
    slope = float(law.damping()) if slope is None else slope
    history = [float(slope)]
    stop = len(prep.z) if stop is None else stop
    n = min(stop - start, max(MIN_SAMPLES, int(settings.statlin_window * prep.rate)))
    sl = slice(start, start + n)
    iters = settings.statlin_iterations if iterations is None else iterations
    if law.stateful and not follow:
        return slope, history, mass
    lo, hi = LOAD_BAND[0] * prep.params.m, LOAD_BAND[1] * prep.params.m

    def one_pass(c, m):
        """A coarse pass at slope c and load m: the describing slope and the load its unbalance gives."""
        s = RunSchedule(sched.omega, np.full(len(sched.omega), c), sched.unbalance, sched.auger_on,
                        np.full(len(sched.omega), m) if follow else None)
        _, out, _ = run_pass(prep, s, settings, sl, sensor_height=sensor_height, coarse=True)
        c_new = describing_slope(out.x_smooth, out.std_smooth, with_load(prep, m).contact_law)
        if not follow or prep.r_net <= 0:
            return c_new, m
        # the middle three fifths of the window: the pass's ends carry its prior's transient
        k0, k1 = n // 5, n - n // 5
        w = sched.omega[sl][k0:k1]
        amp = np.hypot(out.x_smooth[k0:k1, ss.IFC], out.x_smooth[k0:k1, ss.IFS])
        return c_new, float(np.mean(amp) / (np.mean(w * w) * prep.r_net))

    g = mass
    for _ in range(iters):
        c, g = one_pass(slope, mass)
        if not np.isfinite(c):
            break
        slope = c
        history.append(float(slope))
    if not follow or iters == 0 or not np.isfinite(g) or abs(g / mass - 1.0) <= LOAD_TOLERANCE:
        return float(slope), history, mass
    if not lo <= g <= hi:
        # far outside the plausible load: a wrong declared design (half the unbalance) or a load the model
        # does not hold; the hopper keeps its declared mass and the unbalance check warns
        return float(slope), history, mass
    prev = (mass, g)
    nxt = g
    for _ in range(LOAD_ITERATIONS):
        m_try = float(min(max(nxt, lo), hi))
        c, g_try = one_pass(slope, m_try)
        if not (np.isfinite(c) and np.isfinite(g_try)):
            break
        slope, mass = c, m_try
        history.append(float(slope))
        if abs(g_try / m_try - 1.0) <= LOAD_CONVERGED:
            break
        k = (g_try - prev[1]) / (m_try - prev[0]) if m_try != prev[0] else 0.0  # slope of m -> A(m) / (omega^2 R)
        nxt = m_try + (g_try - m_try) / (1.0 - k) if k < 0.9 else g_try           # secant step
        prev = (m_try, g_try)
    return float(slope), history, mass


#: The loads the hopper may be given, as multiples of the declared mixture mass [-]: the mixture mass's
#: plausible band in feedmix.params relative to its nominal (3000-4400 kg of 4000 kg).  A fused load
#: outside it is not followed: a two-way auger declared as the baseline reads as half the load, and the
#: unbalance check warns of it.
LOAD_BAND = tuple(x / MixerParams().m for x in MixerParams.spec("m")["plausible"])
#: A segment's load is re-fitted when its fused mixture mass leaves the declared one by more than this [-]:
#: a 1 % load error moves the hopper mass by 0.5 % and the slip energy by about 0.6 % (3100 kg read at
#: 4000 kg: +13 %), within the fusion's parameter interval.
LOAD_TOLERANCE = 0.01
#: The load's fixed point is taken as converged within this [-], after at most LOAD_ITERATIONS passes.
LOAD_CONVERGED = 0.002
LOAD_ITERATIONS = 4
