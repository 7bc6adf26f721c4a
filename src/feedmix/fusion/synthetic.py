"""Synthetic field logs with known truth: the nonlinear simulator plus a realistic accelerometer.

For tests, benchmarks and examples.  The log follows the field-log schema
(``t`` [s from start], ``acc_lat`` [m s^-2] with NaN where missing,
optional ``omega`` [rad s^-1], ``acc_hub_1``, ``acc_hub_3`` [m s^-2]); the
truth is what :func:`feedmix.simulate.simulate` computed (:func:`synthetic_log`,
stationary) or a fixed-step integration of the same equations with a speed,
load and on/off schedule (:func:`working_day_log`, the working days of
:data:`WORKING_DAYS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import pandas as pd

from .. import dynamics as dyn
from ..designs import Design, get_design, net_unbalance
from ..params import MixerParams
from ..simulate import simulate


@dataclass(frozen=True)
class AccelNoise:
    """A MEMS accelerometer's errors.

    Attributes
    ----------
    density : float
        White-noise density [m s^-2 Hz^-1/2]; 150 ug/sqrt(Hz) by default,
        between a navigation-grade MEMS part (about 25 ug/sqrt(Hz)) and a
        consumer one (about 400 ug/sqrt(Hz)).
    bias : float
        Constant bias [m s^-2] (3 mg).
    quantum : float
        Quantisation step [m s^-2]: 16 bits over +-8 g.
    dropout : float
        Fraction of samples lost at random [-].
    """

    density: float = 150e-6 * 9.80665
    bias: float = 0.03
    quantum: float = 16 * 9.80665 / 65536
    dropout: float = 0.002

    def std(self, rate: float) -> float:
        """White-noise standard deviation at sample rate ``rate`` [Hz]: density * sqrt(rate / 2) [m s^-2]."""
        return self.density * np.sqrt(rate / 2.0)


def measure(true_acc, rate, noise: AccelNoise, rng) -> np.ndarray:
    """Accelerometer reading of a true specific force: bias, white noise, quantisation, dropouts."""
    z = true_acc + noise.bias + rng.normal(0.0, noise.std(rate), size=true_acc.shape)
    if noise.quantum > 0:
        z = np.round(z / noise.quantum) * noise.quantum
    if noise.dropout > 0:
        z[rng.random(z.shape) < noise.dropout] = np.nan
    return z


def synthetic_log(params: MixerParams, design: Design | str, duration: float, rate: float = 100.0,
                  sensor_height: float = 0.5, noise: AccelNoise | None = None, seed: int = 0,
                  model: str = "paper", contact: str = "sine", warmup: float = 10.0,
                  with_omega: bool = False, hubs: bool = False):
    """A field log made by the nonlinear simulator, with its truth.

    Parameters
    ----------
    params : MixerParams
    design : Design or str
    duration : float
        Logged time [s].
    rate : float
        Sample rate [Hz].
    sensor_height : float
        Height of the hopper accelerometer above the centre of mass [m].
    noise : AccelNoise, optional
        Sensor errors (the same for every accelerometer, biases aside).
    seed : int
        Seed of the noise.
    model, contact : str
        Simulator variant.
    warmup : float
        Simulated time before the log starts [s] (the log begins mid-run).
    with_omega : bool
        Add the auger-speed channel ``omega`` (with 0.5 % white noise).
    hubs : bool
        Add wheel-hub lateral accelerometers ``acc_hub_1``, ``acc_hub_3``.

    Returns
    -------
    (DataFrame, dict)
        The log and the truth: ``states`` (the simulator's frame over the log),
        ``slip_energy`` [J] per wheel over the log, ``unbalance_force``
        amplitude [N], ``mR`` [kg m].
    """
    if isinstance(design, str):
        design = get_design(design)
    noise = noise or AccelNoise()
    rng = np.random.default_rng(seed)
    res = simulate(params, design, model=model, contact=contact, duration=warmup + duration, rate=rate)
    df = res.to_pandas()
    i0 = int(round(warmup * rate))
    sim = df.iloc[i0:].reset_index(drop=True)
    true_acc = dyn.hopper_acceleration(sim["a2"].to_numpy(), sim["ddphi"].to_numpy(), sim["phi"].to_numpy(),
                                       sensor_height, params.g)
    log = pd.DataFrame({"t": np.arange(len(sim)) / rate, "acc_lat": measure(true_acc, rate, noise, rng)})
    if with_omega:
        log["omega"] = params.omega * (1 + 0.005 * rng.standard_normal(len(sim)))
    if hubs:
        # the filter has no bias state for the hub channels (their bias is removed upstream)
        hub_noise = AccelNoise(noise.density, 0.0, noise.quantum, noise.dropout)
        log["acc_hub_1"] = measure(sim["a1"].to_numpy(), rate, hub_noise, rng)
        log["acc_hub_3"] = measure(sim["a3"].to_numpy(), rate, hub_noise, rng)
    e = sim[["slip_energy_1", "slip_energy_3"]].to_numpy()
    r_net, _ = net_unbalance(design)
    truth = {"states": sim, "slip_energy": e[-1] - e[0], "unbalance_force": params.m * params.omega**2 * r_net,
             "mR": params.m * r_net, "true_acc_lat": true_acc}
    return log, truth


def write_phyphox_csv(log: pd.DataFrame, path, seed: int = 0) -> int:
    """Write a synthetic log as a phyphox "Acceleration (without g)" CSV (comma, decimal point).

    The phone lies flat, top forward: lateral is -x (phyphox's default mapping in
    :mod:`feedmix.sensors.phyphox`).  Lost samples (NaN) are not written, as phyphox
    writes none; y and z carry 0.02 m/s^2 of seeded noise.  Returns the rows written.

    Parameters
    ----------
    log : DataFrame
        ``t`` [s] and ``acc_lat`` [m s^-2], e.g. from :func:`synthetic_log`.
    path : str or Path
    seed : int
        Seed of the y/z noise.
    """
    from pathlib import Path

    rng = np.random.default_rng(seed)
    keep = np.isfinite(log["acc_lat"].to_numpy())
    t = log["t"].to_numpy()[keep]
    x = -log["acc_lat"].to_numpy()[keep]
    y = 0.02 * rng.standard_normal(keep.sum())
    z = 0.02 * rng.standard_normal(keep.sum())
    lines = ['"Time (s)","Acceleration x (m/s^2)","Acceleration y (m/s^2)","Acceleration z (m/s^2)"']
    lines += [f"{a:.9E},{b:.9E},{c:.9E},{d:.9E}" for a, b, c, d in zip(t, x, y, z)]
    Path(path).write_text("\n".join(lines) + "\n")
    return int(keep.sum())


# ------------------------------------------------------------------------------------- working days

@dataclass(frozen=True)
class Profile:
    """A piecewise-linear time profile: ``value(t)`` through the knots ``(t, value)``, constant outside.

    Attributes
    ----------
    t : tuple of float
        Knot times [s from the start of the log], increasing.
    value : tuple of float
        Values at the knots (unit of the profiled quantity).
    """

    t: tuple
    value: tuple

    def __call__(self, t):
        return np.interp(t, self.t, self.value)

    @classmethod
    def constant(cls, value: float) -> "Profile":
        return cls((0.0,), (float(value),))


@numba.njit(cache=True)
def _rk4_schedule(y, h, n_steps, every, p, omega, theta, amp, t_start, out_y, out_f):
    """RK4 with the auger speed, phase and unbalance (m R) tabulated at half steps; samples every ``every`` steps.

    ``omega[j], theta[j], amp[j]`` hold the values at ``t_start + j h / 2``.  The state may carry a
    contact law's internal states after the ten mechanical and energy states (the tyre law's 14,
    :func:`feedmix.dynamics.n_state`): every loop runs over ``len(y)``.
    """
    n = y.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    q = p.copy()
    phase0 = p[dyn.UPHASE]
    n_out = 0
    for i in range(n_steps + 1):
        t = t_start + i * h
        j = 2 * i
        q[dyn.OMEGA] = omega[j]
        q[dyn.UPHASE] = theta[j] - omega[j] * t + phase0
        q[dyn.UAMP] = amp[j]
        dyn.rhs_into(t, y, q, k1)
        if i % every == 0:
            out_y[n_out, :] = y
            out_f[n_out, :] = k1
            n_out += 1
        if i == n_steps:
            break
        for s in range(n):
            tmp[s] = y[s] + 0.5 * h * k1[s]
        q[dyn.OMEGA] = omega[j + 1]
        q[dyn.UPHASE] = theta[j + 1] - omega[j + 1] * (t + 0.5 * h) + phase0
        q[dyn.UAMP] = amp[j + 1]
        dyn.rhs_into(t + 0.5 * h, tmp, q, k2)
        for s in range(n):
            tmp[s] = y[s] + 0.5 * h * k2[s]
        dyn.rhs_into(t + 0.5 * h, tmp, q, k3)
        for s in range(n):
            tmp[s] = y[s] + h * k3[s]
        q[dyn.OMEGA] = omega[j + 2]
        q[dyn.UPHASE] = theta[j + 2] - omega[j + 2] * (t + h) + phase0
        q[dyn.UAMP] = amp[j + 2]
        dyn.rhs_into(t + h, tmp, q, k4)
        for s in range(n):
            y[s] += h / 6.0 * (k1[s] + 2.0 * k2[s] + 2.0 * k3[s] + k4[s])


def working_day_log(params: MixerParams, design: Design | str, duration: float, rate: float = 50.0,
                    omega: Profile | None = None, mass: Profile | None = None, auger_on: Profile | None = None,
                    sensor_height: float = 0.5, noise: AccelNoise | None = None, seed: int = 0,
                    model: str = "paper", contact: str = "sine", warmup: float = 10.0, with_omega: bool = False,
                    max_step: float = 1e-3):
    """A field log of a non-stationary working day, made by integrating the model, with its truth.

    The auger speed, the mixture mass and the auger's on/off state follow
    time profiles; the unbalance force is ``m(t) R_net omega(t)^2 cos(theta(t))``
    with ``theta = integral of omega`` (eq. (5) of the paper with a slowly
    varying speed; the tangential term ``m R omega'`` is below 1e-3 of it for
    the profiles used here and is left out).

    Parameters
    ----------
    params : MixerParams
        Parameters; ``omega`` and ``m`` are the profiles' defaults.
    design : Design or str
    duration : float
        Logged time [s].
    rate : float
        Sample rate [Hz].
    omega : Profile, optional
        Auger speed [rad s^-1] over log time; constant ``params.omega`` by default.
    mass : Profile, optional
        Mixture mass [kg]; constant ``params.m`` by default.
    auger_on : Profile, optional
        1 where the auger turns, 0 where it is off (values are rounded); on by default.
    sensor_height : float
        Height of the hopper accelerometer above the centre of mass [m].
    noise : AccelNoise, optional
    seed : int
    model, contact : str
        Simulator variant.
    warmup : float
        Simulated time before the log starts, at the profiles' initial values [s].
    with_omega : bool
        Add the ``omega`` channel (the true speed with 0.5 % white noise).
    max_step : float
        Largest integration step [s] (RK4; it must also stay below the stability limit,
        about 2.8 ms for the 26 kg wheels on the friction law).

    Returns
    -------
    (DataFrame, dict)
        The log and the truth: ``states`` (frame of the simulated states,
        accelerations and cumulative slip energies per sample), ``slip_energy``
        [J] per wheel over the log, ``omega``, ``mass``, ``auger_on`` per sample,
        ``unbalance_force`` amplitude per sample [N].
    """
    if isinstance(design, str):
        design = get_design(design)
    noise = noise or AccelNoise()
    omega = omega or Profile.constant(params.omega)
    mass = mass or Profile.constant(params.m)
    auger_on = auger_on or Profile.constant(1.0)
    rng = np.random.default_rng(seed)
    r_net, phase_net = net_unbalance(design)
    packed = dyn.pack(params, r_net, phase_net, model, contact)
    every = max(1, int(np.ceil(1.0 / (rate * max_step))))
    h = 1.0 / (rate * every)
    n_warm = int(round(warmup * rate)) * every
    n_log = int(np.floor(duration * rate * (1 + 1e-12)))
    n_steps = n_warm + n_log * every
    t_start = -n_warm * h
    th = t_start + 0.5 * h * np.arange(2 * n_steps + 1)
    w = omega(np.maximum(th, 0.0))
    on = np.round(auger_on(np.maximum(th, 0.0)))
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * 0.5 * h)])
    amp = mass(np.maximum(th, 0.0)) * r_net * on
    n_out = n_steps // every + 1
    n_y = dyn.n_state(contact)  # the tyre law's patch states too: a 10-state vector would be read past its end
    ys = np.empty((n_out, n_y))
    fs = np.empty((n_out, n_y))
    _rk4_schedule(np.zeros(n_y), h, n_steps, every, packed, np.ascontiguousarray(w), theta,
                  np.ascontiguousarray(amp), t_start, ys, fs)
    i0 = n_warm // every
    ys, fs = ys[i0:], fs[i0:]
    t = np.arange(len(ys)) / rate
    names = dyn.STATE_NAMES[:8]
    sim = pd.DataFrame({"t": t, **{nm: ys[:, i] for i, nm in enumerate(names)},
                        "a1": fs[:, 4], "a2": fs[:, 5], "a3": fs[:, 6], "ddphi": fs[:, 7],
                        "slip_power_1": fs[:, 8], "slip_power_3": fs[:, 9],
                        "slip_energy_1": ys[:, 8] - ys[0, 8], "slip_energy_3": ys[:, 9] - ys[0, 9]})
    true_acc = dyn.hopper_acceleration(fs[:, 5], fs[:, 7], ys[:, 3], sensor_height, params.g)
    log = pd.DataFrame({"t": t, "acc_lat": measure(true_acc, rate, noise, rng)})
    w_s, on_s, m_s = omega(t), np.round(auger_on(t)).astype(bool), mass(t)
    if with_omega:
        log["omega"] = np.where(on_s, w_s, 0.0) * (1 + 0.005 * rng.standard_normal(len(t)))
    truth = {"states": sim, "slip_energy": ys[-1, 8:10] - ys[0, 8:10], "omega": w_s, "mass": m_s,
             "auger_on": on_s, "unbalance_force": m_s * r_net * w_s**2 * on_s, "mR": m_s * r_net,
             "true_acc_lat": true_acc, "sensor_height": sensor_height, "model": model, "contact": contact}
    return log, truth


def slip_energy_between(truth: dict, t0: float, t1: float) -> np.ndarray:
    """True slip energy per wheel [J] between log times ``t0`` and ``t1`` [s] (nearest samples)."""
    st = truth["states"]
    t = st["t"].to_numpy()
    i0, i1 = int(np.searchsorted(t, t0)), int(min(np.searchsorted(t, t1), len(t) - 1))
    e = st[["slip_energy_1", "slip_energy_3"]].to_numpy()
    return e[i1] - e[i0]


def _day(params, design="baseline", duration=240.0, rate=50.0, **kw):
    return working_day_log(params, design, duration, rate, **kw)


#: The simulated working days of the fusion tests: name -> (what it is, maker(params, seed) -> (log, truth)).
#: Short logs (4 min at 50 Hz) keep the tests quick; each holds at least 100 auger revolutions.
WORKING_DAYS = {
    "speed_drift": ("auger speed drifting +-1 % (two slow sine periods)",
                    lambda p, seed: _day(p, seed=seed, omega=Profile(
                        tuple(np.linspace(0, 240, 49)),
                        tuple(p.omega * (1 + 0.01 * np.sin(2 * np.pi * np.linspace(0, 240, 49) / 120))))),
                    ),
    "speed_ramp": ("auger speed ramping -5 % to +5 % over the middle two minutes",
                   lambda p, seed: _day(p, seed=seed, omega=Profile((0, 60, 180, 240),
                                                                    tuple(p.omega * np.array([0.95, 0.95, 1.05, 1.05]))))),
    "auger_off_first_third": ("auger off for the first third, then on",
                              lambda p, seed: _day(p, seed=seed, duration=270.0,
                                                   auger_on=Profile((0, 89.99, 90.0, 270), (0, 0, 1, 1)))),
    "load_step": ("mixture mass halving by a step (4000 -> 2000 kg at mid-log)",
                  lambda p, seed: _day(p, seed=seed, mass=Profile((0, 119.99, 120.0, 240),
                                                                  (p.m, p.m, p.m / 2, p.m / 2)))),
    "load_ramp": ("mixture mass halving over a 2-minute ramp",
                  lambda p, seed: _day(p, seed=seed, duration=300.0,
                                       mass=Profile((0, 90, 210, 300), (p.m, p.m, p.m / 2, p.m / 2)))),
    "coupled_truth": ("the coupled model as truth (fused with the paper model)",
                      lambda p, seed: _day(p, seed=seed, model="coupled")),
    "two_way_declared_baseline": ("a two-way auger's log (declared baseline when fused)",
                                  lambda p, seed: _day(p, design="two-way", seed=seed)),
}
