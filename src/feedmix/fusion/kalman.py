"""Generic linear Kalman filter and Rauch-Tung-Striebel smoother: a fast compiled path and filterpy's reference.

The filter knows ``x, P, F, Q, H, R`` and nothing of the application.  Both
paths run the model ``x_k = F x_{k-1} + w``, ``z_k = H x_k + v`` with
``w ~ N(0, Q)`` and ``v ~ N(0, diag(R))``, predicting before each update
(as :meth:`filterpy.kalman.KalmanFilter.batch_filter` does).  A sample
whose measurement is NaN skips the update of that channel; a NaN never
enters the state.

The transition may change from step to step within a small bank of models:
``F[schedule[k]], Q[schedule[k]]`` (a time-varying system whose transition
takes few distinct values, e.g. one per auger-speed bin).  One model and a
schedule of zeros is the ordinary time-invariant filter.

Besides the smoothed states the smoother returns the posterior covariance
of linearised functionals ``J_w = sum_k weights_k g_w(c_w . x_k)``
(:class:`LinearFunctional`), including the correlation between samples
(e.g. an energy integrated over the log from a power that is a nonlinear
function of one state).

How the fast path is fast
-------------------------
* Compiled loops (Numba) with the channels of a step processed one after
  the other as scalar updates (exactly the vector update when R is
  diagonal; no matrix inverse in the filter).
* Steady state.  With F, Q, H, R constant the predicted covariance
  converges to the fixed point of the Riccati recursion.  Once two
  successive predicted covariances agree to ``tol`` (element-wise,
  relative to sqrt(P_ii P_jj)), the gain, the filtered covariance and the
  smoother gain are frozen and a step costs two small matrix-vector
  products.  A missing sample leaves the steady state (its covariance
  grows) and the full recursion runs until it has converged again.  The
  smoother does the same backwards.  Only the covariances of non-steady
  steps are stored, so an 8 h log at 100 Hz fits in memory.
* A scheduled model change is a step with the steady values of the new
  model (see :func:`steady_state` ); the covariance is then that model's
  fixed point, to the scheduling's accuracy.
* Gaps.  After a gap of L samples (every channel missing) entered from the
  steady state, the covariance, gain and innovation-variance sequence until
  the filter is steady again depends only on L and the model, not on the
  data; so do the smoother gains and smoothed covariances from there back to
  where the smoother is steady again.  Both are computed at the first gap of
  each (L, model) and replayed at the others, where only the means are
  computed (:class:`GapCache`); the replayed steps share the first gap's
  stored covariances, so repeated gaps cost neither time nor memory.  Where a
  later gap's log leaves the recorded pattern (another gap, a model change
  during the re-convergence) the full recursion takes over from the stored
  covariance of the step before.

The reference path (:func:`reference_filter_smoother`) is filterpy's
``KalmanFilter.batch_filter`` and ``rts_smoother``, step by step in Python.

References
----------
.. [1] H. E. Rauch, F. Tung, C. T. Striebel, "Maximum likelihood estimates
   of linear dynamic systems", AIAA Journal 3(8), 1445-1450, 1965.
   doi:10.2514/3.3166
.. [2] R. Labbe, "Kalman and Bayesian Filters in Python" (filterpy), ch. 8 and 13.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numba
import numpy as np

#: Default convergence tolerance of the steady-state switch (relative, element-wise).
STEADY_TOL = 1e-13
#: Tolerance of the switch onto a precomputed steady state of a bank's model (relative, element-wise):
#: adjacent models of a speed bank differ by about this much, so a closer switch would never happen.
BANK_TOL = 1e-3

#: Named status fields of one filter-smoother run (a one-element record array inside the kernels).
STATUS_DTYPE = np.dtype([
    ("steady", np.int64),           # 1 while the forward pass runs on the frozen gain
    ("have_prev", np.int64),        # 1 when the previous step's predicted covariance is a valid comparison
    ("n_buffered", np.int64),       # stored (non-steady) filtered covariances
    ("n_steady", np.int64),         # forward steps run on the frozen gain
    ("n_steady_backward", np.int64),  # backward steps run on the frozen smoothed covariance
    ("n_ps", np.int64),             # stored smoothed covariances (for the functional pass)
    ("b_steady", np.int64),         # 1 while the backward pass runs on the frozen smoothed covariance
    ("b_prev_fst", np.int64),       # 1 when the previous backward step was a forward-steady one
    ("b_pending", np.int64),        # 1 when the backward pass stopped with a step left to store
    ("b_model", np.int64),          # model whose steady smoothed covariance the backward pass holds
    ("b_exact", np.int64),          # 1 when that covariance is the model's precomputed one
    ("b_slot", np.int64),           # PSbuf entry of the current smoothed covariance
    # the gap cache (:class:`GapCache`)
    ("gap_cache", np.int64),        # 1 when gaps may be cached and replayed
    ("n_gap", np.int64),            # entries of the cache
    ("n_events", np.int64),         # gaps the forward pass took whole from an entry (GapCache.ev_k)
    ("f_rec", np.int64),            # 1 while the forward pass records a gap's sequence
    ("f_rec_b", np.int64),          # its model, gap length, first step and first Pbuf slot
    ("f_rec_L", np.int64),
    ("f_rec_k0", np.int64),
    ("f_rec_slot0", np.int64),
    ("f_rep", np.int64),            # 1 while the forward pass replays an entry
    ("f_rep_e", np.int64),          # its entry, position in it and first step
    ("f_rep_j", np.int64),
    ("f_rep_k0", np.int64),
    ("f_shared_prev", np.int64),    # 1 when the previous step's Pbuf slot may be shared with other gaps
    ("n_replayed", np.int64),       # forward steps taken from the cache
    ("b_event", np.int64),          # next gap (GapCache.ev_k index) the backward pass meets, descending
    ("b_rec", np.int64),            # 1 while the backward pass records an entry's smoothed sequence
    ("b_rec_e", np.int64),
    ("b_rep", np.int64),            # 1 while the backward pass replays one
    ("b_rep_e", np.int64),
    ("b_rep_j", np.int64),
    ("b_rep_k0", np.int64),
    ("n_replayed_backward", np.int64),  # backward steps taken from the cache
])


class Model(NamedTuple):
    """The filter's matrices (in the coordinates the kernels run on).

    F, Q : ndarray, shape (B, n, n) -- transitions and process-noise covariances of the bank.
    H : ndarray, shape (m, n) -- measurement rows.
    R : ndarray, shape (m,) -- measurement-noise variances (diagonal R).
    """

    F: np.ndarray
    Q: np.ndarray
    H: np.ndarray
    R: np.ndarray


class ForwardStore(NamedTuple):
    """What the forward pass leaves for the smoother.

    x, P : current mean (n,) and covariance (n, n); xf : filtered means (N, n);
    slot : index into Pbuf per step, -1 for a steady step (N,) int32; Pbuf : stored
    filtered covariances (cap, n, n); Kbuf, Sbuf : the gain rows (cap, m, n) and innovation
    variances (cap, m) of those steps (for the gap cache); innov : normalised innovations (N, m);
    loglik : (1,).
    """

    x: np.ndarray
    P: np.ndarray
    xf: np.ndarray
    slot: np.ndarray
    Pbuf: np.ndarray
    Kbuf: np.ndarray
    Sbuf: np.ndarray
    innov: np.ndarray
    loglik: np.ndarray


class SteadyState(NamedTuple):
    """Frozen quantities of the steady state, one per model of the bank.

    P : filtered covariance (B, n, n); Pp : predicted covariance (B, n, n);
    K : gain rows per channel (B, m, n); S : innovation variances (B, m);
    G : smoother gain (B, n, n); Ps : smoothed covariance (B, n, n);
    known : per model (B,): 0 unknown, 1 found by this run, 2 precomputed (:func:`steady_state`).
    """

    P: np.ndarray
    Pp: np.ndarray
    K: np.ndarray
    S: np.ndarray
    G: np.ndarray
    Ps: np.ndarray
    known: np.ndarray


class GapCache(NamedTuple):
    """Covariance sequences after a gap, computed at the first gap of each (model, length) and replayed at the others.

    A gap is a run of steps with every channel missing, entered from the steady state.  From
    there until the filter is steady again the filtered covariances, gains and innovation
    variances depend only on the model and the gap's length, not on the data; so do the
    smoother's gains and smoothed covariances from the step the filter is steady again back to
    the step the smoother is.  The first such gap is run by the full recursion and recorded (its
    covariances stay in ``Pbuf``/``PSbuf``); at a later gap of the same length and model the
    stored sequence is replayed (only the means are computed), as long as the log matches the
    recorded pattern (every channel valid after the gap, the same model); where it stops
    matching, the full recursion takes over from the stored covariance of the step before.

    key_b, key_L : (C,) model and gap length [samples] of each entry; slot0, length : (C,) its
    first ``Pbuf`` slot and number of steps (gap plus re-convergence); back_k0 : (C,) the step at
    which the backward pass recorded the entry's smoothed sequence (its template, -1: none yet);
    back_len : (C,) its number of steps (0: none); back_exact : (C,) ``b_exact`` at its end;
    ev_k, ev_e : (E,) first step and entry of each gap the forward pass took whole from an entry
    (recorded or replayed), in ascending order.
    """

    key_b: np.ndarray
    key_L: np.ndarray
    slot0: np.ndarray
    length: np.ndarray
    back_k0: np.ndarray
    back_len: np.ndarray
    back_exact: np.ndarray
    ev_k: np.ndarray
    ev_e: np.ndarray

    @classmethod
    def empty(cls, entries: int, events: int) -> "GapCache":
        C, E = max(1, entries), max(1, events)
        z = lambda n: np.zeros(n, dtype=np.int64)  # noqa: E731
        return cls(z(C), z(C), z(C), z(C), np.full(C, -1, dtype=np.int64), z(C), z(C), z(E), z(E))


@dataclass(frozen=True)
class LinearFunctional:
    """Functionals ``J_w = sum_k weights_k g_w(u_wk)`` of the state, ``u_wk = rows[w] . x_k``.

    The smoother returns the posterior covariance of their linearisation at
    the smoothed means, ``sum_k weights_k g_w'(u_wk) rows[w] . x_k``.

    Attributes
    ----------
    rows : ndarray, shape (nw, n)
        One row per functional: the linear combination of the state it reads.
    weights : ndarray, shape (N,) or (nw, N)
        Quadrature weights per step (e.g. trapezoid weights, [s]), shared or one row per functional.
    slope : callable
        ``slope(u) -> g'(u)``, vectorised; ``u`` has shape (nw, N), so each
        row ``w`` may use its own ``g_w``.
    """

    rows: np.ndarray
    weights: np.ndarray
    slope: Callable[[np.ndarray], np.ndarray]


@dataclass
class FilterOutput:
    """Result of :func:`filter_smooth`.

    Attributes
    ----------
    x_filt : ndarray, shape (N, n) or None
        Filtered means (with ``return_filtered``).
    x_smooth : ndarray, shape (N, n)
        Smoothed means.
    std_smooth : ndarray, shape (N, n) or (N, len(std_states))
        Square roots of the diagonal of the smoothed covariances.
    cov_pairs : ndarray, shape (N, len(pairs))
        Smoothed covariances of the requested state pairs.
    innov : ndarray, shape (N, m)
        Normalised innovations ``y / sqrt(S)`` of each channel (NaN where missing).
    loglik : float
        Log-likelihood of the measurements, sum of log N(y; 0, S).
    functional_cov : ndarray, shape (nw, nw)
        Posterior covariance of the linearised functionals (:class:`LinearFunctional`).
    steady_forward, steady_backward : int
        Number of steps run with the frozen (steady-state) gain.
    P_first : ndarray, shape (n, n)
        Smoothed covariance at the first sample (None without smoother).
    replayed_forward, replayed_backward : int
        Number of steps whose covariances came from the gap cache (:class:`GapCache`).
    gap_cache_entries : int
        Number of (model, gap length) entries the cache recorded.
    """

    x_filt: np.ndarray | None
    x_smooth: np.ndarray
    std_smooth: np.ndarray
    cov_pairs: np.ndarray
    innov: np.ndarray
    loglik: float
    functional_cov: np.ndarray
    steady_forward: int
    steady_backward: int
    P_first: np.ndarray | None = None
    replayed_forward: int = 0
    replayed_backward: int = 0
    gap_cache_entries: int = 0

    @property
    def nis(self) -> np.ndarray:
        """Normalised innovation squared per step, y^T S^-1 y (NaN where no channel was valid)."""
        s = np.nansum(self.innov**2, axis=1)
        return np.where(self.dof > 0, s, np.nan)

    @property
    def dof(self) -> np.ndarray:
        """Number of valid channels per step (degrees of freedom of its NIS)."""
        return np.sum(np.isfinite(self.innov), axis=1)


@numba.njit(cache=True)
def _converged(A, B, tol):
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            s = np.sqrt(abs(A[i, i] * A[j, j]))
            if abs(A[i, j] - B[i, j]) > tol * s:
                return False
    return True


@numba.njit(cache=True)
def _quad(F, P, Q, out, tmp):
    """out = F P F^T + Q."""
    n = F.shape[0]
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += F[i, k] * P[k, j]
            tmp[i, j] = s
    for i in range(n):
        for j in range(i, n):
            s = Q[i, j]
            for k in range(n):
                s += tmp[i, k] * F[j, k]
            out[i, j] = s
            out[j, i] = s


@numba.njit(cache=True)
def _all_missing(z, k):
    for c in range(z.shape[1]):
        if not np.isnan(z[k, c]):
            return False
    return True


@numba.njit(cache=True)
def _gap_entry(gc, n_gap, b, L):
    """The cache entry of a gap of ``L`` samples on model ``b`` (-1: none)."""
    for e in range(n_gap):
        if gc.key_b[e] == b and gc.key_L[e] == L:
            return e
    return -1


@numba.njit(cache=True)
def _add_event(gc, s, k, e):
    if s.n_events < gc.ev_k.shape[0]:
        gc.ev_k[s.n_events] = k
        gc.ev_e[s.n_events] = e
        s.n_events += 1


@numba.njit(cache=True)
def _forward(model, z, schedule, k0, fw, ss, st, tol, tol_known, update_first, gc):
    """Forward pass from step k0; returns the step at which it stopped (N, or earlier if Pbuf is full)."""
    F_all, Q_all, H, R = model.F, model.Q, model.H, model.R
    x, P = fw.x, fw.P
    s = st[0]
    N = z.shape[0]
    n = x.shape[0]
    m = H.shape[0]
    cap = fw.Pbuf.shape[0]
    xp = np.empty(n)
    Pp = np.empty((n, n))
    Pp_prev = np.empty((n, n))
    tmp = np.empty((n, n))
    PHT = np.empty(n)
    Kc = np.empty((m, n))
    Sc = np.empty(m)
    log2pi = np.log(2.0 * np.pi)
    b_prev = schedule[k0 - 1] if k0 > 0 else schedule[0]
    for k in range(k0, N):
        b = schedule[k]
        F = F_all[b]
        allv = True
        for c in range(m):
            if np.isnan(z[k, c]):
                allv = False
        if b != b_prev:
            if s.f_shared_prev == 1 and fw.slot[k - 1] >= 0:
                # the previous step's covariance is a cache entry's, shared with gaps whose next model is the
                # entry's: the smoother gain into this model needs a slot of its own (GapCache)
                if s.n_buffered >= cap:
                    return k
                nb = s.n_buffered
                fw.Pbuf[nb] = fw.Pbuf[fw.slot[k - 1]]
                fw.Kbuf[nb] = fw.Kbuf[fw.slot[k - 1]]
                fw.Sbuf[nb] = fw.Sbuf[fw.slot[k - 1]]
                fw.slot[k - 1] = nb
                s.n_buffered = nb + 1
                s.f_shared_prev = 0
            # a scheduled model change: steady only if the new model's steady state is known
            s.have_prev = 0
            if s.steady == 1:
                if ss.known[b] != 0:
                    for i in range(n):
                        for j in range(n):
                            P[i, j] = ss.P[b, i, j]
                else:
                    s.steady = 0
        b_prev = b
        # --- the gap cache: record the first gap of each (model, length), replay the others
        if s.f_rec == 1:
            j = k - s.f_rec_k0
            if not (b == s.f_rec_b and (j < s.f_rec_L or allv)):
                s.f_rec = 0  # the log leaves the pattern (a model change, a channel missing): no entry
        if s.gap_cache == 1 and s.f_rep == 0 and s.steady == 1 and k > 0 and _all_missing(z, k):
            L = 1
            while k + L < N and _all_missing(z, k + L):
                L += 1
            e = _gap_entry(gc, s.n_gap, b, L)
            if e >= 0:
                s.f_rep = 1
                s.f_rep_e = e
                s.f_rep_j = 0
                s.f_rep_k0 = k
                s.steady = 0
                s.have_prev = 0
            elif s.n_gap < gc.key_b.shape[0]:
                s.f_rec = 1
                s.f_rec_b = b
                s.f_rec_L = L
                s.f_rec_k0 = k
                s.f_rec_slot0 = s.n_buffered
        if s.f_rep == 1:
            e = s.f_rep_e
            j = s.f_rep_j
            sl = gc.slot0[e] + j
            if b == gc.key_b[e] and (j < gc.key_L[e] or allv):
                for i in range(n):                    # x = F x
                    acc = 0.0
                    for jj in range(n):
                        acc += F[i, jj] * x[jj]
                    xp[i] = acc
                for i in range(n):
                    x[i] = xp[i]
                if j >= gc.key_L[e]:
                    for c in range(m):
                        hx = 0.0
                        for jj in range(n):
                            hx += H[c, jj] * x[jj]
                        y = z[k, c] - hx
                        for jj in range(n):
                            x[jj] += fw.Kbuf[sl, c, jj] * y
                        S = fw.Sbuf[sl, c]
                        fw.innov[k, c] = y / np.sqrt(S)
                        fw.loglik[0] -= 0.5 * (log2pi + np.log(S) + y * y / S)
                else:
                    for c in range(m):
                        fw.innov[k, c] = np.nan
                for i in range(n):
                    fw.xf[k, i] = x[i]
                fw.slot[k] = sl
                s.f_shared_prev = 1
                s.n_replayed += 1
                s.f_rep_j = j + 1
                if j + 1 == gc.length[e]:
                    # the recorded gap ended on the steady state: so does this one
                    s.f_rep = 0
                    s.steady = 1
                    for i in range(n):
                        for jj in range(n):
                            P[i, jj] = fw.Pbuf[sl, i, jj]
                    _add_event(gc, s, s.f_rep_k0, e)
                continue
            # the log leaves the recorded pattern: the full recursion goes on from the stored covariance
            for i in range(n):
                for jj in range(n):
                    P[i, jj] = fw.Pbuf[sl - 1, i, jj]
            s.f_rep = 0
            s.have_prev = 0
        if not (s.steady == 1 and allv) and s.n_buffered >= cap:
            return k
        skip = update_first and k == 0  # the prior is at the first sample
        if not skip:
            for i in range(n):                        # x = F x
                acc = 0.0
                for j in range(n):
                    acc += F[i, j] * x[j]
                xp[i] = acc
            for i in range(n):
                x[i] = xp[i]
        if s.steady == 1 and allv:
            # steady state: frozen gain, P = P_ss
            for c in range(m):
                hx = 0.0
                for j in range(n):
                    hx += H[c, j] * x[j]
                y = z[k, c] - hx                      # y = z - Hx
                for j in range(n):
                    x[j] += ss.K[b, c, j] * y         # x = x + Ky
                S = ss.S[b, c]
                fw.innov[k, c] = y / np.sqrt(S)
                fw.loglik[0] -= 0.5 * (log2pi + np.log(S) + y * y / S)
            fw.slot[k] = -1
            s.f_shared_prev = 0
            s.n_steady += 1
            for i in range(n):
                fw.xf[k, i] = x[i]
            continue
        if s.steady == 1:
            s.steady = 0  # a missing channel: leave the steady state (P holds P_ss)
            s.have_prev = 0
        if skip:
            for i in range(n):
                for j in range(n):
                    Pp[i, j] = P[i, j]
        else:
            _quad(F, P, Q_all[b], Pp, tmp)            # P = F P F' + Q
        for i in range(n):
            for j in range(n):
                P[i, j] = Pp[i, j]
        for c in range(m):
            if np.isnan(z[k, c]):
                fw.innov[k, c] = np.nan
                continue
            S = R[c]
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += P[i, j] * H[c, j]
                PHT[i] = acc
                S += H[c, i] * acc                    # S = H P H' + R
            hx = 0.0
            for j in range(n):
                hx += H[c, j] * x[j]
            y = z[k, c] - hx                          # y = z - Hx
            for i in range(n):
                Kc[c, i] = PHT[i] / S                 # K = P H' / S
                x[i] += Kc[c, i] * y                  # x = x + Ky
            Sc[c] = S
            for i in range(n):                        # P = P - K S K'
                for j in range(i, n):
                    v = P[i, j] - PHT[i] * PHT[j] / S
                    P[i, j] = v
                    P[j, i] = v
            fw.innov[k, c] = y / np.sqrt(S)
            fw.loglik[0] -= 0.5 * (log2pi + np.log(S) + y * y / S)
        for i in range(n):
            fw.xf[k, i] = x[i]
        nb = s.n_buffered
        for i in range(n):
            for j in range(n):
                fw.Pbuf[nb, i, j] = P[i, j]
        for c in range(m):
            fw.Sbuf[nb, c] = Sc[c]
            for j in range(n):
                fw.Kbuf[nb, c, j] = Kc[c, j]
        fw.slot[k] = nb
        s.f_shared_prev = s.f_rec
        s.n_buffered = nb + 1
        if allv:
            if ss.known[b] == 2:
                # precomputed steady state: switch when the recursion has come close to it
                if _converged(Pp, ss.Pp[b], tol_known):
                    s.steady = 1
            elif s.have_prev == 1 and _converged(Pp, Pp_prev, tol):
                s.steady = 1
                ss.known[b] = 1
                for i in range(n):
                    for j in range(n):
                        ss.P[b, i, j] = P[i, j]
                for c in range(m):
                    ss.S[b, c] = Sc[c]
                    for j in range(n):
                        ss.K[b, c, j] = Kc[c, j]
            for i in range(n):
                for j in range(n):
                    Pp_prev[i, j] = Pp[i, j]
            s.have_prev = 1
            if s.steady == 1 and s.f_rec == 1:
                # a recorded gap is over: its sequence becomes an entry of the cache
                e = s.n_gap
                gc.key_b[e] = s.f_rec_b
                gc.key_L[e] = s.f_rec_L
                gc.slot0[e] = s.f_rec_slot0
                gc.length[e] = k - s.f_rec_k0 + 1
                s.n_gap = e + 1
                s.f_rec = 0
                _add_event(gc, s, s.f_rec_k0, e)
        else:
            s.have_prev = 0
    return N


@numba.njit(cache=True)
def _rts_mean(F, G, xf, xs, k, d):
    """The RTS smoother's mean step, x_s[k] = x_f[k] + G (x_s[k+1] - F x_f[k]) (Rauch, Tung & Striebel 1965)."""
    n = F.shape[0]
    for i in range(n):                          # d = x_s[k+1] - F x_f[k]
        acc = 0.0
        for j in range(n):
            acc += F[i, j] * xf[k, j]
        d[i] = xs[k + 1, i] - acc
    for i in range(n):                          # x_s = x_f + G d
        acc = xf[k, i]
        for j in range(n):
            acc += G[i, j] * d[j]
        xs[k, i] = acc


