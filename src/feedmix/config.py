"""Pipeline definitions: one TOML file with the mixer, wear, duty-cycle, study and input settings.

Tables (all optional but ``[duty_cycle]``; see ``pipelines/default.toml``
for every key with its documentation):

``[mixer]``       mixer parameters (:class:`feedmix.params.MixerParams`)
``[wear]``        tyre and wear-law parameters (:class:`feedmix.wear.WearParams`)
``[designs.X]``   extra auger designs (:func:`feedmix.designs.design_from_mapping`)
``[duty_cycle]``  the working day (:mod:`feedmix.dutycycle`)
``[study]``       which designs, model, contact law, Monte Carlo size and seed
``[calibration]`` a tread-depth CSV and the design it was measured on
``[sensors]``     field logs to ingest and fuse, and how
``[fusion]``      settings of the Kalman fusion
``[fleet]``       a fleet's machines, tread readings, logs and usage (docs/fleet.md)

Relative file paths are resolved against the folder of the TOML file.
``-S a.b=value`` overrides deep-merge into the file before validation;
the value is read as a TOML value (``2e-4``, ``"text"``, ``[1, 2]``) and
taken as a plain string when it is not one.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .designs import resolve_designs
from .dutycycle import DutyCycle, cycle_from_mapping
from .errors import FeedmixError, InputFileError, ParameterError
from .iotools import read_toml
from .laws import LAWS, get_law
from .params import MixerParams
from .settings import STUDY_KEYS, StudySettings  # noqa: F401  (STUDY_KEYS: the [study] keys, from the registry)
from .wear import WearParams


class ConfigError(FeedmixError, ValueError):
    """A pipeline definition has an unknown key, a wrong type or a missing file."""


TABLES = ("pipeline", "mixer", "wear", "designs", "duty_cycle", "study", "bands", "calibration", "sensors",
          "fusion", "fleet", "report")

CALIBRATION_KEYS = {"tread_csv": (None, str, "CSV of measured tread depths (tyre, hours, depth_mm)"),
                    "design": ("baseline", str, "design the tyres were measured on")}
SENSOR_KEYS = {"logs": ([], list, "field-log CSV files"), "format": ("auto", str, "logger format or auto"),
               "mapping": (None, str, "column-mapping TOML for unknown formats"),
               "axis": (None, str, "sensor axis mapping, e.g. lateral=y"),
               "rate": (None, float, "resampling rate [Hz]; the log's median rate when omitted"),
               "design": ("baseline", str, "design the logs were recorded on"),
               "platform": (None, str, "phone platform of Sensor Logger logs, ios or android, when no "
                                       "Metadata.csv lies beside them (iOS axes have the opposite sign)")}
FUSION_KEYS = {"calibrate": (False, bool, "fit unbalance, C2 and the contact coefficient by maximum likelihood")}
# the other [fusion] keys are the fields of feedmix.fusion.FusionSettings (validated by it)
FLEET_KEYS = {"machines": (None, str, "CSV of the machines: machine, design[, sensor_height_m][, notes]"),
              "tread": (None, str, "CSV of tread readings: machine, tyre, date, hours[, km], depth_mm"),
              "logs": (None, str, "folder with one sub-folder of logger files per machine"),
              "usage": (None, str, "CSV of use per period: machine, date, operating_hours, auger_hours, km"),
              "samples": (1000, int, "samples of the wear law (posterior and prior)"),
              "drive_speed": (None, float, "forward speed while driving [m/s]; the duty cycle's by default")}
#: Most wear-law samples of the fleet assessment.
MAX_FLEET_SAMPLES = 1_000_000
#: Most Monte Carlo samples (about 5 h on 2 cores at the measured 50-60 samples/s).
MAX_MONTE_CARLO = 1_000_000
#: Most points per axis of the gain map: 25 x 25 days of both designs, about 40 s of CPU on the tyre law.
MAX_GAIN_MAP_POINTS = 25
#: Most contact laws compared in one run (each costs both designs' day).
MAX_CONTACT_LAWS = 8


@dataclass
class Config:
    """A validated pipeline definition."""

    path: Path | None
    raw: dict
    params: MixerParams
    wear: WearParams
    cycle: DutyCycle
    designs: dict
    study: StudySettings
    calibration: dict
    sensors: dict
    fusion: dict
    extra: dict = field(default_factory=dict)
    #: The [fusion] table as a validated feedmix.fusion.FusionSettings (all keys but ``calibrate``).
    fusion_settings: object = None
    #: The validated [fleet] table (paths as given; None values where not set).
    fleet: dict = field(default_factory=dict)
    #: The study bands (feedmix.bands.Band, resolved) and the relative spread of the phase durations.
    bands: tuple = ()
    duration_spread: float = 0.3
    #: One line each for the user: overrides of a mixer value that a phase setting its own does not see.
    notes: list = field(default_factory=list)

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path else Path.cwd()

    def resolve(self, p: str | Path) -> Path:
        """A path from the config, resolved against the config file's folder."""
        p = Path(p)
        return p if p.is_absolute() else (self.base_dir / p)

    def section_hash(self, *keys: str) -> str:
        """Content hash of the named top-level tables (for the pipeline's cache)."""
        sub = {k: self.raw.get(k) for k in keys}
        return hashlib.sha256(json.dumps(sub, sort_keys=True, default=str).encode()).hexdigest()[:16]


