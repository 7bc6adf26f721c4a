"""Slip power under the smoother's Gaussian posterior of the wheel states, and quadrature weights.

The contact law comes from :class:`feedmix.dynamics.ContactLaw`; this module
only takes expectations of its slip power: of the wheel velocity alone for
the memoryless laws, of the tyre deflection and velocity for the ``tyre``
law, whose filter model holds the patch stuck (:mod:`feedmix.fusion.statespace`).
The slip energy's posterior variance is that of a
:class:`feedmix.fusion.kalman.LinearFunctional`
(:func:`feedmix.fusion.smoothing.segment_functional`).
"""

from __future__ import annotations

import numpy as np

from .. import dynamics as dyn
_CHUNK = 131072


def expected_slip_power(mean, var, law: dyn.ContactLaw):
    """Expected slip power E[-F(v) v] [W] for v ~ N(mean, var), and its standard deviation [W].

    Parameters
    ----------
    mean, var : ndarray
        Posterior mean [m s^-1] and variance [m^2 s^-2] of the wheel velocity.
    law : feedmix.dynamics.ContactLaw
        The wheel's contact law ``F = -F_k shape(kv v)``.

    Notes
    -----
    Sine law, closed forms (Stein's lemma, E[v f(v)] = mu E[f] + s^2 E[f'] for Gaussian v):
    ``E[v sin(kv v)] = exp(-kv^2 var / 2) (mean sin(kv mean) + kv var cos(kv mean))``, and the
    second moment from the Gaussian characteristic function.  Tanh laws: 20-point
    Gauss-Hermite quadrature.
    """
    mean = np.asarray(mean, dtype=float)
    var = np.maximum(np.asarray(var, dtype=float), 0.0)
    if mean.ndim == 1 and len(mean) > _CHUNK:
        # in chunks: the quadrature holds 20 nodes per sample
        parts = [expected_slip_power(mean[a:a + _CHUNK], var[a:a + _CHUNK], law) for a in range(0, len(mean), _CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    if law.shape == 0:
        fk, kv = law.fk, law.kv
        e = fk * np.exp(-0.5 * kv * kv * var) * (mean * np.sin(kv * mean) + kv * var * np.cos(kv * mean))
        # E[v^2 sin^2(kv v)] = (E[v^2] - Re E[v^2 exp(2 i kv v)]) / 2, with
        # E[v^2 exp(i a v)] = (var + (mean + i a var)^2) exp(i a mean - a^2 var / 2)
        a = 2.0 * kv
        c = mean + 1j * a * var
        m2 = fk * fk * 0.5 * (mean * mean + var - np.real((var + c * c) * np.exp(1j * a * mean - 0.5 * a * a * var)))
        return e, np.sqrt(np.maximum(m2 - e * e, 0.0))
    xg, wg = np.polynomial.hermite_e.hermegauss(20)
    wg = wg / wg.sum()
    sd = np.sqrt(var)
    v = mean[..., None] + sd[..., None] * xg
    p = law.slip_power(v)
    m2 = np.sum(p * p * wg, axis=-1)
    e = np.sum(p * wg, axis=-1)
    return e, np.sqrt(np.maximum(m2 - e * e, 0.0))


#: Gauss-Hermite (probabilists') nodes and weights per dimension of the tyre law's 2-D expectation: exact for
#: polynomials of degree 5 in each variable; the posterior's spread is a few per mille of the motion.
_GH_NODES, _GH_WEIGHTS = np.polynomial.hermite_e.hermegauss(3)
_GH_WEIGHTS = _GH_WEIGHTS / _GH_WEIGHTS.sum()


def expected_patch_power(mean_e, mean_v, var_e, var_v, cov_ev, law: dyn.ContactLaw):
    """Expected slip power E[F u] [W] of the ``tyre`` law for Gaussian (e, v), and its standard deviation [W].

    Parameters
    ----------
    mean_e, mean_v : ndarray
        Posterior means of the tyre deflection [m] and of its rate [m s^-1]: the
        filter's wheel position and velocity, its patch being stuck.
    var_e, var_v, cov_ev : ndarray
        Their variances [m^2], [m^2 s^-2] and covariance [m^2 s^-1].
    law : feedmix.dynamics.ContactLaw
        A stateful law (``tyre``).

    Notes
    -----
    The power is the patch law's at standstill from the deflection and its rate
    (:func:`feedmix.dynamics.stuck_patch_power`): below breakaway the micro-slip
    of the patch edges on loading (Dupont et al. 2002).  3 x 3 Gauss-Hermite
    points on the Cholesky factor of the 2 x 2 covariance.
    """
    me, mv = np.asarray(mean_e, dtype=float), np.asarray(mean_v, dtype=float)
    l11 = np.sqrt(np.maximum(var_e, 0.0))
    l21 = np.where(l11 > 0, cov_ev / np.where(l11 > 0, l11, 1.0), 0.0)
    l22 = np.sqrt(np.maximum(np.asarray(var_v, dtype=float) - l21 * l21, 0.0))
    e_sum = np.zeros(me.shape)
    m2 = np.zeros(me.shape)
    for z1, w1 in zip(_GH_NODES, _GH_WEIGHTS):
        for z2, w2 in zip(_GH_NODES, _GH_WEIGHTS):
            p, _, _ = law.stuck_power(me + l11 * z1, mv + l21 * z1 + l22 * z2)
            e_sum += w1 * w2 * p
            m2 += w1 * w2 * p * p
    return e_sum, np.sqrt(np.maximum(m2 - e_sum * e_sum, 0.0))


def patch_demand(mean_e, mean_v, var_e, var_v, cov_ev, law: dyn.ContactLaw):
    """Force the stuck patch must carry, ``F = k e + c v`` [N], and its posterior standard deviation [N].

    With ``|F| + 2 sd >= mu N`` the patch may slide: there the filter's stuck
    linearisation does not hold (``k``, ``c``: :meth:`feedmix.dynamics.ContactLaw.stiffness`,
    :meth:`~feedmix.dynamics.ContactLaw.damping`).
    """
    k, c = law.stiffness(), law.damping()
    f = k * np.asarray(mean_e, dtype=float) + c * np.asarray(mean_v, dtype=float)
    var = k * k * np.asarray(var_e) + c * c * np.asarray(var_v) + 2.0 * k * c * np.asarray(cov_ev)
    return f, np.sqrt(np.maximum(var, 0.0))


def patch_power_slopes(u, law: dyn.ContactLaw):
    """Slopes of the tyre law's slip power for the functionals ``(e_w, v_w)`` in pairs of rows.

    ``u`` has shape (2 J, N): rows ``2 j`` the deflections [m], ``2 j + 1`` the
    velocities [m s^-1]; returns dP/de [N s^-1] and dP/dv [N] in the same layout.
    """
    u = np.asarray(u, dtype=float)
    _, pe, pv = law.stuck_power(u[0::2], u[1::2])
    out = np.empty_like(u)
    out[0::2], out[1::2] = pe, pv
    return out


def trapezoid_weights(n: int, dt: float) -> np.ndarray:
    """Trapezoid quadrature weights [s] of ``n`` samples ``dt`` apart."""
    w = np.full(n, float(dt))
    w[0] *= 0.5
    w[-1] *= 0.5
    return w
