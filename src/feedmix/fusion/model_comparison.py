"""Measured against simulated: lateral-acceleration spectra and slip energy for the same phase (for the report)."""

from __future__ import annotations

import numpy as np
from scipy.signal import welch

from .. import dynamics as dyn
from ..simulate import simulate
from .inputs import valid_channel
from .segments import runs_of


#: Holes of at most this many samples (dropped samples, not measured: feedmix.sensors.timebase.bridged) are
#: filled by linear interpolation for the spectrum only: a spectral estimate over minutes does not see them.
SPECTRUM_FILL = 3


def _fill_short_holes(x, longest: int = SPECTRUM_FILL):
    """``x`` with runs of at most ``longest`` missing samples between finite ones filled linearly."""
    bad = ~np.isfinite(x)
    if not bad.any():
        return x
    out = x.copy()
    idx = np.arange(len(x))
    for a, b, missing in runs_of(bad):
        if missing and b - a <= longest and a > 0 and b < len(x):
            out[a:b] = np.interp(idx[a:b], [a - 1, b], [x[a - 1], x[b]])
    return out


def _psd(x, rate, nper):
    """Welch PSD averaged over the gap-free runs of ``x`` at least ``nper`` long (weighted by length).

    Holes of up to :data:`SPECTRUM_FILL` samples are filled first.
    """
    x = _fill_short_holes(np.asarray(x, dtype=float))
    good = np.isfinite(x)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], good.astype(np.int8), [0]])))
    acc, wsum, f = None, 0, None
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a >= nper:
            f, p = welch(x[a:b] - np.mean(x[a:b]), fs=rate, nperseg=nper)
            acc = p * (b - a) if acc is None else acc + p * (b - a)
            wsum += b - a
    return f, (acc / wsum if acc is not None else None)


def compare_with_model(log, result, params, design, settings, nperseg: int | None = None) -> dict:
    """Measured against simulated: lateral-acceleration spectra and slip energy for the same phase.

    Parameters
    ----------
    log : DataFrame
        The fused log.
    result : FusionResult
        Its fusion.
    params : MixerParams
        Parameters to simulate with (the auger speed is the fused estimate).
    design : Design or str
    settings : FusionSettings
        Gives the model and contact law; the sensor height is the one the fusion used.
    nperseg : int, optional
        Welch segment length [samples]; about 20 s by default.

    Returns
    -------
    dict
        ``frequency`` [Hz], ``psd_measured`` and ``psd_simulated`` [(m s^-2)^2 Hz^-1],
        ``slip_energy_fused`` and ``slip_energy_simulated`` [J] per wheel, with the
        fused standard deviation, and ``duration`` [s].
    """
    s = result.summary
    rate = s["rate_hz"]
    n = len(log)
    duration = (n - 1) / rate
    p = params.replace(omega=s["omega"]["value_rad_s"])
    height = s.get("sensor_height_m", settings.sensor_height)
    sim = simulate(p, design, model=settings.model, contact=settings.contact, duration=duration, rate=rate)
    df = sim.to_pandas()
    acc_sim = dyn.hopper_acceleration(df["a2"].to_numpy(), df["ddphi"].to_numpy(), df["phi"].to_numpy(), height, p.g)
    nper = nperseg or int(min(n, 2 ** int(np.log2(max(20 * rate, 16)))))
    f, psd_meas = _psd(valid_channel(log, "acc_lat"), rate, nper)
    _, psd_sim = _psd(acc_sim, rate, nper)
    return {"frequency": f, "psd_measured": psd_meas, "psd_simulated": psd_sim, "duration": duration,
            "slip_energy_fused": np.array([s["slip_energy_J"]["wheel_1"], s["slip_energy_J"]["wheel_3"]]),
            "slip_energy_fused_std": np.array([s["slip_energy_std_J"]["wheel_1"], s["slip_energy_std_J"]["wheel_3"]]),
            "slip_energy_simulated": np.asarray(sim.slip_energy, dtype=float)}