def parse_set(text: str) -> tuple[list[str], object]:
    """Parse ``TABLE.KEY=value`` into a key path and a value (TOML literal, else string).

    The one override grammar of every command (``-S/--set``); a bare ``KEY`` is
    short for ``mixer.KEY``.

    Examples
    --------
    >>> parse_set("wear.k_a=2e-4")
    (['wear', 'k_a'], 0.0002)
    >>> parse_set("m=3000")
    (['mixer', 'm'], 3000)
    """
    if "=" not in text:
        raise ConfigError(f"-S {text!r}: expected TABLE.KEY=VALUE, e.g. wear.k_a=2e-4")
    key, value = text.split("=", 1)
    path = [k.strip() for k in key.strip().split(".")]
    if not all(path):
        raise ConfigError(f"-S {text!r}: empty part in key path {key!r}")
    if len(path) == 1:
        path = ["mixer", *path]
    from .userfiles import MAX_NESTING, nesting_depth

    if len(path) > MAX_NESTING:
        raise ConfigError(f"-S {text[:80]!r}...: a key path of {len(path)} parts; at most {MAX_NESTING}")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    except RecursionError:
        parsed = None
    if parsed is None or nesting_depth(parsed) > MAX_NESTING:
        raise ConfigError(f"-S {text[:80]!r}...: arrays or tables nested more than {MAX_NESTING} deep")
    return path, parsed


def deep_merge(base: dict, path: list[str], value) -> dict:
    """Return a copy of ``base`` with ``value`` set at ``path`` (tables created as needed)."""
    out = copy.deepcopy(base)
    node = out
    for k in path[:-1]:
        nxt = node.get(k)
        if nxt is None:
            nxt = node[k] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(f"-S {'.'.join(path)}: {k!r} is not a table")
        node = nxt
    node[path[-1]] = value
    return out


def _section(raw: dict, name: str, keys: dict, where: str) -> dict:
    table = raw.get(name, {})
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: [{name}] must be a table")
    unknown = set(table) - set(keys)
    if unknown:
        raise ConfigError(f"{where}: unknown key {name}.{sorted(unknown)[0]}; allowed: {', '.join(keys)}")
    out = {}
    for key, (default, typ, _help) in keys.items():
        val = table.get(key, default)
        if val is not None and not (isinstance(val, typ) and not (typ is not bool and isinstance(val, bool))):
            if typ is float and isinstance(val, int) and not isinstance(val, bool):
                val = float(val)
            else:
                raise ConfigError(f"{where}: {name}.{key} = {val!r} has the wrong type; expected {typ.__name__} "
                                  f"({_help})")
        out[key] = val
    return out


