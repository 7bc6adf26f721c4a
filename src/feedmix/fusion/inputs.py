"""What is read from a log before filtering: schema checks, rate, channels, noise level, auger speed, motion.

:func:`prepare` gathers them, with the packed model parameters, into a
:class:`PreparedLog` that the filter passes (:mod:`feedmix.fusion.smoothing`)
take.  The log is never modified.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import dynamics as dyn
from ..designs import Design, get_design, net_unbalance
from ..errors import FeedmixError
from ..params import MixerParams
from . import spectrum
from . import statespace as ss
from .segments import driving_mask
from .settings import FusionSettings
from .speed import SpeedTrack, track_speed


class FusionInputError(FeedmixError, ValueError):
    """A log cannot be fused: missing channel, too few samples, a rate that cannot resolve the auger."""


#: Fewest samples a log must hold (and fewest auger revolutions).
MIN_SAMPLES = 500
MIN_REVOLUTIONS = 10
#: Fewest samples per auger revolution.
MIN_SAMPLES_PER_REV = 8
#: Largest acceleration a measurement channel may hold [m s^-2]: about 200 g, the range of shock
#: accelerometers; a mixer's hopper vibrates at a few m s^-2, so a larger value is a unit or scaling error.
ACC_LIMIT = 2000.0


def check_log(log: pd.DataFrame, omega_hint: float | None = None) -> tuple[float, tuple]:
    """Check a log against the field-log schema; return its rate [Hz] and measurement channels.

    Raises :class:`FusionInputError` with a one-line message saying what is missing.
    """
    if "t" not in log.columns:
        raise FusionInputError("the log has no time column 't' [s]")
    if "acc_lat" not in log.columns:
        raise FusionInputError("the log has no lateral acceleration column 'acc_lat' [m/s^2]")
    n = len(log)
    if n < MIN_SAMPLES:
        raise FusionInputError(f"the log has {n} samples; the filter needs at least {MIN_SAMPLES}")
    t = log["t"].to_numpy(dtype=float)
    dt = np.diff(t)
    if not np.all(np.isfinite(t)) or np.any(dt <= 0):
        raise FusionInputError("the log's time column 't' must be finite and strictly increasing")
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 1e-3 * h:
        raise FusionInputError(f"the log's rate is not uniform (steps from {dt.min():.6g} to {dt.max():.6g} s); "
                               "resample it first")
    rate = 1.0 / h
    acc = valid_channel(log, "acc_lat")
    if np.count_nonzero(np.isfinite(acc)) < MIN_SAMPLES:
        raise FusionInputError(f"the log's lateral channel 'acc_lat' has {np.count_nonzero(np.isfinite(acc))} "
                               f"valid samples; the filter needs at least {MIN_SAMPLES}")
    for name in (c for c in ss.CHANNELS if c in log.columns):
        z = np.abs(valid_channel(log, name))
        if np.nanmax(z, initial=0.0) > ACC_LIMIT:
            i = int(np.nanargmax(z))
            raise FusionInputError(f"the log's '{name}' reaches {z[i]:.3g} m/s^2 at t = {t[i]:.6g} s, beyond "
                                   f"{ACC_LIMIT:g} m/s^2 (about 200 g): a unit or scaling error (the normalised "
                                   "log is in m/s^2)")
    if omega_hint is not None and omega_hint > 0:
        f_aug = omega_hint / (2 * math.pi)
        if rate < MIN_SAMPLES_PER_REV * f_aug:
            raise FusionInputError(f"the log's rate {rate:.3g} Hz cannot resolve the auger frequency "
                                   f"{f_aug:.3g} Hz; at least {MIN_SAMPLES_PER_REV * f_aug:.3g} Hz is needed")
        if n / rate < MIN_REVOLUTIONS / f_aug:
            raise FusionInputError(f"the log spans {n / rate:.3g} s, fewer than {MIN_REVOLUTIONS} auger "
                                   f"revolutions ({MIN_REVOLUTIONS / f_aug:.3g} s)")
    channels = tuple(c for c in ss.CHANNELS if c in log.columns and np.any(np.isfinite(valid_channel(log, c))))
    return rate, channels


def valid_channel(log, name) -> np.ndarray:
    """A channel as float array with NaN where it is missing, not finite, or ``valid`` is False."""
    z = log[name].to_numpy(dtype=float).copy()
    if "valid" in log.columns:
        z[~log["valid"].to_numpy(dtype=bool)] = np.nan
    z[~np.isfinite(z)] = np.nan
    return z


def measurement_noise(z, t, rate, channels, settings):
    """Noise standard deviation per channel [m s^-2] of the measurements ``z`` (N, m) and how it was obtained."""
    out, how = [], []
    for c, ch in enumerate(channels):
        zc = z[:, c]
        given = settings.accel_noise if ch == "acc_lat" else settings.hub_noise
        if given is not None:
            out.append(float(given))
            how.append("settings")
        elif settings.quiet_start is not None and settings.quiet_end is not None:
            sel = (t >= settings.quiet_start) & (t <= settings.quiet_end) & np.isfinite(zc)
            if np.count_nonzero(sel) < 50:
                raise FusionInputError(f"the quiet stretch {settings.quiet_start:g}-{settings.quiet_end:g} s "
                                       f"holds {np.count_nonzero(sel)} valid samples of {ch!r}; at least 50 needed")
            out.append(float(np.std(zc[sel])))
            how.append("quiet stretch")
        else:
            out.append(spectrum.noise_floor(zc, rate))
            how.append("spectrum floor")
    return np.array(out), how


def prior_spread(params: MixerParams, r_net: float) -> np.ndarray:
    """Broad prior standard deviations of the state (zero mean), in state units.

    Positions 0.5 m, angle 0.3 rad, velocities 2 m/s, angular rate 5 rad/s:
    about twice the paper's baseline response (Fig. 3-4); harmonic states
    twice the design's unbalance force (at least 1 kN); bias 0.5 m/s^2 (50 mg).
    """
    f_nom = params.m * params.omega**2 * r_net
    return np.array([0.5, 0.5, 0.5, 0.3, 2.0, 2.0, 2.0, 5.0, max(2 * f_nom, 1e3), max(2 * f_nom, 1e3), 0.5])


@dataclass
class PreparedLog:
    """A checked log (or a stretch of one) with what the filter needs from it.

    Attributes
    ----------
    rate : float
        Sample rate [Hz].
    channels : tuple of str
        Measurement channels used.
    z : ndarray, shape (N, m)
        Measurements [m s^-2], NaN where missing.
    R : ndarray, shape (m,)
        Measurement-noise variances [m^2 s^-4]; ``noise_source`` says how each was found.
    omega : float
        Median auger speed over the samples with the auger on [rad s^-1].
    track : SpeedTrack
        Speed, phase and on/off state per sample (:mod:`feedmix.fusion.speed`).
    params : MixerParams
        Parameters with ``omega`` set to the median speed.
    r_net, phase_net : float
        Net unbalance radius [m] and phase [rad] of the design.
    packed : ndarray
        Packed parameters (:func:`feedmix.dynamics.pack`).
    spread : ndarray
        Prior standard deviations (:func:`prior_spread`).
    t : ndarray, shape (N,)
        Time [s from the start of the log].
    driving : ndarray of bool, shape (N,)
        Where the mixer drives; ``driving_source`` says how that was found.
    offset : int
        Index of the first sample in the whole log.
    """

    rate: float
    channels: tuple
    z: np.ndarray
    R: np.ndarray
    noise_source: list
    omega: float
    track: SpeedTrack
    params: MixerParams
    r_net: float
    phase_net: float
    packed: np.ndarray
    spread: np.ndarray
    t: np.ndarray
    driving: np.ndarray
    driving_source: str
    offset: int = 0

    @property
    def contact_law(self) -> dyn.ContactLaw:
        """The contact law of the packed parameters."""
        return dyn.ContactLaw.from_packed(self.packed)

    @property
    def omega_t(self) -> np.ndarray:
        """Auger speed per sample [rad s^-1]."""
        return self.track.omega

    def stretch(self, a: int, b: int, settings: FusionSettings) -> "PreparedLog":
        """Samples ``a:b`` as a prepared log of their own, with their own noise estimate."""
        z = self.z[a:b]
        if a == 0 and b >= len(self.z):  # all of it: its noise estimate is this one's (the same samples)
            R_std, how = np.sqrt(self.R), list(self.noise_source)
        else:
            R_std, how = measurement_noise(z, self.t[a:b], self.rate, self.channels, settings)
        if np.any(~(R_std > 0)):
            R_std, how = np.sqrt(self.R), list(self.noise_source)
        tr = self.track
        track = SpeedTrack(tr.omega[a:b], tr.phase[a:b] if len(tr.phase) else tr.phase, tr.on[a:b],
                           tr.envelope[a:b] if len(tr.envelope) else tr.envelope, tr.source, tr.median, tr.windows)
        return dataclasses.replace(self, z=z, R=R_std**2, noise_source=how, track=track, t=self.t[a:b],
                                   driving=self.driving[a:b], offset=self.offset + a)


def prepare(log: pd.DataFrame, params: MixerParams, design: Design | str, settings: FusionSettings) -> PreparedLog:
    """Checks, auger speed and phase, on/off and driving state, and measurement noise of a log."""
    if isinstance(design, str):
        design = get_design(design)
    rate, channels = check_log(log, params.omega)
    r_net, phase_net = net_unbalance(design)
    base = dyn.pack(params, r_net, phase_net, settings.model, settings.contact)
    modes = ss.lightly_damped_modes(ss.continuous_matrix(base))
    z = np.column_stack([valid_channel(log, c) for c in channels])
    t = log["t"].to_numpy(dtype=float) - float(log["t"].iloc[0])
    R_std, how = measurement_noise(z, t, rate, channels, settings)
    if np.any(~(R_std > 0)):
        raise FusionInputError("the measurement-noise level came out as zero or could not be estimated (no "
                               "stretch of valid samples); give it with --set fusion.accel_noise=... [m/s^2]")
    channel = None
    if "omega" in log.columns and np.any(np.isfinite(log["omega"].to_numpy(dtype=float))):
        channel = log["omega"].to_numpy(dtype=float)
    band = (settings.omega_band_lo * params.omega, min(settings.omega_band_hi * params.omega, math.pi * rate * 0.8))
    track = track_speed(z[:, 0], rate, params.omega, band, modes, window=settings.omega_window,
                        revs=settings.phase_window, noise_std=float(R_std[0]), omega_channel=channel)
    if not np.any(track.on):
        if track.source == "channel":
            raise FusionInputError(f"the log's 'omega' channel never exceeds 30 % of the nominal speed "
                                   f"{params.omega:.3g} rad/s: the auger is off throughout")
        raise FusionInputError(f"no auger line found in the acceleration spectrum between {band[0]:.3g} and "
                               f"{band[1]:.3g} rad/s; give the speed with an 'omega' channel")
    omega = track.median
    check_log(log, omega)
    p = params.replace(omega=omega)
    packed = dyn.pack(p, r_net, phase_net, settings.model, settings.contact)
    driving, driving_source = driving_mask(log, rate)
    return PreparedLog(rate, channels, z, R_std**2, how, omega, track, p, r_net, phase_net, packed,
                       prior_spread(p, r_net), t, driving, driving_source)
