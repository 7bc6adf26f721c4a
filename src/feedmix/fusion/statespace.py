"""Linear state-space form of the mixer model for the Kalman filter.

The filter's state is the model's mechanical state, two harmonic states for
the rotating unbalance force and an accelerometer bias:

    x = [x1, x2, x3, phi, v1, v2, v3, dphi, f_c, f_s, b]

with ``f_c = A cos(omega t + theta)`` and ``f_s = A sin(omega t + theta)``
[N]: ``f_c`` is the lateral projection of the unbalance force, eq. (5) of
the paper, and ``A = sqrt(f_c^2 + f_s^2) = m omega^2 R`` its amplitude, so
amplitude and phase are estimated, not assumed.  ``b`` [m s^-2] is the
lateral accelerometer's bias.

The continuous-time matrices are not written out here: they are the
Jacobian of :func:`feedmix.dynamics.rhs_into` at rest, taken by complex
step (exact to rounding), so filter and simulator share one set of
equations.  The contact law enters through its slope at zero velocity; the
slope the filter uses is an input (``contact_slope``), set by statistical
linearisation in :mod:`feedmix.fusion.smoothing` because the wheels' lateral
velocities (0.3-0.7 m/s) reach the curved part of the sine law.  The
``tyre`` law enters with its patch stuck (its internal states held at zero):
at standstill the tyre is then a lateral spring k and damper c to the
ground, the law's exact small-signal form below breakaway; its micro-slip
loss and the stretches where the patch would slide are evaluated on the
smoothed states (:mod:`feedmix.fusion.slip_power`).

Discretisation is exact at the log's sample interval: ``F = expm(A dt)``
and the process noise by Van Loan's method [1].  The wheel mode of the
``paper`` model is fast (about -700 s^-1 with 26 kg wheels on an
18.5 kN s/m friction slope), so an Euler step would be unstable at 100 Hz.

References
----------
.. [1] C. F. Van Loan, "Computing integrals involving the matrix
   exponential", IEEE Trans. Automatic Control 23(3), 395-404, 1978.
   doi:10.1109/TAC.1978.1101743
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numba
import numpy as np

from .. import dynamics as dyn
from ..errors import ParameterError

#: Filter state names and units, in order.
STATE_NAMES = ("x1", "x2", "x3", "phi", "v1", "v2", "v3", "dphi", "f_c", "f_s", "b")
STATE_UNITS = ("m", "m", "m", "rad", "m s^-1", "m s^-1", "m s^-1", "rad s^-1", "N", "N", "m s^-2")
N_X = len(STATE_NAMES)
IX = {name: i for i, name in enumerate(STATE_NAMES)}
#: Indices of the mechanical states, of the harmonic pair and of the bias.
MECH = slice(0, 8)
IFC, IFS, IB = IX["f_c"], IX["f_s"], IX["b"]

#: Measurement channels the filter understands: column -> what it measures.
#: ``acc_lat`` is the hopper accelerometer (specific force at height H above
#: the centre of mass); ``acc_hub_1`` / ``acc_hub_3`` are optional wheel-hub
#: lateral accelerometers (x1'', x3'').
CHANNELS = ("acc_lat", "acc_hub_1", "acc_hub_3")

#: Models whose equations the filter can linearise (eq. (7)'s extra
#: C2 d sin(omega t) forcing is a known misprint; see feedmix.dynamics).
SUPPORTED_MODELS = ("paper", "coupled")


@dataclass(frozen=True)
class ProcessNoise:
    """Continuous-time white-noise spectral densities driving the filter's model.

    Attributes
    ----------
    hopper_force : float
        Lateral force on the hopper, as acceleration density [m^2 s^-3].
    wheel_force : float
        Lateral force on each wheel, as acceleration density [m^2 s^-3].
    torque : float
        Torque on the hopper, as angular-acceleration density [rad^2 s^-3].
    unbalance : float
        Random walk of each harmonic state [N^2 s^-1]: lets the unbalance's
        amplitude and phase drift as the mixture moves.
    bias : float
        Random walk of the accelerometer bias [m^2 s^-5].
    """

    # Tuned on simulator logs (tests/fusion) so that the NIS of the
    # nonlinear simulator's data sits near its chi-square mean: smaller
    # densities make the filter overconfident against the model's own
    # linearisation errors (sine contact law, sin(phi)), larger ones waste
    # accuracy.  Real logs: refit them with --calibrate or by NIS.
    hopper_force: float = 1e-4
    wheel_force: float = 1e-2
    torque: float = 3e-4
    unbalance: float = 1e2
    bias: float = 1e-6


@dataclass(frozen=True)
class StateSpace:
    """Continuous and discrete matrices of the filter model.

    Attributes
    ----------
    A : ndarray, shape (11, 11)
        Continuous-time system matrix [s^-1], ``x' = A x + w``.
    Qc : ndarray, shape (11, 11)
        Continuous-time process-noise density (diagonal) [state^2 s^-1].
    F : ndarray, shape (11, 11)
        Transition over one sample, ``F = expm(A dt)``.
    Q : ndarray, shape (11, 11)
        Discrete process-noise covariance (Van Loan).
    H : ndarray, shape (m, 11)
        Measurement rows, one per channel.
    channels : tuple of str
        Channel names, one per row of ``H``.
    dt : float
        Sample interval [s].
    omega : float
        Auger speed the harmonic states rotate at [rad s^-1].
    packed : ndarray
        The packed parameter vector the model was linearised from.
    """

    A: np.ndarray
    Qc: np.ndarray
    F: np.ndarray
    Q: np.ndarray
    H: np.ndarray
    channels: tuple
    dt: float
    omega: float
    packed: np.ndarray


def continuous_matrix(packed: np.ndarray, contact_slope: float | None = None) -> np.ndarray:
    """System matrix A [s^-1] of the augmented state, from the model's equations linearised at rest.

    Parameters
    ----------
    packed : ndarray
        Packed parameters (:func:`feedmix.dynamics.pack`); its ``OMEGA`` is
        the speed of the harmonic states.
    contact_slope : float, optional
        Slope ``-dF/dv`` [N s m^-1] of each wheel's contact law used for the
        linearisation; the law's own slope at v = 0 (``F_k kv``) when omitted.

    Returns
    -------
    ndarray, shape (11, 11)

    Notes
    -----
    Mechanical block: ``A[:, j] = Im(rhs(0, i h e_j)) / h`` (complex step),
    with the unbalance switched off.  Force input: the difference of the
    right-hand sides with a 1 N and a 0 N unbalance force at ``omega t = 0``
    (the force enters linearly).  Harmonic pair, eq. (5):
    ``f_c' = -omega f_s``, ``f_s' = omega f_c``.  Bias: random walk.
    """
    code = int(packed[dyn.MODEL])
    names = {v: k for k, v in dyn.MODELS.items()}
    if names.get(code) not in SUPPORTED_MODELS:
        raise ParameterError(f"model {names.get(code)!r} cannot be used for fusion; "
                             f"supported models: {', '.join(SUPPORTED_MODELS)}")
    p = packed.copy()
    p[dyn.UAMP_RATE] = p[dyn.M2_RATE] = p[dyn.FK_RATE] = 0.0
    w = p[dyn.OMEGA]
    if contact_slope is not None and not dyn.ContactLaw.from_packed(p).stateful:
        # the law's damping at rest is F_k kv (ContactLaw.damping): scale kv to give the wanted slope
        law = dyn.ContactLaw.from_packed(p)
        p[dyn.KV] = law.kv * contact_slope / law.damping() if law.damping() > 0 else 0.0
    free = p.copy()
    free[dyn.UAMP] = 0.0
    free[dyn.UPHASE] = 0.0
    t0 = p[dyn.T0]  # the ramps are zeroed; evaluate at their origin
    h = 1e-30
    jac = np.empty((8, 8))
    # the tyre law's patch states stay at zero: the patch is stuck (its law's linearisation at rest)
    n_y = dyn.n_state(dyn.law_name(p))
    out = np.empty(n_y, dtype=complex)
    for j in range(8):
        y = np.zeros(n_y, dtype=complex)
        y[j] = 1j * h
        dyn.rhs_into(t0, y, free, out)
        jac[:, j] = out[:8].imag / h
    # force input column: one newton of unbalance at omega t + phase = 0
    unit = free.copy()
    unit[dyn.UAMP] = 1.0 / (w * w) if w > 0 else 0.0
    unit[dyn.UPHASE] = -w * t0
    f1 = np.empty(n_y)
    f0 = np.empty(n_y)
    dyn.rhs_into(t0, np.zeros(n_y), unit, f1)
    dyn.rhs_into(t0, np.zeros(n_y), free, f0)
    b_force = (f1 - f0)[:8]
    A = np.zeros((N_X, N_X))
    A[MECH, MECH] = jac
    A[MECH, IFC] = b_force
    A[IFC, IFS] = -w  # f_c' = -omega f_s
    A[IFS, IFC] = w   # f_s' =  omega f_c
    return A


def measurement_rows(A: np.ndarray, g: float, sensor_height: float, channels=("acc_lat",)) -> np.ndarray:
    """Measurement matrix H: one row per channel, ``z = H x + v``.

    Parameters
    ----------
    A : ndarray, shape (11, 11)
        Continuous system matrix (:func:`continuous_matrix`); its rows of
        v2' and dphi' give the accelerations as linear functions of x.
    g : float
        Gravitational acceleration [m s^-2].
    sensor_height : float
        Height H of the hopper accelerometer above the mixer's centre of mass [m].
    channels : sequence of str
        Names from :data:`CHANNELS`.

    Returns
    -------
    ndarray, shape (len(channels), 11)

    Notes
    -----
    Hopper accelerometer: specific force ``z = x2'' + H phi'' + g sin(phi) + b``
    (:func:`feedmix.dynamics.hopper_acceleration`), linearised at phi = 0 with
    :func:`feedmix.dynamics.hopper_acceleration_jacobian`.
    Hub accelerometers: ``z = x1''`` and ``z = x3''`` (no bias state).
    """
    d_a2, d_ddphi, d_phi = dyn.hopper_acceleration_jacobian(sensor_height, g)
    rows = []
    for ch in channels:
        r = np.zeros(N_X)
        if ch == "acc_lat":
            r += d_a2 * A[IX["v2"]] + d_ddphi * A[IX["dphi"]]  # x2'' + H phi''
            r[IX["phi"]] += d_phi                              # + g phi
            r[IB] += 1.0                                       # + b
        elif ch == "acc_hub_1":
            r += A[IX["v1"]]
        elif ch == "acc_hub_3":
            r += A[IX["v3"]]
        else:
            raise ParameterError(f"unknown measurement channel {ch!r}; known: {', '.join(CHANNELS)}")
        rows.append(r)
    return np.array(rows)


def noise_density(noise: ProcessNoise) -> np.ndarray:
    """Diagonal continuous process-noise density Qc of the augmented state."""
    q = np.zeros(N_X)
    q[IX["v1"]] = q[IX["v3"]] = noise.wheel_force
    q[IX["v2"]] = noise.hopper_force
    q[IX["dphi"]] = noise.torque
    q[IFC] = q[IFS] = noise.unbalance
    q[IB] = noise.bias
    return np.diag(q)


# Pade(13) coefficients of the scaling-and-squaring matrix exponential (Higham 2005, eq. (2.3))
_PADE13 = np.array([64764752532480000., 32382376266240000., 7771770303897600., 1187353796428800.,
                    129060195264000., 10559470521600., 670442572800., 33522128640., 1323241920., 40840800.,
                    960960., 16380., 182., 1.])


def _expm(A, b):
    """Matrix exponential by scaling and squaring with the degree-13 Pade approximant.

    N. J. Higham, "The scaling and squaring method for the matrix exponential
    revisited", SIAM J. Matrix Anal. Appl. 26(4), 1179-1193, 2005 (theta_13 = 5.37).
    Plain numpy: a few dozen products of matrices of a few dozen rows take microseconds,
    where compiling them took seconds on a user's first run.
    """
    n = A.shape[0]
    norm = float(np.max(np.sum(np.abs(A), axis=0)))
    s = 0
    if norm > 5.371920351148152:
        s = int(np.ceil(np.log2(norm / 5.371920351148152)))
    X = A / (2.0 ** s)
    eye = np.eye(n)
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X2 @ X4
    U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2) + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * eye)
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 + b[0] * eye
    E = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        E = E @ E
    return E


def discretise(A: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order discretisation: ``F = expm(A dt)`` and Van Loan's ``Q``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Continuous system matrix [s^-1].
    Qc : ndarray, shape (n, n)
        Continuous white-noise density.
    dt : float
        Sample interval [s].

    Returns
    -------
    (F, Q) : ndarrays, shape (n, n)

    Notes
    -----
    Van Loan [1]: ``M = [[-A, Qc], [0, A^T]] h``, ``expm(M) = [[., M12], [0, M22]]``,
    ``F_h = M22^T``, ``Q_h = F_h M12`` (= integral of expm(A s) Qc expm(A s)^T ds over [0, h]),
    on a step ``h = dt / 2^k`` with ``|A| h < 1`` (``expm(-A h)`` overflows for stiff
    contact laws otherwise), then doubled k times: ``Q_2h = Q_h + F_h Q_h F_h^T``,
    ``F_2h = F_h^2`` (exact).
    """
    n = A.shape[0]
    norm = float(np.max(np.sum(np.abs(A), axis=0)))
    k = max(0, int(np.ceil(np.log2(max(norm * dt, 1e-300)))) + 1)
    h = dt / 2.0**k
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    E = _expm(np.ascontiguousarray(M * h), _PADE13)
    F = E[n:, n:].T            # F = expm(A h)
    Q = F @ E[:n, n:]          # Q = F M12
    for _ in range(k):
        Q = Q + F @ Q @ F.T
        F = F @ F
    Q = 0.5 * (Q + Q.T)
    return F, Q