def from_dict(raw: dict, path: Path | None = None, require_cycle: bool = True) -> Config:
    """Validate a parsed pipeline definition (``require_cycle=False``: a [duty_cycle] is optional)."""
    where = str(path) if path else "config"
    unknown = set(raw) - set(TABLES)
    if unknown:
        raise ConfigError(f"{where}: unknown table [{sorted(unknown)[0]}]; known tables: {', '.join(TABLES)}")
    for name in ("mixer", "wear", "designs"):
        if not isinstance(raw.get(name, {}), dict):
            raise ConfigError(f"{where}: [{name}] must be a table")
    try:
        params = MixerParams.from_mapping(raw.get("mixer", {}), where=f"{where} [mixer]")
        wear = WearParams.from_mapping(raw.get("wear", {}), where=f"{where} [wear]")
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None
    designs = resolve_designs(raw.get("designs", {}), where)
    if "duty_cycle" not in raw and require_cycle:
        raise ConfigError(f"{where}: no [duty_cycle] table; a pipeline needs a working day")
    cycle = cycle_from_mapping(raw["duty_cycle"], where, params) if "duty_cycle" in raw else None
    try:
        study = StudySettings.from_table(raw.get("study", {}), where)
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None
    for key in ("baseline", "improved"):
        if study[key] not in designs:
            raise ConfigError(f"{where}: study.{key} = {study[key]!r} is not a design; known: {', '.join(designs)}")
    from .dynamics import MODELS

    if study["model"] not in MODELS:
        raise ConfigError(f"{where}: study.model = {study['model']!r}; known: {', '.join(MODELS)}")
    if study["contact"] not in LAWS:
        raise ConfigError(f"{where}: study.contact = {study['contact']!r}; known: {', '.join(LAWS)}")
    if study["method"] not in ("fast", "transient"):
        raise ConfigError(f"{where}: study.method = {study['method']!r}; known: fast, transient")
    _check_study_sizes(study, where)
    _check_rolling(study, cycle, where)
    _check_hopper(params, cycle, where)
    if study["background"] not in ("distance", "hours"):
        raise ConfigError(f"{where}: study.background = {study['background']!r}; expected \"distance\" or \"hours\"")
    if study["background"] == "distance" and cycle is not None and not any(ph.V > 0 for ph in cycle.phases):
        raise ConfigError(f"{where}: study.background = \"distance\" needs a duty cycle that drives (a phase with "
                          "V > 0); set study.background = \"hours\" for a stationary mixer")
    from .bands import resolve_bands

    if not isinstance(raw.get("bands", {}), dict):
        raise ConfigError(f"{where}: [bands] must be a table")
    try:
        bands, spread = resolve_bands(raw.get("bands"), params, wear, study["contact"], study["background"], where)
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None
    calibration = _section(raw, "calibration", CALIBRATION_KEYS, where)
    sensors = _section(raw, "sensors", SENSOR_KEYS, where)
    fusion_raw = raw.get("fusion", {})
    if not isinstance(fusion_raw, dict):
        raise ConfigError(f"{where}: [fusion] must be a table")
    from .fusion import FusionSettings

    try:
        fusion_settings = FusionSettings().replace(**{k: v for k, v in fusion_raw.items() if k != "calibrate"})
    except FeedmixError as exc:
        raise ConfigError(f"{where}: [fusion] {exc}") from None
    if "contact" not in fusion_raw:  # the fusion linearises the study's own law unless told otherwise
        fusion_settings = fusion_settings.replace(contact=get_law(study.contact).fused_as)
    fusion = _section({"fusion": {k: v for k, v in fusion_raw.items() if k == "calibrate"}}, "fusion", FUSION_KEYS,
                      where)
    fleet = _section(raw, "fleet", FLEET_KEYS, where)
    cfg = Config(path, raw, params, wear, cycle, designs, study, calibration, sensors, fusion,
                 {k: raw[k] for k in ("pipeline", "report") if k in raw}, fusion_settings, fleet)
    cfg.bands, cfg.duration_spread = bands, spread
    _check_fleet(cfg, where)
    if calibration.get("tread_csv"):
        input_file(cfg.resolve(calibration["tread_csv"]), f"{where}: calibration.tread_csv = "
                                                          f"{calibration['tread_csv']!r}")
    if sensors.get("mapping"):
        input_file(cfg.resolve(sensors["mapping"]), f"{where}: sensors.mapping = {sensors['mapping']!r}")
    if calibration.get("tread_csv") and calibration["design"] not in designs:
        raise ConfigError(f"{where}: calibration.design = {calibration['design']!r} is not a design")
    for i, log in enumerate(sensors["logs"]):
        if not isinstance(log, str):
            raise ConfigError(f"{where}: sensors.logs[{i}] = {log!r} must be a file path string")
        input_file(cfg.resolve(log), f"{where}: sensors.logs[{i}] = {log!r}")
    from .sensors.detect import FORMATS

    if sensors["format"] not in FORMATS:
        raise ConfigError(f"{where}: sensors.format = {sensors['format']!r}; expected one of {', '.join(FORMATS)}")
    if sensors["platform"] not in (None, "ios", "android"):
        raise ConfigError(f"{where}: sensors.platform = {sensors['platform']!r}; expected \"ios\" or \"android\"")
    if sensors["design"] not in designs:
        raise ConfigError(f"{where}: sensors.design = {sensors['design']!r} is not a design")
    _refuse_unit_slips(raw, params, wear, where)
    return cfg