@numba.njit(cache=True)
def _scaled_gain(Pf, F, Pp):
    """G = Pf F' Pp^-1, by a Cholesky solve on the diagonally scaled Pp (its entries span many decades).

    ``(D Pp D) Y = D F Pf`` with ``D = diag(Pp)^-1/2``, ``G' = D Y``; Pp is symmetric positive
    definite (a predicted covariance).  Loops, no allocation beyond the result: this runs
    at every non-steady smoother step.
    """
    n = Pf.shape[0]
    d = np.empty(n)
    for i in range(n):
        d[i] = 1.0 / np.sqrt(Pp[i, i]) if Pp[i, i] > 0 else 1.0
    L = np.zeros((n, n))
    for j in range(n):                                 # Cholesky of D Pp D = L L'
        s = d[j] * Pp[j, j] * d[j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            return _scaled_gain_lu(Pf, F, Pp)
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = d[i] * Pp[i, j] * d[j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    G = np.empty((n, n))
    y = np.empty(n)
    for c in range(n):
        for i in range(n):                             # right-hand side column c: D F Pf[:, c]
            s = 0.0
            for k in range(n):
                s += F[i, k] * Pf[k, c]
            y[i] = d[i] * s
        for i in range(n):                             # L u = y
            s = y[i]
            for k in range(i):
                s -= L[i, k] * y[k]
            y[i] = s / L[i, i]
        for i in range(n - 1, -1, -1):                 # L' Y = u
            s = y[i]
            for k in range(i + 1, n):
                s -= L[k, i] * y[k]
            y[i] = s / L[i, i]
        for i in range(n):
            G[c, i] = d[i] * y[i]                      # G' = D Y
    return G


@numba.njit(cache=True)
def _scaled_gain_lu(Pf, F, Pp):
    """G = Pf F' Pp^-1 by LU (a Pp that rounding left not quite positive definite).

    Gaussian elimination with partial pivoting in loops (as LAPACK's ``gesv``; numba's
    ``np.linalg.solve`` would compile its LAPACK bindings and error messages for this fallback).
    """
    n = Pf.shape[0]
    d = np.empty(n)
    for i in range(n):
        d[i] = 1.0 / np.sqrt(Pp[i, i]) if Pp[i, i] > 0 else 1.0
    A = np.empty((n, n))
    Y = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            A[i, j] = d[i] * Pp[i, j] * d[j]
            s = 0.0
            for k in range(n):
                s += F[i, k] * Pf[k, j]
            Y[i, j] = d[i] * s                        # D F Pf
    for c in range(n):                                 # (D Pp D) Y = D F Pf: eliminate column c
        p = c
        for i in range(c + 1, n):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
                Y[c, j], Y[p, j] = Y[p, j], Y[c, j]
        for i in range(c + 1, n):
            f = A[i, c] / A[c, c]
            for j in range(c + 1, n):
                A[i, j] -= f * A[c, j]
            for j in range(n):
                Y[i, j] -= f * Y[c, j]
    for i in range(n - 1, -1, -1):                     # back substitution
        for j in range(n):
            s = Y[i, j]
            for k in range(i + 1, n):
                s -= A[i, k] * Y[k, j]
            Y[i, j] = s / A[i, i]
    G = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            G[j, i] = d[i] * Y[i, j]                  # G' = D Y
    return G


class SmoothStore(NamedTuple):
    """What the backward pass writes.

    xs, std : smoothed means and standard deviations (N, n) (std in original coordinates);
    cpairs : pair covariances (N, p); Gbuf : smoother gains of the non-steady steps (cap, n, n),
    indexed like Pbuf; bslot : index into PSbuf per step (N,); PSbuf : smoothed covariances
    (cap2, n, n), one shared entry per steady run; Ps : the running smoothed covariance (n, n);
    P_first : (n, n); ps_slot, std_model, cp_model : per model of a precomputed bank (B,), its
    steady smoothed covariance's PSbuf entry (-1: not stored yet), std (B, n) and pairs (B, p).
    """

    xs: np.ndarray
    Ps: np.ndarray
    std: np.ndarray
    cpairs: np.ndarray
    Gbuf: np.ndarray
    bslot: np.ndarray
    PSbuf: np.ndarray
    P_first: np.ndarray
    ps_slot: np.ndarray
    std_model: np.ndarray
    cp_model: np.ndarray


@numba.njit(cache=True)
def _std_pairs(Ps, T, srows, pairs, std_k, cp_k):
    """sqrt(diag(T Ps T')) of the states ``srows`` and the requested entries of T Ps T'."""
    n = Ps.shape[0]
    for r in range(srows.shape[0]):
        i = srows[r]
        s = 0.0
        for j in range(n):
            if T[i, j] != 0.0:
                for l in range(n):
                    s += T[i, j] * Ps[j, l] * T[i, l]
        std_k[r] = np.sqrt(max(s, 0.0))
    for p in range(pairs.shape[0]):
        s = 0.0
        for j in range(n):
            if T[pairs[p, 0], j] != 0.0:
                for l in range(n):
                    s += T[pairs[p, 0], j] * Ps[j, l] * T[pairs[p, 1], l]
        cp_k[p] = s


@numba.njit(cache=True)
def _backward(model, schedule, k_start, fw, ss, tol, tol_known, T, srows, pairs, sm, st, gc):
    """RTS smoother from step ``k_start`` down to 0 (filter coordinates x~; ``T`` maps back std and pairs).

    Resumable: returns -1 when done, or the step to resume from when ``sm.PSbuf`` is full
    (the running smoothed covariance is kept in ``sm.Ps``, the flags in ``st``).
    """
    F_all, Q_all = model.F, model.Q
    xf, slot, Pbuf = fw.xf, fw.slot, fw.Pbuf
    xs, Ps = sm.xs, sm.Ps
    s = st[0]
    N, n = xf.shape
    cap2 = sm.PSbuf.shape[0]
    Pn = np.empty((n, n))
    Pp = np.empty((n, n))
    dP = np.empty((n, n))
    tmp = np.empty((n, n))
    d = np.empty(n)
    if k_start == N - 1:
        k = N - 1
        if slot[k] < 0:
            Ps[:, :] = ss.P[schedule[k]]
        else:
            Ps[:, :] = Pbuf[slot[k]]
        for i in range(n):
            xs[k, i] = xf[k, i]
        s.b_steady = 0
        s.b_exact = 0
        s.b_prev_fst = 1 if slot[k] < 0 else 0
    for k in range(k_start, -1, -1):
        changed = True
        if k < N - 1 and not (k == k_start and s.b_pending == 1) and s.gap_cache == 1:
            # --- the gap cache (see GapCache): record the smoothed sequence of an entry, replay it at its other gaps
            if s.b_rec == 1:
                e = s.b_rec_e
                if not _in_gap_region(gc, e, gc.back_k0[e], k, slot, schedule):
                    s.b_rec = 0
                    gc.back_k0[e] = -1
            if s.b_rep == 0:
                while s.b_event >= 0 and gc.ev_k[s.b_event] + gc.length[gc.ev_e[s.b_event]] - 1 > k:
                    s.b_event -= 1
                if s.b_event >= 0 and gc.ev_k[s.b_event] + gc.length[gc.ev_e[s.b_event]] - 1 == k:
                    # the last step of a gap the forward pass took from an entry: the smoother enters it steady?
                    e = gc.ev_e[s.b_event]
                    s.b_event -= 1
                    be = gc.key_b[e]
                    if (s.b_steady == 1 and s.b_model == be and schedule[k + 1] == be
                            and (ss.known[be] != 2 or s.b_exact == 1)):
                        if gc.back_len[e] > 0:
                            s.b_rep = 1
                            s.b_rep_e = e
                            s.b_rep_j = 0
                            s.b_rep_k0 = k
                        elif s.b_rec == 0 and gc.back_k0[e] < 0:
                            s.b_rec = 1
                            s.b_rec_e = e
                            gc.back_k0[e] = k
            if s.b_rep == 1:
                e = s.b_rep_e
                j = s.b_rep_j
                kt = gc.back_k0[e] - j                  # the template's step
                be = gc.key_b[e]
                if _in_gap_region(gc, e, s.b_rep_k0, k, slot, schedule):
                    F = F_all[be]
                    G = sm.Gbuf[slot[k]] if slot[k] >= 0 else ss.G[be]
                    _rts_mean(F, G, xf, xs, k, d)
                    sm.bslot[k] = sm.bslot[kt]
                    for i in range(sm.std.shape[1]):
                        sm.std[k, i] = sm.std[kt, i]
                    for p in range(pairs.shape[0]):
                        sm.cpairs[k, p] = sm.cpairs[kt, p]
                    s.n_replayed_backward += 1
                    s.b_rep_j = j + 1
                    if j + 1 == gc.back_len[e]:
                        # the template ended on the steady smoothed covariance: so does this gap
                        s.b_rep = 0
                        s.b_slot = sm.bslot[kt]
                        Ps[:, :] = sm.PSbuf[s.b_slot]
                        s.b_steady = 1
                        s.b_exact = gc.back_exact[e]
                        s.b_model = be
                        s.b_prev_fst = 1 if slot[k] < 0 else 0
                    continue
                # the log leaves the template's pattern: the full recursion goes on from its covariance
                s.b_rep = 0
                s.b_slot = sm.bslot[kt + 1]
                Ps[:, :] = sm.PSbuf[s.b_slot]
                s.b_steady = 0
                s.b_exact = 0
                s.b_model = be
                s.b_prev_fst = 0
        if k < N - 1 and not (k == k_start and s.b_pending == 1):
            b = schedule[k + 1]
            F = F_all[b]
            bk = schedule[k]
            fst = slot[k] < 0 and bk == b
            # a scheduled switch between two precomputed models inside a steady stretch: steady on both
            # sides, to the bank's accuracy (as the forward pass treats it)
            steady_switch = (slot[k] < 0 and bk != b and s.b_steady == 1 and ss.known[b] == 2
                             and ss.known[bk] == 2)
            if fst or steady_switch:
                G = ss.G[b]
                Pf = ss.P[bk]
                for i in range(n):
                    for j in range(n):
                        Pp[i, j] = ss.Pp[b, i, j]
            else:
                Pf = ss.P[schedule[k]] if slot[k] < 0 else Pbuf[slot[k]]
                _quad(F, Pf, Q_all[b], Pp, tmp)       # Pp = F P F' + Q
                G = _scaled_gain(Pf, F, Pp)            # G = P F' Pp^-1
                if slot[k] >= 0:
                    sm.Gbuf[slot[k]] = G
            _rts_mean(F, G, xf, xs, k, d)
            if steady_switch:
                s.b_model = bk
                s.b_exact = 1
                for i in range(n):
                    for j in range(n):
                        Ps[i, j] = ss.Ps[bk, i, j]
            elif not (fst and s.b_steady == 1):
                for i in range(n):
                    for j in range(n):
                        dP[i, j] = Ps[i, j] - Pp[i, j]
                _quad(G, dP, Pf, Pn, tmp)               # Ps = Pf + G (Ps - Pp) G'
                s.b_exact = 0
                if fst and ss.known[b] == 2 and _converged(Pn, ss.Ps[b], tol_known):
                    s.b_steady = 1
                    s.b_exact = 1
                    for i in range(n):
                        for j in range(n):
                            Pn[i, j] = ss.Ps[b, i, j]
                else:
                    s.b_steady = 1 if (fst and s.b_prev_fst == 1 and _converged(Pn, Ps, tol)) else 0
                s.b_model = b
                for i in range(n):
                    for j in range(n):
                        Ps[i, j] = Pn[i, j]
            elif ss.known[b] == 2 and s.b_model != b:
                # steady, on a model of a precomputed bank other than the last: its smoothed covariance
                s.b_model = b
                s.b_exact = 1
                for i in range(n):
                    for j in range(n):
                        Ps[i, j] = ss.Ps[b, i, j]
            else:
                s.n_steady_backward += 1
                changed = False
            s.b_prev_fst = 1 if (fst or steady_switch) else 0
        s.b_pending = 0
        if changed and s.b_exact == 1 and sm.ps_slot[s.b_model] >= 0:
            # a precomputed model's steady smoothed covariance, stored once per model
            bm = s.b_model
            s.b_slot = sm.ps_slot[bm]
            for i in range(sm.std.shape[1]):
                sm.std[k, i] = sm.std_model[bm, i]
            for p in range(pairs.shape[0]):
                sm.cpairs[k, p] = sm.cp_model[bm, p]
        elif changed:
            if s.n_ps >= cap2:
                s.b_pending = 1  # this step's mean and Ps are done; store them on resumption
                return k
            sm.PSbuf[s.n_ps] = Ps
            s.b_slot = s.n_ps
            s.n_ps += 1
            _std_pairs(Ps, T, srows, pairs, sm.std[k], sm.cpairs[k])
            if s.b_exact == 1:
                bm = s.b_model
                sm.ps_slot[bm] = s.b_slot
                for i in range(sm.std.shape[1]):
                    sm.std_model[bm, i] = sm.std[k, i]
                for p in range(pairs.shape[0]):
                    sm.cp_model[bm, p] = sm.cpairs[k, p]
        else:
            for i in range(sm.std.shape[1]):
                sm.std[k, i] = sm.std[k + 1, i]
            for p in range(pairs.shape[0]):
                sm.cpairs[k, p] = sm.cpairs[k + 1, p]
        sm.bslot[k] = s.b_slot
        if s.b_rec == 1 and s.b_steady == 1:
            # the recorded gap's smoothed sequence is back on the steady state: the entry's template
            e = s.b_rec_e
            gc.back_len[e] = gc.back_k0[e] - k + 1
            gc.back_exact[e] = s.b_exact
            s.b_rec = 0
    if s.b_rep == 1:
        Ps[:, :] = sm.PSbuf[sm.bslot[0]]
    sm.P_first[:, :] = Ps
    return -1


@numba.njit(cache=True)
def _in_gap_region(gc, e, k_last, k, slot, schedule):
    """Whether step ``k`` of the backward pass still matches entry ``e``'s pattern (its gap ends at ``k_last``).

    Inside the forward sequence it does (the forward pass checked it); before the gap the forward
    pass must be steady on the entry's model.
    """
    if k > k_last - gc.length[e]:
        return True
    be = gc.key_b[e]
    return slot[k] < 0 and schedule[k] == be and schedule[k + 1] == be


@numba.njit(cache=True)
def _functional_cov(schedule, slot, ss, sm, cw, alpha, out):
    """Posterior covariance of ``sum_k alpha_wk cw[w] . x_k`` (x~ coordinates) from the smoother's gains.

    ``Cov(x_j, x_k) = G_j ... G_{k-1} Ps_k`` for j < k [1]; accumulated backwards with
    ``r_k = G_k (Ps_{k+1} a_{k+1} + r_{k+1})``.
    """
    N = alpha.shape[1]
    nw, n = cw.shape
    r = np.zeros((nw, n))
    pcw = np.zeros((nw, n))
    u = np.empty(n)
    for k in range(N - 1, -1, -1):
        if k < N - 1:
            b = schedule[k + 1]
            if slot[k] < 0 and schedule[k] == b:
                G = ss.G[b]
            elif slot[k] >= 0:
                G = sm.Gbuf[slot[k]]
            else:
                G = ss.G[schedule[k]]
            for w in range(nw):
                for i in range(n):
                    u[i] = alpha[w, k + 1] * pcw[w, i] + r[w, i]
                for i in range(n):
                    acc = 0.0
                    for j in range(n):
                        acc += G[i, j] * u[j]
                    r[w, i] = acc
        if k == N - 1 or sm.bslot[k] != sm.bslot[k + 1]:
            Ps = sm.PSbuf[sm.bslot[k]]
            for w in range(nw):
                for i in range(n):
                    acc = 0.0
                    for j in range(n):
                        acc += Ps[i, j] * cw[w, j]
                    pcw[w, i] = acc                     # Ps c_w
        for p_ in range(nw):
            for q_ in range(nw):
                acc = 0.0
                for j in range(n):
                    acc += cw[p_, j] * (alpha[q_, k] * pcw[q_, j] + r[q_, j]) + cw[q_, j] * r[p_, j]
                out[p_, q_] += alpha[p_, k] * acc


@numba.njit(cache=True)
def _rows_times(X, A, out):
    """out[k] = A @ X[k] for every row k (loops: no BLAS threads; ``out`` may be ``X``)."""
    N, n = X.shape
    m = A.shape[0]
    row = np.empty(m)
    for k in range(N):
        for i in range(m):
            acc = 0.0
            for j in range(n):
                acc += A[i, j] * X[k, j]
            row[i] = acc
        for i in range(m):
            out[k, i] = row[i]


def _transform_bank(Ti, T, F, Q):
    """``Ti F_b T`` and the symmetrised ``Ti Q_b Ti'`` for every model of a bank (C-contiguous, as the kernels take)."""
    Fo = Ti @ F @ T
    q = Ti @ Q @ Ti.T
    return np.ascontiguousarray(Fo), np.ascontiguousarray(0.5 * (q + q.transpose(0, 2, 1)))


def _grown(buf):
    """``buf`` with twice its rows; the new ones are not touched (so they cost no memory until written)."""
    out = np.empty((2 * buf.shape[0],) + buf.shape[1:], dtype=buf.dtype)
    out[:buf.shape[0]] = buf
    return out


def _bank(a, n):
    a = np.asarray(a, dtype=float)
    return np.ascontiguousarray(a.reshape(-1, n, n))


def filter_smooth(F, Q, H, R, z, x0, P0, tol=STEADY_TOL, pairs=(), functional: LinearFunctional | None = None,
                  smooth=True, buffer=4096, transform=None, update_first=False, schedule=None,
                  tol_known=BANK_TOL, return_filtered=False, precompute=None, std_states=None,
                  gap_cache=True) -> FilterOutput:
    """Fast Kalman filter and RTS smoother.

    Parameters
    ----------
    F, Q : ndarray, shape (n, n) or (B, n, n)
        Transition and process-noise covariance per step; a bank of B models with ``schedule``.
    H : ndarray, shape (m, n)
        Measurement rows.
    R : array_like, shape (m,)
        Measurement-noise variances (diagonal R).
    z : ndarray, shape (N, m) or (N,)
        Measurements; NaN where missing.
    x0, P0 : ndarray
        Prior mean and covariance at the step before the first sample.
    tol : float
        Steady-state switch tolerance; 0 runs the full recursion at every step.
    pairs : sequence of (i, j)
        State pairs whose smoothed covariance is returned per step.
    functional : LinearFunctional, optional
        Also the posterior covariance of these functionals (rows in the original coordinates).
    smooth : bool
        Run the smoother (False: filter and likelihood only).
    buffer : int
        Initial number of stored non-steady covariances (grows as needed).
    transform : ndarray, shape (n, n), optional
        Run on the coordinates ``x~ = T^-1 x`` (results are returned in the
        original ones).  For states that span many decades and mix well- and
        poorly-observed directions; see :func:`transformed_model`.
    update_first : bool
        The prior is at the first sample (no prediction before its update),
        as filterpy's ``batch_filter(update_first=True)``.
    schedule : ndarray of int, shape (N,), optional
        Model of the bank used by the prediction into each step (zeros by default).
    tol_known : float
        With a bank of more than one model, the steady state of each model is
        precomputed (:func:`steady_state`) and the recursion switches to it
        once within this tolerance (relative, element-wise) [-].
    precompute : bool, optional
        Precompute the steady states (and switch at ``tol_known``); by default only
        for a bank of more than one model.
    std_states : sequence of int, optional
        States whose smoothed standard deviation is returned (all by default): ``std_smooth``
        has one column per entry.
    return_filtered : bool
        Also return the filtered means (``x_filt``; None otherwise: on long logs the
        smoothed means are written into their memory).
    gap_cache : bool
        Record the covariance sequence after the first gap of each length and model and
        replay it at the others (:class:`GapCache`); False runs the full recursion after
        every gap (the reference of the cache).

    Returns
    -------
    FilterOutput
    """
    n = np.shape(P0)[0]
    T = np.eye(n) if transform is None else np.asarray(transform, dtype=float)
    Fb, Qb = _bank(F, n), _bank(Q, n)
    Ti = np.linalg.inv(T)
    Fb, Qb = _transform_bank(np.ascontiguousarray(Ti), np.ascontiguousarray(T), Fb, Qb)
    _, _, Ht, x0t, P0t = transformed_model(np.eye(n), np.eye(n), H, x0, P0, T)
    model = Model(Fb, Qb, np.ascontiguousarray(Ht), np.ascontiguousarray(np.atleast_1d(R), dtype=float))
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    z = np.ascontiguousarray(z)
    N, m, B = z.shape[0], model.H.shape[0], Fb.shape[0]
    sched = np.zeros(N, dtype=np.int64) if schedule is None else np.ascontiguousarray(schedule, dtype=np.int64)
    st = np.zeros(1, dtype=STATUS_DTYPE)
    cap0 = max(1, min(buffer, N))
    fw = ForwardStore(np.array(x0t, dtype=float).ravel().copy(), np.array(P0t, dtype=float).copy(),
                      np.empty((N, n)), np.empty(N, dtype=np.int32), np.empty((cap0, n, n)), np.empty((cap0, m, n)),
                      np.empty((cap0, m)), np.full((N, m), np.nan), np.zeros(1))
    # gaps (every channel missing) entered from a valid sample: the cache holds at most one entry per gap
    missing = np.isnan(z).all(axis=1)
    n_gaps = int(np.count_nonzero(missing[1:] & ~missing[:-1]))
    del missing
    gc = GapCache.empty(min(n_gaps, 256), n_gaps)
    st[0]["gap_cache"] = 1 if (gap_cache and tol > 0 and n_gaps > 1) else 0
    ss = SteadyState(np.zeros((B, n, n)), np.zeros((B, n, n)), np.zeros((B, m, n)), np.ones((B, m)),
                     np.zeros((B, n, n)), np.zeros((B, n, n)), np.zeros(B, dtype=np.int64))
    tol_run = tol if tol > 0 else -1.0
    tol_kn = tol_known if tol > 0 else -1.0
    if (B > 1 if precompute is None else precompute) and tol > 0:
        for b in np.unique(sched):
            P_b, Pp_b, K_b, S_b, G_b, Ps_b = _steady_state(Fb[b], Qb[b], model.H, model.R)
            ss.P[b], ss.Pp[b], ss.K[b], ss.S[b], ss.G[b], ss.Ps[b] = P_b, Pp_b, K_b, S_b, G_b, Ps_b
            ss.known[b] = 2
    k = 0
    while True:
        k = _forward(model, z, sched, k, fw, ss, st, tol_run, tol_kn, update_first, gc)
        if k >= N:
            break
        fw = fw._replace(Pbuf=_grown(fw.Pbuf), Kbuf=_grown(fw.Kbuf), Sbuf=_grown(fw.Sbuf))
    pairs_arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    s = st[0]
    if not smooth:
        empty = np.empty((0, n))
        return FilterOutput(fw.xf @ T.T if return_filtered else None, empty, empty, np.empty((0, len(pairs_arr))),
                            fw.innov, float(fw.loglik[0]), np.zeros((0, 0)), int(s["n_steady"]), 0,
                            replayed_forward=int(s["n_replayed"]), gap_cache_entries=int(s["n_gap"]))
    tmp = np.empty((n, n))
    for b in range(B):
        if ss.known[b] == 1:
            _quad(Fb[b], ss.P[b], Qb[b], ss.Pp[b], tmp)
            ss.G[b] = _scaled_gain(ss.P[b], Fb[b], ss.Pp[b])
    cap = fw.Pbuf.shape[0]
    Tc = np.ascontiguousarray(T)
    # the smoothed means overwrite the filtered ones in place (xs[k] is written once xf[k] is used):
    # an 8 h log's third (N, n) array would cost 0.25 GB
    if return_filtered:
        x_filt = fw.xf @ T.T
    srows = np.arange(n, dtype=np.int64) if std_states is None else np.asarray(std_states, dtype=np.int64)
    sm = SmoothStore(fw.xf, np.empty((n, n)), np.empty((N, len(srows))), np.empty((N, len(pairs_arr))),
                     np.empty((cap, n, n)), np.empty(N, dtype=np.int32), np.empty((max(16, min(buffer, N)), n, n)),
                     np.empty((n, n)), np.full(B, -1, dtype=np.int64), np.empty((B, len(srows))),
                     np.empty((B, len(pairs_arr))))
    st[0]["b_event"] = st[0]["n_events"] - 1
    k = N - 1
    while True:
        k = _backward(model, sched, k, fw, ss, tol_run, tol_kn, Tc, srows, pairs_arr, sm, st, gc)
        if k < 0:
            break
        sm = sm._replace(PSbuf=_grown(sm.PSbuf))
    fcov = np.zeros((0, 0))
    if functional is not None:
        rows = np.atleast_2d(np.asarray(functional.rows, dtype=float))
        cw = np.ascontiguousarray(rows @ T)
        alpha = np.empty((len(cw), N))
        wts = np.broadcast_to(np.asarray(functional.weights, dtype=float), alpha.shape)
        u = np.empty((131072, len(cw)))
        for a in range(0, N, 131072):                   # in chunks: u and the slope's temporaries are (nw, chunk)
            b = min(N, a + 131072)
            _rows_times(sm.xs[a:b], cw, u[:b - a])
            alpha[:, a:b] = np.asarray(functional.slope(np.ascontiguousarray(u[:b - a].T)), dtype=float) * wts[:, a:b]
        del u
        fcov = np.zeros((len(rows), len(rows)))
        _functional_cov(sched, fw.slot, ss, sm, cw, alpha, fcov)
    if not return_filtered:
        x_filt = None
    # back to the original coordinates, in place
    xs = sm.xs
    _rows_times(sm.xs, Tc, xs)
    s = st[0]
    return FilterOutput(x_filt, xs, sm.std, sm.cpairs, fw.innov, float(fw.loglik[0]), fcov,
                        int(s["n_steady"]), int(s["n_steady_backward"]), T @ sm.P_first @ T.T,
                        replayed_forward=int(s["n_replayed"]), replayed_backward=int(s["n_replayed_backward"]),
                        gap_cache_entries=int(s["n_gap"]))


def _rel_change(A, B):
    return float(np.max(np.abs(A - B))) / max(float(np.max(np.abs(A))), 1e-300)


def _dare(F, Q, H, R):
    """Predicted steady covariance ``Pp = Q + F Pp (I + H' R^-1 H Pp)^-1 F'`` by structure-preserving doubling.

    Chu, Fan, Lin, "Structure-preserving doubling algorithms for nonlinear matrix
    equations", Linear Algebra Appl. 396, 2005, alg. 3.1, with A = F', G = H' R^-1 H.
    Converges quadratically when the filter's closed loop is stable.  Plain numpy (a few
    dozen small products, once per model: compiling them cost more than running them).
    """
    n = F.shape[0]
    A = F.T.copy()
    G = (H.T / R) @ H
    X = Q.copy()
    eye = np.eye(n)
    for _ in range(100):
        W = np.linalg.inv(eye + G @ X)                      # (I + G X)^-1
        AW = A @ W
        A_new = AW @ A                                      # A (I + G X)^-1 A
        G_new = G + (AW @ G) @ A.T                          # G + A (I + G X)^-1 G A'
        X_new = X + (A.T @ X) @ (W @ A)                     # X + A' X (I + G X)^-1 A
        done = _rel_change(X_new, X) < 1e-15
        A, G, X = A_new, 0.5 * (G_new + G_new.T), 0.5 * (X_new + X_new.T)
        if done:
            break
    return X


def _stein(G, C):
    """X with ``X - G X G' = C`` by doubling (Smith's method): X = sum_k G^k C G'^k."""
    X = C.copy()
    M = G.copy()
    for _ in range(100):
        X_new = X + (M @ X) @ M.T
        M = M @ M
        done = _rel_change(X_new, X) < 1e-15
        X = 0.5 * (X_new + X_new.T)
        if done:
            break
    return X


def _steady_state(F, Q, H, R):
    Pp = _dare(F, Q, H, R)
    m, n = H.shape
    P = Pp.copy()
    K = np.empty((m, n))
    S = np.empty(m)
    for c in range(m):                                  # the sequential scalar updates of the kernels
        pht = P @ H[c]
        S[c] = R[c] + H[c] @ pht
        K[c] = pht / S[c]
        P = P - np.outer(pht, pht) / S[c]
    G = _scaled_gain(P, F, Pp)                          # the kernels' own gain (compiled with the smoother)
    Ps = _stein(G, P - (G @ Pp) @ G.T)
    return P, Pp, K, S, G, Ps


def steady_state(F, Q, H, R):
    """Steady state of the filter and smoother of one time-invariant model.

    Parameters
    ----------
    F, Q : ndarray, shape (n, n)
    H : ndarray, shape (m, n)
    R : ndarray, shape (m,)

    Returns
    -------
    (P, Pp, K, S, G, Ps)
        Filtered and predicted covariance, per-channel gain rows (m, n) and
        innovation variances (m,) of the sequential scalar updates, the
        smoother gain ``G = P F' Pp^-1`` and the smoothed covariance.

    Notes
    -----
    ``Pp`` solves the discrete algebraic Riccati equation
    ``Pp = F Pp F' - F Pp H' (H Pp H' + R)^-1 H Pp F' + Q`` (structure-preserving
    doubling); ``Ps`` the Stein equation ``Ps - G Ps G' = P - G Pp G'`` of the
    RTS recursion ``Ps = P + G (Ps - Pp) G'`` at its fixed point (Smith doubling).
    """
    F = np.ascontiguousarray(F, dtype=float)
    Q = np.ascontiguousarray(Q, dtype=float)
    H = np.ascontiguousarray(np.atleast_2d(H), dtype=float)
    R = np.ascontiguousarray(np.atleast_1d(R), dtype=float)
    return _steady_state(F, Q, H, R)


def transformed_model(F, Q, H, x0, P0, T):
    """The same model on the coordinates ``x~ = T^-1 x``.

    ``F~ = T^-1 F T``, ``Q~ = T^-1 Q T^-T``, ``H~ = H T``, ``x0~ = T^-1 x0``,
    ``P0~ = T^-1 P0 T^-T``.  Mathematically the same filter; numerically much
    better conditioned when the new coordinates are about uncorrelated and
    of unit spread.
    """
    T = np.asarray(T, dtype=float)
    Ti = np.linalg.inv(T)
    F = Ti @ np.asarray(F, dtype=float) @ T
    Q = Ti @ np.asarray(Q, dtype=float) @ Ti.T
    Q = 0.5 * (Q + Q.T)
    H = np.atleast_2d(np.asarray(H, dtype=float)) @ T
    x0 = Ti @ np.asarray(x0, dtype=float).ravel()
    P0 = Ti @ np.asarray(P0, dtype=float) @ Ti.T
    P0 = 0.5 * (P0 + P0.T)
    return F, Q, H, x0, P0


def reference_filter_smoother(F, Q, H, R, z, x0, P0, transform=None, update_first=False):
    """filterpy's ``KalmanFilter.batch_filter`` and ``rts_smoother`` on the same model (the reference).

    Parameters are as in :func:`filter_smooth` (one model); a step with any NaN
    channel skips its update (filterpy takes ``None``).  With ``transform``
    filterpy runs on the same coordinates as the fast path (in badly scaled
    coordinates its ``inv(Pp)`` in the smoother loses accuracy).  Results are
    returned in the original units.

    Returns
    -------
    dict
        ``x_filt``, ``P_filt``, ``x_smooth``, ``P_smooth`` (shapes (N, n) and (N, n, n)),
        ``innov`` (N, m) normalised innovations and ``loglik``.
    """
    from filterpy.kalman import KalmanFilter

    T = np.eye(np.shape(F)[0]) if transform is None else np.asarray(transform, dtype=float)
    F, Q, H, x0, P0 = transformed_model(F, Q, H, x0, P0, T)
    H = np.atleast_2d(np.asarray(H, dtype=float))
    R = np.atleast_1d(np.asarray(R, dtype=float))
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    n, m = F.shape[0], H.shape[0]
    kf = KalmanFilter(dim_x=n, dim_z=m)
    kf.F = np.array(F, dtype=float)
    kf.Q = np.array(Q, dtype=float)
    kf.H = H.copy()
    kf.R = np.diag(R)
    kf.x = np.array(x0, dtype=float).reshape(n, 1)
    kf.P = np.array(P0, dtype=float)
    N = z.shape[0]
    xf = np.empty((N, n))
    Pf = np.empty((N, n, n))
    innov = np.full((N, m), np.nan)
    ll = 0.0
    for k in range(N):
        if not (update_first and k == 0):
            kf.predict()
        zk = None if np.any(np.isnan(z[k])) else z[k].reshape(m, 1)
        kf.update(zk)
        if zk is not None:
            innov[k] = kf.y.ravel() / np.sqrt(np.diag(kf.S))
            ll += float(kf.log_likelihood)
        xf[k] = kf.x.ravel()
        Pf[k] = kf.P
    xs, Ps, _, _ = kf.rts_smoother(xf.reshape(N, n, 1), Pf)
    return {"x_filt": xf @ T.T, "P_filt": T @ Pf @ T.T, "x_smooth": xs.reshape(N, n) @ T.T,
            "P_smooth": T @ Ps @ T.T, "innov": innov, "loglik": ll}
