"""The fast filter/smoother against filterpy's KalmanFilter + rts_smoother (issue 5, item 7)."""

import numpy as np
import pytest

from feedmix.fusion import FusionSettings, kalman
from feedmix.fusion import statespace as ss
from feedmix.fusion.inputs import prepare
from feedmix.fusion.smoothing import GAP_TOL, STD_STATES, RunSchedule, run_pass, segment_functional
from feedmix.fusion.synthetic import synthetic_log


@pytest.fixture(scope="module")
def setup(params_module):
    params = params_module
    log, truth = synthetic_log(params, "baseline", 100.0, rate=100.0, sensor_height=0.5, seed=5)
    assert len(log) >= 10_000
    log = log.iloc[:10_000]
    settings = FusionSettings(sensor_height=0.5)
    prep = prepare(log, params, "baseline", settings)
    model, out, prior = run_pass(prep, RunSchedule.constant(len(prep.z), prep.omega, 17500.0, settings.unbalance),
                                 settings)
    return prep, model, prior


@pytest.fixture(scope="module")
def params_module():
    from feedmix.params import MixerParams

    return MixerParams()


def _rel(a, b):
    """Largest error of each state relative to that state's largest magnitude."""
    return np.max(np.abs(a - b), axis=0) / np.max(np.abs(b), axis=0)


def test_fast_path_agrees_with_filterpy_to_1e8(setup):
    prep, model, (x0, P0) = setup
    T = ss.filter_coordinates(P0)
    fast = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, prep.z, x0, P0, transform=T,
                                update_first=True, return_filtered=True)
    ref = kalman.reference_filter_smoother(model.F, model.Q, model.H, prep.R, prep.z, x0, P0, transform=T,
                                           update_first=True)
    assert np.count_nonzero(np.isnan(prep.z)) > 0  # dropouts skip the update in both
    assert np.max(_rel(fast.x_filt, ref["x_filt"])) < 1e-8
    assert np.max(_rel(fast.x_smooth, ref["x_smooth"])) < 1e-8
    sd_ref = np.sqrt(np.einsum("kii->ki", ref["P_smooth"]))
    assert np.max(np.abs(fast.std_smooth - sd_ref) / sd_ref) < 1e-8
    np.testing.assert_allclose(fast.innov, ref["innov"], rtol=0, atol=1e-8)
    assert fast.loglik == pytest.approx(ref["loglik"], rel=1e-10)


def test_steady_state_path_agrees_with_full_recursion(setup):
    # a prior at the steady state makes the frozen gain run from the first steps
    prep, model, (x0, P0) = setup
    T = ss.filter_coordinates(P0)
    z = prep.z.copy()
    full = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, z, x0, P0, tol=0.0, transform=T)
    # converge once, then restart from the converged covariance
    warm = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, np.tile(z, (6, 1)), x0, P0, tol=0.0,
                                smooth=False, transform=T)
    assert warm.steady_forward == 0
    fast = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, z, x0, P0, transform=T)
    assert np.max(_rel(fast.x_smooth, full.x_smooth)) < 1e-8


def test_nan_never_enters_the_state(setup):
    prep, model, (x0, P0) = setup
    z = prep.z.copy()
    z[100:400] = np.nan
    out = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, z, x0, P0, transform=ss.filter_coordinates(P0))
    assert np.all(np.isfinite(out.x_smooth)) and np.all(np.isfinite(out.std_smooth))
    assert np.all(np.isnan(out.innov[100:400]))
    # the gap's uncertainty is larger than around it
    assert out.std_smooth[250, ss.IX["x2"]] > out.std_smooth[1000, ss.IX["x2"]]