def build(packed: np.ndarray, dt: float, g: float, sensor_height: float, channels=("acc_lat",),
          noise: ProcessNoise | None = None, contact_slope: float | None = None) -> StateSpace:
    """The filter model at one sample interval: continuous and discrete matrices and measurement rows.

    Parameters
    ----------
    packed : ndarray
        Packed model parameters (:func:`feedmix.dynamics.pack`).
    dt : float
        Sample interval of the log [s].
    g : float
        Gravitational acceleration [m s^-2].
    sensor_height : float
        Hopper accelerometer height above the centre of mass [m].
    channels : sequence of str
        Measurement channels (:data:`CHANNELS`).
    noise : ProcessNoise, optional
        Process-noise densities; defaults of :class:`ProcessNoise`.
    contact_slope : float, optional
        Linearised contact slope [N s m^-1] (see :func:`continuous_matrix`).
    """
    noise = noise or ProcessNoise()
    A = continuous_matrix(packed, contact_slope)
    Qc = noise_density(noise)
    F, Q = discretise(A, Qc, dt)
    H = measurement_rows(A, g, sensor_height, channels)
    return StateSpace(A=A, Qc=Qc, F=F, Q=Q, H=H, channels=tuple(channels), dt=dt,
                      omega=float(packed[dyn.OMEGA]), packed=packed.copy())


