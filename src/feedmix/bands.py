"""Study bands: which parameters the uncertainty study varies, over which range and with which distribution.

A definition's ``[bands]`` table says it (docs/model.md, section 10)::

    [bands.wear]
    k_a = [1e-5, 1e-3, "log-uniform"]   # low, high[, distribution]
    tread_width = false                 # not varied
    [bands.mixer]
    f = [0.3, 0.7]
    [bands.duty_cycle]
    duration_spread = 0.3               # each phase duration +-30 %, uniform

Parameters not named take their *default band*: the plausible band of the
parameter's metadata (:mod:`feedmix.params`, :mod:`feedmix.wear`), scaled by
value / default when the definition moved the value (a band follows its
parameter: k_a = 3e-4 is varied over 3e-5 to 3e-3, keeping its decades), and
clipped to the values the parameter accepts.  Varied by default: the mixer's
m, omega, f (and the tyre law's parameters when the study uses it); k_a, the
background life (L_bg per hour or L_bg_km per km, by ``study.background``),
the tread depth, the replacement wear, the tread width and the rolling
circumference; every phase duration.  The wear-law exponent is a model-form
choice, studied by its own definition (``pipelines/sensitivity.toml``), not
sampled.  A value configured outside an explicit band is an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError
from .laws import LAWS, get_law

#: Relative spread of each phase duration (assumed: +-30 %).
DURATION_SPREAD = 0.3

DISTRIBUTIONS = ("uniform", "log-uniform")

#: Parameters varied by default: (table, name, distribution).
DEFAULT_VARIED = (("wear", "k_a", "log-uniform"), ("wear", "L_bg", "uniform"), ("mixer", "f", "uniform"),
                  ("mixer", "m", "uniform"), ("mixer", "omega", "uniform"), ("wear", "tread_depth", "uniform"),
                  ("wear", "replacement_wear", "uniform"), ("wear", "tread_width", "uniform"),
                  ("wear", "rolling_circumference", "uniform"))
#: The tyre law's parameters, varied when the study's contact law is ``tyre`` (its registry entry's
#: :attr:`feedmix.laws.ContactModel.varied`, uniform).
TYRE_VARIED = tuple(("mixer", name, "uniform") for name in LAWS["tyre"].varied)
#: Not sampled (model-form choices).
NOT_SAMPLED = {("wear", "exponent"): "the wear-law exponent is a model-form choice: study it with its own "
                                     "definition (pipelines/sensitivity.toml)",
               ("wear", "p_ref"): "p_ref is a normalisation, not a property of the tyre"}


@dataclass(frozen=True)
class Band:
    """One varied parameter: ``table.name`` from ``low`` to ``high`` with ``distribution``; ``explicit`` if set."""

    table: str
    name: str
    low: float
    high: float
    distribution: str
    explicit: bool = False

    @property
    def key(self) -> str:
        return f"{self.table}.{self.name}"


def _clip(obj, name, lo, hi):
    spec = obj.spec(name)
    if spec.get("lo") is not None:
        lo = max(lo, spec["lo"])
    if spec.get("hi") is not None:
        hi = min(hi, spec["hi"])
    return lo, hi


def resolve_bands(raw: dict | None, params, wear, contact: str = "sine", background: str = "hours",
                  where: str = "config") -> tuple[tuple[Band, ...], float]:
    """The study bands of a definition and the duration spread (module docstring).

    Parameters
    ----------
    raw : dict or None
        The definition's ``[bands]`` table.
    params, wear : MixerParams, WearParams
        The definition's values.
    contact : str
        The study's contact law (the tyre law's parameters are varied with it).
    background : str
        ``hours`` (L_bg) or ``distance`` (L_bg_km).
    """
    raw = dict(raw or {})
    bad = set(raw) - {"mixer", "wear", "duty_cycle"}
    if bad:
        raise ParameterError(f"{where}: unknown table [bands.{sorted(bad)[0]}]; expected bands.mixer, bands.wear, "
                             "bands.duty_cycle")
    objs = {"mixer": params, "wear": wear}
    chosen = list(DEFAULT_VARIED) + [("mixer", name, "uniform") for name in get_law(contact).varied]
    if background == "distance":
        chosen = [("wear", "L_bg_km", "log-uniform") if (t, n) == ("wear", "L_bg") else (t, n, d)
                  for t, n, d in chosen]
    order = {(t, n): d for t, n, d in chosen}
    explicit = {}
    for table in ("mixer", "wear"):
        tab = raw.get(table, {})
        if not isinstance(tab, dict):
            raise ParameterError(f"{where}: [bands.{table}] must be a table")
        for name, value in tab.items():
            key = f"bands.{table}.{name}"
            if name not in objs[table].names():
                raise ParameterError(f"{where}: {key}: {table}.{name} is not a parameter")
            if (table, name) in NOT_SAMPLED and value is not False:
                raise ParameterError(f"{where}: {key}: {NOT_SAMPLED[(table, name)]}")
            if value is False:
                explicit[(table, name)] = None
                continue
            if not (isinstance(value, list) and len(value) in (2, 3)
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value[:2])
                    and (len(value) == 2 or value[2] in DISTRIBUTIONS)):
                raise ParameterError(f"{where}: {key} = {value!r}; expected [low, high] or [low, high, "
                                     "\"uniform\" | \"log-uniform\"], or false (not varied)")
            lo, hi = float(value[0]), float(value[1])
            dist = value[2] if len(value) == 3 else order.get((table, name), "uniform")
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ParameterError(f"{where}: {key} = {value!r}: low must be below high, both finite")
            if dist == "log-uniform" and lo <= 0:
                raise ParameterError(f"{where}: {key} = {value!r}: a log-uniform band needs low > 0")
            try:
                objs[table].replace(**{name: lo})
                objs[table].replace(**{name: hi})
            except ParameterError as exc:
                raise ParameterError(f"{where}: {key} = {value!r}: {exc}") from None
            v = getattr(objs[table], name)
            if not lo <= v <= hi:
                raise ParameterError(f"{where}: {table}.{name} = {v:g} lies outside its band {key} = "
                                     f"[{lo:g}, {hi:g}]; widen the band or set the value inside it")
            explicit[(table, name)] = Band(table, name, lo, hi, dist, True)
            if (table, name) not in order:
                chosen.append((table, name, dist))
    bands = []
    for table, name, dist in chosen:
        if (table, name) in explicit:
            if explicit[(table, name)] is not None:
                bands.append(explicit[(table, name)])
            continue
        obj = objs[table]
        lo, hi = obj.spec(name)["plausible"]
        scale = getattr(obj, name) / obj.spec(name)["default"]
        lo, hi = _clip(obj, name, lo * scale, hi * scale)
        bands.append(Band(table, name, lo, hi, dist))
    dc = raw.get("duty_cycle", {})
    if not isinstance(dc, dict) or set(dc) - {"duration_spread"}:
        raise ParameterError(f"{where}: [bands.duty_cycle] takes only duration_spread (relative, 0 to 0.9)")
    spread = dc.get("duration_spread", DURATION_SPREAD)
    if isinstance(spread, bool) or not isinstance(spread, (int, float)) or not 0 <= spread <= 0.9:
        raise ParameterError(f"{where}: bands.duty_cycle.duration_spread = {spread!r} must lie in [0, 0.9]")
    return tuple(bands), float(spread)
