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

from dataclasses import dataclass

import numpy as np

from .. import dynamics as dyn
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
    """

    omega: np.ndarray
    slope: np.ndarray
    unbalance: np.ndarray
    auger_on: bool = True

    def sliced(self, sl) -> "RunSchedule":
        return RunSchedule(self.omega[sl], self.slope[sl], self.unbalance[sl], self.auger_on)

    @classmethod
    def constant(cls, n: int, omega: float, slope: float, unbalance: float, auger_on: bool = True):
        return cls(np.full(n, float(omega)), np.full(n, float(slope)), np.full(n, float(unbalance)), auger_on)


def _levels(q):
    """Unbalance random-walk densities quantised to half decades (a process noise needs no finer resolution)."""
    q = np.maximum(np.asarray(q, dtype=float), 1e-300)
    return 10.0 ** (np.round(2.0 * np.log10(q)) / 2.0)


def _unique_inverse(a):
    """``np.unique(a, return_inverse=True)``, without its sort when ``a`` holds one value (0.4 s on 8 h)."""
    a = np.asarray(a)
    if len(a) and np.all(a == a[0]):
        return a[:1].copy(), np.zeros(len(a), dtype=np.int64)
    return np.unique(a, return_inverse=True)


def model_bank(prep: PreparedLog, sched: RunSchedule, settings: FusionSettings, sensor_height: float):
    """The bank of discrete models of a stretch and the model index per sample: ``(F, Q, H, first, index)``."""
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
             weights=None, smooth=True, prior=None, sensor_height=None, coarse=False, gap_cache=True):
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
    law = prep.contact_law
    if rows is not None:
        slope = (lambda u: patch_power_slopes(u, law)) if law.stateful else law.slip_power_slope
        functional = kalman.LinearFunctional(rows, weights, slope)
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
                          iterations: int | None = None) -> tuple[float, list]:
    """Statistically linearised contact slope c [N s m^-1]: the fixed point of c = sum E[P(v)] / sum E[v^2].

    Iterated on the first ``settings.statlin_window`` seconds of samples
    ``start:stop``, from the law's slope at rest ``F_k kv``.  Returns the
    slope and its iterates.

    Notes
    -----
    Energy-matching statistical linearisation (Gelb, *Applied Optimal
    Estimation*, 1974, sec. 6.2); for a sinusoidal velocity of amplitude V
    it is the describing function 2 F_k J1(kv V) / V.
    """
    law = prep.contact_law
    if law.stateful:  # the stuck patch is the law's own linearisation (describing_slope)
        return float(law.damping()), [float(law.damping())]
    slope = law.damping() if slope0 is None or not np.isfinite(slope0) else float(slope0)
    history = [float(slope)]
    stop = len(prep.z) if stop is None else stop
    n = min(stop - start, max(MIN_SAMPLES, int(settings.statlin_window * prep.rate)))
    sl = slice(start, start + n)
    for _ in range(settings.statlin_iterations if iterations is None else iterations):
        s = RunSchedule(sched.omega, np.full(len(sched.omega), slope), sched.unbalance, sched.auger_on)
        _, out, _ = run_pass(prep, s, settings, sl, sensor_height=sensor_height, coarse=True)
        c = describing_slope(out.x_smooth, out.std_smooth, law)
        if not np.isfinite(c):
            break
        slope = c
        history.append(float(slope))
    return float(slope), history
