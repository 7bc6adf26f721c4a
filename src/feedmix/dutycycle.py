"""Duty cycles (working days) and the slip energy of a whole day.

A duty cycle is an ordered list of phases (loading, mixing, transport,
distribution, return ...).  Each phase has a duration, an auger speed, a
mixture mass that ramps linearly from ``mass_start`` to ``mass_end``, a
forward speed, a road friction coefficient and a number of repeats per
day.  The day plays the list in order as rounds: round ``i`` (0-based)
includes the phases with ``repeats > i``, so three batches a day are three
rounds of a list whose phases all have ``repeats = 3``.

Within a phase the mixture mass sets the unbalance (F0 = m omega^2 R,
eq. (5)); with ``hopper_includes_mixture`` (default) it also sets the
hopper mass, ``m2 = m2_paper + (m - m_paper)`` (assumed: the paper's
m2 = 7500 kg is the loaded mixer at m = 4000 kg, an empty mixer of
3500 kg), and through it the wheel load in F_k = (m1 + m2/2) g f.

Two ways to get a day's slip energy (:func:`day_slip_energy`):

``fast``
    The physics shortcut: the auger turns hundreds of times in a phase
    while the mixer's slowest mode relaxes in about 3 s, so a phase of
    constant parameters is its periodic steady state times its duration,
    and a slow mass ramp is quasi-static: the mean power of the steady
    states at Gauss-Legendre nodes of the mass, averaged with their
    weights.  A law with a friction limit (the ``tyre`` law) changes regime
    within a ramp where the tyres break loose (:mod:`feedmix.demand`): the
    ramp is split there, and the pieces where the tyres slide are taken with
    a Gauss-Kronrod rule and bisected until it agrees with the Gauss rule
    (:data:`RAMP_TOL`).  Transients at
    phase changes are neglected; a test checks the day against ``transient``
    to 0.5 %, and G across the friction and auger-speed bands to 1 %.
``transient``
    The full integration of every phase in order, with the state carried
    over (the ``tyre`` law's patch positions too), mass ramps integrated as
    time-varying parameters.

Where a phase has no periodic steady state (:func:`feedmix.simulate.periodic_orbit`
finds none: the regularised Coulomb law sticking with nothing to damp a free
oscillation, the sine law driven past its range), the fast day integrates that
phase instead, from rest over its duration, and says so in the day's
``meta["warnings"]``.  With the ``tyre`` law the tyres' lateral damping damps the
stuck system, so its phases have a steady state; the fall-back is a safety net
(and in the Monte Carlo it is taken silently, so a sample never fails for it).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from . import dynamics as dyn
from .demand import demand_ratio
from .designs import Design, name_problem
from .errors import FeedmixError, ParameterError, SimulationError
from .laws import DEFAULT_LAW, get_law, orbit_settings
from .params import MixerParams
from .simulate import periodic_orbit, simulate
from .wear import wear_work

#: Keys of a phase table, with their unit and whether they are required.  A phase that leaves out
#: omega, f, V or mass_start inherits the mixer's value (:data:`INHERITED`).
PHASE_KEYS = {
    "name": ("", True), "duration": ("s", True), "omega": ("rad s^-1", False), "mass_start": ("kg", False),
    "mass_end": ("kg", False), "V": ("m s^-1", False), "f": ("1", False), "repeats": ("1", False),
    "source": ("", False),
}
#: Phase keys a phase inherits from the mixer ([mixer], :class:`feedmix.params.MixerParams`) when it does
#: not set them: phase key -> mixer parameter (a phase's mass ramp starts at the mixer's m).
INHERITED = {"omega": "omega", "f": "f", "V": "V", "mass_start": "m"}
CYCLE_KEYS = {"name", "phases", "operating_days_per_year", "hopper_includes_mixture", "source"}
#: Most occurrences of a phase per day (assumed: a feeding day has a handful of batches; the transient
#: method integrates every occurrence on its own).
MAX_REPEATS = 1000
#: Most operating time per day [s]: a day.
MAX_DAY = 86400.0


class DutyCycleError(FeedmixError, ValueError):
    """A duty cycle breaks a rule; the message names the file, the phase and the rule."""


@dataclass(frozen=True)
class Phase:
    """One phase of the working day.

    Attributes
    ----------
    name : str
    duration : float
        Duration of one occurrence [s].
    omega : float
        Auger angular speed [rad s^-1]; 0 = auger off.
    mass_start, mass_end : float
        Mixture mass at the start and end of the phase [kg] (linear ramp).
    V : float
        Forward speed [m s^-1].
    f : float
        Tyre-road friction coefficient [-].
    repeats : int
        Occurrences per day.
    source : str
        Where the numbers come from, or ``assumed``.
    """

    name: str
    duration: float
    omega: float
    mass_start: float
    mass_end: float
    V: float
    f: float
    repeats: int = 1
    source: str = ""

    @property
    def ramped(self) -> bool:
        return self.mass_end != self.mass_start


@dataclass(frozen=True)
class DutyCycle:
    """An ordered list of phases plus the operating days per year."""

    phases: tuple[Phase, ...]
    operating_days_per_year: float = 365.0
    hopper_includes_mixture: bool = True
    name: str = ""
    source: str = ""

    @property
    def operating_seconds_per_day(self) -> float:
        """Operating time per day [s] (all phases, auger on or off)."""
        return sum(p.duration * p.repeats for p in self.phases)

    def rounds(self):
        """Yield the phases in the order they are played through the day."""
        for i in range(max(p.repeats for p in self.phases)):
            for ph in self.phases:
                if ph.repeats > i:
                    yield ph

    def scaled(self, durations=None, mass_scale: float = 1.0, omega_scale: float = 1.0, f=None,
               f_scale: float = 1.0) -> "DutyCycle":
        """A copy with phase durations replaced and masses, auger speeds and friction scaled (for studies).

        ``f`` sets every phase's friction coefficient; ``f_scale`` scales each phase's own, so a
        phase that sets another f than its neighbours keeps its place in the band.
        """
        phases = []
        for i, ph in enumerate(self.phases):
            phases.append(Phase(ph.name, ph.duration if durations is None else float(durations[i]),
                                ph.omega * omega_scale, ph.mass_start * mass_scale, ph.mass_end * mass_scale,
                                ph.V, ph.f * f_scale if f is None else float(f), ph.repeats, ph.source))
        return DutyCycle(tuple(phases), self.operating_days_per_year, self.hopper_includes_mixture, self.name,
                         self.source)

    def with_mixer(self, params: MixerParams, values: dict) -> "DutyCycle":
        """The cycle with the mixer's ``values`` (m, omega, f) moved from ``params``'s: each phase's own
        value scaled by new / old (a band follows its value; an f of 0 is set instead)."""
        def scale(name):
            old = getattr(params, name)
            return values.get(name, old) / old if old else 1.0
        f = values.get("f") if "f" in values and params.f == 0 else None  # nothing to scale from 0
        return self.scaled(mass_scale=scale("m"), omega_scale=scale("omega"), f=f, f_scale=scale("f"))


def phase_params(params: MixerParams, phase: Phase, mass: float, cycle: DutyCycle) -> MixerParams:
    """The mixer parameters in a phase at mixture mass ``mass`` [kg]."""
    m2 = params.m2 + (mass - params.m) if cycle.hopper_includes_mixture else params.m2
    if m2 <= 0:
        raise ParameterError(f"phase {phase.name!r}: mixture mass {mass:g} kg gives a hopper mass m2 = {m2:g} kg "
                             f"<= 0 (m2 = {params.m2:g} kg holds m = {params.m:g} kg of mixture)")
    return params.replace(omega=phase.omega, m=mass, m2=m2, f=phase.f, V=phase.V)


def phase_contact(contact: str, phase: Phase) -> str:
    """Kernel contact law of a phase (:meth:`feedmix.laws.ContactModel.of_phase`: ``physical`` is ``rolling``
    while driving and ``coulomb`` at standstill)."""
    return get_law(contact).of_phase(phase)


#: Gauss-Legendre nodes per piece of a mass ramp (exact for a power polynomial of degree 5 in the mass).
RAMP_NODES = 3
#: Where the tyres slide on a ramp, a piece is bisected until its Gauss-Kronrod and Gauss estimates agree to
#: this tolerance, relative to the ramp's mean and weighted by the piece's share of the ramp [-] (per wheel).
#: With :data:`RAMP_DEPTH` = 4 it keeps G within 0.44 % of the transient day over f 0.15-0.8 x omega 2.5,
#: 3.14, 4.0 rad/s at 38 orbits per day pair on average (tests/benchmarks/bench_ramps.py; at 0.3 % and depth 5:
#: 0.35 % and 58 orbits).
RAMP_TOL = 1e-2
#: Deepest bisection of a sliding piece (1/16 of the piece and less).
RAMP_DEPTH = 4
#: Points of the scan for regime changes along a ramp (then Brent's method on each sign change).
RAMP_SCAN = 8


#: What the linear demand raises for parameters it cannot judge (a hopper emptied below zero, a model it
#: does not cover, a singular linearisation).
_DEMAND_ERRORS = (ParameterError, ValueError, KeyError, np.linalg.LinAlgError)


def _excess(params: MixerParams, phase: Phase, cycle: DutyCycle, design: Design, model: str, m: float) -> float:
    """Excess demand D / (mu N) - 1 [-] of the phase's tyres at mixture mass ``m`` [kg]; +inf at an undamped
    resonance."""
    r = demand_ratio(phase_params(params, phase, float(m), cycle), design, model)
    return r - 1.0 if math.isfinite(r) else math.inf


def _demand_scan(params: MixerParams, phase: Phase, cycle: DutyCycle, design: Design, model: str,
                 lo: float, hi: float):
    """:func:`_excess` at :data:`RAMP_SCAN` + 1 masses of [lo, hi] (one mass when equal): masses, values."""
    xs = np.linspace(lo, hi, RAMP_SCAN + 1) if hi > lo else np.array([lo])
    return xs, [_excess(params, phase, cycle, design, model, m) for m in xs]


def regime_changes(params: MixerParams, phase: Phase, cycle: DutyCycle, design: Design, model: str,
                   lo: float, hi: float) -> tuple[list, bool]:
    """Mixture masses in (lo, hi) [kg] where the tyres of a ramped phase break loose or stick again,
    and whether they slide anywhere on the ramp.

    Where the linear demand on the worse tyre reaches its friction limit, D / (mu N) = 1
    (:func:`feedmix.demand.demand_ratio`; exact for the ``tyre`` law, linear below the limit):
    a scan of :data:`RAMP_SCAN` intervals, then Brent's method on each sign change.  No change
    (and sliding, so the ramp is refined) for a model the linear demand does not cover.
    """
    try:
        xs, vals = _demand_scan(params, phase, cycle, design, model, lo, hi)
    except _DEMAND_ERRORS:
        return [], True
    out = []
    for a, b, fa, fb in zip(xs[:-1], xs[1:], vals[:-1], vals[1:]):
        if (fa < 0) != (fb < 0):
            if math.isinf(fa) or math.isinf(fb):  # an undamped resonance: change at the scan point
                out.append(float(a if math.isinf(fa) else b))
            else:
                out.append(float(brentq(lambda m: _excess(params, phase, cycle, design, model, m), a, b,
                                        xtol=1e-9 * max(hi - lo, 1.0))))
    return out, bool(max(vals) >= 0)


def _slides_at(params: MixerParams, phase: Phase, cycle: DutyCycle, design: Design, model: str, m: float) -> bool:
    """The tyres slide at mixture mass ``m`` [kg] (demand at or above the limit; True where it cannot be told)."""
    try:
        return not (_excess(params, phase, cycle, design, model, m) < 0.0)
    except _DEMAND_ERRORS:
        return True


def standing_demand_ratio(params: MixerParams, design: Design, cycle: DutyCycle, model: str = "paper") -> float:
    """The largest demand over friction limit, D / (mu N) [-], of the standing tyres over the day.

    Over the phases that stand (V = 0) with the auger on, each over its mass ramp
    (:data:`RAMP_SCAN` + 1 masses; the linear demand of :mod:`feedmix.demand`, exact below
    breakaway for the ``tyre`` law): at 1 and above the standing tyres break loose somewhere
    in the day (the sliding regime), below it they stick throughout.  0 for a day that never
    stands with the auger on; NaN for a model the linear demand does not cover.
    """
    worst = 0.0
    for ph in cycle.phases:
        if ph.V > 0.0 or ph.omega == 0.0 or max(ph.mass_start, ph.mass_end) == 0.0:
            continue
        lo, hi = sorted((ph.mass_start, ph.mass_end))
        try:
            _, vals = _demand_scan(params, ph, cycle, design, model, lo, hi)
        except _DEMAND_ERRORS:
            return math.nan
        worst = max(worst, 1.0 + max(vals))
    return worst


#: The 7-point Gauss-Kronrod rule on [-1, 1] that extends the 3-point Gauss rule (nodes, weights; Kronrod 1965,
#: the values of QUADPACK's qk15 family, Piessens et al. 1983): the difference of the two estimates a piece's error.
_KRONROD_X = np.array([-0.9604912687080202834235071, -0.7745966692414833770358531, -0.4342437493468025580020715, 0.0,
                       0.4342437493468025580020715, 0.7745966692414833770358531, 0.9604912687080202834235071])
_KRONROD_W = np.array([0.1046562260264672651938239, 0.2684880898683334407285693, 0.4013974147759622229050518,
                       0.4509165386584741423451092, 0.4013974147759622229050518, 0.2684880898683334407285693,
                       0.1046562260264672651938239])
#: The 3-point Gauss weights at the Kronrod nodes (zero at the four Kronrod-only nodes).
_GAUSS3_AT_KRONROD = np.array([0.0, 5.0 / 9.0, 0.0, 8.0 / 9.0, 0.0, 5.0 / 9.0, 0.0])


def _ramp_mean(node, lo: float, hi: float, breaks, x, w, sliding) -> np.ndarray:
    """Mean of ``node(m)`` over the mass ramp [lo, hi].

    Gauss-Legendre on the pieces between regime changes; a piece where the tyres slide (``sliding``, one flag
    per piece) is taken with the 7-point Gauss-Kronrod rule and bisected while the Kronrod and Gauss estimates
    differ by more than :data:`RAMP_TOL` of the ramp's mean, weighted by the piece's share of the ramp (at most
    :data:`RAMP_DEPTH` times): the effort goes where the power changes fast (the steep rise to gross sliding),
    not to the stuck part of the ramp, whose power is smooth.
    """
    def gauss(a, b):
        return sum(wt / 2 * node(a + (b - a) * (xi + 1) / 2) for xi, wt in zip(x, w))

    def kronrod(a, b):
        vals = [node(a + (b - a) * (xi + 1) / 2) for xi in _KRONROD_X]
        return (sum(wk / 2 * v for wk, v in zip(_KRONROD_W, vals)),
                sum(wg / 2 * v for wg, v in zip(_GAUSS3_AT_KRONROD, vals) if wg))

    edges = [lo, *breaks, hi]
    pieces = list(zip(edges[:-1], edges[1:], sliding))
    first = {}
    for a, b, slides in pieces:
        first[a] = kronrod(a, b) if slides else (gauss(a, b), None)
    total = sum((b - a) / (hi - lo) * first[a][0] for a, b, _ in pieces)
    floor = RAMP_TOL * np.maximum(np.abs(total), 1e-300)

    def refined(a, b, est, depth):
        k, g = est
        if depth == 0 or np.all((b - a) / (hi - lo) * np.abs(k - g) <= floor):
            return k
        mid = (a + b) / 2
        return (refined(a, mid, kronrod(a, mid), depth - 1) + refined(mid, b, kronrod(mid, b), depth - 1)) / 2

    return sum((b - a) / (hi - lo) * (refined(a, b, first[a], RAMP_DEPTH) if slides else first[a][0])
               for a, b, slides in pieces)


def phase_mean_power(params: MixerParams, design: Design, cycle: DutyCycle, model: str = "paper",
                     contact: str = DEFAULT_LAW, exponent: float = 1.0, p_ref: float = 1000.0,
                     nodes: int = RAMP_NODES, fallback: bool | None = None, notes: list | None = None,
                     window: float | None = None) -> np.ndarray:
    """Steady-state mean of ``p_ref (P / p_ref)^n`` per phase and wheel [W], shape (n_phases, 2).

    A ramped phase averages the steady states over its mass ramp, quasi-statically:
    ``nodes`` Gauss-Legendre nodes on each piece between the masses where the tyres break
    loose (:func:`regime_changes`, for a law with a friction limit), the pieces where they
    slide taken with the 7-point Gauss-Kronrod rule and bisected until it agrees with the
    3-point Gauss rule (:data:`RAMP_TOL`).  Where nothing
    changes regime this is the plain Gauss-Legendre mean (the sine-law power is close to m^2).

    Parameters
    ----------
    params, design, cycle, model, contact, exponent, p_ref, nodes
        As in :func:`day_slip_energy`; ``nodes`` Gauss-Legendre nodes per piece of a mass ramp.
    fallback : bool, optional
        Where a phase (node) has no periodic steady state, integrate it from rest over
        the phase's duration (:func:`transient_phase_power`) instead of raising
        :class:`~feedmix.errors.SimulationError`.  Default: on for the laws with
        internal states (``tyre``), off for the others (the Monte Carlo records those
        samples as failed).
    notes : list, optional
        Receives one sentence per phase node that took the fall-back, with the reason.
    window : float, optional
        Integrate the fall-back over at most this long [s] instead of the whole phase (its mean
        power from rest over the window).
    """
    if fallback is None:
        fallback = any(get_law(phase_contact(contact, ph)).stateful for ph in cycle.phases)
    out = np.zeros((len(cycle.phases), 2))
    x, w = np.polynomial.legendre.leggauss(nodes)
    for i, ph in enumerate(cycle.phases):
        if ph.omega == 0.0 or (ph.mass_start == 0.0 and ph.mass_end == 0.0):
            continue
        law = phase_contact(contact, ph)

        def node(m, ph=ph, law=law):
            pp = phase_params(params, ph, float(m), cycle)
            if not (get_law(law).needs_speed or get_law(law).stateful):  # V only enters the rolling and tyre laws
                pp = pp.replace(V=params.V)
            try:
                return steady_power(pp, design, model, law, exponent, p_ref)
            except SimulationError as exc:
                if not fallback:
                    raise
                span = ph.duration if window is None else min(ph.duration, window)
                if notes is not None:
                    notes.append(f"phase {ph.name!r} (mixture {m:.0f} kg): {exc}; integrated over "
                                 f"{span:g} s from rest instead")
                return transient_phase_power(pp, design, model, law, span, exponent, p_ref)

        # from the sorted ends, so a ramp up and a ramp down share their nodes (and cache entries)
        lo, hi = sorted((ph.mass_start, ph.mass_end))
        if not ph.ramped:
            out[i] = node(lo)
            continue
        breaks, slides = regime_changes(params, ph, cycle, design, model, lo, hi) if get_law(law).breakaway \
            else ([], False)
        edges = [lo, *breaks, hi]
        sliding = [slides and _slides_at(params, ph, cycle, design, model, (a + b) / 2)
                   for a, b in zip(edges[:-1], edges[1:])]
        out[i] = _ramp_mean(node, lo, hi, breaks, x, w, sliding)
    return out


@functools.lru_cache(maxsize=8192)
def steady_power(params: MixerParams, design: Design, model: str, contact: str, exponent: float = 1.0,
                 p_ref: float = 1000.0) -> np.ndarray:
    """Mean wear work rate [W] of wheels 1 and 3 on the periodic steady state (cached; do not modify)."""
    max_step, tol = orbit_settings(contact)
    out = periodic_orbit(params, design, model, contact, max_step=max_step, tol=tol).mean_power_law(exponent, p_ref)
    out.flags.writeable = False
    return out


def transient_phase_power(params: MixerParams, design: Design, model: str, contact: str, duration: float,
                          exponent: float = 1.0, p_ref: float = 1000.0, rate: float = 20.0) -> np.ndarray:
    """Mean wear work rate [W] of wheels 1 and 3 over ``duration`` [s] from rest (no steady state needed).

    Parameters
    ----------
    params : MixerParams
        Constant parameters of the phase (node).
    design : Design
    model, contact : str
        Model variant and contact law.
    duration : float
        Integrated time [s].
    exponent, p_ref : float
        Wear-law exponent [-] and reference power [W]; for n != 1 the power is sampled at ``rate`` [Hz].
    """
    res = simulate(params, design, model, contact, duration=duration, rate=rate)
    if exponent == 1.0:
        return res.slip_energy / duration
    return np.trapezoid(wear_work(res.slip_power, exponent, p_ref), res.t, axis=0) / duration


@dataclass
class DayResult:
    """Slip energy of one design over one day, per phase and wheel.

    ``table`` columns: phase, repeats, duration [s], slip_energy_1, slip_energy_3
    [J per day], wear_work_1, wear_work_3 [J per day] (the integral of
    p_ref (P/p_ref)^n, equal to the slip energy for n = 1).  ``meta["warnings"]``:
    phases the fast method integrated for want of a steady state, and the
    simulations' own warnings (transient method).
    """

    design: str
    table: pd.DataFrame
    method: str
    meta: dict = field(default_factory=dict)

    @property
    def slip_energy(self) -> np.ndarray:
        """Slip energy per day of wheels 1 and 3 [J]."""
        return self.table[["slip_energy_1", "slip_energy_3"]].sum().to_numpy()

    @property
    def wear_work(self) -> np.ndarray:
        """Wear work per day of wheels 1 and 3 [J]."""
        return self.table[["wear_work_1", "wear_work_3"]].sum().to_numpy()


def day_slip_energy(params: MixerParams, design: Design, cycle: DutyCycle, model: str = "paper",
                    contact: str = DEFAULT_LAW, method: str = "fast", exponent: float = 1.0, p_ref: float = 1000.0,
                    max_step: float = 1e-3, rate: float = 20.0, progress=None) -> DayResult:
    """Slip energy per phase and wheel over one day of the duty cycle.

    Parameters
    ----------
    params : MixerParams
        Mixer parameters; each phase replaces omega, m, m2, f and V.
    design : Design
    cycle : DutyCycle
    model, contact : str
        Model variant and contact law (``physical`` switches rolling/coulomb by V).
    method : {"fast", "transient"}
        See the module docstring.
    exponent, p_ref : float
        Wear-law exponent n [-] and its reference power [W].
    max_step : float
        Largest integration step [s] (transient method).
    rate : float
        Sample rate [Hz] for the wear work of n != 1 in the transient method.
    progress : callable, optional
        Called with a short message per phase (transient method).
    """
    rows = {ph.name: [0.0, 0.0, 0.0, 0.0] for ph in cycle.phases}
    warnings = []
    if method == "fast":
        powers = phase_mean_power(params, design, cycle, model, contact, 1.0, p_ref, fallback=True, notes=warnings)
        works = powers if exponent == 1.0 else phase_mean_power(params, design, cycle, model, contact, exponent,
                                                                p_ref, fallback=True)
        for i, ph in enumerate(cycle.phases):
            occ = ph.duration * ph.repeats
            rows[ph.name] = [occ * powers[i, 0], occ * powers[i, 1], occ * works[i, 0], occ * works[i, 1]]
    elif method == "transient":
        y, t = None, 0.0
        for ph in cycle.rounds():
            if progress:
                progress(f"{design.name}: {ph.name} at t = {t:.0f} s")
            p0 = phase_params(params, ph, ph.mass_start, cycle)
            dm = (ph.mass_end - ph.mass_start) / ph.duration
            rates = None
            if dm:
                dm2 = dm if cycle.hopper_includes_mixture else 0.0
                rates = {"m": dm, "m2": dm2, "F_k": 0.5 * dm2 * p0.g * p0.f}
            law = phase_contact(contact, ph)
            if y is not None and len(y) != dyn.n_state(law):  # a law without the previous one's states
                y = y[:8]
            res = simulate(p0, design, model, law, duration=ph.duration, rate=rate,
                           y0=y, t0=t, max_step=max_step, rates=rates)
            warnings.extend(f"phase {ph.name!r} at t = {t:.0f} s: {w}" for w in res.warnings)
            # carry the motion (and a stateful law's patch positions) over; energies restart at 0
            y, t = res.final_state.copy(), t + ph.duration
            y[dyn.energy_states(law)] = 0.0
            work = res.slip_energy if exponent == 1.0 else np.trapezoid(
                wear_work(res.slip_power, exponent, p_ref), res.t, axis=0)
            r = rows[ph.name]
            rows[ph.name] = [r[0] + res.slip_energy[0], r[1] + res.slip_energy[1], r[2] + work[0], r[3] + work[1]]
    else:
        raise ParameterError(f"unknown day method {method!r}; known methods: fast, transient")
    table = pd.DataFrame([
        {"phase": ph.name, "repeats": ph.repeats, "duration": ph.duration,
         "slip_energy_1": rows[ph.name][0], "slip_energy_3": rows[ph.name][1],
         "wear_work_1": rows[ph.name][2], "wear_work_3": rows[ph.name][3]}
        for ph in cycle.phases])
    return DayResult(design.name, table, method, {"model": model, "contact": contact, "exponent": exponent,
                                                  "warnings": warnings})


# ---------------------------------------------------------------------------------------------- TOML


def cycle_from_mapping(data: dict, where: str = "duty cycle", params: MixerParams | None = None) -> DutyCycle:
    """Build and validate a duty cycle from a ``[duty_cycle]`` TOML table.

    A phase that leaves out omega, f, V or mass_start takes the mixer's value from
    ``params`` (:data:`INHERITED`; the paper's when omitted), so a value set once in
    ``[mixer]`` reaches every phase that does not set its own.  Every broken rule
    raises :class:`DutyCycleError` naming ``where``, the phase (number and name) and the rule.
    """
    params = params if params is not None else MixerParams()
    if not isinstance(data, dict):
        raise DutyCycleError(f"{where}: [duty_cycle] must be a table")
    unknown = set(data) - CYCLE_KEYS
    if unknown:
        raise DutyCycleError(f"{where}: unknown key {sorted(unknown)[0]!r} in [duty_cycle]; "
                             f"allowed: {', '.join(sorted(CYCLE_KEYS))}")
    rows = data.get("phases")
    if not isinstance(rows, list) or not rows:
        raise DutyCycleError(f"{where}: the phase list is empty; give at least one [[duty_cycle.phases]] table")
    phases = []
    for i, row in enumerate(rows, start=1):
        label = f"{where}: phase {i}" + (f" ({row.get('name')!r})" if isinstance(row, dict) and "name" in row
                                          else "")
        if not isinstance(row, dict):
            raise DutyCycleError(f"{label}: must be a table")
        bad = set(row) - set(PHASE_KEYS)
        if bad:
            raise DutyCycleError(f"{label}: unknown key {sorted(bad)[0]!r}; allowed: {', '.join(PHASE_KEYS)}")
        for key, (unit, required) in PHASE_KEYS.items():
            if required and key not in row:
                raise DutyCycleError(f"{label}: missing {key!r}" + (f" [{unit}]" if unit else ""))
        vals = {}
        for key in ("duration", "omega", "mass_start", "mass_end", "V", "f"):
            if key in row:
                v = row[key]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise DutyCycleError(f"{label}: {key} = {v!r} is not a finite number "
                                         f"[{PHASE_KEYS[key][0]}]")
                vals[key] = float(v)
        for key, name in INHERITED.items():
            vals.setdefault(key, float(getattr(params, name)))
        vals.setdefault("mass_end", vals["mass_start"])
        rules = [
            (vals["duration"] > 0, f"duration = {vals['duration']:g} s must be > 0"),
            (vals["omega"] >= 0, f"omega = {vals['omega']:g} rad/s must be >= 0"),
            (vals["mass_start"] >= 0, f"mass_start = {vals['mass_start']:g} kg must be >= 0 (a mass ramp below zero)"),
            (vals["mass_end"] >= 0, f"mass_end = {vals['mass_end']:g} kg must be >= 0 (a mass ramp below zero)"),
            (vals["V"] >= 0, f"V = {vals['V']:g} m/s must be >= 0"),
            (0 <= vals["f"] <= 2, f"f = {vals['f']:g} must lie in [0, 2]"),
        ]
        for ok, rule in rules:
            if not ok:
                raise DutyCycleError(f"{label}: {rule}")
        repeats = row.get("repeats", 1)
        if isinstance(repeats, bool) or not isinstance(repeats, int) or not 1 <= repeats <= MAX_REPEATS:
            raise DutyCycleError(f"{label}: repeats = {repeats!r} must be a whole number >= 1 and <= {MAX_REPEATS} (occurrences a day)")
        name = row["name"]
        if not isinstance(name, str) or not name:
            raise DutyCycleError(f"{label}: name must be a non-empty string")
        why = name_problem(name)
        if why:
            raise DutyCycleError(f"{label}: name = {name!r}: {why}")
        if name in {p.name for p in phases}:
            raise DutyCycleError(f"{label}: the name {name!r} is used twice; phase names must be unique")
        phases.append(Phase(name, vals["duration"], vals["omega"], vals["mass_start"], vals["mass_end"], vals["V"],
                            vals["f"], repeats, str(row.get("source", ""))))
    day = sum(p.duration * p.repeats for p in phases)
    if day > MAX_DAY:
        raise DutyCycleError(f"{where}: the phases add up to {day:g} s ({day / 3600:.4g} h) of operation a day "
                             f"(duration x repeats); a day has {MAX_DAY:g} s")
    days = data.get("operating_days_per_year", 365)
    if isinstance(days, bool) or not isinstance(days, (int, float)) or not 0 < days <= 366:
        raise DutyCycleError(f"{where}: operating_days_per_year = {days!r} must be a number in (0, 366]")
    hop = data.get("hopper_includes_mixture", True)
    if not isinstance(hop, bool):
        raise DutyCycleError(f"{where}: hopper_includes_mixture = {hop!r} must be true or false")
    return DutyCycle(tuple(phases), float(days), hop, str(data.get("name", "")), str(data.get("source", "")))
