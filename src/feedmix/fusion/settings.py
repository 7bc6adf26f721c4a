"""Settings of the fusion stage: the :class:`FusionSettings` record and the parsing of its string overrides."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import ParameterError
from ..laws import KERNEL_LAWS, PAPER_LAW
from . import kalman
from . import statespace as ss


@dataclass(frozen=True)
class FusionSettings:
    """Settings of the fusion stage (SI units).

    Attributes
    ----------
    sensor_height : float or None
        Height H of the hopper accelerometer above the mixer's centre of mass [m].
        Required: :func:`feedmix.fusion.fuse` refuses None.  It cannot be
        estimated from the lateral channel: the profile likelihood over H on
        simulated logs peaks at the same height whatever the true one (0, 0.5
        or 1.2 m), because ``H phi''`` trades off against the free unbalance
        and the torque noise.
    model, contact : str
        Model variant and contact law the filter linearises (:mod:`feedmix.dynamics`).
    accel_noise : float or None
        Standard deviation of the lateral accelerometer's noise per sample
        [m s^-2]; estimated from the log when None.
    hub_noise : float or None
        The same for the wheel-hub accelerometers [m s^-2].
    quiet_start, quiet_end : float or None
        A stretch of the log [s from start] with the auger off: its variance
        gives the noise level.  Otherwise the spectrum's white floor is used.
    hopper_force, wheel_force, torque, unbalance, bias : float
        Process-noise densities, see :class:`feedmix.fusion.statespace.ProcessNoise`
        (units m^2 s^-3, m^2 s^-3, rad^2 s^-3, N^2 s^-1, m^2 s^-5).
    omega_window : float
        Window of the auger-speed tracker [s].
    omega_band_lo, omega_band_hi : float
        Search band of the auger speed, as multiples of the nominal speed [-].
    statlin_iterations : int
        Fixed-point iterations of the contact-law linearisation.
    statlin_window : float
        Stretch of the log the linearisation is iterated on [s].
    init_window : float
        Stretch used for the prior's first pass [s].
    prior_inflation : float
        Factor on the prior covariance from the first pass (its data are
        used twice) [-].
    steady_tol : float
        Steady-state switch tolerance of the fast filter (0: never) [-].
    nis_confidence : float
        Two-sided confidence of the NIS band [-].
    divergence_fraction : float
        The filter is flagged as diverged when fewer NIS values than this
        lie in their band, or the mean NIS leaves [1/3, 3] [-].
    speed_bin : float
        Width of the auger-speed bins of the filter's model bank, relative to
        the median speed [-] (:func:`feedmix.fusion.statespace.speed_bins`).
    phase_window : float
        Low-pass window of the auger line's envelope [revolutions] (:mod:`feedmix.fusion.speed`).
    min_segment : float
        Shortest segment [s]; shorter stretches join their neighbours.
    load_window, load_rate : float
        The load is changing where the relative unbalance moves by more than
        ``load_rate`` [-] within ``load_window`` [s] (:mod:`feedmix.fusion.segments`).
    phi_limit : float
        Largest |phi| [rad] of the linearisation ``sin(phi) ~ phi`` before a
        warning: at 0.2 rad the error g phi^3 / 6 reaches 13 mm s^-2, about the
        noise of a MEMS accelerometer at 100 Hz.
    unbalance_tolerance : float
        Warn when the fused unbalance of the most loaded segment differs from
        the declared design's nominal by more than this fraction [-] (the
        load's plausible band is 75-110 % of nominal, :class:`feedmix.params.MixerParams`).
    gravity_limit : float
        Warn when the lateral channel's mean exceeds this [m s^-2] (0.5 m s^-2:
        a 3 degree tilt, or a vertical axis mapped as lateral).
    f_rel_std, C2_rel_std : float or None
        Relative standard deviations of the friction coefficient f and the
        suspension stiffness C2, taken as known by the filter [-]; f's default
        (None) comes from its plausible band (:mod:`feedmix.fusion.uncertainty`),
        C2's 10 % is assumed.
    sensor_height_std : float
        Standard deviation of the given sensor height [m], propagated into the
        slip energy like the parameters (0: taken as exact; a 1 m error moves the
        slip energy by about 10-15 % on the paper's baseline).
    variant_window : float
        Longest stretch [s] fused again with each model variant and moved
        parameter (longer logs: their opening stretch).
    model_uncertainty : bool
        Fuse the variants and moved parameters at all (False: statistical sigma only).
    hopper_follows_load : bool
        The model's hopper carries each segment's fused load: ``m2 = m2 + (mass - m)``
        (the paper's m2 is the mixer loaded with m; the duty cycle's
        ``hopper_includes_mixture``).  False: the declared m and m2 throughout.
    """

    sensor_height: float | None = None
    model: str = "paper"
    #: The filter's own default, the paper's law; a definition's fusion takes the study's law
    #: (:func:`feedmix.config.from_dict`: ``fusion.contact`` unset is ``study.contact``'s fused law).
    contact: str = PAPER_LAW
    accel_noise: float | None = None
    hub_noise: float | None = None
    quiet_start: float | None = None
    quiet_end: float | None = None
    hopper_force: float = ss.ProcessNoise.hopper_force
    wheel_force: float = ss.ProcessNoise.wheel_force
    torque: float = ss.ProcessNoise.torque
    unbalance: float = ss.ProcessNoise.unbalance
    bias: float = ss.ProcessNoise.bias
    omega_window: float = 60.0
    omega_band_lo: float = 0.3
    omega_band_hi: float = 3.0
    statlin_iterations: int = 4
    statlin_window: float = 120.0
    init_window: float = 20.0
    prior_inflation: float = 4.0
    steady_tol: float = kalman.STEADY_TOL
    nis_confidence: float = 0.95
    divergence_fraction: float = 0.8
    speed_bin: float = 5e-4
    phase_window: float = 4.0
    min_segment: float = 20.0
    load_window: float = 10.0
    load_rate: float = 0.015
    phi_limit: float = 0.2
    unbalance_tolerance: float = 0.3
    gravity_limit: float = 0.5
    f_rel_std: float | None = None
    C2_rel_std: float = 0.1
    sensor_height_std: float = 0.0
    variant_window: float = 180.0
    model_uncertainty: bool = True
    hopper_follows_load: bool = True

    def process_noise(self) -> ss.ProcessNoise:
        """The process-noise densities as a :class:`~feedmix.fusion.statespace.ProcessNoise`."""
        return ss.ProcessNoise(self.hopper_force, self.wheel_force, self.torque, self.unbalance, self.bias)

    def replace(self, **changes) -> "FusionSettings":
        """A copy with fields changed; values given as strings (``--set fusion.KEY=VALUE``) are converted."""
        known = {f.name: f for f in dataclasses.fields(self)}
        out = {}
        for key, value in changes.items():
            if key not in known:
                raise ParameterError(f"unknown fusion setting {key!r}; known settings: {', '.join(known)}")
            out[key] = _convert_setting(key, value, getattr(FusionSettings, key, None))
        return dataclasses.replace(self, **out)


def _convert_setting(key, value, default):
    if not isinstance(value, str):
        return value
    if key == "model" and value not in ss.SUPPORTED_MODELS:
        raise ParameterError(f"fusion setting 'model': {value!r} cannot be fused; supported models: "
                             f"{', '.join(ss.SUPPORTED_MODELS)}")
    if key == "contact" and value not in KERNEL_LAWS:
        raise ParameterError(f"fusion setting 'contact': {value!r} is not a contact law the filter can linearise; "
                             f"known laws: {', '.join(KERNEL_LAWS)}")
    if key in ("model", "contact"):
        return value
    if isinstance(default, bool):
        if value.lower() in ("true", "1", "yes"):
            return True
        if value.lower() in ("false", "0", "no"):
            return False
        raise ParameterError(f"fusion setting {key!r}: {value!r} is not true or false")
    if value.lower() in ("none", ""):
        return None
    try:
        return int(value) if isinstance(default, int) and not isinstance(default, bool) else float(value)
    except ValueError:
        raise ParameterError(f"fusion setting {key!r}: {value!r} is not a number") from None
