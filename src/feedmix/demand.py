"""The linear lateral demand on the tyres below breakaway: the peak force the unbalance asks of them.

Below breakaway the ``tyre`` law (:func:`feedmix.dynamics.tyre_patch`) is linear: each
tyre a spring and damper to the ground at standstill, the linear rolling tyre when
driving (Pacejka 2012, ch. 7).  The steady harmonic response of the equations
linearised at rest gives each tyre's peak lateral force, the *demand* D; the tyres
break loose where D reaches the friction limit mu N (:func:`demand_ratio` = 1).

This module sits below the duty cycle, so the fast day can split a mass ramp where
the regime changes (:func:`feedmix.dutycycle.phase_mean_power`); the breakaway
analysis (:mod:`feedmix.breakaway`) builds its thresholds on the same two functions.
All functions are pure.
"""

from __future__ import annotations

import math

import numpy as np

from . import dynamics as dyn
from .designs import Design, get_design, net_unbalance
from .params import MixerParams, friction_limit, tyre_stiffnesses


def tyre_impedance(params: MixerParams, omega: float, V: float | None = None) -> complex:
    """Complex lateral stiffness of the linear tyre, force over hub displacement [N m^-1].

    Standstill (V = 0), patch stuck: ``k + i omega c``.  Rolling at V > 0, the patch
    slipping at ``V F / C_alpha`` (the brush model's linear range): the spring-damper in
    series with the cornering slip, ``z / (1 + z V / (i omega C_alpha))`` with
    ``z = k + i omega c`` (the relaxation-length model, Pacejka 2012, ch. 7).

    Parameters
    ----------
    params : MixerParams
        Tyre parameters and wheel load.
    omega : float
        Angular frequency [rad s^-1], > 0.
    V : float, optional
        Forward speed [m s^-1]; ``params.V`` when omitted.

    Examples
    --------
    >>> z = tyre_impedance(MixerParams(), 3.14, V=0.0)
    >>> round(z.real / 1e3), round(z.imag / 1e3)
    (637, 63)
    """
    st = tyre_stiffnesses(params)
    V = params.V if V is None else V
    z = st["k"] + 1j * omega * st["damping"]
    if V > 0:
        z = z / (1.0 + z * V / (1j * omega * st["C_alpha"]))
    return complex(z)


def demand_closed_form(params: MixerParams, design: Design | str, V: float | None = None) -> float:
    """Peak lateral force per tyre [N] below breakaway, ``paper`` model, in closed form.

    Eq. (6) with the linear tyre ``F = z x`` (:func:`tyre_impedance`) in place of the
    friction, both wheels alike (x1 = x3 = X1 e^{i omega t}, x2 = X2 e^{i omega t}):

        (C1 + C2 + z - m1 omega^2) X1 = C2 X2
        (2 C2 - m2 omega^2) X2 - 2 C2 X1 = F0,     F0 = m omega^2 R_net

    so ``X2 = F0 / (2 C2 - m2 omega^2 - 2 C2^2 / a)`` with ``a = C1 + C2 + z - m1 omega^2``,
    and the demand is ``D = |z X1| = |z C2 X2 / a|``.  The angle equation is
    decoupled and does not enter.

    Parameters
    ----------
    params : MixerParams
    design : Design or str
    V : float, optional
        Forward speed [m s^-1]; ``params.V`` when omitted.
    """
    design = get_design(design) if isinstance(design, str) else design
    r_net, _ = net_unbalance(design)
    w = params.omega
    if w <= 0 or params.m * r_net <= 0:
        return 0.0
    z = tyre_impedance(params, w, V)
    a = params.C1 + params.C2 + z - params.m1 * w**2
    x2 = params.m * w**2 * r_net / (2 * params.C2 - params.m2 * w**2 - 2 * params.C2**2 / a)
    return float(abs(z * params.C2 * x2 / a))


def lateral_demand(params: MixerParams, design: Design | str, model: str = "paper",
                   V: float | None = None) -> np.ndarray:
    """Peak lateral force of tyres 1 and 3 [N] below breakaway, any model (linear solve).

    The steady harmonic response of the equations with the ``tyre`` law linearised
    at rest (:func:`feedmix.dynamics.harmonic_response`: patches stuck at standstill,
    linear cornering slip when rolling); the tyre force is
    ``F = k' (x - p) + c' v`` with the law's slopes at rest (k', c' =
    :meth:`~feedmix.dynamics.ContactLaw.stiffness`, :meth:`~feedmix.dynamics.ContactLaw.damping`).
    For ``coupled`` this linearises sin(phi) (0.5 % at phi = 0.18 rad).  NaN at an
    undamped resonance.

    Parameters
    ----------
    params : MixerParams
    design : Design or str
    model : str
        ``paper`` or ``coupled`` (``paper-eq7`` has a forcing outside the unbalance).
    V : float, optional
        Forward speed [m s^-1]; ``params.V`` when omitted.
    """
    design = get_design(design) if isinstance(design, str) else design
    p = params if V is None else params.replace(V=V)
    r_net, phase = net_unbalance(design)
    if p.omega <= 0 or p.m * r_net <= 0:
        return np.zeros(2)
    packed = dyn.pack(p, r_net, phase, model, "tyre")
    y = dyn.harmonic_response(packed)
    law = dyn.ContactLaw.from_params(p, "tyre")
    # dynamic-state positions: x1 0, x3 2, v1 4, v3 6, p1 8, p3 9
    force = [law.stiffness() * (y[ix] - y[ip]) + law.damping() * y[iv] for ix, iv, ip in ((0, 4, 8), (2, 6, 9))]
    return np.abs(np.asarray(force))


def demand_ratio(params: MixerParams, design: Design | str, model: str = "paper", V: float | None = None) -> float:
    """Demand over friction limit of the worse tyre, D / (mu N) [-]: the tyres break loose where it reaches 1.

    Infinite for a zero friction limit; NaN at an undamped resonance (:func:`lateral_demand`).
    """
    fk = friction_limit(params)
    # the paper model's demand in closed form (30 us; the linear solve, 1 ms, agrees to 1e-7 relative,
    # tests/test_breakaway.py): the fast day and the Monte Carlo ask this for every node of every sample
    d = demand_closed_form(params, design, V) if model == "paper" else float(np.max(lateral_demand(params, design,
                                                                                                  model, V)))
    return d / fk if fk > 0 else math.inf