def lightly_damped_modes(A: np.ndarray, zeta_max: float = 0.05) -> np.ndarray:
    """Natural frequencies [rad s^-1] of the mechanical modes with damping ratio below ``zeta_max``.

    Used by the auger-speed search to skip structural resonances (the
    ``paper`` model's angular mode is undamped, at sqrt(C_K / I2) = 19.4 rad/s).
    """
    ev = np.linalg.eigvals(A[MECH, MECH])
    ev = ev[ev.imag > 1e-9]
    wn = np.abs(ev)
    zeta = -ev.real / np.maximum(wn, 1e-300)
    return np.sort(wn[zeta < zeta_max])


def _wheel_mixing() -> np.ndarray:
    """M with x = M x_M: x1 = sum + diff, x3 = sum - diff (positions and velocities)."""
    M = np.eye(N_X)
    for a, b in ((IX["x1"], IX["x3"]), (IX["v1"], IX["v3"])):
        M[a, a], M[a, b] = 1.0, 1.0
        M[b, a], M[b, b] = 1.0, -1.0
    return M


def with_stationary_difference(P: np.ndarray, A: np.ndarray, Qc: np.ndarray) -> np.ndarray:
    """P with its wheel-difference block replaced by that mode's stationary covariance.

    The accelerometer never sees the wheels' antisymmetric motion ((x1 - x3) / 2
    and its rate): the model is symmetric, so that mode is driven only by the
    process noise and decays (about -14 and -700 s^-1 for the ``paper`` model).
    Its stationary covariance, from ``A_d P + P A_d^T + Qc_d = 0``, is its
    correct prior; a broad prior instead would leave seconds of huge wheel
    velocity variance that the slip-power expectation would count.
    """
    from scipy.linalg import solve_continuous_lyapunov

    M = _wheel_mixing()
    Mi = np.linalg.inv(M)
    d = [IX["x3"], IX["v3"]]  # diff coordinates in M coordinates
    AM = Mi @ A @ M
    QM = Mi @ Qc @ Mi.T
    Pd = solve_continuous_lyapunov(AM[np.ix_(d, d)], -QM[np.ix_(d, d)])
    PM = Mi @ P @ Mi.T
    PM[d, :] = 0.0
    PM[:, d] = 0.0
    PM[np.ix_(d, d)] = 0.5 * (Pd + Pd.T)
    out = M @ PM @ M.T
    return 0.5 * (out + out.T)


