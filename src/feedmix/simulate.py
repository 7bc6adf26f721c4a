"""The integrator of the mixer model and its result object.

:func:`simulate` integrates any model variant and contact law
(:mod:`feedmix.dynamics`) from any initial state over any duration and
samples displacements, velocities, accelerations and slip powers at a
requested rate.

How it is fast
--------------
* A compiled (Numba) classical Runge-Kutta kernel with a fixed step ``h``
  that divides the forcing period ``T = 2 pi / omega`` exactly, bounded by
  ``max_step`` and by the stability limit ``2 / rho`` of RK4, ``rho`` the
  spectral radius of the equations linearised at rest (the 26 kg wheels on
  an 18.5 kN s/m friction law give rho of about 700 s^-1).
* The periodic steady state.  With constant parameters the forcing is
  T-periodic and the friction damps every lateral mode, so the state
  after each period converges geometrically to a periodic orbit (slowest
  mode about -0.35 s^-1, a factor of about 0.5 per period at 3.14 rad/s).
  The integration goes on period by period until the state at the end of a
  period matches its start to ``periodic_tol`` (relative to the period's
  amplitude of each state) and the slip energy of the period matches the
  previous one; from then on the remaining time is the converged period
  repeated: states by interpolation in it, slip energy as whole periods
  plus a part.  The error this adds is of order ``periodic_tol``.  For the
  ``paper`` model the angle phi is linear, undamped and decoupled, so it
  is not periodic (it keeps its free oscillation at omega_n); there it is
  taken from its exact closed form (:func:`feedmix.dynamics.phi_closed_form`).
  ``method="transient"`` switches the shortcut off (integrates every step).
* Laws with internal states (``tyre``) carry them after the slip energies
  (:func:`feedmix.dynamics.n_state`); :func:`periodic_orbit` finds their
  steady state by Newton shooting on the half period with the orbit's
  symmetry, starting from the linear steady state (:func:`_symmetric_orbit`).

Examples
--------
>>> from feedmix.params import MixerParams
>>> res = simulate(MixerParams(), "baseline", duration=4.0, rate=50.0)
>>> res.to_pandas().shape
(201, 17)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np
import pandas as pd

from . import __version__
from . import dynamics as dyn
from .designs import Design, get_design, net_unbalance
from .errors import ParameterError, SimulationError
from .params import MixerParams
from .laws import get_law
from .wear import wear_work

#: Output columns of :meth:`SimulationResult.to_pandas` with their units.
COLUMNS = {
    "t": "s",
    "x1": "m", "x2": "m", "x3": "m", "phi": "rad",
    "v1": "m s^-1", "v2": "m s^-1", "v3": "m s^-1", "dphi": "rad s^-1",
    "a1": "m s^-2", "a2": "m s^-2", "a3": "m s^-2", "ddphi": "rad s^-2",
    "slip_power_1": "W", "slip_power_3": "W",
    "slip_energy_1": "J", "slip_energy_3": "J",
    # stateful contact laws only (``tyre``): the tyre force on the hub, the patch's lateral
    # position and slip velocity, and the energy dissipated by the tyre's lateral damping
    "tyre_force_1": "N", "tyre_force_3": "N", "patch_position_1": "m", "patch_position_3": "m",
    "patch_slip_velocity_1": "m s^-1", "patch_slip_velocity_3": "m s^-1",
    "tyre_damping_energy_1": "J", "tyre_damping_energy_3": "J",
}

METHODS = ("auto", "transient")

#: Most samples one simulation returns: 10 M rows of the 17 float64 columns above are 1.4 GB, plus copies.
MAX_SAMPLES = 10_000_000
#: Longest simulated span [s] (7 days): the transient method integrates every 1 ms step of it.
MAX_DURATION = 7 * 86400.0


def check_size(duration: float, rate: float, keys=("duration", "rate")) -> None:
    """Refuse a simulation of more than :data:`MAX_SAMPLES` samples or :data:`MAX_DURATION`, before allocating.

    ``keys`` name the duration [s] and the rate [Hz] in the message (an option or a config key).
    """
    if duration > MAX_DURATION:
        raise ParameterError(f"{keys[0]} = {duration:g} s is longer than the {MAX_DURATION:g} s (7 days) one "
                             "simulation may span")
    if not duration * rate >= 1:  # (also NaN) a rate of 1e-300 Hz: no second sample, a singular fit later
        raise ParameterError(f"{keys[0]} = {duration:g} s at {keys[1]} = {rate:g} Hz is fewer than 2 samples; "
                             "raise the rate or the duration")
    if duration * rate + 1 > MAX_SAMPLES:
        raise ParameterError(f"{keys[0]} = {duration:g} s at {keys[1]} = {rate:g} Hz is {duration * rate:.3g} "
                             f"samples; at most {MAX_SAMPLES:,} (shorten it or lower the rate)")

# RK4's stability region reaches about -2.79 on the real axis and +-2.83i on
# the imaginary one; 2.0 keeps a margin for the nonlinear contact laws.
_RK4_STABLE_HRHO = 2.0


@numba.njit(cache=True)
def _rk4_steps(t0, y0, h, n, p, ys, fs):
    """Integrate n RK4 steps of size h from (t0, y0); store states and slopes at every node."""
    m = y0.shape[0]
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    tmp = np.empty(m)
    y = y0.copy()
    for i in range(n):
        t = t0 + i * h
        dyn.rhs_into(t, y, p, k1)
        ys[i, :] = y
        fs[i, :] = k1
        for j in range(m):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        dyn.rhs_into(t + 0.5 * h, tmp, p, k2)
        for j in range(m):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        dyn.rhs_into(t + 0.5 * h, tmp, p, k3)
        for j in range(m):
            tmp[j] = y[j] + h * k3[j]
        dyn.rhs_into(t + h, tmp, p, k4)
        for j in range(m):
            y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    dyn.rhs_into(t0 + n * h, y, p, k1)
    ys[n, :] = y
    fs[n, :] = k1


@numba.njit(cache=True)
def _hermite_into(tq, node0, h, ys, fs, out):
    """Cubic Hermite interpolation on uniform nodes ``node0 + i h`` (values ``ys``, slopes ``fs``) at ``tq``."""
    last = ys.shape[0] - 2
    for k in range(tq.shape[0]):
        x = (tq[k] - node0) / h
        i = min(max(int(math.floor(x)), 0), last)
        s = x - i
        h00 = (1.0 + 2.0 * s) * (1.0 - s) ** 2
        h10 = s * (1.0 - s) ** 2 * h
        h01 = s * s * (3.0 - 2.0 * s)
        h11 = s * s * (s - 1.0) * h
        for j in range(ys.shape[1]):
            out[k, j] = h00 * ys[i, j] + h10 * fs[i, j] + h01 * ys[i + 1, j] + h11 * fs[i + 1, j]


@numba.njit(cache=True)
def _rhs_samples(t, states, p, out):
    """Evaluate the right-hand side at every sample (rows of ``states``)."""
    for k in range(t.shape[0]):
        dyn.rhs_into(t[k], states[k], p, out[k])


def _hermite(tq, t_nodes, ys, fs):
    out = np.empty((len(tq), ys.shape[1]))
    _hermite_into(np.ascontiguousarray(tq, dtype=float), t_nodes[0], t_nodes[1] - t_nodes[0], ys, fs, out)
    return out


@dataclass
class SimulationResult:
    """Sampled solution of one simulation.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    states : ndarray, shape (n, 10) or (n, 14)
        x1, x2, x3 [m], phi [rad], v1, v2, v3 [m s^-1], dphi [rad s^-1],
        cumulative slip energies E1, E3 [J] since the start; with the ``tyre``
        law also the patch positions p1, p3 [m] and the tyre damping energies
        D1, D3 [J] (:data:`feedmix.dynamics.TYRE_STATE_NAMES`).
    accelerations : ndarray, shape (n, 4)
        a1, a2, a3 [m s^-2], ddphi [rad s^-2].
    slip_power : ndarray, shape (n, 2)
        Slip power of wheels 1 and 3 [W].
    slip_energy : ndarray, shape (2,)
        Slip energy of wheels 1 and 3 over the whole duration [J]
        (exact end value, independent of the sample rate).
    final_state : ndarray, shape (10,) or (14,)
        State at the end of the duration (to chain simulations).
    meta : dict
        Model, contact law, design, parameters, method, step, the time
        from which the periodic steady state was used (``periodic_from``), and
        ``warnings``: why the result may not be physical (negative slip power,
        a response outside the contact law's valid range); empty when none.
    tyre_force : ndarray, shape (n, 2), optional
        With the ``tyre`` law: the lateral force of tyres 1 and 3 on their hubs [N].
    """

    t: np.ndarray
    states: np.ndarray
    accelerations: np.ndarray
    slip_power: np.ndarray
    slip_energy: np.ndarray
    final_state: np.ndarray
    meta: dict = field(default_factory=dict)
    tyre_force: np.ndarray | None = None
    patch_slip_velocity: np.ndarray | None = None

    @property
    def warnings(self) -> list[str]:
        """Why the result may not be physical (``meta["warnings"]``); empty when none."""
        return list(self.meta.get("warnings", []))

    def to_pandas(self) -> pd.DataFrame:
        """One row per sample with the columns of :data:`COLUMNS` (SI units; ``tyre_*``/``patch_*`` with ``tyre``)."""
        data = {"t": self.t}
        for i, name in enumerate(dyn.STATE_NAMES[:8]):
            data[name] = self.states[:, i]
        for i, name in enumerate(("a1", "a2", "a3", "ddphi")):
            data[name] = self.accelerations[:, i]
        data["slip_power_1"] = self.slip_power[:, 0]
        data["slip_power_3"] = self.slip_power[:, 1]
        data["slip_energy_1"] = self.states[:, 8]
        data["slip_energy_3"] = self.states[:, 9]
        if self.tyre_force is not None:
            for k, wheel in enumerate((1, 3)):
                data[f"tyre_force_{wheel}"] = self.tyre_force[:, k]
            for k, wheel in enumerate((1, 3)):
                data[f"patch_position_{wheel}"] = self.states[:, dyn.IP1 + k]
            for k, wheel in enumerate((1, 3)):
                data[f"patch_slip_velocity_{wheel}"] = self.patch_slip_velocity[:, k]
            for k, wheel in enumerate((1, 3)):
                data[f"tyre_damping_energy_{wheel}"] = self.states[:, dyn.ID1 + k]
        return pd.DataFrame(data)


def tyre_force(states: np.ndarray, t: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """Lateral tyre force on the hubs of wheels 1 and 3 [N] along sampled states (``tyre`` law), shape (n, 2).

    Parameters
    ----------
    states : ndarray, shape (n, 14)
        Sampled states with the patch positions.
    t : ndarray, shape (n,)
        Sample times [s] (the wheel load follows the ramps of ``packed``).
    packed : ndarray
        Packed parameters (:func:`feedmix.dynamics.pack`) with the ``tyre`` law.
    """
    out = np.empty((len(t), 2))
    _tyre_forces(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(states), packed, out)
    return out


@numba.njit(cache=True)
def _tyre_forces(t, states, p, out):
    for i in range(t.shape[0]):
        dt = t[i] - p[dyn.T0]
        wl = p[dyn.TN] + p[dyn.TN_RATE] * dt
        fk = p[dyn.FK] + p[dyn.FK_RATE] * dt
        c_alpha = p[dyn.TCC] * wl
        k_t = c_alpha / p[dyn.TSIG]
        for j in range(2):
            x = states[i, 2 * j]
            v = states[i, 4 + 2 * j]
            f, _ = dyn.tyre_patch(x - states[i, dyn.IP1 + j], v, fk, c_alpha, k_t, p[dyn.TC], p[dyn.TA] / p[dyn.TSIG],
                                  p[dyn.TV])
            out[i, j] = -f


def check_result(states: np.ndarray, slip_power: np.ndarray, slip_energy: np.ndarray, law: dyn.ContactLaw) -> list:
    """Warnings for a simulated response the contact law does not describe physically.

    * slip power below zero: the law gives energy to the motion (the sine law beyond
      |v| = pi / kv, where sin turns negative; e.g. ``paper-eq7``'s metre-sized response);
    * a negative total slip energy;
    * a wheel velocity beyond the law's monotonic range (:attr:`ContactLaw.monotonic_limit`:
      the sine law's friction falls off beyond pi/2 v_ref, no friction law does that).

    Parameters
    ----------
    states : ndarray, shape (n, >= 8)
        Sampled states (SI units).
    slip_power : ndarray, shape (n, 2)
        Slip power of wheels 1 and 3 [W].
    slip_energy : ndarray, shape (2,)
        Slip energy over the run [J].
    law : ContactLaw
        The contact law used.

    Returns
    -------
    list of str
        One sentence per problem found; empty when none.
    """
    out = []
    scale = float(np.max(np.abs(slip_power))) if slip_power.size else 0.0
    # 1e-9 of the largest power (and 1e-9 W) is rounding, not physics (a stuck tyre's u is ~1e-16 m/s)
    low = float(np.min(slip_power)) if slip_power.size else 0.0
    if low < -(1e-9 * scale + 1e-9):
        wheel, k = np.unravel_index(int(np.argmin(slip_power)), slip_power.shape)
        out.append(f"slip power goes negative (down to {low:.4g} W): the {law.name} contact law gives energy to "
                   "the motion there, so the slip energy is not a dissipated energy; the response is outside the "
                   "law's valid range")
    for j, e in zip((1, 3), slip_energy):
        if e < -1e-9 * max(1.0, abs(e)):
            out.append(f"slip energy of wheel {j} is negative ({e / 1e3:.4g} kJ): not a dissipated energy")
    vmax = float(np.max(np.abs(states[:, [4, 6]]))) if len(states) else 0.0
    if vmax > law.monotonic_limit:
        out.append(f"wheel velocity reaches {vmax:.3g} m/s, beyond the {law.name} law's monotonic range "
                   f"{law.monotonic_limit:.3g} m/s, where its friction force falls off with speed: not physical")
    return out


def step_size(packed: np.ndarray, chunk: float, max_step: float, jac: np.ndarray | None = None) -> tuple[float, int]:
    """Step [s] and steps per chunk: ``chunk / n`` no larger than ``max_step`` or the RK4 stability limit.

    ``jac``: the Jacobian at rest (:func:`feedmix.dynamics.linear_jacobian`) when already computed.
    """
    rho = dyn.linear_spectral_radius(packed) if jac is None else float(np.max(np.abs(np.linalg.eigvals(jac))))
    h_max = min(max_step, _RK4_STABLE_HRHO / rho) if rho > 0 else max_step
    n = max(1, math.ceil(chunk / h_max - 1e-9))
    return chunk / n, n


def simulate(params: MixerParams, design: Design | str, model: str = "paper", contact: str = "sine",
             duration: float = 20.0, rate: float = 100.0, y0=None, t0: float = 0.0, method: str = "auto",
             max_step: float = 1e-3, periodic_tol: float = 1e-10, rates: dict | None = None) -> SimulationResult:
    """Integrate the mixer model and sample the solution.

    Parameters
    ----------
    params : MixerParams
        Physical parameters.
    design : Design or str
        Auger design, or the name of a built-in one.
    model : str
        Model variant, one of :data:`feedmix.dynamics.MODELS`.
    contact : str
        Contact law, one of :data:`feedmix.dynamics.CONTACT_LAWS`.
    duration : float
        Simulated time span [s], > 0.
    rate : float
        Output sample rate [Hz]; samples at ``t0 + k / rate`` up to ``t0 + duration``.
    y0 : array_like, optional
        Initial state: 8 values (x1, x2, x3, phi, v1, v2, v3, dphi) in SI
        units, or 10 with the slip energies; rest when omitted.
    t0 : float
        Start time [s]; the forcing phase is ``omega t``, so chained
        simulations stay in phase.
    method : {"auto", "transient"}
        ``auto`` uses the periodic steady state once reached (module docstring).
    max_step : float
        Largest integration step [s].
    periodic_tol : float
        Relative tolerance of the periodic-steady-state test.
    rates : dict, optional
        Linear parameter ramps (:func:`feedmix.dynamics.pack`); a ramp
        disables the periodic shortcut.

    Returns
    -------
    SimulationResult
    """
    started = time.perf_counter()
    if isinstance(design, str):
        design = get_design(design)
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; known methods: {', '.join(METHODS)}")
    if not (duration > 0 and math.isfinite(duration)):
        raise ParameterError(f"duration must be a finite number of seconds > 0, got {duration!r}")
    if not (rate > 0 and math.isfinite(rate)):
        raise ParameterError(f"rate must be a finite number of Hz > 0, got {rate!r}")
    if not max_step > 0:
        raise ParameterError(f"max_step must be > 0 s, got {max_step!r}")
    check_size(duration, rate)
    r_net, phase_net = net_unbalance(design)
    packed = dyn.pack(params, r_net, phase_net, model, contact, rates=rates, t0=t0)
    n_state = dyn.n_state(contact)
    y = np.zeros(n_state)
    if y0 is not None:
        y0 = np.asarray(y0, dtype=float).ravel()
        sizes = sorted({8, 10, n_state})
        if y0.size not in sizes or not np.all(np.isfinite(y0)):
            raise ParameterError(f"initial state must hold {' or '.join(map(str, sizes))} finite numbers, "
                                 f"got {y0.size}")
        y[: y0.size] = y0
    y_start = y.copy()
    ramped = bool(rates) and any(v != 0.0 for v in rates.values())
    chunk = 2 * math.pi / params.omega if params.omega > 0 else 1.0
    h, n = step_size(packed, chunk, max_step)
    # the angle of the decoupled models has an exact form (used when the shortcut is on)
    closed_phi = (model in dyn.DECOUPLED_ANGLE and not ramped
                  and abs(params.C_K - params.I2 * params.omega**2) > 1e-6 * params.C_K)
    periodic_ok = method == "auto" and not ramped
    check = [i for i in dyn.dynamic_states(contact) if not (closed_phi and i in (3, 7))]
    energies = dyn.energy_states(contact)

    t_end = t0 + duration
    n_samples = int(math.floor(duration * rate * (1 + 1e-12))) + 1
    t_samples = t0 + np.arange(n_samples) / rate
    out = np.empty((n_samples, n_state))
    filled = 0
    ys = np.empty((n + 1, n_state))
    fs = np.empty((n + 1, n_state))
    t_chunk = t0
    prev_e = None
    periodic_from = None
    while t_end - t_chunk > 1e-12 * max(1.0, abs(t_end)):
        remaining = t_end - t_chunk
        if remaining < chunk * (1 - 1e-12):
            m_steps = max(1, math.ceil(remaining / h - 1e-9))
            hh = remaining / m_steps
        else:
            m_steps, hh = n, h
        _rk4_steps(t_chunk, y, hh, m_steps, packed, ys, fs)
        if not np.all(np.isfinite(ys[m_steps])):
            raise SimulationError(f"the integration diverged at t = {t_chunk:.3f} s (model {model!r}, "
                                  f"contact {contact!r}); check the parameters")
        nodes = t_chunk + hh * np.arange(m_steps + 1)
        t_next = t_chunk + m_steps * hh
        last = t_next >= t_end - 1e-12 * max(1.0, abs(t_end))
        sel_end = np.searchsorted(t_samples, t_next + (1e-9 * hh if last else -1e-9 * hh), side="left")
        if sel_end > filled:
            out[filled:sel_end] = _hermite(t_samples[filled:sel_end], nodes, ys[: m_steps + 1], fs[: m_steps + 1])
            filled = sel_end
        y_new = ys[m_steps].copy()
        if periodic_ok and m_steps == n:
            e_period = y_new[energies] - y[energies]
            amp = np.max(np.abs(ys[: n + 1, check]), axis=0)
            # relative to each state's amplitude over the period, with absolute floors far below
            # any physical resolution (1e-13 m or m/s, 1e-9 J) for states that have decayed to rest
            same_state = np.all(np.abs(y_new[check] - y[check]) <= periodic_tol * amp + 1e-13)
            same_energy = prev_e is not None and np.all(
                np.abs(e_period - prev_e) <= periodic_tol * np.abs(e_period) + 1e-9)
            prev_e = e_period
            if same_state and same_energy and not last:
                periodic_from = t_next
                _orbit_into(t_samples[filled:], out[filled:], t_chunk, chunk, ys[: n + 1], fs[: n + 1], h, energies)
                y = _orbit_into(np.array([t_end]), np.empty((1, n_state)), t_chunk, chunk,
                                ys[: n + 1], fs[: n + 1], h, energies)[0]
                filled = n_samples
                break
        y = y_new
        t_chunk = t_next
    if filled < n_samples:  # a last sample that rounding left out
        out[filled:] = y
    final = y.copy()
    if closed_phi:
        phi0, dphi0 = y_start[3], y_start[7]
        out[:, 3], out[:, 7] = dyn.phi_closed_form(t_samples, packed, phi0, dphi0, t0)
        fphi, fdphi = dyn.phi_closed_form(np.array([t_end]), packed, phi0, dphi0, t0)
        final[3], final[7] = fphi[0], fdphi[0]
    deriv = np.empty((n_samples, n_state))
    _rhs_samples(t_samples, out, packed, deriv)
    law = dyn.ContactLaw.from_params(params, contact)
    slip_energy = final[8:10].copy()
    warnings = check_result(out, deriv[:, 8:10], slip_energy, law)
    forces = slips = None
    if law.stateful:
        forces = tyre_force(out, t_samples, packed)
        slips = deriv[:, [dyn.IP1, dyn.IP3]]
    meta = {
        "model": model, "contact": contact, "design": design.name,
        "windings": [vars(w) for w in design.windings], "r_net": r_net, "phase_net": phase_net,
        "params": params.to_dict(), "method": method, "step": h, "periodic_from": periodic_from,
        "phi_closed_form": closed_phi, "duration": duration, "rate": rate, "t0": t0,
        "feedmix_version": __version__, "wall_time": time.perf_counter() - started, "warnings": warnings,
    }
    return SimulationResult(
        t=t_samples, states=out, accelerations=deriv[:, 4:8], slip_power=deriv[:, 8:10],
        slip_energy=slip_energy, final_state=final, meta=meta, tyre_force=forces, patch_slip_velocity=slips)


def _orbit_into(tq, out, t_start, period, ys, fs, h, energies):
    """States on the converged period (nodes from ``t_start``), energies continued by whole periods."""
    if len(tq) == 0:
        return out
    k, tau = np.divmod(np.asarray(tq, dtype=float) - t_start, period)
    _hermite_into(np.minimum(tau, h * (len(ys) - 1)), 0.0, h, ys, fs, out)
    out[:, energies] += k[:, None] * (ys[-1, energies] - ys[0, energies])
    return out


@dataclass
class PeriodicOrbit:
    """The periodic steady state of one parameter set: one forcing period on the RK4 grid.

    Attributes
    ----------
    period : float
        Forcing period 2 pi / omega [s] (1 s when there is no forcing).
    h : float
        Step of the grid [s].
    states : ndarray, shape (n + 1, 10) or (n + 1, 14)
        States at the grid nodes; the energy columns start at 0.
    slopes : ndarray, like ``states``
        dy/dt at the nodes (columns 8, 9 are the slip powers [W]).
    iterations : int
        Newton iterations (periods integrated; half periods for the ``tyre`` law) it took.
    """

    period: float
    h: float
    states: np.ndarray
    slopes: np.ndarray
    iterations: int

    @property
    def initial_state(self) -> np.ndarray:
        """The full state at the start of the orbit (energies 0): ``y0`` to continue it with :func:`simulate`."""
        return self.states[0].copy()

    @property
    def mean_slip_power(self) -> np.ndarray:
        """Mean slip power of wheels 1 and 3 over the period [W]."""
        return (self.states[-1, 8:10] - self.states[0, 8:10]) / self.period

    @property
    def mean_damping_power(self) -> np.ndarray:
        """Mean power of the tyres' lateral damping, wheels 1 and 3 [W] (``tyre`` law; zeros otherwise)."""
        if self.states.shape[1] < dyn.N_STATE_TYRE:
            return np.zeros(2)
        return (self.states[-1, [dyn.ID1, dyn.ID3]] - self.states[0, [dyn.ID1, dyn.ID3]]) / self.period

    def mean_power_law(self, exponent: float, p_ref: float) -> np.ndarray:
        """Mean of ``p_ref (P / p_ref)^n`` over the period [W], for wear laws with exponent n != 1.

        The trapezoid rule on the periodic grid converges spectrally; for n = 1
        it is the exact :attr:`mean_slip_power`.
        """
        if exponent == 1.0:
            return self.mean_slip_power
        return np.mean(wear_work(self.slopes[:-1, 8:10], exponent, p_ref), axis=0)


def _monodromy(jac: np.ndarray, period: float) -> np.ndarray:
    """expm(J T) by eigendecomposition (J T has modes near -1400, where scaling-and-squaring is slow)."""
    lam, vec = np.linalg.eig(jac)
    if np.linalg.cond(vec) < 1e8:
        return np.real((vec * np.exp(lam * period)) @ np.linalg.inv(vec))
    from scipy.linalg import expm

    return expm(jac * period)


def periodic_orbit(params: MixerParams, design: Design | str, model: str = "paper", contact: str = "sine",
                   max_step: float = 1e-3, tol: float = 1e-10, max_iter: int = 400) -> PeriodicOrbit:
    """Find the periodic steady state directly, by Newton shooting on the period map.

    With ``Phi`` the map from the state at the start of a period to the state
    at its end, the orbit solves ``Phi(y) = y``.  Newton's step uses the
    monodromy matrix of the equations linearised at rest, ``M = expm(J T)``:

        y <- y + (I - M)^-1 (Phi(y) - y)

    which is exact for the linear part and converges linearly (factor about
    0.1 per period for the paper's baseline, whose sine law is 7 % softer at
    its velocity amplitude than at rest), against about 0.5 per period when
    simply integrating forward.  It costs some 5-12 periods instead of 35,
    and skips the transient, so it gives the steady state only: the
    quasi-static wear shortcut (:mod:`feedmix.dutycycle`).

    A law with internal states (``tyre``) takes :func:`_symmetric_orbit` instead: its stuck
    patch makes ``I - M`` singular.

    Parameters
    ----------
    params, design, model, contact, max_step
        As in :func:`simulate`.
    tol : float
        Relative closure of the orbit (to each state's amplitude) [-].
    max_iter : int
        Iterations before giving up with :class:`SimulationError`.
    """
    if isinstance(design, str):
        design = get_design(design)
    r_net, phase_net = net_unbalance(design)
    packed = dyn.pack(params, r_net, phase_net, model, contact)
    forced = params.omega > 0 and params.m * r_net > 0
    period = 2 * math.pi / params.omega if params.omega > 0 else 1.0
    if contact in dyn.STATEFUL_LAWS:
        return _symmetric_orbit(packed, design, model, contact, params, period, max_step, tol, max_iter, forced)
    h, n = step_size(packed, period, max_step)
    ys = np.zeros((n + 1, dyn.N_STATE))
    fs = np.zeros((n + 1, dyn.N_STATE))
    if not forced:  # the orbit is rest: no slip
        return PeriodicOrbit(period, h, ys, fs, 0)
    shoot = np.linalg.inv(np.eye(8) - _monodromy(dyn.linear_jacobian(packed), period))
    y = np.zeros(dyn.N_STATE)
    newton, last = True, np.inf
    for it in range(1, max_iter + 1):
        _rk4_steps(0.0, y, h, n, packed, ys, fs)
        gap = ys[n, :8] - ys[0, :8]
        amp = np.max(np.abs(ys[:, :8]), axis=0)
        if not np.all(np.isfinite(gap)):
            break
        rel = np.max(np.abs(gap) / (tol * amp + 1e-13))
        if rel <= 1.0:
            return PeriodicOrbit(period, h, ys, fs, it)
        # a contact law far from its linearisation (Coulomb sticking) can stall Newton's
        # step; then fall back to plain forward iteration, which contracts like the decay
        if newton and it > 3 and rel > 0.5 * last:
            newton = False
        last = rel
        y = y.copy()
        y[:8] = y[:8] + shoot @ gap if newton else ys[n, :8]
    raise SimulationError(f"no periodic steady state found for design {design.name!r} (model {model!r}, "
                          f"contact {contact!r}, omega {params.omega:g} rad/s, m {params.m:g} kg) "
                          f"after {max_iter} periods"
                          + ("; with the Coulomb law the wheels stick and the model has no other damping, so a "
                             "free oscillation never dies out: use the transient method"
                             if not get_law(contact).standstill_orbit else ""))


@numba.njit(cache=True)
def _tyre_slope_rows(t, y, p, a0, b0, coef):
    """Tyre terms of the Jacobian at state ``y``, minus their values at rest: ``coef[j, row, (x, p, v)]``.

    With alpha = dF/de, beta = dF/dv of wheel j (:func:`feedmix.dynamics.tyre_patch`):
    v_j' gains -(alpha - a0) / m_j on x_j, +(alpha - a0) / m_j on p_j and -(beta - b0) / m_j
    on v_j (row 0); p_j' = v_j - (F - k e_j) / c the same with c in place of m_j (row 1).
    """
    dt = t - p[dyn.T0]
    wl = p[dyn.TN] + p[dyn.TN_RATE] * dt
    fk = p[dyn.FK] + p[dyn.FK_RATE] * dt
    c_alpha = p[dyn.TCC] * wl
    k_t = c_alpha / p[dyn.TSIG]
    for j in range(2):
        _, dfde, dfdv = dyn._tyre_solve(y[2 * j] - y[dyn.IP1 + j], y[4 + 2 * j], fk, c_alpha, k_t, p[dyn.TC],
                                        p[dyn.TA] / p[dyn.TSIG], p[dyn.TV])
        da = dfde - a0
        db = dfdv - b0
        mass = p[dyn.M1] if j == 0 else p[dyn.M3]
        coef[j, 0, 0] = -da / mass
        coef[j, 0, 1] = da / mass
        coef[j, 0, 2] = -db / mass
        coef[j, 1, 0] = -da / p[dyn.TC]
        coef[j, 1, 1] = da / p[dyn.TC]
        coef[j, 1, 2] = -db / p[dyn.TC]


@numba.njit(cache=True)
def _jac_times(lin, nz, nnz, coef, phi, out):
    """``J(t) phi`` with J = the rest Jacobian (nonzeros ``nz[r, :nnz[r]]`` of row r) plus the tyre rows ``coef``."""
    m = lin.shape[0]
    for r in range(m):
        for c in range(m):
            out[r, c] = 0.0
        for k in range(nnz[r]):  # row r of J times phi, the inner loop over contiguous columns
            q = nz[r, k]
            a = lin[r, q]
            for c in range(m):
                out[r, c] += a * phi[q, c]
    for j in range(2):
        ix = 2 * j
        iv = 4 + 2 * j
        ip = 8 + j
        for c in range(m):
            out[iv, c] += coef[j, 0, 0] * phi[ix, c] + coef[j, 0, 1] * phi[ip, c] + coef[j, 0, 2] * phi[iv, c]
            out[ip, c] += coef[j, 1, 0] * phi[ix, c] + coef[j, 1, 1] * phi[ip, c] + coef[j, 1, 2] * phi[iv, c]


@numba.njit(cache=True)
def _variational_monodromy(ys, h, n, p, lin, a0, b0):
    """Fundamental matrix of the equations linearised along a computed trajectory, over ``n`` steps.

    Heun's method on ``Phi' = J(t) Phi`` on the trajectory's grid, J(t) the rest Jacobian with
    the tyre slopes at the nodes (:func:`_tyre_slope_rows`; exact but for the coupled model's
    cos(phi)).  Second order is enough: Newton only needs the monodromy approximately (an
    error of ~(omega h)^2 = 1e-4 makes each step contract the residual 1e4-fold instead of
    quadratically), and Heun is stable for the stiff wheel modes where RK4 is (h lambda > -2).
    """
    m = lin.shape[0]
    nz = np.zeros((m, m), dtype=np.int64)
    nnz = np.zeros(m, dtype=np.int64)
    for r in range(m):
        for q in range(m):
            if lin[r, q] != 0.0:
                nz[r, nnz[r]] = q
                nnz[r] += 1
    phi = np.eye(m)
    k1 = np.empty((m, m))
    k2 = np.empty((m, m))
    tmp = np.empty((m, m))
    c0 = np.empty((2, 2, 3))
    c1 = np.empty((2, 2, 3))
    _tyre_slope_rows(0.0, ys[0], p, a0, b0, c1)
    for i in range(n):
        c0[:, :, :] = c1
        _tyre_slope_rows((i + 1) * h, ys[i + 1], p, a0, b0, c1)
        _jac_times(lin, nz, nnz, c0, phi, k1)
        for a in range(m):
            for b in range(m):
                tmp[a, b] = phi[a, b] + h * k1[a, b]
        _jac_times(lin, nz, nnz, c1, tmp, k2)
        for a in range(m):
            for b in range(m):
                phi[a, b] += 0.5 * h * (k1[a, b] + k2[a, b])
    return phi


def _symmetric_orbit(packed, design, model, contact, params, period, max_step, tol, max_iter, forced):
    """Periodic orbit of a law with internal states, by shooting on the half period with its symmetry.

    The equations are odd and the forcing changes sign after half a period
    (cos(omega (t + T/2)) = -cos(omega t)), so the orbit the motion settles to
    satisfies ``y(t + T/2) = -y(t)`` in the dynamic states.  Shooting on
    ``r(y) = Phi_{T/2}(y) + y = 0`` rather than ``Phi_T(y) = y`` fixes the stuck
    patch's neutral direction: at standstill in stick any constant patch offset
    is an equilibrium (the period map has an eigenvalue 1 there, I - M is
    singular), while ``I + M_{T/2}`` is not; the symmetric orbit is the one the
    micro-slip centres the patch on.  Newton's first Jacobian is
    ``I + expm(J T/2)`` with the Jacobian J at rest (exact in stick), then
    Broyden's rank-one updates follow the nonlinear (sliding) orbit; if the
    residual stops falling, plain iteration ``y <- -Phi_{T/2}(y)`` takes over.
    The second half of the grid follows from the symmetry.
    """
    idx = dyn.dynamic_states(contact)
    energies = dyn.energy_states(contact)
    n_state = dyn.n_state(contact)
    lin = dyn.linear_jacobian(packed)
    h, n = step_size(packed, period, max_step, lin)
    n = n + (n % 2)  # an even grid: the half period lies on a node
    h = period / n
    half = n // 2
    ys = np.zeros((n + 1, n_state))
    fs = np.zeros((n + 1, n_state))
    if not forced:
        return PeriodicOrbit(period, h, ys, fs, 0)
    eye = np.eye(len(idx))
    y = np.zeros(n_state)
    # start next to the orbit: the linear steady state (for the stuck tyre the orbit up to the
    # micro-slip), not from rest, whose start-up transient breaks the patches loose
    start = dyn.harmonic_response(packed, lin).real
    y[idx] = np.where(np.isfinite(start), start, 0.0)
    law = dyn.ContactLaw.from_packed(packed)
    a0, b0 = law.stiffness(), law.damping()
    newton, last, stall = True, np.inf, 0
    for it in range(1, max_iter + 1):
        _rk4_steps(0.0, y, h, half, packed, ys, fs)
        r = ys[half, idx] + y[idx]
        if not np.all(np.isfinite(r)):
            break
        amp = np.max(np.abs(ys[: half + 1, idx]), axis=0)
        # a patch position is judged against its hub's amplitude: its error acts through e = x - p
        amp[-2:] = np.maximum(amp[-2:], amp[[0, 2]])
        scale = tol * amp + 1e-13
        rel = np.max(np.abs(r) / scale)
        if rel <= 1.0:
            # second half by the symmetry: dynamic states change sign, energies accumulate
            ys[half + 1:, :] = -ys[1: half + 1, :]
            fs[half + 1:, :] = -fs[1: half + 1, :]
            ys[half + 1:, energies] = ys[half, energies] + ys[1: half + 1, energies]
            fs[half + 1:, energies] = fs[1: half + 1, energies]
            return PeriodicOrbit(period, h, ys, fs, it)
        stall = stall + 1 if rel > 0.5 * last else 0
        if stall >= 4:  # Newton does not converge on this (non-smooth) orbit: plain iteration from here
            newton = False
        last = rel
        y = y.copy()
        if newton:
            # Newton with the monodromy of the equations linearised along the trajectory just computed
            jac = eye + _variational_monodromy(ys, h, half, packed, lin, a0, b0)
            y[idx] = y[idx] - np.linalg.solve(jac, r)
        else:
            y[idx] = -ys[half, idx]
    raise SimulationError(f"no periodic steady state found for design {design.name!r} (model {model!r}, "
                          f"contact {contact!r}, omega {params.omega:g} rad/s, m {params.m:g} kg) "
                          f"after {max_iter} half periods")


def simulate_reference(params: MixerParams, design: Design | str, model: str = "paper", contact: str = "sine",
                       duration: float = 20.0, rate: float = 100.0, y0=None, t0: float = 0.0,
                       method: str = "Radau", rtol: float = 1e-10, atol: float = 1e-12):
    """Tight-tolerance reference solve with :func:`scipy.integrate.solve_ivp` and the plain Python RHS.

    For tests and benchmarks.  Returns ``(t, states)`` with states of shape (n, 10) (n, 14 with ``tyre``).
    """
    from scipy.integrate import solve_ivp

    if isinstance(design, str):
        design = get_design(design)
    r_net, phase_net = net_unbalance(design)
    packed = dyn.pack(params, r_net, phase_net, model, contact, t0=t0)
    y = np.zeros(dyn.n_state(contact))
    if y0 is not None:
        y0 = np.asarray(y0, dtype=float).ravel()
        y[: y0.size] = y0
    n_samples = int(math.floor(duration * rate * (1 + 1e-12))) + 1
    t_eval = t0 + np.arange(n_samples) / rate
    scale = np.ones(len(y)) * atol
    scale[dyn.energy_states(contact)] = 1e6 * atol
    sol = solve_ivp(dyn.rhs, (t0, t0 + duration), y, method=method, t_eval=t_eval, rtol=rtol, atol=scale,
                    args=(packed,))
    if not sol.success:
        raise SimulationError(f"reference solve failed: {sol.message}")
    return sol.t, sol.y.T
