"""Parameter set of the mixer model: values, units, sources and allowed ranges.

All quantities are SI.  The defaults are the paper's simulation inputs
(Revenko et al., "Improving efficiency of mobile combined feed mixer",
section "Results and discussion"); the few parameters the paper does not
give are flagged ``assumed`` with the reasoning in their source text.

The set is immutable (:class:`MixerParams` is a frozen dataclass); derive
a changed copy with :meth:`MixerParams.replace`.

Examples
--------
>>> p = MixerParams()
>>> p.m2, p.C2
(7500.0, 248000.0)
>>> round(friction_limit(p))
18515
>>> p.replace(m=3000.0).m
3000.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from .errors import ParameterError

PAPER = "paper, simulation inputs (Results and discussion)"


def param_field(default, unit, source, *, lo=None, hi=None, lo_open=False, assumed=False, description="",
           plausible=None):
    """A dataclass field carrying unit, source, allowed range and plausible range in its metadata.

    ``lo``/``hi`` bound what is accepted at all; ``plausible`` is the
    (low, high) band used by the uncertainty and sensitivity studies.
    """
    return field(
        default=float(default),
        metadata={
            "unit": unit,
            "source": source,
            "assumed": assumed,
            "lo": lo,
            "hi": hi,
            "lo_open": lo_open,
            "description": description,
            "plausible": plausible,
        },
    )


#: A value more than this factor beyond its parameter's plausible band is refused as a unit slip
#: (a tread depth of 16 for 0.016 m is 800 beyond; the study's widest band, k_a's, spans a factor 100).
UNIT_SLIP_FACTOR = 100.0

#: A parameter without an upper bound of its own may be at most this many times its default (or the top of its
#: plausible band): six decades beyond the paper's mixer is no mixer, and near 1e308 the model's matrices overflow
#: (``mixer.m2 = 1e308`` ended in a LinAlgError after the first stages had run).
CEILING_FACTOR = 1e6


class ParamSet:
    """Base of the immutable, validated parameter sets (mixer, wear).

    A subclass is a frozen dataclass whose fields are made with
    :func:`param_field`; their metadata gives unit, source and allowed range.
    """

    #: Name of the TOML table the set is read from.
    table = ""

    def __post_init__(self):
        for f_ in dataclasses.fields(self):
            self._check_value(f_.name, getattr(self, f_.name), f_.metadata)

    @classmethod
    def names(cls) -> list[str]:
        """Names of all parameters, in declaration order."""
        return [f_.name for f_ in dataclasses.fields(cls)]

    @classmethod
    def spec(cls, name: str) -> dict:
        """Metadata of one parameter: unit, source, assumed, lo, hi, range, description, default."""
        for f_ in dataclasses.fields(cls):
            if f_.name == name:
                return dict(f_.metadata, default=f_.default)
        raise ParameterError(cls._unknown_message(name))

    @classmethod
    def describe(cls) -> list[dict]:
        """One row per parameter (name, default, unit, source, assumed, range), for tables and reports."""
        return [dict(name=n, **cls.spec(n)) for n in cls.names()]

    def replace(self, **changes):
        """Return a copy with the given fields changed (validated)."""
        unknown = sorted(set(changes) - set(self.names()))
        if unknown:
            raise ParameterError(self._unknown_message(unknown[0]))
        return dataclasses.replace(self, **{k: self._coerce(k, v) for k, v in changes.items()})

    def to_dict(self) -> dict:
        """The values as a plain ``{name: float}`` dictionary."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, values: dict, base=None, where: str = ""):
        """Build a set from a ``{name: value}`` mapping on top of ``base`` (the defaults when omitted).

        ``where`` prefixes error messages (e.g. a file name and table).
        """
        base = base if base is not None else cls()
        try:
            return base.replace(**dict(values))
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}" if where else str(exc)) from None

    @classmethod
    def _allowed(cls, name: str) -> str:
        md = cls.spec(name)
        parts = []
        if md["lo"] is not None:
            parts.append(("> " if md["lo_open"] else ">= ") + f"{md['lo']:g}")
        if md["hi"] is not None:
            parts.append(f"<= {md['hi']:g}")
        ceiling = cls._ceiling(name)
        if md["hi"] is None and ceiling is not None:
            parts.append(f"<= {ceiling:g} (a million times its plausible size)")
        rng = " and ".join(parts)
        return f"a number in {md['unit']}" + (f", {rng}" if rng else "")

    @classmethod
    def unit_slip(cls, name: str, value: float, factor: float = UNIT_SLIP_FACTOR) -> str | None:
        """Why ``value`` looks typed in another unit, or None.

        A value more than ``factor`` beyond its plausible band (the default value where the parameter
        has no band) is far from anything the study means, as 16 for a tread depth of 0.016 m: the
        message names the unit the parameter is in.  Zero and parameters without a reference value
        are not judged.
        """
        md = cls.spec(name)
        lo, hi = md["plausible"] or (md["default"], md["default"])
        if value == 0 or lo <= 0 or hi <= 0:
            return None
        if lo / factor <= abs(value) <= hi * factor:
            return None
        band = f"{lo:g}-{hi:g} {md['unit']}" if md["plausible"] else f"the default {hi:g} {md['unit']}"
        return (f"{value:g} {md['unit']} lies more than a factor {factor:g} from {band}: {name} is in "
                f"{md['unit']} (was the value meant in another unit?)")

    @classmethod
    def _ceiling(cls, name: str) -> float | None:
        """The implicit upper bound of a parameter without ``hi`` (:data:`CEILING_FACTOR`); None for a default of 0."""
        md = cls.spec(name)
        top = max(abs(md["default"]), abs((md["plausible"] or (0.0, 0.0))[1]))
        return CEILING_FACTOR * top if top > 0 else None

    @classmethod
    def _unknown_message(cls, name: str) -> str:
        prefix = f"{cls.table}." if cls.table and cls.table != "mixer" else ""
        return f"unknown parameter {prefix}{name!r}; known parameters: {', '.join(cls.names())}"

    @classmethod
    def _check_value(cls, name: str, value: float, md=None) -> None:
        md = cls.spec(name) if md is None else md
        if not isinstance(value, float) or not math.isfinite(value):
            raise ParameterError(f"parameter {name!r}: value {value!r} is not allowed; expected {cls._allowed(name)}")
        lo, hi = md["lo"], md["hi"] if md["hi"] is not None else cls._ceiling(name)
        if hi is None and abs(value) > 1e100:  # a default of 0: still no 1e308
            hi = 1e100
        if (lo is not None and (value < lo or (md["lo_open"] and value == lo))) or (hi is not None and value > hi):
            raise ParameterError(f"parameter {name!r}: value {value!r} is out of range; expected {cls._allowed(name)}")

    @classmethod
    def _coerce(cls, name: str, value) -> float:
        """Turn a TOML or command-line value into a float, refusing bools and non-numbers."""
        if name not in cls.names():
            raise ParameterError(cls._unknown_message(name))
        if isinstance(value, bool):
            raise ParameterError(f"parameter {name!r}: value {value!r} is a boolean; expected {cls._allowed(name)}")
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value.strip())
            except ValueError:
                pass
        raise ParameterError(f"parameter {name!r}: value {value!r} is not a number; expected {cls._allowed(name)}")


