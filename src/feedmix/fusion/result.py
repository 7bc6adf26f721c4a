"""The result object of one fused log (:class:`FusionResult`) and its output columns."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import statespace as ss

#: Output columns of :meth:`FusionResult.to_pandas` with their units.
COLUMNS = {"t": "s"}
for _n, _u in zip(ss.STATE_NAMES[:8], ss.STATE_UNITS[:8]):
    COLUMNS[_n] = _u
    COLUMNS[_n + "_std"] = _u
COLUMNS.update({"slip_power_1": "W", "slip_power_1_std": "W", "slip_power_3": "W", "slip_power_3_std": "W",
                "unbalance_force": "N", "unbalance_force_std": "N", "omega": "rad s^-1", "nis": "1",
                "mixture_mass": "kg", "mixture_mass_std": "kg", "segment": "1", "auger_on": "1"})


@dataclass
class FusionResult:
    """Smoothed states and derived quantities of one fused log.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time [s from the start of the log].
    x : ndarray, shape (N, 11)
        Smoothed state (:data:`statespace.STATE_NAMES`).
    std : ndarray, shape (N, 9)
        Its standard deviation for x1..dphi and the bias b
        (:data:`feedmix.fusion.smoothing.STD_STATES`; the unbalance's is ``unbalance_force_std``).
    slip_power, slip_power_std : ndarray, shape (N, 2)
        Posterior mean and standard deviation of the slip power of wheels 1, 3 [W].
    unbalance_force, unbalance_force_std : ndarray, shape (N,)
        Amplitude of the rotating unbalance force sqrt(f_c^2 + f_s^2) [N].
    omega : ndarray, shape (N,)
        Auger speed [rad s^-1] (channel or tracked estimate).
    nis : ndarray, shape (N,)
        Normalised innovation squared per sample (NaN where missing).
    summary : dict
        Slip energy per wheel with its standard deviation, unbalance, speed,
        noise settings, diagnostics, segments, warnings (JSON-ready).
    mixture_mass, mixture_mass_std : ndarray, shape (N,), optional
        Mixture mass m = A / (omega^2 R_net) from the fused unbalance [kg]
        (NaN where the auger is off).
    segment : ndarray of int, shape (N,), optional
        Index of the segment (``summary["segments"]``) each sample belongs to.
    auger_on : ndarray of bool, shape (N,), optional
        Whether the auger turns at each sample.
    """

    t: np.ndarray
    x: np.ndarray
    std: np.ndarray
    slip_power: np.ndarray
    slip_power_std: np.ndarray
    unbalance_force: np.ndarray
    unbalance_force_std: np.ndarray
    omega: np.ndarray
    nis: np.ndarray
    summary: dict = field(default_factory=dict)
    model: ss.StateSpace | None = None
    innov: np.ndarray | None = None
    mixture_mass: np.ndarray | None = None
    mixture_mass_std: np.ndarray | None = None
    segment: np.ndarray | None = None
    auger_on: np.ndarray | None = None

    @property
    def diverged(self) -> bool:
        """True when the innovation tests flag the filter as diverged."""
        return bool(self.summary.get("diagnostics", {}).get("diverged", False))

    def to_pandas(self, start: int = 0, stop: int | None = None) -> pd.DataFrame:
        """One row per sample (rows ``start:stop``) with the columns of :data:`COLUMNS` (SI units)."""
        return pd.DataFrame(self.columns(start, stop))[list(COLUMNS)]

    def columns(self, start: int = 0, stop: int | None = None) -> dict:
        """The columns of :data:`COLUMNS` over rows ``start:stop`` as NumPy arrays (views where possible)."""
        sl = slice(start, stop)
        t = self.t[sl]
        n = len(t)
        data = {"t": t}
        for i, name in enumerate(ss.STATE_NAMES[:8]):
            data[name] = self.x[sl, i]
            data[name + "_std"] = self.std[sl, i]
        data["slip_power_1"], data["slip_power_3"] = self.slip_power[sl, 0], self.slip_power[sl, 1]
        data["slip_power_1_std"], data["slip_power_3_std"] = self.slip_power_std[sl, 0], self.slip_power_std[sl, 1]
        data["unbalance_force"] = self.unbalance_force[sl]
        data["unbalance_force_std"] = self.unbalance_force_std[sl]
        data["omega"] = self.omega[sl]
        data["nis"] = self.nis[sl]
        data["mixture_mass"] = np.full(n, np.nan) if self.mixture_mass is None else self.mixture_mass[sl]
        data["mixture_mass_std"] = np.full(n, np.nan) if self.mixture_mass_std is None else self.mixture_mass_std[sl]
        data["segment"] = (np.zeros(n, dtype=np.int32) if self.segment is None
                           else self.segment[sl].astype(np.int32))
        data["auger_on"] = np.ones(n, dtype=bool) if self.auger_on is None else self.auger_on[sl].astype(bool)
        return {name: data[name] for name in COLUMNS}
