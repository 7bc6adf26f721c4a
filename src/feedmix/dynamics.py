"""Equations of motion of the 4-DOF mixer model and the tyre contact laws, as pure functions.

Generalised coordinates (paper, Fig. 2): ``x1``, ``x3`` lateral positions of
the wheels with their suspensions [m], ``x2`` lateral position of the
mixer's centre of mass [m], ``phi`` angular (bending) deflection of the
hopper/rotor [rad].  The state vector is

    y = [x1, x2, x3, phi, v1, v2, v3, dphi, E1, E3]

with ``E1``, ``E3`` the slip energy dissipated at wheels 1 and 3 [J]
(integrated with the motion, so it is as accurate as the states).  The
``tyre`` contact law has internal states, appended after ``E3`` so that the
first eight stay the mechanical states and the first ten keep their meaning
for every law (:data:`TYRE_STATE_NAMES`, :func:`n_state`):

    y = [x1, x2, x3, phi, v1, v2, v3, dphi, E1, E3, p1, p3, D1, D3]

``p1``, ``p3`` the lateral positions of the contact patches [m] (the
accumulated patch slip) and ``D1``, ``D3`` the energy dissipated by the
tyres' lateral damping [J].

Model variants (:data:`MODELS`)
-------------------------------
``paper``
    Eq. (6) of the paper with the friction of eq. (5), ``-F_k sin(x')``, in
    place of the constant ``-(m1 + m2/2) g f`` that eq. (6) prints (a
    dropped factor: the constant pushes the unit about 3 m off-centre at
    rest, contradicting Fig. 3).  The angular equation is linear and
    decoupled.  Used for both designs; only the unbalance differs.
``coupled``
    All four equations derived by Lagrange's equations (1) from the kinetic
    energy (2) and the potential energy (3), reading the ``d sin(omega t)``
    of eq. (3) as ``d sin(phi)``: the lateral offset of a centre of mass at
    height d on a body tilted by phi.  Conservative when friction and
    forcing are off (T + Pi constant, see :func:`energy`).
``paper-eq7``
    Eq. (7) as printed, with its extra ``C2 d sin(omega t)`` terms: a
    forcing of C2 d = 248 kN, ten times the unbalance force itself, which
    gives displacements of metres against the paper's 0.04 m (Fig. 6).  Kept
    only to show that the printed equation cannot be what produced Fig. 6;
    eq. (7) differs from (6) only by this term, so the two-way design is
    simulated with ``paper`` (or ``coupled``) and R = 0.3 m.

Contact laws (:data:`CONTACT_LAWS`)
-----------------------------------
The lateral friction force of a wheel is ``F = -F_k shape(kv * v)``:

``sine``    shape = sin, kv = 1 / v_ref: the paper's ``F_k sin(x')``, eq. (5).
``rolling`` shape = tanh, kv = C_alpha / (V F_k): a rolling tyre's lateral
            force C_alpha v / V (cornering stiffness times slip angle v/V),
            saturating at F_k.
``coulomb`` shape = tanh, kv = 1 / v_eps: a regularised sign law, which
            sticks (stiff viscous) near standstill.
``tyre``    a tyre with lateral stiffness k and damping c in series with a
            brush contact patch: stick and micro-slip at standstill, the
            brush model with its relaxation length when rolling
            (:func:`tyre_patch`; docs/contact.md).

All functions are written with NumPy elementwise operations on scalar
parameter entries, so they run unchanged on scalars, on arrays of states
(shape (10, n)) and inside the compiled kernel (Numba).

References
----------
.. [1] Revenko I., Khmelovsky V. et al., "Improving efficiency of mobile
   combined feed mixer", eqs. (1)-(7).
.. [2] Pacejka H. B., *Tire and Vehicle Dynamics*, 3rd ed., Butterworth-
   Heinemann, 2012: ch. 3 (brush model), ch. 7 (relaxation length).
.. [3] Dupont P., Hayward V., Armstrong B., Altpeter F., "Single state
   elastoplastic friction models", IEEE Trans. Automatic Control 47(5),
   787-792, 2002.
.. [4] Canudas de Wit C., Olsson H., Astrom K. J., Lischinsky P., "A new
   model for control of systems with friction", IEEE Trans. Automatic
   Control 40(3), 419-425, 1995.
.. [5] Dahl P. R., "A solid friction model", Aerospace Corp. report
   TOR-0158(3107-18)-1, 1968.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numba.extending import register_jitable

from .errors import ParameterError
from .params import MixerParams, friction_limit, tyre_stiffnesses, wheel_load

#: State names, in order.
STATE_NAMES = ("x1", "x2", "x3", "phi", "v1", "v2", "v3", "dphi", "E1", "E3")
STATE_UNITS = ("m", "m", "m", "rad", "m s^-1", "m s^-1", "m s^-1", "rad s^-1", "J", "J")
N_STATE = 10
#: Internal states of the ``tyre`` law, appended after ``E3``: patch positions and damper energies.
TYRE_STATE_NAMES = ("p1", "p3", "D1", "D3")
TYRE_STATE_UNITS = ("m", "m", "J", "J")
N_STATE_TYRE = N_STATE + len(TYRE_STATE_NAMES)
IP1, IP3, ID1, ID3 = range(N_STATE, N_STATE_TYRE)

#: Model variants: name -> integer code used by the kernel.
MODELS = {"paper": 0, "coupled": 1, "paper-eq7": 2}
#: Contact laws: name -> integer code of the law in the kernel (0 sine, 1 tanh, 2 tyre).
CONTACT_LAWS = {"sine": 0, "rolling": 1, "coulomb": 1, "tyre": 2}
#: Contact laws with internal states (appended to the state vector, :func:`n_state`).
STATEFUL_LAWS = {"tyre"}
#: Models whose angular equation is linear and decoupled from the lateral ones.
DECOUPLED_ANGLE = {"paper", "paper-eq7"}
TYRE_CODE = 2

# Layout of the packed parameter vector ``p`` (one place, used by all functions).
M1, M2, M3, I2, C1, C2, CK, D, FK, KV, UAMP, UPHASE, OMEGA, MODEL, LAW, UAMP_RATE, M2_RATE, FK_RATE, T0 = range(19)
# the tyre law's entries: wheel load and its ramp, cornering coefficient, relaxation length,
# contact half length, lateral damping, forward speed
TN, TN_RATE, TCC, TSIG, TA, TC, TV = range(19, 26)
N_PACKED = 26


def n_state(contact: str) -> int:
    """Length of the state vector for the contact law ``contact`` (10, or 14 for ``tyre``)."""
    if contact not in CONTACT_LAWS:
        raise ParameterError(f"unknown contact law {contact!r}; known laws: {', '.join(CONTACT_LAWS)}")
    return N_STATE_TYRE if contact in STATEFUL_LAWS else N_STATE


def dynamic_states(contact: str) -> list[int]:
    """Indices of the states that repeat on a periodic orbit: the mechanical eight and the patch positions."""
    return list(range(8)) + ([IP1, IP3] if contact in STATEFUL_LAWS else [])


def energy_states(contact: str) -> list[int]:
    """Indices of the accumulated energies (slip, and for ``tyre`` the damper energies) [J]."""
    return [8, 9] + ([ID1, ID3] if contact in STATEFUL_LAWS else [])


def law_name(packed: np.ndarray) -> str:
    """Name of the contact law a packed vector carries (``rolling`` for the tanh code, which ``coulomb`` shares)."""
    code = int(packed[LAW])
    return next(k for k, v in CONTACT_LAWS.items() if v == code)


def contact_kv(p: MixerParams, contact: str) -> float:
    """Argument scale kv [s m^-1] of the contact law ``F = -F_k shape(kv v)``.

    Parameters
    ----------
    p : MixerParams
        Uses v_ref [m s^-1] (sine), C_alpha [N rad^-1] and V [m s^-1] (rolling),
        v_eps [m s^-1] (coulomb), and F_k from m1, m2, g, f.
    contact : str
        One of :data:`CONTACT_LAWS`.
    """
    if contact == "sine":
        return 1.0 / p.v_ref
    if contact == "rolling":
        if p.V <= 0.0:
            raise ParameterError(
                f"contact law 'rolling' needs forward speed V > 0 m s^-1, got V = {p.V!r}; "
                "use 'sine' or 'coulomb' at standstill")
        fk = friction_limit(p)
        return p.C_alpha / (p.V * fk) if fk > 0 else 0.0
    if contact == "coulomb":
        return 1.0 / p.v_eps
    if contact == "tyre":  # no velocity scale: the tyre law has states (tyre_patch)
        return 0.0
    raise ParameterError(f"unknown contact law {contact!r}; known laws: {', '.join(CONTACT_LAWS)}")


def pack(p: MixerParams, r_net: float, phase_net: float = 0.0, model: str = "paper", contact: str = "sine",
         rates: dict | None = None, t0: float = 0.0) -> np.ndarray:
    """Pack parameters, design unbalance and variant into the vector the equations read.

    Parameters
    ----------
    p : MixerParams
    r_net : float
        Net unbalance radius of the design [m].
    phase_net : float
        Net unbalance phase [rad].
    model, contact : str
        Names from :data:`MODELS` and :data:`CONTACT_LAWS`.
    rates : dict, optional
        Linear ramps from time ``t0``: ``{"m": dm/dt [kg s^-1], "m2": dm2/dt [kg s^-1],
        "F_k": dF_k/dt [N s^-1]}``; used for loading and distribution phases.
    t0 : float
        Time origin of the ramps [s].
    """
    if model not in MODELS:
        raise ParameterError(f"unknown model {model!r}; known models: {', '.join(MODELS)}")
    rates = rates or {}
    out = np.zeros(N_PACKED)
    out[M1], out[M2], out[M3], out[I2] = p.m1, p.m2, p.m3, p.I2
    out[C1], out[C2], out[CK], out[D] = p.C1, p.C2, p.C_K, p.d
    out[FK] = friction_limit(p)
    out[KV] = contact_kv(p, contact)
    out[UAMP] = p.m * r_net
    out[UPHASE] = phase_net
    out[OMEGA] = p.omega
    out[MODEL] = MODELS[model]
    out[LAW] = CONTACT_LAWS[contact]
    out[UAMP_RATE] = rates.get("m", 0.0) * r_net
    out[M2_RATE] = rates.get("m2", 0.0)
    out[FK_RATE] = rates.get("F_k", 0.0)
    out[T0] = t0
    out[TN] = wheel_load(p)
    out[TN_RATE] = 0.5 * rates.get("m2", 0.0) * p.g
    out[TCC] = p.tyre_cornering_coefficient
    out[TSIG] = p.tyre_relaxation_length
    out[TA] = p.tyre_contact_half_length
    out[TC] = p.tyre_damping
    out[TV] = p.V
    return out


@register_jitable
def contact_force(v, fk, kv, law):
    """Lateral friction force of one wheel [N], eq. (5) and its variants.

    Parameters
    ----------
    v : array_like
        Lateral velocity of the wheel [m s^-1].
    fk : float
        Friction limit F_k [N].
    kv : float
        Argument scale [s m^-1] (:func:`contact_kv`).
    law : int
        Shape code: 0 sine, 1 tanh (:data:`CONTACT_LAWS`).

    Returns
    -------
    array_like
        The force on the wheel [N]; opposes v, so the slip power
        ``-F v`` is >= 0 wherever ``|kv v| <= pi``.
    """
    if law == 0:
        return -fk * np.sin(kv * v)
    return -fk * np.tanh(kv * v)


@register_jitable
def _tyre_solve(e, v, fk, c_alpha, k, c, rho, V):
    """Patch force of the tyre law for real arguments: (F [N], dF/de [N m^-1], dF/dv [N s m^-1]).

    Solves ``H(q) = F(q) - k e - c (1 - lambda_eff(q)) w(q) = 0`` for the brush
    parameter q = 1 - (1 - |F| / F_k)^(1/3) in [0, 1] (see :func:`tyre_patch`)
    by Newton's method inside a bisection bracket; H increases with q, H(0) =
    -|k e + c v| and H(1) >= 0, so the root is unique.
    """
    f0 = k * e + c * v
    kp = 3.0 * V * fk / c_alpha  # w = v - V tan(alpha) = v - kp q
    if fk <= 0.0:  # no friction: the patch transmits nothing
        return 0.0, 0.0, 0.0
    if f0 == 0.0:  # the root is F = 0, on the unloading (elastic) branch
        h1 = 3.0 * fk + c * kp
        return 0.0, 3.0 * fk * k / h1, 3.0 * fk * c / h1
    sg = 1.0 if f0 > 0.0 else -1.0
    ee = sg * e
    vv = sg * v
    a0 = sg * f0
    if kp == 0.0 and vv <= 0.0:  # standstill, unloading: elastic, the patch sticks (F = k e + c v)
        if a0 <= fk:
            return f0, k, c
        return sg * fk, 0.0, 0.0
    # full sliding (q = 1) when H(1) <= 0: the patch force is mu N
    w1 = vv - kp
    if fk - k * ee - (c * w1 if w1 <= 0.0 else 0.0) <= 0.0:
        return sg * fk, 0.0, 0.0
    lo = 0.0
    hi = 1.0
    d0 = 3.0 * fk + c * kp + (c * rho * vv if vv > 0.0 else 0.0)
    q = min(a0 / d0, 1.0)
    hq = d0
    one_l = 1.0
    for _ in range(100):
        om = 1.0 - q
        fq = fk * q * (3.0 - 3.0 * q + q * q)
        w = vv - kp * q
        if w > 0.0:  # loading: the patch micro-slips (elastoplastic, lambda > 0)
            den = 1.0 - (1.0 - rho) * q
            one_l = om / den
            h = fq - k * ee - c * one_l * w
            hq = 3.0 * fk * om * om + c * (rho / (den * den) * w + one_l * kp)
        else:  # unloading: elastic
            one_l = 1.0
            h = fq - k * ee - c * w
            hq = 3.0 * fk * om * om + c * kp
        if h == 0.0:
            break
        if h > 0.0:
            hi = q
        else:
            lo = q
        step = h / hq
        if abs(step) <= 1e-14 * q + 1e-300:  # converged: the Newton correction is below rounding
            q = min(max(q - step, lo), hi)
            break
        qn = q - step
        if not (lo < qn < hi):  # Newton left the bracket (the loading/unloading kink): bisect
            qn = 0.5 * (lo + hi)
        q = qn
        if hi - lo <= 1e-16:
            break
    om = 1.0 - q
    fq = fk * q * (3.0 - 3.0 * q + q * q)
    dfq = 3.0 * fk * om * om
    hq = max(hq, 1e-300)
    return sg * fq, dfq * k / hq, dfq * c * one_l / hq


@register_jitable
def tyre_patch(e, v, fk, c_alpha, k, c, rho, V):
    """The tyre law: lateral tyre force and patch slip of one wheel.

    The tyre is a lateral spring k and damper c (Kelvin-Voigt) in series with
    a brush contact patch; the patch's lateral position p moves (slips) at the
    velocity u, the tyre deflection is ``e = x - p`` and the force it carries,
    ``F = k e + c de/dt``, is the patch force.  The patch law, with the brush
    parameter ``q = C_alpha tan(alpha) / (3 F_k)`` (Pacejka 2012, ch. 3, pure
    side slip, parabolic pressure):

        F = F_k q (3 - 3 q + q^2)                  brush model, |F| <= F_k = mu N
        V tan(alpha) = 3 F_k q / C_alpha            rolling (transport) slip
        w = v - V tan(alpha)                        what the patch must absorb
        de/dt = (1 - lambda) w,  u = v - de/dt     lambda = rho q / (1 - (1 - rho) q) when
                                                    F w > 0 (loading), 0 otherwise

    with rho = a / sigma (contact half length over relaxation length).  Steady
    rolling (de/dt = 0) gives the brush curve F(alpha) exactly; linearised,
    ``de/dt = v - (V / sigma) e``: Pacejka's relaxation equation with
    sigma = C_alpha / k.  At standstill (V = 0) it is an elastoplastic law
    (Dupont et al. 2002: elastic on unloading, a plastic share lambda of the
    motion on loading) whose loading curve is the brush model's at standstill,
    ``dF/dx_tread = k_tread (1 - F / F_k)^(1/3)`` with k_tread = C_alpha / a:
    the patch edges, where the pressure vanishes, micro-slip at any load
    (Cattaneo-Mindlin partial slip, loss ~ F^3), and the whole patch slides
    (lambda = 1) at F = F_k.

    Parameters
    ----------
    e : float or complex
        Tyre lateral deflection x - p [m].
    v : float or complex
        Lateral velocity of the wheel hub [m s^-1].
    fk : float
        Friction limit mu N [N].
    c_alpha : float
        Cornering stiffness [N rad^-1].
    k : float
        Lateral stiffness C_alpha / sigma [N m^-1].
    c : float
        Lateral damping [N s m^-1], > 0.
    rho : float
        a / sigma in (0, 1] [-].
    V : float
        Forward speed [m s^-1].

    Returns
    -------
    (F, u)
        Force the tyre carries [N] (the force on the hub is -F) and the patch slip
        velocity [m s^-1]; the slip power F u is >= 0.  Complex arguments (complex-step
        differentiation) carry the exact first derivatives.
    """
    er = e.real
    vr = v.real
    fr, dfde, dfdv = _tyre_solve(er, vr, fk, c_alpha, k, c, rho, V)
    force = fr + dfde * (e - er) + dfdv * (v - vr)
    edot = (force - k * e) / c
    return force, v - edot


@njit(cache=True)
def _patch_arrays(e, v, fk, c_alpha, k, c, rho, V, force, slip):
    """:func:`tyre_patch` over 1-D arrays of real arguments."""
    for i in range(e.shape[0]):
        force[i], slip[i] = tyre_patch(e[i], v[i], fk, c_alpha, k, c, rho, V)


def stuck_patch_power(e, edot, fk, k, c, rho):
    """Slip power of the tyre law at standstill from the deflection and its rate, and its slopes.

    At V = 0 the tyre law (:func:`tyre_patch`) gives, while the tyre is loaded
    (``F de/dt > 0``), ``de/dt = (1 - lambda) v`` and a patch slip ``u = lambda v``;
    so from the deflection ``e`` and its rate ``de/dt`` alone

        F = k e + c de/dt,   u = lambda / (1 - lambda) de/dt = rho q / (1 - q) de/dt,
        q = 1 - (1 - |F| / F_k)^(1/3)

    and ``u = 0`` on unloading (elastic).  A filter that holds the patch stuck
    estimates exactly ``e`` and ``de/dt`` (its wheel position and velocity), so
    this is the law's loss on its states.  Near breakaway ``u`` grows without
    bound; the factor ``rho q / (1 - q)`` is capped at 1, i.e. the power at
    ``|F| |de/dt|``, Coulomb sliding at the deflection rate (the stuck model does
    not hold there and the fusion flags it).

    Parameters
    ----------
    e : array_like
        Tyre lateral deflection [m].
    edot : array_like
        Its rate [m s^-1].
    fk : float
        Friction limit mu N [N].
    k, c : float
        Lateral stiffness [N m^-1] and damping [N s m^-1] of the tyre.
    rho : float
        Contact half length over relaxation length a / sigma [-].

    Returns
    -------
    (P, dP/de, dP/dedot)
        Slip power [W] >= 0 and its partial derivatives [N s^-1], [N].
    """
    e = np.asarray(e, dtype=float)
    edot = np.asarray(edot, dtype=float)
    f = k * e + c * edot
    af = np.abs(f)
    a = np.minimum(af / fk, 1.0) if fk > 0 else np.ones_like(f)
    s = np.cbrt(1.0 - a)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = rho * (1.0 - s) / s
        # dg/d|F| = rho / (3 F_k s^4), zero where capped
        dg = np.where(g < 1.0, rho / (3.0 * fk * s**4), 0.0)
    g = np.where(np.isfinite(g), np.minimum(g, 1.0), 1.0)
    dg = np.where(np.isfinite(dg), dg, 0.0)
    load = f * edot > 0.0
    p = np.where(load, f * edot * g, 0.0)
    common = np.where(load, edot * (g + af * dg), 0.0)
    return p, k * common, np.where(load, f * g, 0.0) + c * common


@register_jitable
def rhs_into(t, y, p, out):
    """Right-hand side dy/dt of the equations of motion, written into ``out``.

    Parameters
    ----------
    t : float or ndarray
        Time [s].
    y : ndarray, shape (10,) or (10, n)
        State (see module docstring), SI units.
    p : ndarray, shape (19,)
        Packed parameters (:func:`pack`).
    out : ndarray, like ``y``
        Receives dy/dt.

    Notes
    -----
    ``paper`` (eq. (6) with the friction of eq. (5))::

        m1 x1'' = F1 - (C1 + C2) x1 + C2 x2
        m2 x2'' = F - C2 (2 x2 - x1 - x3)
        m3 x3'' = F3 - (C1 + C2) x3 + C2 x2
        I2 phi'' = -F d - C_K phi

    ``coupled`` (Lagrange (1) on (2), (3) with u = x2 + d sin(phi))::

        m1 x1'' = F1 - C1 x1 + C2 (u - x1)
        m2 x2'' = F - C2 (2 u - x1 - x3)
        m3 x3'' = F3 - C1 x3 - C2 (x3 - u)
        I2 phi'' = -F d - C_K phi - C2 d cos(phi) (2 u - x1 - x3)

    with F = m omega^2 R cos(omega t + phase) (eq. (5)) and F1, F3 the
    contact forces (:func:`contact_force`).  With the ``tyre`` law F1 = -F(x1 - p1, v1)
    (:func:`tyre_patch`), p1' = u1, the slip power is F u (patch force times patch
    slip velocity) and D1' = c (v1 - u1)^2; the wheel load N (and with it C_alpha
    and k) follows the hopper mass ramp.
    """
    dt = t - p[T0]
    m1 = p[M1]
    m3 = p[M3]
    m2 = p[M2] + p[M2_RATE] * dt
    fk = p[FK] + p[FK_RATE] * dt
    w = p[OMEGA]
    force = (p[UAMP] + p[UAMP_RATE] * dt) * w * w * np.cos(w * t + p[UPHASE])
    x1 = y[0]
    x2 = y[1]
    x3 = y[2]
    phi = y[3]
    v1 = y[4]
    v3 = y[6]
    stateful = p[LAW] == TYRE_CODE
    if stateful:
        wl = p[TN] + p[TN_RATE] * dt
        c_alpha = p[TCC] * wl
        k_t = c_alpha / p[TSIG]
        c_t = p[TC]
        has_states = y.shape[0] >= N_STATE_TYRE
        p1 = y[IP1] if has_states else 0.0 * x1
        p3 = y[IP3] if has_states else 0.0 * x3
        tf1, u1 = tyre_patch(x1 - p1, v1, fk, c_alpha, k_t, c_t, p[TA] / p[TSIG], p[TV])
        tf3, u3 = tyre_patch(x3 - p3, v3, fk, c_alpha, k_t, c_t, p[TA] / p[TSIG], p[TV])
        f1 = -tf1
        f3 = -tf3
        # patch force times patch slip velocity (not the hub's velocity)
        out[8] = tf1 * u1
        out[9] = tf3 * u3
        if has_states and out.shape[0] >= N_STATE_TYRE:
            out[IP1] = u1
            out[IP3] = u3
            out[ID1] = c_t * (v1 - u1) * (v1 - u1)
            out[ID3] = c_t * (v3 - u3) * (v3 - u3)
    else:
        f1 = contact_force(v1, fk, p[KV], p[LAW])
        f3 = contact_force(v3, fk, p[KV], p[LAW])
        out[8] = -f1 * v1
        out[9] = -f3 * v3
    c1 = p[C1]
    c2 = p[C2]
    d = p[D]
    model = p[MODEL]
    out[0] = y[4]
    out[1] = y[5]
    out[2] = y[6]
    out[3] = y[7]
    if model == 1.0:
        u = x2 + d * np.sin(phi)
        spring = 2.0 * u - x1 - x3
        out[4] = (f1 - c1 * x1 + c2 * (u - x1)) / m1
        out[5] = (force - c2 * spring) / m2
        out[6] = (f3 - c1 * x3 - c2 * (x3 - u)) / m3
        out[7] = (-force * d - p[CK] * phi - c2 * d * np.cos(phi) * spring) / p[I2]
    else:
        # eq. (7) as printed adds C2 d sin(omega t) to the suspension deflection
        e = d * np.sin(w * t) if model == 2.0 else 0.0 * x2
        out[4] = (f1 - (c1 + c2) * x1 + c2 * (x2 + e)) / m1
        out[5] = (force - c2 * (2.0 * x2 + e - x1 - x3)) / m2
        out[6] = (f3 - (c1 + c2) * x3 + c2 * (x2 + e)) / m3
        out[7] = (-force * d - p[CK] * phi) / p[I2]


def rhs(t, y, p):
    """dy/dt as a new array: ``f(t, y, p)`` for :func:`scipy.integrate.solve_ivp`.

    See :func:`rhs_into` for arguments and equations.
    """
    y = np.asarray(y)
    out = np.empty_like(y, dtype=np.result_type(y.dtype, float))
    if y.ndim == 2 and p[LAW] == TYRE_CODE:  # the tyre law's implicit solve is scalar: one column at a time
        tt = np.broadcast_to(np.asarray(t, dtype=float), y.shape[1:])
        for j in range(y.shape[1]):
            rhs_into(tt[j], y[:, j], p, out[:, j])
        return out
    rhs_into(t, y, p, out)
    return out


def slip_power(v, fk, kv, law):
    """Friction (slip) power dissipated at a wheel, P = -F v >= 0 [W].

    Parameters
    ----------
    v : array_like
        Lateral velocity of the wheel [m s^-1].
    fk, kv, law
        As in :func:`contact_force`.
    """
    return -contact_force(v, fk, kv, law) * v


def slip_power_slope(v, fk, kv, law):
    """Derivative dP/dv of the slip power P = -F(v) v with respect to the lateral velocity [N].

    ``F_k (shape(kv v) + kv v shape'(kv v))``: the linear functional a filter
    or smoother needs to propagate the uncertainty of v into the slip power.

    Parameters
    ----------
    v : array_like
        Lateral velocity of the wheel [m s^-1].
    fk, kv, law
        As in :func:`contact_force`.
    """
    x = kv * v
    if law == 0:
        return fk * (np.sin(x) + x * np.cos(x))
    th = np.tanh(x)
    return fk * (th + x * (1.0 - th * th))


@dataclass(frozen=True)
class ContactLaw:
    """One wheel's lateral tyre contact law: force, slip power, slopes and, for ``tyre``, its stiffnesses.

    The memoryless laws are ``F = -F_k shape(kv v)``; the ``tyre`` law has internal
    states (:attr:`stateful`; :func:`tyre_patch`) and is described by its cornering
    stiffness, lateral stiffness and damping, contact half length and forward speed.
    The one object the simulator (through :func:`pack`), the Kalman fusion and
    the synthetic logs take the contact law from.

    Attributes
    ----------
    name : str
        One of :data:`CONTACT_LAWS`.
    fk : float
        Friction limit F_k = (m1 + m2/2) g f [N] (paper, eq. (5)).
    kv : float
        Argument scale [s m^-1] (:func:`contact_kv`; 0 for ``tyre``).
    c_alpha, k, c, a, V : float
        ``tyre`` only: cornering stiffness [N rad^-1], lateral stiffness [N m^-1],
        lateral damping [N s m^-1], contact half length [m], forward speed [m s^-1].

    Examples
    --------
    >>> law = ContactLaw.from_params(MixerParams(), "sine")
    >>> round(law.damping())   # F_k kv: the viscous slope at rest [N s m^-1]
    18515
    >>> float(law.slip_power(0.0))
    0.0
    >>> tyre = ContactLaw.from_params(MixerParams().replace(V=0.0), "tyre")
    >>> tyre.stateful, round(tyre.stiffness() / 1e3), round(tyre.relaxation_length, 2)
    (True, 637, 0.5)
    """

    name: str
    fk: float
    kv: float
    c_alpha: float = 0.0
    k: float = 0.0
    c: float = 0.0
    a: float = 0.0
    V: float = 0.0

    @classmethod
    def from_params(cls, p: MixerParams, name: str) -> "ContactLaw":
        """The law ``name`` for the parameters ``p`` (F_k from m1, m2, g, f; kv from :func:`contact_kv`)."""
        if name in STATEFUL_LAWS:
            st = tyre_stiffnesses(p)
            return cls(name, float(friction_limit(p)), 0.0, st["C_alpha"], st["k"], st["damping"],
                       p.tyre_contact_half_length, p.V)
        return cls(name, float(friction_limit(p)), float(contact_kv(p, name)))

    @classmethod
    def from_packed(cls, p: np.ndarray) -> "ContactLaw":
        """The law a packed parameter vector (:func:`pack`) carries, at its time origin."""
        name = law_name(p)
        if name in STATEFUL_LAWS:
            c_alpha = float(p[TCC] * p[TN])
            return cls(name, float(p[FK]), 0.0, c_alpha, c_alpha / float(p[TSIG]), float(p[TC]), float(p[TA]),
                       float(p[TV]))
        return cls(name, float(p[FK]), float(p[KV]))

    @property
    def stateful(self) -> bool:
        """Whether the law has internal states (the ``tyre`` law: patch positions, appended to the state)."""
        return self.name in STATEFUL_LAWS

    @property
    def n_state(self) -> int:
        """Length of the state vector with this law (:func:`n_state`)."""
        return n_state(self.name)

    @property
    def shape(self) -> int:
        """Kernel code of the law: 0 sine, 1 tanh, 2 tyre."""
        return CONTACT_LAWS[self.name]

    @property
    def relaxation_length(self) -> float:
        """Relaxation length sigma = C_alpha / k [m] (``tyre``; 0 for the memoryless laws)."""
        return self.c_alpha / self.k if self.stateful else 0.0

    def _memoryless(self, what):
        if self.stateful:
            raise ParameterError(f"the {self.name} contact law has internal states (the patch position): its "
                                 f"{what} is not a function of the wheel velocity alone; use ContactLaw.patch")

    def force(self, v):
        """Lateral contact force on the wheel [N] at lateral velocity ``v`` [m s^-1] (memoryless laws)."""
        self._memoryless("force")
        return contact_force(np.asarray(v, dtype=float), self.fk, self.kv, self.shape)

    def slip_power(self, v):
        """Slip power -F v [W] at lateral velocity ``v`` [m s^-1] (memoryless laws)."""
        self._memoryless("slip power")
        return slip_power(np.asarray(v, dtype=float), self.fk, self.kv, self.shape)

    def slip_power_slope(self, v):
        """dP/dv [N] at lateral velocity ``v`` [m s^-1] (:func:`slip_power_slope`; memoryless laws)."""
        self._memoryless("slip power slope")
        return slip_power_slope(np.asarray(v, dtype=float), self.fk, self.kv, self.shape)

    def patch(self, e, v):
        """``tyre``: tyre force [N] and patch slip velocity [m s^-1] at deflection ``e`` [m], hub velocity ``v``.

        Elementwise over arrays (:func:`tyre_patch`); the slip power is their product.
        """
        if not self.stateful:
            raise ParameterError(f"the {self.name} contact law has no patch state; use ContactLaw.force")
        return self._patch_all(e, v)

    def stuck_power(self, e, edot):
        """``tyre`` at standstill: slip power [W] from deflection ``e`` [m] and its rate [m s^-1], and its slopes.

        :func:`stuck_patch_power`; the loss a filter that holds the patch stuck reads off its states.
        """
        if not self.stateful:
            raise ParameterError(f"the {self.name} contact law has no patch state; use ContactLaw.slip_power")
        return stuck_patch_power(e, edot, self.fk, self.k, self.c, self.a / self.relaxation_length)

    def _patch_all(self, e, v):
        e, v = np.broadcast_arrays(np.asarray(e, dtype=float), np.asarray(v, dtype=float))
        shape = e.shape
        e = np.ascontiguousarray(e).ravel()
        v = np.ascontiguousarray(v).ravel()
        out = [np.empty(e.shape) for _ in range(2)]
        _patch_arrays(e, v, self.fk, self.c_alpha, self.k, self.c, self.a / self.relaxation_length, self.V, *out)
        return tuple(o.reshape(shape) for o in out)

    def steady_force(self, slip_angle):
        """``tyre``: steady lateral force [N] of the brush model at slip angle ``slip_angle`` [rad].

        ``F = F_k (3 q - 3 q^2 + q^3)`` with ``q = C_alpha tan(alpha) / (3 F_k)`` for q < 1,
        ``F_k`` beyond (Pacejka 2012, ch. 3, parabolic pressure); odd in alpha.
        """
        if not self.stateful:
            raise ParameterError(f"the {self.name} contact law is not a brush model; use ContactLaw.force")
        return brush_force(slip_angle, self.fk, self.c_alpha)

    def damping(self) -> float:
        """Slope -dF/dv at rest [N s m^-1]: F_k kv for the memoryless laws; c / (1 + c V / C_alpha) for ``tyre``."""
        if self.stateful:
            return self.c / (1.0 + self.c * self.V / self.c_alpha)
        return self.fk * self.kv

    def stiffness(self) -> float:
        """Slope -dF/dx at rest with the patch stuck [N m^-1]: k / (1 + c V / C_alpha) for ``tyre``, 0 otherwise.

        At standstill the stuck patch makes the tyre a spring k and damper c to the
        ground: the linearisation a filter needs (:func:`tyre_patch` at rest).
        """
        if self.stateful:
            return self.k / (1.0 + self.c * self.V / self.c_alpha)
        return 0.0

    @property
    def monotonic_limit(self) -> float:
        """Largest |v| [m s^-1] up to which the force grows with |v| (pi/2 / kv for sine; inf otherwise)."""
        return 0.5 * np.pi / self.kv if self.shape == 0 and self.kv > 0 else np.inf


def brush_force(slip_angle, fk, c_alpha):
    """Steady lateral force of the brush model [N], pure side slip, parabolic pressure (Pacejka 2012, ch. 3).

    ``F = F_k (3 q - 3 q^2 + q^3) sign(alpha)``, ``q = min(C_alpha |tan alpha| / (3 F_k), 1)``.

    Parameters
    ----------
    slip_angle : array_like
        Slip angle alpha [rad].
    fk : float
        Friction limit mu F_z [N].
    c_alpha : float
        Cornering stiffness [N rad^-1].

    Examples
    --------
    >>> round(float(brush_force(1e-7, 18515.0, 318000.0)) / 1e-7)   # C_alpha at small slip
    318000
    """
    t = np.tan(np.asarray(slip_angle, dtype=float))
    q = np.minimum(c_alpha * np.abs(t) / (3.0 * fk), 1.0) if fk > 0 else np.ones_like(t)
    return np.sign(t) * fk * q * (3.0 - 3.0 * q + q * q)


def hopper_acceleration(a2, ddphi, phi, sensor_height, g):
    """Lateral specific force measured by an accelerometer on the hopper [m s^-2].

    ``a = x2'' + H phi'' + g sin(phi)``: the lateral acceleration of a point at
    height H above the centre of mass on a body tilted by phi, plus the
    component of gravity the tilted sensor axis picks up (an accelerometer
    measures specific force; rigid-body kinematics, e.g. Titterton & Weston,
    *Strapdown Inertial Navigation Technology*, 2nd ed., 2004, ch. 3).

    Parameters
    ----------
    a2 : array_like
        Lateral acceleration of the centre of mass x2'' [m s^-2].
    ddphi : array_like
        Angular acceleration phi'' [rad s^-2].
    phi : array_like
        Angular deflection [rad].
    sensor_height : float
        Height H of the sensor above the centre of mass [m].
    g : float
        Gravitational acceleration [m s^-2].

    Examples
    --------
    >>> float(hopper_acceleration(1.0, 2.0, 0.0, 0.5, 9.81))
    2.0
    """
    return np.asarray(a2) + sensor_height * np.asarray(ddphi) + g * np.sin(phi)


def hopper_acceleration_jacobian(sensor_height, g, phi=0.0):
    """Partial derivatives of :func:`hopper_acceleration` by (a2, ddphi, phi): (1, H, g cos(phi))."""
    return 1.0, float(sensor_height), float(g * np.cos(phi))


def energy(y, p):
    """Mechanical energy T + Pi [J] of the ``coupled`` model, eqs. (2) and (3).

    With ``d sin(phi)`` in place of the printed ``d sin(omega t)``:

        T  = 1/2 (m1 x1'^2 + m2 x2'^2 + I2 phi'^2 + m3 x3'^2)
        Pi = 1/2 C1 x1^2 + 1/2 C2 (x2 + d sin(phi) - x1)^2 + 1/2 C_K phi^2
             + 1/2 C2 (x3 - x2 - d sin(phi))^2 + 1/2 C1 x3^2

    Parameters
    ----------
    y : ndarray, shape (10,) or (10, n)
        State.
    p : ndarray
        Packed parameters (:func:`pack`).
    """
    x1, x2, x3, phi, v1, v2, v3, dphi = (y[i] for i in range(8))
    kin = 0.5 * (p[M1] * v1**2 + p[M2] * v2**2 + p[I2] * dphi**2 + p[M3] * v3**2)
    u = x2 + p[D] * np.sin(phi)
    pot = 0.5 * (p[C1] * x1**2 + p[C2] * (u - x1) ** 2 + p[CK] * phi**2 + p[C2] * (x3 - u) ** 2 + p[C1] * x3**2)
    return kin + pot


def phi_closed_form(t, p, phi0=0.0, dphi0=0.0, t0=0.0):
    """Exact solution of the decoupled angular equation of ``paper``, eq. (6) line 4.

    ``I2 phi'' + C_K phi = -d m omega^2 R cos(omega t + phase)`` from
    ``phi(t0) = phi0``, ``phi'(t0) = dphi0``.  From rest with zero phase this is
    ``phi = A (cos(omega t) - cos(omega_n t))`` (docs/model.md, section 3) with
    ``A = -m omega^2 R d / (C_K - I2 omega^2)`` and ``omega_n = sqrt(C_K / I2)``.

    Parameters
    ----------
    t : array_like
        Time [s].
    p : ndarray
        Packed parameters (:func:`pack`); ramps must be zero.
    phi0 : float
        Initial angle [rad].
    dphi0 : float
        Initial angular rate [rad s^-1].
    t0 : float
        Initial time [s].

    Returns
    -------
    (ndarray, ndarray)
        phi [rad] and phi' [rad s^-1] at ``t``.
    """
    t = np.asarray(t, dtype=float)
    w, wn = p[OMEGA], np.sqrt(p[CK] / p[I2])
    f0 = p[UAMP] * w * w
    a = -p[D] * f0 / (p[CK] - p[I2] * w * w)
    th0 = w * t0 + p[UPHASE]
    b = phi0 - a * np.cos(th0)
    c = (dphi0 + a * w * np.sin(th0)) / wn
    s = t - t0
    phi = a * np.cos(w * t + p[UPHASE]) + b * np.cos(wn * s) + c * np.sin(wn * s)
    dphi = -a * w * np.sin(w * t + p[UPHASE]) - b * wn * np.sin(wn * s) + c * wn * np.cos(wn * s)
    return phi, dphi


def linear_jacobian(p: np.ndarray) -> np.ndarray:
    """Jacobian of the motion equations at rest over the dynamic states, forcing removed (finite differences).

    8 x 8 over the mechanical states; 10 x 10 with the patch positions for the
    ``tyre`` law (:func:`dynamic_states`, in that order; the patch stuck).  The
    contact laws are steepest at zero velocity, so its eigenvalues bound the
    stiffness, and its matrix exponential over a period approximates the
    monodromy matrix of the periodic orbit (used for Newton shooting).
    """
    eps = 1e-7
    q = _without_forcing(p)
    name = law_name(p)
    idx = dynamic_states(name)
    ys = np.zeros((len(idx) + 1, n_state(name)))
    for col, j in enumerate(idx):
        ys[col + 1, j] = eps
    out = np.empty_like(ys)
    _rhs_rows(q[T0], ys, q, out)
    return ((out[1:, idx] - out[0, idx]) / eps).T


@njit(cache=True)
def _rhs_rows(t, ys, p, out):
    """The right-hand side at time t for each row of ``ys`` (compiled: the tyre law's solve is scalar)."""
    for i in range(ys.shape[0]):
        rhs_into(t, ys[i], p, out[i])


def harmonic_response(p: np.ndarray, jac: np.ndarray | None = None) -> np.ndarray:
    """Complex amplitudes Y of the steady harmonic response of the equations linearised at rest.

    The forcing of the dynamic states (:func:`dynamic_states`) is
    ``B_c cos(omega t) + B_s sin(omega t)`` (the right-hand side at rest at t = 0
    and at a quarter period); the linear steady state is ``Re(Y e^{i omega t})``
    with ``(i omega I - J) Y = B_c - i B_s`` (J from :func:`linear_jacobian`).
    With the ``tyre`` law at standstill this is the response with the patches
    stuck: the tyre a spring k and damper c to the ground.

    Parameters
    ----------
    p : ndarray
        Packed parameters (:func:`pack`), ramps zero, omega > 0.
    jac : ndarray, optional
        The Jacobian at rest, when already computed.

    Returns
    -------
    ndarray of complex, shape (8,) or (10,)
        Amplitudes of the dynamic states (x1, x2, x3, phi, v1, v2, v3, dphi[, p1, p3]),
        SI units; NaN where the linearisation is undamped at omega (a resonance).
    """
    name = law_name(p)
    idx = dynamic_states(name)
    jac = linear_jacobian(p) if jac is None else jac
    w = p[OMEGA]
    y0 = np.zeros(n_state(name))
    b_c = rhs(p[T0], y0, p)[idx]
    b_s = rhs(p[T0] + 0.5 * np.pi / w, y0, p)[idx]
    try:
        return np.linalg.solve(1j * w * np.eye(len(idx)) - jac, b_c - 1j * b_s)
    except np.linalg.LinAlgError:
        return np.full(len(idx), np.nan + 0j)


def linear_spectral_radius(p: np.ndarray) -> float:
    """Largest eigenvalue magnitude [s^-1] of the equations linearised at rest (:func:`linear_jacobian`)."""
    return float(np.max(np.abs(np.linalg.eigvals(linear_jacobian(p)))))


def _without_forcing(p):
    q = p.copy()
    q[UAMP] = 0.0
    q[UAMP_RATE] = 0.0
    q[MODEL] = min(q[MODEL], 1.0)
    return q