@dataclass(frozen=True)
class MixerParams(ParamSet):
    """Physical parameters of the 4-DOF mixer model (SI units).

    Each field's metadata holds its unit, its source, whether it is
    ``assumed`` and its allowed range; :func:`describe` lists them.
    """

    m: float = param_field(4000.0, "kg", PAPER, lo=0.0, plausible=(3000.0, 4400.0),
                      description="mass of the mixture (the unbalanced mass); plausible band assumed: "
                                  "loads of 75-110 % of the paper's")
    d: float = param_field(1.0, "m", PAPER, lo=0.0, description="height of the mixer's centre of mass above the wheel axis")
    m1: float = param_field(26.0, "kg", PAPER, lo=0.0, lo_open=True, description="mass of wheel 1 with its suspension")
    m2: float = param_field(7500.0, "kg", PAPER, lo=0.0, lo_open=True, description="mass of the mixer (hopper)")
    m3: float = param_field(26.0, "kg", PAPER, lo=0.0, lo_open=True, description="mass of wheel 3 with its suspension")
    I2: float = param_field(720.0, "kg m^2", PAPER, lo=0.0, lo_open=True,
                       description="moment of inertia of the rotor and mixture about the rotation axis")
    omega: float = param_field(3.14, "rad s^-1", PAPER, lo=0.0, hi=100.0, plausible=(2.5, 4.0),
                          description="auger angular speed; plausible band assumed: 24-38 rpm, the range of "
                                      "vertical-auger mixer wagons")
    C1: float = param_field(6000.0, "N m^-1", PAPER, lo=0.0, lo_open=True,
                       description="transverse stiffness of a tyre against the road")
    C2: float = param_field(248000.0, "N m^-1", PAPER, lo=0.0, lo_open=True,
                       description="transverse stiffness of the suspension")
    C_K: float = param_field(271989.0, "N m rad^-1", PAPER + "; printed once as C3", lo=0.0, lo_open=True,
                        description="torsional (bending) stiffness of the mixer, eq. (4)")
    f: float = param_field(0.5, "1", PAPER, lo=0.0, hi=2.0, plausible=(0.3, 0.7),
                      description="tyre-road friction coefficient; plausible band assumed: wet or soiled "
                                  "yard to dry concrete")
    g: float = param_field(9.80665, "m s^-2", "standard gravity (3rd CGPM, 1901)", lo=0.0, lo_open=True,
                      description="gravitational acceleration")
    V: float = param_field(1.4, "m s^-1", "assumed: 5 km/h, a typical feeding-alley speed (docs/model.md, section 13)",
                      lo=0.0, hi=15.0, assumed=True, description="forward speed (used by the rolling contact law)")
    C_alpha: float = param_field(
        26000.0, "N rad^-1",
        "assumed: the cornering stiffness (Pacejka, Tire and Vehicle Dynamics, 3rd ed., ch. 1) for which "
        "C_alpha/V equals the paper's F_k [N s/m] at 5 km/h (docs/model.md, section 5); measured values "
        "for loaded agricultural tyres span about 20-200 kN/rad",
        lo=0.0, lo_open=True, assumed=True, description="lateral (cornering) stiffness of a tyre")
    v_eps: float = param_field(0.01, "m s^-1", "assumed: regularisation width of the Coulomb law, small against "
                          "the 0.1-1 m/s wheel velocities of the model", lo=0.0, lo_open=True, assumed=True,
                          description="velocity scale of the regularised Coulomb law tanh(v / v_eps)")
    v_ref: float = param_field(1.0, "m s^-1", "paper eq. (5) writes sin(x'), the sine of a velocity in m/s; "
                          "read as sin(v / 1 m/s)", lo=0.0, lo_open=True,
                          description="velocity scale of the paper's sine friction law")

    # --- the tyre contact law (``contact = "tyre"``, feedmix.dynamics): a 385/65 R22.5 trailer tyre, the size
    # feedmix.wear assumes, at the paper's wheel load F_z = (m1 + m2/2) g = 37 kN
    tyre_cornering_coefficient: float = param_field(
        8.6, "rad^-1",
        "cornering stiffness over wheel load C_alpha / F_z: radial truck tyres about 0.15 of the load per degree "
        "(range 0.11-0.19), bias-ply 0.12 (0.08-0.18) (Gillespie, Fundamentals of Vehicle Dynamics, SAE 1992, "
        "pp. 347-355); 0.15 /deg = 8.6 /rad gives C_alpha = 318 kN/rad at 37 kN",
        lo=0.0, lo_open=True, hi=60.0, plausible=(4.6, 10.9),
        description="cornering stiffness of one tyre per unit wheel load; plausible band: 0.08-0.19 per degree, "
                    "bias-ply implement tyre to radial truck tyre")
    tyre_relaxation_length: float = param_field(
        0.5, "m",
        "assumed: Pacejka's rule of thumb, at nominal load the relaxation length is of the order of the wheel "
        "radius (Pacejka, Tire and Vehicle Dynamics, 3rd ed. 2012, ch. 7); a loaded 385/65 R22.5 has about "
        "0.50 m. With C_alpha it sets the lateral stiffness k = C_alpha / sigma = 0.64 MN/m, about 100 times "
        "the paper's C1",
        lo=0.0, lo_open=True, hi=10.0, assumed=True, plausible=(0.3, 0.9),
        description="lateral relaxation length sigma of the rolling tyre (= cornering stiffness / lateral "
                    "stiffness); plausible band assumed: 0.6-1.8 wheel radii")
    tyre_contact_half_length: float = param_field(
        0.07, "m",
        "assumed: half of the contact length F_z / (p_i w) with F_z = 37 kN, inflation p_i = 900 kPa (ETRTO "
        "385/65 R22.5 160K) and tread width w = 0.30 m (feedmix.wear): 0.069 m",
        lo=0.0, lo_open=True, hi=1.0, assumed=True, plausible=(0.05, 0.12),
        description="half length a of the contact patch; sets the tread (brush) stiffness C_alpha / a that "
                    "governs the micro-slip below breakaway; must not exceed the relaxation length")
    tyre_damping: float = param_field(
        20000.0, "N s m^-1",
        "assumed: viscous equivalent c = eta k / omega of a tyre loss factor eta = 0.1 at the auger "
        "frequency (3.14 rad/s) with the lateral stiffness k = 0.64 MN/m; no lateral damping measured for "
        "this size was found",
        lo=0.0, lo_open=True, plausible=(5000.0, 40000.0), assumed=True,
        description="lateral damping of the tyre, in parallel with its lateral stiffness and in series with "
                    "the contact patch; plausible band assumed: loss factor 0.025-0.2")

    table = "mixer"

    def __post_init__(self):
        super().__post_init__()
        if self.tyre_contact_half_length > self.tyre_relaxation_length:
            raise ParameterError(
                f"parameter 'tyre_contact_half_length': {self.tyre_contact_half_length!r} m exceeds "
                f"tyre_relaxation_length = {self.tyre_relaxation_length!r} m; the relaxation length of a tyre is "
                "the half contact length plus the carcass share C_alpha / k_carcass, so it cannot be shorter")