def filter_coordinates(P0: np.ndarray, whiten: bool = True) -> np.ndarray:
    """Coordinates the filter runs in: wheel sums and differences, scaled to the prior's spread.

    Parameters
    ----------
    P0 : ndarray, shape (11, 11)
        Prior covariance of the state, in the units of :data:`STATE_UNITS`.

    Returns
    -------
    ndarray, shape (11, 11)
        ``T`` with ``x = T x~``.  The model is symmetric in the two wheels, so
        the accelerometer sees their common motion and never their
        difference; in x1, x3 coordinates that makes the covariance nearly
        singular (filterpy's smoother then loses about 1e-3 relative,
        measured against a long-double run).  In sum/difference coordinates
        the two decouple; each new coordinate is scaled to unit prior spread
        and, with ``whiten``, the prior's correlations are factored out
        (Cholesky), so the prior covariance is the identity.
    whiten : bool
        Factor out the prior's correlations as well.
    """
    M = _wheel_mixing()
    Mi = np.linalg.inv(M)
    PM = Mi @ P0 @ Mi.T
    spread = np.sqrt(np.diag(PM))
    if whiten:
        # Cholesky factor of the prior in scaled sum/difference coordinates: the prior becomes I
        C = PM / np.outer(spread, spread)
        try:
            return M @ (spread[:, None] * np.linalg.cholesky(0.5 * (C + C.T)))
        except np.linalg.LinAlgError:
            pass
    return M * spread[None, :]