@pytest.mark.slow
def test_steady_state_is_used_on_long_logs(params_module):
    # 30 min without dropouts: the gain freezes once converged, and agrees with the full recursion
    from feedmix.fusion.synthetic import AccelNoise

    log, _ = synthetic_log(params_module, "two-way", 1800.0, sensor_height=0.5, seed=3,
                           noise=AccelNoise(dropout=0.0))
    settings = FusionSettings(sensor_height=0.5)
    prep = prepare(log, params_module, "two-way", settings)
    model, fast, prior = run_pass(prep, RunSchedule.constant(len(prep.z), prep.omega, 18279.0, settings.unbalance),
                                  settings)
    x0, P0 = prior
    full = kalman.filter_smooth(model.F, model.Q, model.H, prep.R, prep.z, x0, P0, tol=0.0,
                                transform=ss.filter_coordinates(P0), update_first=True)
    assert fast.steady_forward > 0.5 * len(log)
    assert fast.steady_backward > 0.5 * len(log)
    assert np.max(_rel(fast.x_smooth, full.x_smooth)) < 1e-8
    sd_full = full.std_smooth[:, list(STD_STATES)]  # a pass returns the std of these states
    assert np.max(np.abs(fast.std_smooth - sd_full) / sd_full) < 1e-8



@pytest.mark.slow
def test_long_passes_switch_onto_the_precomputed_steady_state(params_module, monkeypatch):
    # A single-model pass of at least smoothing.LONG_PASS samples switches onto the precomputed steady state
    # at GAP_TOL instead of converging by successive differences to STEADY_TOL (which the test above ties to
    # the full recursion).  Tried on 30 min of complete log with the threshold lowered to it; a pass below the
    # threshold keeps the exact path to the last bit.
    from feedmix.fusion import smoothing
    from feedmix.fusion.synthetic import AccelNoise

    log, _ = synthetic_log(params_module, "baseline", 1800.0, sensor_height=0.5, seed=4,
                           noise=AccelNoise(dropout=0.0))
    settings = FusionSettings(sensor_height=0.5)
    prep = prepare(log, params_module, "baseline", settings)
    n = len(prep.z)
    sched = RunSchedule.constant(n, prep.omega, 17500.0, settings.unbalance)
    rows, weights = segment_functional([(0, n // 2), (n // 2, n)], n, 0.01)
    _, exact, prior = run_pass(prep, sched, settings, rows=rows, weights=weights)
    assert n < smoothing.LONG_PASS
    monkeypatch.setattr(smoothing, "LONG_PASS", n)
    _, long, _ = run_pass(prep, sched, settings, rows=rows, weights=weights, prior=prior)
    monkeypatch.setattr(smoothing, "LONG_PASS", n + 1)
    _, short, _ = run_pass(prep, sched, settings, rows=rows, weights=weights, prior=prior)
    # the switch is taken: fewer steps of the full recursion at the log's ends
    assert long.steady_forward > exact.steady_forward and long.steady_backward > exact.steady_backward
    assert np.array_equal(short.x_smooth, exact.x_smooth) and np.array_equal(short.std_smooth, exact.std_smooth)
    assert np.array_equal(short.functional_cov, exact.functional_cov)
    d = _compare(long, exact)
    # the covariances to the switch's tolerance GAP_TOL (element-wise, relative to sqrt(P_ii P_jj)), the means (a
    # gain error of GAP_TOL times an innovation) to a fraction of it; measured: 4e-7 in the std, 5e-7 in the
    # harmonic pairs, 2e-8 in the slip energies' covariance, 2e-10 in the states relative to their range, 1e-8 in
    # the normalised innovations, 6e-7 in the log-likelihood
    assert d["std"] < GAP_TOL and d["pairs"] < GAP_TOL and d["fcov"] < GAP_TOL
    assert d["x"] < 1e-2 * GAP_TOL and d["innov"] < 1e-1 * GAP_TOL and d["loglik"] < 5 * GAP_TOL


# --- the gap cache (kalman.GapCache): the covariances after a gap are replayed, not recomputed ---------------------

def _oscillator_bank(dt=0.01):
    """Two models of a lightly damped 2 Hz oscillator (1 % apart in frequency) plus a random-walk bias, one channel."""
    from scipy.linalg import expm

    F, Q = [], []
    for f in (2.0, 2.02):
        w = 2 * np.pi * f
        A = np.array([[0.0, 1.0, 0.0], [-w * w, -0.2 * w, 0.0], [0.0, 0.0, 0.0]])
        Qc = np.diag([0.0, 4.0, 1e-4])
        # Van Loan (1978): the exact discrete process noise of the continuous white noise
        M = expm(np.block([[-A, Qc], [np.zeros((3, 3)), A.T]]) * dt)
        Fd = M[3:, 3:].T
        F.append(Fd)
        Q.append(0.5 * (Fd @ M[:3, 3:] + (Fd @ M[:3, 3:]).T))
    return np.array(F), np.array(Q), np.array([[1.0, 0.0, 1.0]]), np.array([1e-2])


def _simulate(F, Q, H, R, schedule, seed):
    rng = np.random.default_rng(seed)
    n = F.shape[1]
    x = np.zeros(n)
    z = np.empty((len(schedule), 1))
    for k, b in enumerate(schedule):
        x = F[b] @ x + rng.multivariate_normal(np.zeros(n), Q[b])
        z[k] = H @ x + rng.normal(0.0, np.sqrt(R))
    return z


def _compare(a, b):
    """Largest differences of two filter outputs: states relative to their range, std relative, functional relative."""
    return {"x": float(np.max(_rel(a.x_smooth, b.x_smooth))),
            "std": float(np.max(np.abs(a.std_smooth - b.std_smooth) / b.std_smooth)),
            "pairs": float(np.max(np.abs(a.cov_pairs - b.cov_pairs)) / np.max(np.abs(b.cov_pairs))),
            "fcov": float(np.max(np.abs(a.functional_cov - b.functional_cov)) / np.max(np.abs(b.functional_cov))),
            "innov": float(np.nanmax(np.abs(a.innov - b.innov))), "loglik": abs(a.loglik - b.loglik)}


@pytest.mark.slow
def test_gap_cache_replays_gaps_of_equal_length_and_model_and_equals_the_full_recursion():
    F, Q, H, R = _oscillator_bank()
    N = 40_000
    schedule = np.zeros(N, dtype=np.int64)
    schedule[24_000:] = 1
    z = _simulate(F, Q, H, R, schedule, seed=4)
    # gaps of 50, 50, 20, 50, 20 samples on model 0; 50, 50 on model 1; one that meets the model change
    # during its re-convergence (23 990); two 80 apart (the second lands in the first's re-convergence);
    # one at the end of the log
    gaps = [(2000, 50), (5000, 50), (8000, 20), (11000, 50), (14000, 20), (17000, 50), (17080, 50),
            (23_990, 50), (28000, 50), (32000, 50), (36000, 50), (N - 30, 30)]
    for a, L in gaps:
        z[a:a + L] = np.nan
    x0, P0 = np.zeros(3), np.diag([1e-2, 1.0, 1e-2])
    rows, weights = np.eye(3)[[0, 1]], np.full((2, N), 0.01)
    func = kalman.LinearFunctional(rows, weights, lambda u: 2.0 * u)  # g(u) = u^2
    kw = dict(pairs=((0, 1), (2, 2)), functional=func, schedule=schedule, precompute=True)
    exact = kalman.filter_smooth(F, Q, H, R, z, x0, P0, tol=0.0, **kw)
    for tol_known in (1e-6, 1e-11):
        cached = kalman.filter_smooth(F, Q, H, R, z, x0, P0, tol_known=tol_known, **kw)
        full = kalman.filter_smooth(F, Q, H, R, z, x0, P0, tol_known=tol_known, gap_cache=False, **kw)
        # the cache was used, forward and backward: (model 0, 50), (model 0, 20), (model 1, 50) recorded once
        # each and replayed at the other gaps of their kind; steady where the full pass is
        assert cached.gap_cache_entries >= 3
        assert cached.replayed_forward > 5 * 50 and cached.replayed_backward > 5 * 50
        assert full.replayed_forward == full.replayed_backward == 0
        assert (cached.steady_forward, cached.steady_backward) == (full.steady_forward, full.steady_backward)
        d = _compare(cached, full)
        # Both passes hold, when a gap begins, a covariance within tol_known (relative, element-wise) of the
        # steady state: the full pass its own, the cached one that of the gap it recorded.  That is the only
        # difference, and the re-convergence contracts it, so the two agree to about tol_known in the
        # covariances and far better in the means (measured: 2e-9 and 1e-10 at 1e-6; 2e-14 and 1e-15 at 1e-11).
        assert d["std"] < tol_known and d["pairs"] < tol_known and d["fcov"] < tol_known
        assert d["x"] < 1e-3 * tol_known + 1e-12 and d["innov"] < 1e-2 * tol_known + 1e-12
        assert d["loglik"] < tol_known * len(gaps)
        # and both are the exact recursion's (tol = 0) to the switch's accuracy (measured 5e-7 in the std at 1e-6)
        for out in (cached, full):
            e = _compare(out, exact)
            assert e["std"] < 10 * tol_known and e["x"] < 10 * tol_known


@pytest.mark.slow
def test_gap_cache_on_an_hour_of_mixer_log_equals_the_uncached_pass(params_module):
    # 1 h at 100 Hz, gaps of 1 s, 1 s, 0.37 s, 1 s, 0.37 s ten minutes apart (the smoother re-converges in about
    # 6 min): two entries, three gaps replayed
    from feedmix.fusion.synthetic import AccelNoise

    log, _ = synthetic_log(params_module, "baseline", 3600.0, sensor_height=0.5, seed=1, noise=AccelNoise(dropout=0.0))
    z = log["acc_lat"].to_numpy().copy()
    for a, L in ((60_000, 100), (120_000, 100), (180_000, 37), (240_000, 100), (300_000, 37)):
        z[a:a + L] = np.nan
    log["acc_lat"] = z
    settings = FusionSettings(sensor_height=0.5)
    prep = prepare(log, params_module, "baseline", settings)
    sched = RunSchedule.constant(len(prep.z), prep.omega, 17500.0, settings.unbalance)
    rows, weights = segment_functional([(0, len(z))], len(z), 0.01)
    _, cached, prior = run_pass(prep, sched, settings, rows=rows, weights=weights)
    _, full, _ = run_pass(prep, sched, settings, rows=rows, weights=weights, prior=prior, gap_cache=False)
    assert cached.gap_cache_entries == 2 and cached.replayed_forward > 3 * 5000 and cached.replayed_backward > 3 * 20000
    d = _compare(cached, full)
    # as in the test above, at the pass's switch tolerance GAP_TOL = 1e-6: the covariances to GAP_TOL, the means
    # (a gain error of GAP_TOL times an innovation) to a fraction of it (measured: 2e-7 in the std and the
    # harmonic pairs, 6e-9 in the slip energies' covariance, 1e-9 in the states relative to their range,
    # 1e-8 in the normalised innovations, 2e-8 in the log-likelihood)
    assert d["std"] < GAP_TOL and d["pairs"] < GAP_TOL and d["fcov"] < GAP_TOL
    assert d["x"] < 1e-2 * GAP_TOL and d["innov"] < 1e-1 * GAP_TOL and d["loglik"] < 5 * GAP_TOL


def _random_model(seed, n=6, m=2):
    """A stable, well-observed random model (seeded): F with spectral radius 0.95, Q and R positive."""
    rng = np.random.default_rng(seed)
    F = rng.normal(size=(n, n))
    F *= 0.95 / np.max(np.abs(np.linalg.eigvals(F)))
    A = rng.normal(size=(n, n))
    return F, A @ A.T + 0.1 * np.eye(n), rng.normal(size=(m, n)), rng.uniform(0.5, 2.0, m)


def test_steady_state_solves_the_riccati_and_stein_equations():
    """The numpy doublings against scipy's DARE solver and their own equations.

    1e-10 relative: both are backward-stable solutions of equations of condition about 1e2 here.
    """
    from scipy.linalg import solve_discrete_are

    F, Q, H, R = _random_model(1)
    P, Pp, K, S, G, Ps = kalman.steady_state(F, Q, H, R)
    # filterpy's convention: Pp is the predicted covariance, the DARE of the dual (F', H')
    assert Pp == pytest.approx(solve_discrete_are(F.T, H.T, Q, np.diag(R)), rel=1e-10, abs=1e-10)
    Kf = Pp @ H.T @ np.linalg.inv(H @ Pp @ H.T + np.diag(R))
    assert P == pytest.approx(Pp - Kf @ H @ Pp, rel=1e-10, abs=1e-10)    # the sequential updates = the joint one
    assert G == pytest.approx(P @ F.T @ np.linalg.inv(Pp), rel=1e-10, abs=1e-10)
    assert Ps - G @ Ps @ G.T == pytest.approx(P - G @ Pp @ G.T, rel=1e-10, abs=1e-10)


def test_the_smoother_gain_fallback_equals_a_dense_solve():
    """The loop LU of a Pp that is not positive definite: G = Pf F' Pp^-1 to 1e-10 (condition about 1e2)."""
    F, Q, _, _ = _random_model(2)
    rng = np.random.default_rng(3)
    Pp = Q - 0.5 * np.trace(Q) / len(Q) * np.eye(len(Q))   # symmetric, indefinite: the Cholesky fails
    assert np.min(np.linalg.eigvalsh(Pp)) < 0
    Pf = rng.normal(size=Pp.shape)
    Pf = Pf @ Pf.T                                      # a filtered covariance: symmetric
    want = Pf @ F.T @ np.linalg.inv(Pp)
    assert kalman._scaled_gain(Pf, F, Pp) == pytest.approx(want, rel=1e-10, abs=1e-10 * np.max(np.abs(want)))
    assert kalman._scaled_gain_lu(Pf, F, Pp) == pytest.approx(want, rel=1e-10, abs=1e-10 * np.max(np.abs(want)))


def test_discretisation_is_scipys_matrix_exponential():
    """F = expm(A dt) and Van Loan's Q from scipy's expm of the whole step (no halving and doubling), to 1e-10.

    The step's |A| dt is about 3: the code halves it twice, takes its own Pade exponential and doubles
    back; scipy's expm of the full block is the reference (both backward stable, condition about 1e1).
    """
    from scipy.linalg import expm

    rng = np.random.default_rng(4)
    n, dt = 5, 0.01
    A = rng.normal(size=(n, n)) * 30.0          # stiff enough to need the scaling and the doublings
    Qc = np.diag(rng.uniform(0.1, 1.0, n))
    F, Q = ss.discretise(A, Qc, dt)
    M = np.block([[-A, Qc], [np.zeros((n, n)), A.T]]) * dt
    E = expm(M)
    F_ref = E[n:, n:].T
    Q_ref = F_ref @ E[:n, n:]
    assert F == pytest.approx(expm(A * dt), rel=1e-10, abs=1e-10 * np.max(np.abs(F)))
    assert F == pytest.approx(F_ref, rel=1e-10, abs=1e-10 * np.max(np.abs(F)))
    assert Q == pytest.approx(0.5 * (Q_ref + Q_ref.T), rel=1e-10, abs=1e-10 * np.max(np.abs(Q)))
    B = rng.normal(size=(6, 6)) * 4.0           # norm about 20: the exponential's own squarings (s = 2)
    assert ss._expm(B, ss._PADE13) == pytest.approx(expm(B), rel=1e-10, abs=1e-10 * np.max(np.abs(expm(B))))
