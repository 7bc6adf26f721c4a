"""Uncertainty beyond the filter's statistical sigma: model form and the parameters taken as known.

The smoother's posterior is conditional on the model: its standard deviation
shrinks with the log's length while a wrong model's bias stays.  Two more
terms make the interval a user reads:

* Model form: the same log fused with every model variant and contact law
  that applies (:data:`MODEL_VARIANTS` x :data:`CONTACT_VARIANTS`).  Their
  spread is taken as uniform between the main estimate and +-(the largest
  deviation of a variant), standard deviation ``max |E_v - E| / sqrt(3)``.
  A variant whose fused unbalance leaves the declared design's by more than
  ``settings.unbalance_tolerance`` while the main fusion's stays inside is
  listed but left out of the spread: the free unbalance state absorbs a
  wrong model's gain error, and the declared design and load say how much
  unbalance there is.
  With one forcing frequency the variants fit the data equally well (the
  free unbalance absorbs a gain error); with several auger speeds their
  likelihoods differ (their frequency responses do), and the variant the
  data prefer is reported.
* Parameters taken as known (C2, f): first-order propagation,
  ``(E(p + sigma_p) - E(p))`` per parameter, from fusions with each
  parameter moved by its standard deviation.  f's standard deviation comes
  from its plausible band in :class:`feedmix.params.MixerParams` (uniform:
  width / sqrt(12)); C2's is assumed (10 %: no band is published).

The total is the root sum of squares of the statistical, model-form and
parameter terms (independent sources).  For logs longer than
``settings.variant_window`` the extra fusions run on the opening stretch and
their relative deviations are applied to the whole log.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import dynamics as dyn
from ..params import MixerParams

#: Model variants the filter can linearise (the paper's eq. (7) as printed is excluded, see dynamics).
MODEL_VARIANTS = ("paper", "coupled")
#: Contact laws that apply at standstill: the paper's sine law and the tyre law (its patch stuck in the
#: filter; its driving runs as ``rolling``).  Coulomb friction is not among them: at standstill its slip is
#: set by its regularisation, not by physics (docs/contact.md); the tyre law has its friction limit with the
#: carcass's stiffness and damping.  ``rolling`` needs a forward speed V > 0 and applies when driving.
CONTACT_VARIANTS = ("sine", "tyre")


def parameter_std(params: MixerParams, settings) -> dict:
    """Relative standard deviations [-] of the parameters the filter takes as known, and their sources."""
    lo, hi = MixerParams.spec("f")["plausible"]
    f_rel = settings.f_rel_std if settings.f_rel_std is not None else (hi - lo) / math.sqrt(12) / params.f
    return {"f": (float(f_rel), "settings" if settings.f_rel_std is not None
                  else f"plausible band {lo:g}-{hi:g} (uniform) of feedmix.params"),
            "C2": (float(settings.C2_rel_std), "settings" if settings.C2_rel_std != 0.1 else "assumed 10 %")}


def variants(settings, driving: bool) -> list[tuple[str, str]]:
    """(model, contact) pairs to fuse besides the main one."""
    laws = CONTACT_VARIANTS + (("rolling",) if driving else ())
    return [(m, c) for m in MODEL_VARIANTS for c in laws if (m, c) != (settings.model, settings.contact)]


def combine(stat_sd, model_dev, param_dev):
    """Total standard deviation: root sum of squares of statistical, model-form and parameter terms.

    Parameters
    ----------
    stat_sd : ndarray
        Statistical standard deviation [J].
    model_dev : ndarray, shape (V, ...)
        Deviations of the variants from the main estimate [J].
    param_dev : ndarray, shape (P, ...)
        Changes of the estimate for a one-sigma change of each parameter [J].

    Returns
    -------
    (total, model_sd, param_sd)
    """
    model_sd = (np.max(np.abs(model_dev), axis=0) / math.sqrt(3.0)) if len(model_dev) else np.zeros_like(stat_sd)
    param_sd = np.sqrt(np.sum(np.square(param_dev), axis=0)) if len(param_dev) else np.zeros_like(stat_sd)
    return np.sqrt(stat_sd**2 + model_sd**2 + param_sd**2), model_sd, param_sd


def repack(prep, params: MixerParams, model: str, contact: str):
    """``prep`` with other parameters, model or contact law (the speed track and data are kept)."""
    p = params.replace(omega=prep.omega)
    return dataclasses.replace(prep, params=p, packed=dyn.pack(p, prep.r_net, prep.phase_net, model, contact))