def _refuse_unit_slips(raw: dict, params, wear, where: str) -> None:
    """A [mixer] or [wear] value far outside its plausible band, as typed in another unit: one line naming it.

    Checked last, so a value that breaks the model (a mixture heavier than the hopper) is said as such.
    """
    for obj, table in ((params, "mixer"), (wear, "wear")):
        for name in raw.get(table, {}):
            slip = type(obj).unit_slip(name, float(getattr(obj, name)))
            if slip:
                raise ConfigError(f"{where} [{table}] {name}: {slip}")


def input_file(path: Path, what: str) -> None:
    """``path`` (an input file the definition or the command line names) is a regular file, else a one-line error.

    ``what`` says where it was named (``DEFINITION: sensors.logs[0] = 'x.csv'``, ``--sensors x.csv``), followed
    by the path looked at unless ``what`` shows it; a pipe, a device or a folder is named as such, not as a missing file
    (:func:`feedmix.userfiles.check_file`; its size is bounded by its reader).
    """
    from .userfiles import check_file

    try:
        check_file(path, 1 << 62)
    except InputFileError as exc:
        looked = "" if str(path) in what else f" (looked at {path})"
        raise ConfigError(f"{what}: {exc.message}{looked}") from None


def _check_fleet(cfg: Config, where: str) -> None:
    """[fleet]: machines required with any other key, files and folder present, tables readable and consistent.

    The tables are read here (they are small), so a bad fleet stops the run before anything is written.
    """
    fl = cfg.fleet
    if not any(fl[k] for k in ("machines", "tread", "logs", "usage")):
        return
    if not fl["machines"]:
        raise ConfigError(f"{where}: [fleet] needs fleet.machines (a CSV: machine, design[, sensor_height_m])")
    if not 10 <= fl["samples"] <= MAX_FLEET_SAMPLES:
        raise ConfigError(f"{where}: fleet.samples = {fl['samples']} must lie in [10, {MAX_FLEET_SAMPLES:,}]")
    v = fl["drive_speed"]
    if v is not None and not (math.isfinite(v) and 0 < v <= 15):
        raise ConfigError(f"{where}: fleet.drive_speed = {v!r} must lie in (0, 15] m/s")
    if not fl["logs"]:
        raise ConfigError(f"{where}: [fleet] needs fleet.logs (a folder with one sub-folder of logs per machine): "
                          "without logs no slip energy is measured")
    for key in ("machines", "tread", "usage"):
        if fl[key]:
            input_file(cfg.resolve(fl[key]), f"{where}: fleet.{key} = {fl[key]!r}")
    if not cfg.resolve(fl["logs"]).is_dir():
        raise ConfigError(f"{where}: fleet.logs = {fl['logs']!r}: not a folder (looked at {cfg.resolve(fl['logs'])})")
    from .fleet.tables import machine_logs, read_machines, read_tread, read_usage

    machines = read_machines(cfg.resolve(fl["machines"]), cfg.designs)
    if fl["tread"]:
        read_tread(cfg.resolve(fl["tread"]), machines)
    if fl["usage"]:
        read_usage(cfg.resolve(fl["usage"]), machines)
    logs = machine_logs(cfg.resolve(fl["logs"]), machines)
    for m, files in logs.items():
        stems = [p.stem for p in files]
        dup = sorted({s for s in stems if stems.count(s) > 1})
        if dup:
            raise ConfigError(f"{where}: fleet.logs: machine {m!r} has two logs named {dup[0]!r}; names must differ")
    if not any(logs.values()):
        raise ConfigError(f"{where}: fleet.logs = {fl['logs']!r}: no machine has a log file")
    heights = machines["sensor_height_m"]
    if heights.isna().any() and cfg.fusion_settings.sensor_height is None:
        m = machines.loc[heights.isna(), "machine"].iloc[0]
        raise ConfigError(f"{where}: machine {m!r} has no sensor_height_m in fleet.machines and fusion.sensor_height "
                          "is not set: the fusion needs the accelerometer's height above the centre of mass [m]")