@numba.njit(cache=True)
def _noise_shaped_bins(omega, lo, width, dt, tau, out):
    """Bin index per step whose speed's integrated phase follows ``omega``'s (first-order noise shaping)."""
    e = 0.0  # phase error [rad]: integral of (omega - bin speed)
    nb = 0
    for k in range(omega.shape[0]):
        target = omega[k] + e / tau
        b = int(np.floor((target - lo) / width + 0.5))
        if b < 0:
            b = 0
        out[k] = b
        if b > nb:
            nb = b
        e += (omega[k] - (lo + b * width)) * dt
    return nb + 1


def speed_bins(omega: np.ndarray, dt: float, rel_width: float = 5e-4, tau: float = 1.0):
    """Quantise a speed track to bins so that the filter's harmonic phase follows the track's.

    Parameters
    ----------
    omega : ndarray, shape (N,)
        Speed per step [rad s^-1].
    dt : float
        Step [s].
    rel_width : float
        Bin width relative to the median speed [-].
    tau : float
        Time constant of the phase-error loop [s]: the phase error stays
        within about ``width * tau`` [rad].

    Returns
    -------
    (ndarray, ndarray)
        Bin speeds [rad s^-1] and the bin index per step.

    Notes
    -----
    A first-order noise-shaping (sigma-delta) quantiser: each step takes the
    bin nearest to the speed plus the accumulated phase error over ``tau``,
    so the error of the integrated phase is bounded instead of growing with
    the log's length (e.g. Schreier & Temes, *Understanding Delta-Sigma Data
    Converters*, 2005, ch. 2).
    """
    omega = np.ascontiguousarray(omega, dtype=float)
    width = max(rel_width * float(np.median(omega)), 1e-12)
    lo = float(np.min(omega)) - 2 * width
    idx = np.empty(len(omega), dtype=np.int64)
    _noise_shaped_bins(omega, lo, width, dt, tau, idx)
    used, inv = np.unique(idx, return_inverse=True)
    return lo + used * width, inv.astype(np.int64)


