"""Breakaway analysis of the tyre contact: when do the standing (or rolling) tyres break loose?

With the ``tyre`` law (:func:`feedmix.dynamics.tyre_patch`) a tyre sticks as long
as the lateral force the unbalance demands of it stays below the friction limit
mu N, and slides above it.  Below breakaway the motion is that of a linear system:
each tyre a spring k and damper c to the ground (standstill), or the linear
rolling tyre, spring and damper in series with the patch's cornering slip
``V F / C_alpha`` (Pacejka 2012, ch. 7).  Its steady harmonic response gives the
peak lateral force per tyre, the *demand* D, in closed form; the tyres break loose
where D reaches mu N.

* :func:`tyre_impedance` -- the linear tyre's complex stiffness [N m^-1].
* :func:`demand_closed_form` -- D for the ``paper`` model, an explicit formula.
* :func:`lateral_demand` -- D for any model (linear solve of the equations at rest).
* :func:`breakaway_friction`, :func:`breakaway_speed`, :func:`breakaway_mass` -- the
  friction coefficient, auger speed and mixture mass at which D = mu N.
* :func:`margins` -- per design and phase of a duty cycle: D, mu N, the margin and
  the three breakaway values.
* :func:`orbit_force_ratio`, :func:`simulated_breakaway` -- the same thresholds found
  by simulating the nonlinear law (periodic steady states, bisection).
* :func:`breakaway_lines` -- the breakaway lines f*(omega) to draw on the study's gain
  map (:meth:`feedmix.study.Study.gain_map`, which computes the gain: it is a study).

All functions are pure (no I/O) and return numbers or DataFrames.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from . import dynamics as dyn
from .designs import Design, get_design, net_unbalance
from .demand import demand_closed_form, demand_ratio, lateral_demand, tyre_impedance  # noqa: F401 (public here)
from .dutycycle import DutyCycle, phase_params
from .params import MixerParams, friction_limit, wheel_load
from .simulate import periodic_orbit, tyre_force

#: A tyre counts as sliding in a simulated steady state when its peak force reaches mu N to this
#: relative tolerance (the brush patch reaches mu N exactly, in a finite displacement, when it slides).
SLIDING_TOLERANCE = 1e-6


def breakaway_friction(params: MixerParams, design: Design | str, model: str = "paper",
                       V: float | None = None) -> float:
    """Friction coefficient below which the tyres break loose: ``f* = D / N`` [-].

    The demand D does not depend on f (below breakaway the law is linear and f only
    sets the limit mu N), so f* is exact for the linearised response.
    """
    return float(np.max(lateral_demand(params, design, model, V))) / wheel_load(params)


def _first_crossing(fun, lo, hi, n=200):
    """Smallest x in [lo, hi] with fun(x) = 1, fun(lo) < 1 (grid scan, then Brent); NaN if none."""
    xs = np.linspace(lo, hi, n + 1)
    vals = np.array([fun(x) for x in xs])
    bad = ~np.isfinite(vals)
    vals[bad] = np.inf  # an undamped resonance: demand beyond any limit
    above = np.nonzero(vals >= 1.0)[0]
    if len(above) == 0:
        return math.nan
    k = int(above[0])
    if k == 0:
        return float(xs[0])
    if bad[k]:
        return float(xs[k])
    return float(brentq(lambda x: fun(x) - 1.0, xs[k - 1], xs[k], xtol=1e-10, rtol=1e-12))


def breakaway_speed(params: MixerParams, design: Design | str, model: str = "paper", V: float | None = None,
                    omega_max: float = 20.0) -> float:
    """Lowest auger speed at which the tyres break loose, D(omega) = mu N [rad s^-1]; NaN below ``omega_max``."""
    return _first_crossing(lambda w: demand_ratio(params.replace(omega=w), design, model, V), 1e-3, omega_max)


def breakaway_mass(params: MixerParams, design: Design | str, model: str = "paper", V: float | None = None,
                   hopper_includes_mixture: bool = True, m_max: float | None = None) -> float:
    """Smallest mixture mass at which the tyres break loose, D(m) = mu N(m) [kg]; NaN up to ``m_max``.

    With ``hopper_includes_mixture`` the hopper mass follows the mixture,
    ``m2 = m2_paper + (m - m_paper)`` (as in :func:`feedmix.dutycycle.phase_params`), so
    the wheel load and mu N grow with m too.  ``m_max`` defaults to 3 times ``params.m``.
    """
    m_max = 3.0 * max(params.m, 1.0) if m_max is None else m_max
    lo = max(1.0, 1e-3 * m_max)
    m2_empty = params.m2 - params.m

    def at(m):
        m2 = m2_empty + m if hopper_includes_mixture else params.m2
        return demand_ratio(params.replace(m=m, m2=m2), design, model, V) if m2 > 0 else math.nan

    return _first_crossing(at, lo, m_max)


def margins(params: MixerParams, cycle: DutyCycle, designs=("baseline", "two-way"), model: str = "paper",
            design_table=None, mass_points: int = 21) -> pd.DataFrame:
    """Breakaway margins per design and phase of a duty cycle (closed-form linear demand).

    Each phase with the auger on is evaluated at ``mass_points`` masses over its
    ramp; the row gives the worst one (largest demand over mu N).

    Returns
    -------
    DataFrame
        design, phase, V [m s^-1], omega [rad s^-1], f [-], mass [kg] (the worst),
        demand [N] (peak tyre force), mu_N [N], margin [N] = mu N - demand,
        margin_ratio [-] = mu N / demand, sticks (bool, standstill phases: demand < mu N;
        rolling: the tyre does not saturate), f_breakaway [-], omega_breakaway [rad s^-1],
        mass_breakaway [kg] (NaN: not within 3x the phase's mass / 20 rad s^-1).
    """
    rows = []
    for name in designs:
        design = get_design(name, design_table)
        for ph in cycle.phases:
            if ph.omega == 0.0 or max(ph.mass_start, ph.mass_end) == 0.0:
                continue
            masses = np.linspace(ph.mass_start, ph.mass_end, mass_points if ph.ramped else 1)
            worst = None
            for m in masses:
                if m <= 0:
                    continue
                p = phase_params(params, ph, float(m), cycle)
                d = float(np.max(lateral_demand(p, design, model)))
                fk = friction_limit(p)
                if worst is None or d / fk > worst[1] / worst[2]:
                    worst = (p, d, fk)
            p, d, fk = worst
            rows.append({
                "design": design.name, "phase": ph.name, "V": ph.V, "omega": ph.omega, "f": ph.f, "mass": p.m,
                "demand": d, "mu_N": fk, "margin": fk - d, "margin_ratio": fk / d if d > 0 else math.inf,
                "sticks": bool(d < fk), "f_breakaway": d / wheel_load(p),
                "omega_breakaway": breakaway_speed(p, design, model),
                "mass_breakaway": breakaway_mass(p, design, model, hopper_includes_mixture=cycle.hopper_includes_mixture,
                                                 m_max=3.0 * max(ph.mass_start, ph.mass_end)),
            })
    return pd.DataFrame(rows)


#: Units of the :func:`margins` columns.
MARGIN_UNITS = {"V": "m s^-1", "omega": "rad s^-1", "f": "1", "mass": "kg", "demand": "N", "mu_N": "N",
                "margin": "N", "margin_ratio": "1", "sticks": "", "f_breakaway": "1",
                "omega_breakaway": "rad s^-1", "mass_breakaway": "kg"}


def orbit_force_ratio(params: MixerParams, design: Design | str, model: str = "paper") -> float:
    """Peak tyre force over mu N on the simulated periodic steady state (``tyre`` law) [-].

    1 (to :data:`SLIDING_TOLERANCE`) when the patches slide, below 1 when they stick.
    """
    design = get_design(design) if isinstance(design, str) else design
    orbit = periodic_orbit(params, design, model, "tyre", max_step=2.5e-3)
    r_net, phase = net_unbalance(design)
    packed = dyn.pack(params, r_net, phase, model, "tyre")
    t = orbit.h * np.arange(len(orbit.states))
    return float(np.max(np.abs(tyre_force(orbit.states, t, packed)))) / friction_limit(params)


def simulated_breakaway(params: MixerParams, design: Design | str, quantity: str, lo: float, hi: float,
                        model: str = "paper", rtol: float = 1e-3, hopper_includes_mixture: bool = True) -> float:
    """The breakaway value of ``quantity`` found by simulating the nonlinear tyre law (bisection).

    Parameters
    ----------
    params : MixerParams
    design : Design or str
    quantity : {"f", "omega", "m"}
        The parameter varied: friction coefficient [-], auger speed [rad s^-1] or mixture
        mass [kg] (with ``hopper_includes_mixture`` the hopper mass follows it).
    lo, hi : float
        A bracket: the tyres slide at one end and stick at the other.
    model : str
    rtol : float
        Relative width of the final bracket [-].

    Returns
    -------
    float
        The value at which the simulated steady state changes from sticking to sliding
        (peak tyre force reaching mu N, :func:`orbit_force_ratio`).
    """
    if quantity not in ("f", "omega", "m"):
        raise ValueError(f"unknown quantity {quantity!r}; known: f, omega, m")
    m2_empty = params.m2 - params.m

    def slides(x):
        if quantity == "m":
            p = params.replace(m=x, m2=(m2_empty + x) if hopper_includes_mixture else params.m2)
        else:
            p = params.replace(**{quantity: x})
        return orbit_force_ratio(p, design, model) >= 1.0 - SLIDING_TOLERANCE

    s_lo, s_hi = slides(lo), slides(hi)
    if s_lo == s_hi:
        raise ValueError(f"the bracket [{lo:g}, {hi:g}] of {quantity} does not contain the breakaway: the tyres "
                         f"{'slide' if s_lo else 'stick'} at both ends")
    while hi - lo > rtol * abs(hi):
        mid = 0.5 * (lo + hi)
        if slides(mid) == s_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def breakaway_lines(params: MixerParams, cycle: DutyCycle, omega_values, designs=("baseline", "two-way"),
                    model: str = "paper", design_table=None) -> pd.DataFrame:
    """Breakaway friction coefficient against auger speed, per design and standstill phase, for a gain map.

    For each standstill phase with the auger on, at its largest mixture mass:
    ``f*(omega) = D(omega) / N``; below the line the tyres slide, above it they stick.

    Returns
    -------
    DataFrame
        design, phase, omega [rad s^-1], f_breakaway [-].
    """
    rows = []
    for name in designs:
        design = get_design(name, design_table)
        for ph in cycle.phases:
            if ph.V > 0 or ph.omega == 0.0 or max(ph.mass_start, ph.mass_end) == 0.0:
                continue
            p0 = phase_params(params, ph, max(ph.mass_start, ph.mass_end), cycle)
            for w in np.asarray(omega_values, dtype=float):
                rows.append({"design": design.name, "phase": ph.name, "omega": float(w),
                             "f_breakaway": breakaway_friction(p0.replace(omega=float(w)), design, model)})
    return pd.DataFrame(rows)
