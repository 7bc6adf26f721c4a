"""The one registry of the study settings: every ``[study]`` key with its type, default and meaning.

:class:`StudySettings` is where the study's defaults live, and the only place:
the definition's ``[study]`` table is validated into it
(:func:`feedmix.config.load_config`), :class:`feedmix.study.Study` takes its
defaults from it, every command that needs a contact law (``feedmix simulate``,
``fuse``, ``calibrate``, ``wear``), every stage, the fusion and the fleet take
the study's law from the definition resolved here, and docs/model.md lists
these keys from :func:`describe`.  Precedence of a value, highest first: a
command's own option (``--contact``), an override ``-S study.KEY=VALUE``, the
definition (and its ``[pipeline] base``), the default here.

Examples
--------
>>> StudySettings().contact, StudySettings().background
('tyre', 'distance')
>>> StudySettings.from_table({"contact": "sine"}).contact
'sine'
>>> StudySettings()["seed"]
1
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .errors import ParameterError
from .laws import DEFAULT_LAW


def _setting(default, typ, help_text: str):
    kw = {"default_factory": (lambda: list(default))} if isinstance(default, (list, tuple)) else {"default": default}
    return field(metadata={"type": typ, "help": help_text}, **kw)


@dataclass(frozen=True)
class StudySettings:
    """The ``[study]`` table, validated for its types (its values are checked by :mod:`feedmix.config`).

    Attributes
    ----------
    baseline, improved : str
        The designs compared: the improvement of ``improved`` over ``baseline``.
    model : str
        Model variant (:data:`feedmix.dynamics.MODELS`).
    contact : str
        Contact law (:data:`feedmix.laws.LAWS`); the tyre law by default (docs/contact.md).
    method : str
        Day method: ``fast`` (periodic steady state per phase) or ``transient``.
    background : str
        Background tyre wear per km driven (``distance``, wear.L_bg_km) or per operating
        hour (``hours``, wear.L_bg).
    monte_carlo_samples, seed : int
        Size and seed of the uncertainty study.
    timeseries_seconds : float
        Length of each example time series [s].
    timeseries_rate : float
        Sample rate of the example time series [Hz].
    contact_laws : list of str
        Laws compared side by side with the study's own.
    gain_map_points : int
        Points per axis of the gain map over the study bands of f and omega.
    """

    baseline: str = _setting("baseline", str, "design the improvement is measured against")
    improved: str = _setting("two-way", str, "the improved design")
    model: str = _setting("paper", str, "model variant: paper, coupled, paper-eq7")
    contact: str = _setting(DEFAULT_LAW, str, "contact law: tyre (sticks below mu N, slides above; docs/contact.md), "
                                         "sine (the paper's eq. (5)), rolling, coulomb, physical (rolling when "
                                         "driving, coulomb at rest)")
    method: str = _setting("fast", str, "day simulation: fast (periodic steady state) or transient")
    background: str = _setting("distance", str, "background tyre wear per km driven (wear.L_bg_km) or per "
                                                "operating hours (wear.L_bg)")
    monte_carlo_samples: int = _setting(1000, int, "samples of the uncertainty study")
    seed: int = _setting(1, int, "seed of the Monte Carlo")
    timeseries_seconds: float = _setting(20.0, float, "length of the example time series per design and phase [s]")
    timeseries_rate: float = _setting(50.0, float, "sample rate of the example time series [Hz]")
    contact_laws: list = _setting(["sine", "tyre"], list, "contact laws compared side by side with the study's own "
                                  "(sine, rolling, coulomb, tyre, physical); coulomb and physical have no steady "
                                  "state at standstill and integrate those phases (about 40 s of CPU for the "
                                  "default day)")
    gain_map_points: int = _setting(9, int, "points per axis of the gain map over the study bands of f and omega")

    def __getitem__(self, key: str):
        """``settings["contact"]``: the mapping view the stages and reports read."""
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    @classmethod
    def keys(cls) -> list[str]:
        """The setting names, in declaration order."""
        return [f.name for f in dataclasses.fields(cls)]

    def to_dict(self) -> dict:
        """The settings as a plain dictionary (lists copied)."""
        return {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_table(cls, table: dict, where: str = "config") -> "StudySettings":
        """Validate the types of a ``[study]`` table; unknown keys and wrong types name the key."""
        if not isinstance(table, dict):
            raise ParameterError(f"{where}: [study] must be a table")
        specs = {f.name: f for f in dataclasses.fields(cls)}
        unknown = set(table) - set(specs)
        if unknown:
            raise ParameterError(f"{where}: unknown key study.{sorted(unknown)[0]}; allowed: {', '.join(specs)}")
        values = {}
        for key, value in table.items():
            typ, help_text = specs[key].metadata["type"], specs[key].metadata["help"]
            if typ is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if isinstance(value, bool) or not isinstance(value, typ):
                raise ParameterError(f"{where}: study.{key} = {value!r} has the wrong type; expected {typ.__name__} "
                                     f"({help_text})")
            values[key] = list(value) if typ is list else value
        return cls(**values)


def describe() -> list[dict]:
    """One row per study setting: name, default, type, help (for docs and ``--help`` texts)."""
    base = StudySettings()
    return [{"name": f.name, "default": getattr(base, f.name), "type": f.metadata["type"].__name__,
             "help": f.metadata["help"]} for f in dataclasses.fields(StudySettings)]


#: ``{key: (default, type, help)}``: the table form :mod:`feedmix.config` validated before the registry.
STUDY_KEYS = {row["name"]: (row["default"], StudySettings.__dataclass_fields__[row["name"]].metadata["type"],
                            row["help"]) for row in describe()}