def _check_study_sizes(study: dict, where: str) -> None:
    """Bound what [study] makes feedmix compute and allocate, before anything runs."""
    import math

    from .simulate import check_size

    n = study["monte_carlo_samples"]
    if not 1 <= n <= MAX_MONTE_CARLO:
        raise ConfigError(f"{where}: study.monte_carlo_samples = {n} must lie in [1, {MAX_MONTE_CARLO:,}]")
    if study["seed"] < 0:
        raise ConfigError(f"{where}: study.seed = {study['seed']} must be >= 0 (a NumPy random seed)")
    for key, unit in (("timeseries_seconds", "s"), ("timeseries_rate", "Hz")):
        v = study[key]
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"{where}: study.{key} = {v!r} must be a finite number > 0 [{unit}]")
    try:
        check_size(study["timeseries_seconds"], study["timeseries_rate"],
                   ("study.timeseries_seconds", "study.timeseries_rate"))
    except ParameterError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    k = study["gain_map_points"]
    if not 2 <= k <= MAX_GAIN_MAP_POINTS:
        raise ConfigError(f"{where}: study.gain_map_points = {k} must lie in [2, {MAX_GAIN_MAP_POINTS}] (points per "
                          "axis of the gain map)")
    laws = study["contact_laws"]
    if len(laws) > MAX_CONTACT_LAWS:
        raise ConfigError(f"{where}: study.contact_laws has {len(laws)} entries; at most {MAX_CONTACT_LAWS}")
    for i, law in enumerate(laws):
        if law not in LAWS:
            raise ConfigError(f"{where}: study.contact_laws[{i}] = {law!r}; known: {', '.join(LAWS)}")