def build_bank(packed: np.ndarray, dt: float, g: float, sensor_height: float, channels, noise: ProcessNoise,
               combos) -> tuple[np.ndarray, np.ndarray, np.ndarray, StateSpace]:
    """A bank of discrete models, one per (speed [rad s^-1], contact slope [N s m^-1], unbalance density [N^2 s^-1]).

    Returns ``(F, Q, H, first)``: transitions and process-noise covariances of shape
    (B, 11, 11), the measurement rows (the same for all: they do not depend on
    the speed, the contact slope or the noise) and the first model's :class:`StateSpace`.

    Notes
    -----
    The speed enters ``F`` only through the harmonic block, exactly the rotation
    by ``omega dt``, and through the response of the mechanics to the force over
    one step, ``F[mech, harmonic]``, which is smooth in omega: it is interpolated
    quadratically from exact discretisations at the median speed and 1 % either
    side (the error is of order ((omega - omega_0) dt)^3, below 1e-9 relative for
    speeds within 10 % at 50 Hz).  ``Q`` is taken at the median speed: its
    dependence on omega is of relative order (omega dt)^2 in terms of order
    q dt^3.
    """
    combos = [tuple(map(float, c)) for c in combos]
    F = np.empty((len(combos), N_X, N_X))
    Q = np.empty_like(F)
    first = None
    cache = {}
    speeds = np.array([c[0] for c in combos])
    w0 = float(np.median(speeds))
    dw = 0.01 * max(w0, 1e-3)
    h = [IFC, IFS]
    for i, (w, slope, q_unb) in enumerate(combos):
        key = (slope, q_unb)
        if key not in cache:
            nz = dataclasses.replace(noise, unbalance=q_unb)
            ms = []
            for ww in (w0 - dw, w0, w0 + dw):
                p = packed.copy()
                p[dyn.OMEGA] = ww
                ms.append(build(p, dt, g, sensor_height, channels, nz, contact_slope=slope))
            cache[key] = ms
        lo, mid, hi = cache[key]
        first = first or mid
        u = (w - w0) / dw
        Fi = mid.F.copy()
        # quadratic (Lagrange) interpolation of the mechanics' response to the force over a step
        Fi[:, h] = (0.5 * u * (u - 1) * lo.F[:, h] + (1 - u * u) * mid.F[:, h] + 0.5 * u * (u + 1) * hi.F[:, h])
        c, s_ = np.cos(w * dt), np.sin(w * dt)
        Fi[np.ix_(h, h)] = [[c, -s_], [s_, c]]    # f_c' = -omega f_s, f_s' = omega f_c, exactly
        F[i], Q[i] = Fi, mid.Q
    return F, Q, first.H, first