def names() -> list[str]:
    """Names of the mixer parameters, in declaration order."""
    return MixerParams.names()


def spec(name: str) -> dict:
    """Metadata of one mixer parameter (see :meth:`ParamSet.spec`)."""
    return MixerParams.spec(name)


def describe() -> list[dict]:
    """One row per mixer parameter (see :meth:`ParamSet.describe`)."""
    return MixerParams.describe()


def friction_limit(p: MixerParams) -> float:
    """Friction limit per wheel F_k = (m1 + m2/2) g f [N], eq. (5).

    Parameters
    ----------
    p : MixerParams
        Uses m1 [kg], m2 [kg], g [m s^-2] and f [-].

    Returns
    -------
    float
        The friction force limit of one wheel [N]; 18.5 kN for the paper's values.
    """
    return (p.m1 + p.m2 / 2.0) * p.g * p.f


def wheel_load(p: MixerParams) -> float:
    """Vertical load per wheel F_z = (m1 + m2/2) g [N]: the normal force N of mu N, eq. (5).

    Parameters
    ----------
    p : MixerParams
        Uses m1 [kg], m2 [kg] and g [m s^-2].
    """
    return (p.m1 + p.m2 / 2.0) * p.g


def tyre_stiffnesses(p: MixerParams) -> dict:
    """Cornering, lateral and tread stiffness of one tyre at the wheel load of ``p``.

    Parameters
    ----------
    p : MixerParams
        Uses the wheel load (m1, m2, g) and the ``tyre_*`` parameters.

    Returns
    -------
    dict
        ``C_alpha`` [N rad^-1] = cornering coefficient x F_z; ``k`` [N m^-1] = C_alpha / sigma, the
        lateral stiffness at standstill with the patch stuck (Pacejka 2012, ch. 7: the relaxation
        length is the ratio of the two); ``k_tread`` [N m^-1] = C_alpha / a, the brush (tread)
        stiffness (brush model with C_alpha = 2 c_p a^2, Pacejka 2012, ch. 3);
        ``relaxation_length`` [m]; ``damping`` [N s m^-1].

    Examples
    --------
    >>> s = tyre_stiffnesses(MixerParams())
    >>> round(s["C_alpha"] / 1e3), round(s["k"] / 1e3)
    (318, 637)
    """
    c_alpha = p.tyre_cornering_coefficient * wheel_load(p)
    return {"C_alpha": c_alpha, "k": c_alpha / p.tyre_relaxation_length,
            "k_tread": c_alpha / p.tyre_contact_half_length, "relaxation_length": p.tyre_relaxation_length,
            "damping": p.tyre_damping}


def from_mapping(values: dict, base: MixerParams | None = None, where: str = "") -> MixerParams:
    """Build a mixer parameter set from a ``{name: value}`` mapping (see :meth:`ParamSet.from_mapping`)."""
    return MixerParams.from_mapping(values, base, where)