def _check_rolling(study: StudySettings, cycle: DutyCycle | None, where: str) -> None:
    """A law that needs a forward speed (``rolling``): no phase with the auger on may stand (V = 0)."""
    if cycle is None:
        return
    for key, names in (("study.contact", [study.contact]), ("study.contact_laws", study.contact_laws)):
        law = next((n for n in names if LAWS[n].needs_speed), None)
        standing = next(((i, ph) for i, ph in enumerate(cycle.phases, start=1) if ph.omega > 0 and ph.V == 0), None)
        if law and standing:
            i, ph = standing
            raise ConfigError(f"{where}: {key} names {law!r}, but duty-cycle phase {i} ({ph.name!r}) "
                              f"stands with the auger on (V = 0), where the {law} law has no force; use "
                              "'physical' (rolling when driving, coulomb at rest) or 'tyre'")


def _check_hopper(params: MixerParams, cycle: DutyCycle | None, where: str) -> None:
    """With the mixture in the hopper, every phase leaves the empty hopper a positive mass.

    A phase at mixture mass M has the hopper mass m2 + (M - m) (:func:`feedmix.dutycycle.phase_params`),
    so m2 - m + M must be > 0 at each phase's smallest mass.
    """
    if cycle is None or not cycle.hopper_includes_mixture:
        return
    for i, ph in enumerate(cycle.phases, start=1):
        low = min(ph.mass_start, ph.mass_end)
        if params.m2 + low - params.m <= 0:
            raise ConfigError(f"{where}: mixer.m = {params.m:g} kg of mixture does not fit the hopper mass mixer.m2 = "
                              f"{params.m2:g} kg that holds it: duty-cycle phase {i} ({ph.name!r}) at {low:g} kg "
                              f"leaves the empty hopper {params.m2 + low - params.m:g} kg; m must be less than "
                              "m2 plus the phase's smallest mass (or set duty_cycle.hopper_includes_mixture = false)")


#: Keys whose values are file paths (resolved against the definition's folder).
PATH_KEYS = (("calibration", "tread_csv"), ("sensors", "mapping"), ("sensors", "logs"), ("fleet", "machines"),
             ("fleet", "tread"), ("fleet", "logs"), ("fleet", "usage"))


def map_paths(raw: dict, fn) -> dict:
    """A copy of ``raw`` with ``fn`` applied to every relative file path of :data:`PATH_KEYS` (a list: each)."""
    out = copy.deepcopy(raw)
    for table, key in PATH_KEYS:
        t = out.get(table)
        if not isinstance(t, dict) or t.get(key) is None:
            continue
        value = t[key]
        if isinstance(value, str):
            t[key] = value if Path(value).is_absolute() else fn(value)
        elif isinstance(value, list):
            t[key] = [v if not isinstance(v, str) or Path(v).is_absolute() else fn(v) for v in value]
    return out


def relative_path(path: str | Path, folder: str | Path) -> str:
    """``path`` relative to ``folder`` (POSIX separators), or absolute when there is no relative way (drives)."""
    try:
        return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(folder))).as_posix()
    except ValueError:
        return Path(os.path.abspath(path)).as_posix()


def resolved_definition(cfg: Config, folder: str | Path, extra_logs=()) -> dict:
    """The definition as validated (base merged, overrides applied), its file paths relative to ``folder``.

    ``extra_logs`` (``--sensors``) join ``sensors.logs``; written as ``folder/config.toml``, the
    result reproduces the run from there.
    """
    raw = map_paths(cfg.raw, lambda p: relative_path(cfg.resolve(p), folder))
    if extra_logs:
        sensors = raw.setdefault("sensors", {})
        sensors["logs"] = [*sensors.get("logs", []), *(relative_path(p, folder) for p in extra_logs)]
    return raw


def dump_toml(data: dict) -> str:
    """TOML text of a definition: tables, arrays of tables, strings, numbers, booleans, lists, inline tables.

    ``tomllib.loads(dump_toml(d)) == d`` for every definition :func:`read_with_base` returns.
    """
    lines: list[str] = []
    _dump_table(data, [], lines)
    return "\n".join(lines).strip("\n") + "\n"


def _toml_key(k) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", str(k)) else _toml_text(str(k))


def _toml_text(s: str) -> str:
    # a JSON string is a TOML basic string, but for DEL, which TOML wants escaped
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return _toml_text(str(v))  # dates and anything else as text


def _tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _dump_table(table: dict, path: list, lines: list, array: bool = False) -> None:
    plain = {k: v for k, v in table.items() if not isinstance(v, dict) and not _tables(v)}
    subs = {k: v for k, v in table.items() if isinstance(v, dict)}
    arrays = {k: v for k, v in table.items() if _tables(v)}
    name = ".".join(_toml_key(k) for k in path)
    if array:
        lines += ["", f"[[{name}]]"]
    elif path and (plain or not (subs or arrays)):
        lines += ["", f"[{name}]"]
    lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in plain.items()]
    for k, v in subs.items():
        _dump_table(v, [*path, k], lines)
    for k, items in arrays.items():
        for item in items:
            _dump_table(item, [*path, k], lines, array=True)


def merge_tables(base: dict, over: dict) -> dict:
    """Deep merge: tables merge key by key, anything else (values, lists) in ``over`` replaces ``base``'s."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merge_tables(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


#: Longest chain of ``pipeline.base`` definitions (a variant of a variant of ... the default).
MAX_BASES = 16


def read_with_base(path: Path, seen=()) -> dict:
    """Read a pipeline definition; ``[pipeline] base = "other.toml"`` deep-merges it over that file."""
    raw = read_toml(path)
    base = raw.get("pipeline", {}).get("base") if isinstance(raw.get("pipeline"), dict) else None
    if base is None:
        return raw
    if not isinstance(base, str):
        raise ConfigError(f"{path}: pipeline.base = {base!r} must be a file name")
    base_path = (path.parent / base).resolve()
    if base_path in seen:
        raise ConfigError(f"{path}: pipeline.base {base!r} includes itself")
    if len(seen) >= MAX_BASES:
        raise ConfigError(f"{path}: pipeline.base chains more than {MAX_BASES} definitions; at most {MAX_BASES}")
    if not base_path.is_file():
        raise ConfigError(f"{path}: pipeline.base = {base!r}: file not found (looked at {base_path})")
    # the base's relative paths are relative to the base's folder: re-express them from this file's folder
    # (from the resolved folder: a definition reached through a linked folder, as the bundled copies in a
    # source checkout are, opens its relative paths from the link's target)
    base_raw = map_paths(read_with_base(base_path, (*seen, path.resolve())),
                         lambda p: relative_path(base_path.parent / p, path.resolve().parent))
    merged = merge_tables(base_raw, raw)
    merged["pipeline"].pop("base", None)
    return merged


PIPELINE_KEYS = {"base", "description"}


def load_config(path: str | Path | None, overrides=(), require_cycle: bool = True) -> Config:
    """Read, merge ``-S`` overrides into, and validate a pipeline definition.

    ``require_cycle=False`` accepts a definition without a working day (the
    commands that simulate or fuse one design need only [mixer] and [designs]); ``path=None``
    starts from an empty definition (every default) for the overrides; a ``path`` that is no file
    is a definition's name (``load_config("default")``), found as ``--config NAME`` is:
    :func:`find_definition`.
    """
    path = (Path(path) if Path(path).is_file() else find_definition(path)) if path is not None else None
    raw = read_with_base(path) if path is not None else {}
    if isinstance(raw.get("pipeline"), dict):
        bad = set(raw["pipeline"]) - PIPELINE_KEYS
        if bad:
            raise ConfigError(f"{path}: unknown key pipeline.{sorted(bad)[0]}; allowed: {', '.join(PIPELINE_KEYS)}")
    merged = raw
    for text in overrides:
        key_path, value = parse_set(text)
        if key_path[0] not in TABLES:
            raise ConfigError(f"-S {text!r}: unknown table {key_path[0]!r}; known tables: {', '.join(TABLES)}")
        merged = deep_merge(merged, key_path, value)
    try:
        cfg = from_dict(merged, path, require_cycle)
    except FeedmixError:
        blame = _blame_override(raw, overrides, path, require_cycle) if overrides else None
        if blame is None:
            raise
        raise ConfigError(blame) from None
    cfg.notes = _shadowed_overrides(merged, overrides)
    return cfg


def _shadowed_overrides(raw: dict, overrides) -> list[str]:
    """One line per mixer override that a duty-cycle phase does not see because it sets its own value."""
    from .dutycycle import INHERITED

    phases = (raw.get("duty_cycle") or {}).get("phases") or []
    by_param = {name: key for key, name in INHERITED.items()}
    notes = []
    for text in overrides:
        key_path, _ = parse_set(text)
        if len(key_path) != 2 or key_path[0] != "mixer" or key_path[1] not in by_param:
            continue
        key = by_param[key_path[1]]
        own = [f"{ph.get('name')!r} ({key} = {ph[key]!r})" for ph in phases if isinstance(ph, dict) and key in ph]
        if not own:
            continue
        rest = ("no phase takes it" if len(own) == len(phases) else "the other phases take it")
        notes.append(f"-S {text}: duty-cycle phase{'s' if len(own) > 1 else ''} {', '.join(own)} "
                     f"set{'' if len(own) > 1 else 's'} {key} and keep{'' if len(own) > 1 else 's'} it; {rest} "
                     f"(set duty_cycle.phases' {key} to move a phase's own)")
    return notes


def _blame_override(raw: dict, overrides, path: Path, require_cycle: bool) -> str | None:
    """When the file is valid and an override is not: the error of the first bad ``-S``, said of it.

    Only run after validation failed (the file alone, then one more override at a time).
    """
    try:
        from_dict(raw, path, require_cycle)
    except FeedmixError:
        return None  # the file itself is wrong: its message names it
    for text in overrides:
        raw = deep_merge(raw, *parse_set(text))
        try:
            from_dict(raw, path, require_cycle)
        except FeedmixError as exc:
            msg = str(exc)
            msg = msg[len(str(path)):].lstrip(" :") if msg.startswith(str(path)) else msg
            return f"-S {text!r}: {msg}"
    return None


def bundled_dir() -> Path:
    """Folder of the pipeline definitions and sample data shipped inside the package."""
    return Path(__file__).parent / "_bundled"


def bundled_definitions() -> dict[str, Path]:
    """The pipeline definitions shipped inside the package, by name (``default``, ``coupled``, ...)."""
    return {p.stem: p for p in sorted((bundled_dir() / "pipelines").glob("*.toml"))}


def find_definition(name: str | Path | None) -> Path:
    """The definition ``--config`` names: a file, else a definition by name (``coupled``, ``coupled.toml``).

    A name is ``pipelines/NAME.toml`` in the current folder when it exists (a checkout's edited copy),
    else the bundled definition of that name.  Without a name: ``pipelines/default.toml`` in the
    current folder, else the bundled default.
    """
    if name is None:
        return default_config_path()
    path = Path(name)
    if path.is_file() or (os.path.lexists(path) and not path.is_dir()):
        return path  # anything there is what was meant: read_toml names a pipe or a folder as such
    bundled = bundled_definitions()
    key = path.stem if path.suffix == ".toml" and path.parent == Path(".") else str(name)
    local = Path("pipelines") / f"{key}.toml"
    if "/" not in key and "\\" not in key and local.is_file():
        return local
    if key in bundled:
        return bundled[key]
    from .errors import InputFileError

    raise InputFileError(path, f"file not found, and no bundled definition has that name; bundled: "
                               f"{', '.join(bundled)} (`feedmix pipeline list`)")


def default_config_path() -> Path:
    """``pipelines/default.toml`` in the current folder, else the copy shipped inside the package."""
    local = Path("pipelines") / "default.toml"
    return local if local.is_file() else bundled_dir() / "pipelines" / "default.toml"
