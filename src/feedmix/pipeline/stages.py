"""The pipeline's stages as pure nodes: what each reads (config keys, files, datasets) and returns.

Stages, in order: simulate -> wear -> gain -> contact -> ingest -> fuse -> fleet_fuse -> fleet -> report.  A
node takes the slice of the definition its stage declares
(:class:`ConfigSlice`: reading an undeclared key fails, so nothing escapes the
cache), the datasets it reads (loaded from the catalog by the runner) and a
:class:`Context` for progress and workers, calls the study
(:class:`feedmix.study.Study`) and returns its outputs as data, by catalog
name.  The runner (:mod:`feedmix.pipeline.runner`) saves them through the
catalog (:mod:`feedmix.pipeline.catalog`) into a staging folder and commits
them.  The per-log ingest and fuse tasks run on workers and save their
partitions through the catalog into that staging folder themselves, so large
logs never travel back to the client.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pandas as pd

from ..config import Config
from ..errors import FeedmixError, InputFileError
from .catalog import CATALOG, Written, entries_of, outputs_of


class UndeclaredConfigRead(FeedmixError, KeyError):
    """A stage read a configuration key it does not declare (it would escape the cache)."""

    def __str__(self):  # KeyError quotes its message; this one is meant to be read
        return str(self.args[0])


# ------------------------------------------------------------------------------------------ config slice

def _declared(keys: tuple, key: str) -> bool:
    """True when ``key`` (dotted) lies under one of the declared prefixes, or a prefix lies under it."""
    return any(key == k or key.startswith(k + ".") for k in keys)


class _GuardedDict(dict):
    """A config table of which only the declared keys may be read."""

    def __init__(self, data: dict, table: str, keys: tuple, stage: str):
        super().__init__(data)
        self._table, self._keys, self._stage = table, keys, stage

    def _check(self, key):
        if not _declared(self._keys, f"{self._table}.{key}"):
            raise UndeclaredConfigRead(f"stage {self._stage!r} reads {self._table}.{key} without declaring it")

    def __getitem__(self, key):
        self._check(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        self._check(key)
        return super().get(key, default)


class _GuardedObject:
    """A parameter set of which only the declared attributes may be read."""

    def __init__(self, obj, table: str, keys: tuple, stage: str):
        object.__setattr__(self, "_obj", obj)
        object.__setattr__(self, "_where", (table, keys, stage))

    def __getattr__(self, name):
        table, keys, stage = self._where
        if not _declared(keys, f"{table}.{name}"):
            raise UndeclaredConfigRead(f"stage {stage!r} reads {table}.{name} without declaring it")
        return getattr(self._obj, name)


#: Config attribute -> the table it comes from (and whether it is a dict of keys).
_ATTRS = {"params": ("mixer", False), "wear": ("wear", False), "cycle": ("duty_cycle", False),
          "designs": ("designs", False), "study": ("study", True), "calibration": ("calibration", True),
          "sensors": ("sensors", True), "fusion": ("fusion", True), "fusion_settings": ("fusion", False),
          "fleet": ("fleet", True), "bands": ("bands", False), "duration_spread": ("bands", False)}


class ConfigSlice:
    """The part of a validated definition a stage declared in :attr:`Stage.keys`.

    Attributes are those of :class:`feedmix.config.Config`; a whole table is
    returned when it is declared, a guarded view when only some of its keys
    are, and :class:`UndeclaredConfigRead` is raised otherwise.
    ``path`` and :meth:`resolve` are always available (file contents are
    keyed by the stage's ``files``).
    """

    def __init__(self, cfg: Config, keys: tuple, stage: str):
        self._cfg, self._keys, self._stage = cfg, tuple(keys), stage

    @property
    def path(self):
        return self._cfg.path

    def resolve(self, p):
        return self._cfg.resolve(p)

    def __getattr__(self, name):
        if name.startswith("_") or name not in _ATTRS:
            raise AttributeError(name)
        table, is_dict = _ATTRS[name]
        value = getattr(self._cfg, name)
        if table in self._keys:
            return value
        if not any(k.startswith(table + ".") for k in self._keys):
            raise UndeclaredConfigRead(f"stage {self._stage!r} reads [{table}] without declaring it")
        if is_dict:
            return _GuardedDict(value, table, self._keys, self._stage)
        return _GuardedObject(value, table, self._keys, self._stage)


# --------------------------------------------------------------------------------------------- context

@dataclass
class Context:
    """What a node gets besides its data: progress, workers, the extra logs, a staging folder for tasks."""

    logs: list = field(default_factory=list)
    jobs: int | None = None
    executor: object = None  # an executor of feedmix.pipeline.executors (local when None)
    staging: Path | None = None
    provenance: Callable = lambda stage, sources=(): {"stage": stage}
    log: Callable[[str], None] = lambda msg: None
    warn: Callable[[str], None] = lambda msg: None
    progress: Callable[[int, int], None] = lambda done, total: None
    run_files: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.executor is None:
            from .executors import LocalExecutor

            self.executor = LocalExecutor(self.jobs)


@dataclass(frozen=True)
class Stage:
    """One pipeline stage.

    Attributes
    ----------
    name, description : str
    keys : tuple of str
        Dotted prefixes of the definition the node may read (its :class:`ConfigSlice`).
    node : callable
        ``(ConfigSlice, inputs: dict, Context) -> {catalog name: data}``.
    reads : tuple of str
        Catalog names of the datasets it reads; the stages writing them are its upstream.
    files : callable
        ``(cfg, logs) -> [paths]`` of input files whose content it depends on.
    enabled : callable
        ``(cfg, logs) -> bool``; a disabled stage is skipped (e.g. no field logs).
    skipped : str
        Why a disabled stage is skipped (``pipeline status``).
    """

    name: str
    description: str
    keys: tuple
    node: Callable
    reads: tuple = ()
    files: Callable = lambda cfg, logs: []
    enabled: Callable = lambda cfg, logs: True
    skipped: str = "no field logs"

    @property
    def upstream(self) -> tuple:
        """The stages whose outputs this one reads (from the catalog)."""
        out = []
        for name in self.reads:
            st = CATALOG[name].stage
            if st not in out:
                out.append(st)
        return tuple(out)

    def outputs(self, cfg=None, logs=None) -> list[str]:
        """Paths the stage writes, relative to the run folder (from the catalog)."""
        return outputs_of(self.name)

    @property
    def writes(self) -> list[str]:
        """Catalog names of the stage's outputs."""
        return [e.name for e in entries_of(self.name)]


def _study(cfg, with_bands: bool = False):
    from ..study import Study

    return Study.from_config(cfg, with_bands)


# ------------------------------------------------------------------------------------------ simulate

def simulate_node(cfg, inputs, ctx: Context) -> dict:
    """Both designs over the day (slip energy per phase), the example series, the paper table."""
    from ..study import reproduction_summary

    study = _study(cfg)
    days = study.days(progress=ctx.log)
    for name, day in days.items():
        ctx.log(f"simulate: {name} slip energy {day.slip_energy[0] / 1e6:.3f} MJ per wheel and day")
    ex = study.example_series(cfg.study["timeseries_seconds"], cfg.study["timeseries_rate"], days)
    series = {}
    for (design, phase), res in ex.series.items():
        row = ex.windows[(ex.windows["design"] == design) & (ex.windows["phase"] == phase)].iloc[0]
        series[(design, phase)] = (res.to_pandas(), {
            "model": res.meta["model"], "contact": res.meta["contact"], "mass": float(row["mass"]),
            "rate": float(row["rate"]), "omega": float(row["omega"]), "V": float(row["V"]),
            "params": res.meta.get("params")})
    slip = pd.concat([d.table.assign(design=name) for name, d in days.items()], ignore_index=True)
    slip = slip[["design"] + [c for c in slip.columns if c != "design"]]
    repro = study.reproduction()
    summary = {"days": {name: {"slip_energy_J": [float(x) for x in d.slip_energy],
                               "wear_work_J": [float(x) for x in d.wear_work]} for name, d in days.items()},
               "reproduction": reproduction_summary(repro), "series": ex.settings,
               "model": study.model, "contact": study.contact, "method": study.method}
    return {"timeseries": series, "windows": ex.windows, "slip": slip, "reproduction": repro,
            "simulate_summary": summary}


# --------------------------------------------------------------------------------------------- wear

def days_from_slip(slip: pd.DataFrame, method: str) -> dict:
    """The simulate stage's day results (its ``slip`` dataset), by design name."""
    from ..dutycycle import DayResult

    return {name: DayResult(name, grp.drop(columns="design").reset_index(drop=True), method)
            for name, grp in slip.groupby("design", sort=False)}


def wear_node(cfg, inputs, ctx: Context) -> dict:
    """Tread wear, life and gain at the defaults, the claim check and the calibration."""
    from ..iotools import read_tread_csv
    from ..study import wear_summary

    study = _study(cfg, with_bands=True)  # the assumptions table shows the bands the Monte Carlo varies
    days = days_from_slip(inputs["slip"], study.method)
    cmp_ = study.compare(days)
    cal = None
    if cfg.calibration["tread_csv"]:
        cal = study.calibrate(read_tread_csv(cfg.resolve(cfg.calibration["tread_csv"])), cfg.calibration["design"],
                              days, laws=cfg.study["contact_laws"])  # k_a refitted under each law compared
        ctx.log(f"wear: calibrated k_a {cal.fit.k_a:.3g} +- {cal.fit.k_a_std:.2g} mm^3/J under the {study.contact} law")
        for text in cal.warnings:
            ctx.warn(f"calibration: {text}")
    ctx.log(f"wear: gain {cmp_.gain:+.1%} at the defaults, mixer share {cmp_.share:.1%}")
    return {"wear": cmp_.phases, "tyres": cmp_.tyres, "wear_summary": wear_summary(study, cmp_, cal)}


# --------------------------------------------------------------------------------------------- gain

def gain_node(cfg, inputs, ctx: Context) -> dict:
    """Monte Carlo of the gain and the one-at-a-time sensitivity."""
    study = _study(cfg, with_bands=True)
    mc = study.monte_carlo(cfg.study["monte_carlo_samples"], cfg.study["seed"], ctx.jobs, ctx.executor.map,
                           ctx.progress)
    sens = study.sensitivity()
    summary = {**mc.summary(), "largest_swing": sens.largest(), "duration_spread": study.duration_spread,
               "uncertain_parameters": study.uncertain_parameters()}
    ctx.log(f"gain: median {summary['median']:+.1%}, 5-95 % [{summary['p05']:+.1%}, {summary['p95']:+.1%}]")
    return {"gain": mc.samples, "sensitivity": sens.table, "gain_summary": summary}


# ------------------------------------------------------------------------------------------ contact

def contact_node(cfg, inputs, ctx: Context) -> dict:
    """The study under several contact laws side by side, the tyres' breakaway margins, the gain map."""
    import numpy as np

    study = _study(cfg)
    days = days_from_slip(inputs["slip"], study.method)  # the study's own law: simulated already
    cc = study.contact_comparison(cfg.study["contact_laws"], ctx.executor.map, days)
    k = cfg.study["gain_map_points"]
    bands = {(b.table, b.name): (b.low, b.high) for b in cfg.bands}  # the study bands, else the plausible ones
    f_band, w_band = (bands.get(("mixer", name), tuple(cfg.params.spec(name)["plausible"])) for name in ("f", "omega"))
    gm = study.gain_map(np.linspace(*f_band, k), np.linspace(*w_band, k), ctx.executor.map)
    on = [ph for ph in study.cycle.phases if ph.omega > 0]
    f_phases = {ph.f for ph in on}
    summary = {**cc.summary(), "compared_laws": list(cc.table["contact"]), "study_contact": study.contact,
               "map_contact": gm.contact, "map_points": k, "f_band": list(f_band), "omega_band": list(w_band),
               "default_point": {"f": f_phases.pop() if len(f_phases) == 1 else None,
                                 "omega": max((ph.omega for ph in on), default=0.0)}}
    for _, row in cc.table.iterrows():
        ctx.log(f"contact: {row['contact']}: gain {row['gain']:+.1%}, s {row['share']:.1%}, r {row['ratio']:.3f}")
    return {"contact_laws": cc.table, "breakaway": cc.margins, "gain_map": gm.table, "breakaway_lines": gm.lines,
            "contact_summary": summary}


# ------------------------------------------------------------------------------------ ingest / fuse

def all_logs(cfg, logs) -> list[Path]:
    """Field logs from the definition's [sensors] table and from ``--sensors``."""
    return [cfg.resolve(p) for p in cfg.sensors["logs"]] + [Path(p) for p in logs]


@dataclass(frozen=True)
class ReadOptions:
    """How the field logs are read ([sensors]): format, column mapping, axes, rate [Hz], phone platform."""

    fmt: str
    mapping: Path | None
    axes: list
    rate: float | None
    platform: str | None

    @classmethod
    def of(cls, cfg) -> "ReadOptions":
        s = cfg.sensors
        return cls(s["format"], cfg.resolve(s["mapping"]) if s["mapping"] else None, [s["axis"]] if s["axis"] else [],
                   s["rate"], s["platform"])

    def ingest(self, path: Path):
        """:func:`feedmix.sensors.ingest_file` of ``path`` with these options: (log, report)."""
        from ..sensors import ingest_file

        return ingest_file(path, self.fmt, self.mapping, self.axes, self.rate, platform=self.platform)


@dataclass(frozen=True)
class IngestTask:
    """One log for a worker of the ingest stage."""

    path: Path
    staging: Path
    read: ReadOptions
    provenance: dict


def _ingest_task(task: IngestTask):
    """One log: read and normalise it, save its partition through the catalog (runs on a worker)."""
    from ..sensors import UNITS

    path, staging, prov = task.path, task.staging, task.provenance
    try:
        log, report = task.read.ingest(path)
    except FeedmixError as exc:
        return path, exc, None
    report["output"] = str(CATALOG["logs"].partition_dir(Path("."), path.stem) / "part-0.parquet")
    CATALOG["logs"].save_partition(staging, path.stem, log[[c for c in log.columns if c in UNITS]],
                                   {**prov, "source": str(path), "source_files": [str(path)], "ingest": report})
    return path, None, report


def ingest_node(cfg, inputs, ctx: Context) -> dict:
    """Read every field log into the normalised schema, one task per log; one bad log fails the stage."""
    read = ReadOptions.of(cfg)
    paths = all_logs(cfg, ctx.logs)
    seen = {}
    for p in paths:
        if p.stem in seen:
            raise InputFileError(p, f"its name {p.stem!r} is taken by {seen[p.stem]}; log file names must differ")
        seen[p.stem] = p
    prov = ctx.provenance("ingest")
    tasks = [IngestTask(p, ctx.staging, read, prov) for p in paths]
    reports = {}
    for done, (path, error, report) in enumerate(ctx.executor.map(_ingest_task, tasks), start=1):
        if error is not None:
            raise error
        reports[path.stem] = report
        ctx.log(f"ingest: {path.name} ok")
        ctx.progress(done, len(tasks))
    return {"logs": Written(reports), "ingest_reports": reports}


@dataclass(frozen=True)
class FuseTask:
    """One ingested log for a worker of the fuse stage: where it is, the model, the fusion settings."""

    source: Path
    params: object
    design: object
    settings: object
    calibrate: bool
    staging: Path
    stem: str
    provenance: dict


def _fuse_task(task: FuseTask):
    """One log: fuse with the model, save its partition through the catalog; return the summary."""
    from ..fusion import compare_with_model, fuse

    src, params, design, settings, prov = task.source, task.params, task.design, task.settings, task.provenance
    log = pd.read_parquet(src)
    try:
        res = fuse(log, params, design, settings, calibrate=task.calibrate)
    except InputFileError:
        raise
    except FeedmixError as exc:  # the fusion's complaint, with the field log it is about
        from ..datasets import read_metadata

        raise InputFileError((read_metadata(src).get("source_files") or [src])[0], str(exc)) from None
    # measured against simulated spectra and slip energy over the same stretch, for the report
    res.summary["model_comparison"] = compare_with_model(log, res, params, design, settings)
    CATALOG["fusion"].save_partition(task.staging, task.stem, res.to_pandas(), prov)
    return {**res.summary, "provenance": {"stage": "fusion", **prov}}


def fuse_node(cfg, inputs, ctx: Context) -> dict:
    """Kalman fusion of every ingested log with the model, one task per log."""
    from ..designs import get_design

    design = get_design(cfg.sensors["design"], cfg.designs)
    logs = inputs["logs"]
    tasks = []
    for key in logs:
        stem = key[0]
        src = logs.path(key)
        prov = {**ctx.provenance("fuse", [src]), "log": stem, "design": design.name}
        tasks.append(FuseTask(src, cfg.params, design, cfg.fusion_settings, bool(cfg.fusion["calibrate"]), ctx.staging,
                              stem, prov))
    summaries = {}
    for done, (task, summary) in enumerate(zip(tasks, ctx.executor.map(_fuse_task, tasks)), start=1):
        stem = task.stem
        summaries[stem] = summary
        e, sd = summary["slip_energy_J"], summary["slip_energy_std_J"]
        ctx.log(f"fuse: {stem}: slip energy wheel 1 {e['wheel_1'] / 1e3:.1f} ± {sd['wheel_1'] / 1e3:.1f} kJ, "
                f"wheel 3 {e['wheel_3'] / 1e3:.1f} ± {sd['wheel_3'] / 1e3:.1f} kJ")
        for w in summary.get("warnings", []):
            ctx.warn(f"fuse: {stem}: {w}")
        ctx.progress(done, len(tasks))
    return {"fusion": Written(summaries), "fusion_summaries": summaries}


# -------------------------------------------------------------------------------------------- fleet

def _fleet_tables(cfg):
    """The fleet's machines, tread readings and usage (read again: validation read them once)."""
    from ..fleet.tables import read_machines, read_tread, read_usage

    fl = cfg.fleet
    machines = read_machines(cfg.resolve(fl["machines"]), cfg.designs)
    tread = read_tread(cfg.resolve(fl["tread"]), machines) if fl["tread"] else None
    usage = read_usage(cfg.resolve(fl["usage"]), machines) if fl["usage"] else None
    return machines, tread, usage


def fleet_log_files(cfg, machines=None) -> dict:
    """``{machine: [log files]}`` of the fleet's logs folder (``machines``: the machines table, read when omitted)."""
    from ..fleet.tables import machine_logs, read_machines

    if machines is None:
        machines = read_machines(cfg.resolve(cfg.fleet["machines"]), cfg.designs)
    return machine_logs(cfg.resolve(cfg.fleet["logs"]), machines)


@dataclass(frozen=True)
class FleetMachineTask:
    """One fleet machine for a worker: its design, sensor height [m], log files, the model and the reading."""

    machine: str
    design: object
    height: float | None
    paths: list
    params: object
    settings: object
    read: ReadOptions


def _fleet_machine_task(task: FleetMachineTask):
    """One machine: ingest and fuse each of its logs; return ``{log name: fusion summary}`` (runs on a worker)."""
    from ..fusion import fuse

    machine = task.machine
    out = {}
    for path in task.paths:
        try:
            log, _report = task.read.ingest(path)
            res = fuse(log, task.params, task.design, task.settings.replace(sensor_height=task.height))
        except InputFileError as exc:
            return machine, exc, None
        except FeedmixError as exc:
            return machine, InputFileError(path, str(exc)), None
        out[path.stem] = {k: v for k, v in res.summary.items() if k != "timing_s"}
    return machine, None, out


def fleet_fuse_node(cfg, inputs, ctx: Context) -> dict:
    """Ingest and fuse every fleet machine's logs, one task per machine."""
    import math

    from ..designs import get_design

    from ..fleet.tables import read_machines

    machines = read_machines(cfg.resolve(cfg.fleet["machines"]), cfg.designs)
    files = fleet_log_files(cfg, machines)
    read = ReadOptions.of(cfg)
    tasks = []
    for _, m in machines.iterrows():
        if not files.get(m["machine"]):
            continue
        h = m["sensor_height_m"]
        height = float(h) if math.isfinite(h) else cfg.fusion_settings.sensor_height
        tasks.append(FleetMachineTask(m["machine"], get_design(m["design"], cfg.designs), height, files[m["machine"]],
                                      cfg.params, cfg.fusion_settings, read))
    fused = {}
    for done, (machine, error, out) in enumerate(ctx.executor.map(_fleet_machine_task, tasks), start=1):
        if error is not None:
            raise error
        fused[machine] = out
        ctx.log(f"fleet_fuse: machine {machine}: {len(out)} log(s) fused")
        ctx.progress(done, len(tasks))
    return {"fleet_fusion": fused}


def fleet_node(cfg, inputs, ctx: Context) -> dict:
    """Measured duty cycles, the joint wear-law fit, lives and the retrofit gain of the fleet."""
    from ..fleet import assess_fleet

    machines, tread, usage = _fleet_tables(cfg)
    fl = cfg.fleet
    study = _study(cfg, with_bands=True)
    bands = {b.key: b for b in study.study_bands()}
    mode = cfg.study["background"]
    kb, lb = bands.get("wear.k_a"), bands.get("wear.L_bg_km" if mode == "distance" else "wear.L_bg")
    res = assess_fleet(study, machines, inputs["fleet_fusion"], tread, usage, mode,
                       k_band=(kb.low, kb.high) if kb else None, l_band=(lb.low, lb.high) if lb else None,
                       n_samples=fl["samples"], seed=cfg.study["seed"], drive_speed=fl["drive_speed"],
                       l_log=(lb.distribution == "log-uniform") if lb else None)
    for w in res.summary["warnings"]:
        ctx.warn(f"fleet: {w}")
    kinds: dict = {}
    for logs in inputs["fleet_fusion"].values():
        for s in logs.values():
            for k in s.get("warning_kinds", []):
                kinds[k] = kinds.get(k, 0) + 1
    if kinds:  # one line, not one per log: the report and fleet_summary.json list them
        ctx.warn("fleet: fusion warnings on the fleet's logs: " + ", ".join(f"{k} {n}x" for k, n in kinds.items())
                 + " (listed in fleet_summary.json and the report)")
    for w in res.summary["fusion_warnings"]:
        ctx.log(f"fleet: {w}")
    top = res.summary["rungs"].get("tread") or res.summary["rungs"]["duty_cycles"]
    ctx.log(f"fleet: {res.summary['machines']} machines, fleet gain {top['median']:+.1%} "
            f"[{top['p05']:+.1%}, {top['p95']:+.1%}]")
    return {"fleet_machines": res.machines, "fleet_tyres": res.tyres, "fleet_posterior": res.posterior,
            "fleet_prior": res.prior, "fleet_segments": res.segments, "fleet_gain_map": res.gain_map,
            "fleet_summary": res.summary}


def _has_fleet(cfg, logs) -> bool:
    return bool(cfg.fleet.get("machines"))


def _fleet_files(cfg, logs, tables=("machines", "tread", "usage")) -> list:
    """The fleet's input files a stage depends on: the named tables and every log file."""
    fl = cfg.fleet
    out = [cfg.resolve(fl[k]) for k in tables if fl[k]]
    return out + [p for files in fleet_log_files(cfg).values() for p in files]


# ------------------------------------------------------------------------------------------- report

def report_node(cfg, inputs, ctx: Context) -> dict:
    """The HTML/Markdown report with its figures (:mod:`feedmix.report`), as files."""
    from ..report import render_report

    return {"report": render_report(inputs, ctx.run_files, progress=ctx.progress)}


def _has_logs(cfg, logs) -> bool:
    return bool(all_logs(cfg, logs))


_PAIR = ("study.baseline", "study.improved", "study.model", "study.contact", "study.method", "study.background")

#: What the report reads: every dataset and summary of the earlier stages.
REPORT_READS = ("timeseries", "windows", "slip", "reproduction", "simulate_summary", "wear", "tyres", "wear_summary",
                "gain", "sensitivity", "gain_summary", "ingest_reports", "fusion", "fusion_summaries",
                "fleet_machines", "fleet_tyres", "fleet_posterior", "fleet_prior", "fleet_gain_map", "fleet_summary",
                "contact_laws", "breakaway", "gain_map", "breakaway_lines", "contact_summary")

#: Report inputs that exist only when their stage ran (field logs, a fleet).
OPTIONAL_READS = ("ingest_reports", "fusion", "fusion_summaries", "fleet_machines", "fleet_tyres", "fleet_posterior",
                  "fleet_prior", "fleet_gain_map", "fleet_summary")

STAGES: tuple[Stage, ...] = (
    Stage("simulate", "both designs over the duty cycle",
          ("mixer", "designs", "duty_cycle", "wear.exponent", "wear.p_ref", "study.timeseries_seconds",
           "study.timeseries_rate") + _PAIR, simulate_node),
    Stage("wear", "tread wear, tyre life, gain, claim check, calibration",
          ("mixer", "designs", "duty_cycle", "wear", "bands", "calibration", "study.contact_laws") + _PAIR, wear_node,
          reads=("slip",),
          files=lambda cfg, logs: [cfg.resolve(cfg.calibration["tread_csv"])] if cfg.calibration["tread_csv"] else []),
    Stage("gain", "Monte Carlo of the gain and its sensitivity",
          ("mixer", "designs", "duty_cycle", "wear", "bands", "study.monte_carlo_samples", "study.seed") + _PAIR,
          gain_node),
    Stage("contact", "contact laws side by side, breakaway margins, gain map",
          ("mixer", "designs", "duty_cycle", "wear", "bands", "study.contact_laws", "study.gain_map_points") + _PAIR,
          contact_node, reads=("slip",)),
    Stage("ingest", "field logs into the normalised schema",
          ("sensors.logs", "sensors.format", "sensors.mapping", "sensors.axis", "sensors.rate", "sensors.platform"),
          ingest_node,
          files=lambda cfg, logs: all_logs(cfg, logs) + ([cfg.resolve(cfg.sensors["mapping"])]
                                                          if cfg.sensors["mapping"] else []),
          enabled=_has_logs),
    Stage("fuse", "Kalman fusion of the logs with the model", ("mixer", "designs", "fusion", "sensors.design"),
          fuse_node, reads=("logs",), enabled=_has_logs),
    Stage("fleet_fuse", "ingest and fuse the fleet's logs, per machine",
          ("mixer", "designs", "fusion", "fleet.machines", "fleet.logs", "sensors.format", "sensors.mapping",
           "sensors.axis", "sensors.rate", "sensors.platform"), fleet_fuse_node,
          files=lambda cfg, logs: _fleet_files(cfg, logs, ("machines",)) if _has_fleet(cfg, logs) else [],
          enabled=_has_fleet, skipped="no [fleet]"),
    Stage("fleet", "measured duty cycles, joint wear-law fit, lives and gain of the fleet",
          ("mixer", "designs", "duty_cycle", "wear", "bands", "fleet") + _PAIR + ("study.seed",), fleet_node,
          reads=("fleet_fusion",),
          files=lambda cfg, logs: _fleet_files(cfg, logs) if _has_fleet(cfg, logs) else [],
          enabled=_has_fleet, skipped="no [fleet]"),
    Stage("report", "the wear comparison report", ("report",), report_node, reads=REPORT_READS),
)

STAGE_NAMES = tuple(s.name for s in STAGES)


def get_stage(name: str) -> Stage:
    return next(s for s in STAGES if s.name == name)


def effective_config(cfg: Config) -> dict:
    """Flat ``{dotted.key: value}`` view of the definition with every default filled in."""
    tables = {
        "mixer": cfg.params.to_dict(), "wear": cfg.wear.to_dict(), "study": cfg.study.to_dict(),
        "calibration": cfg.calibration, "sensors": cfg.sensors,
        "fusion": {**dataclasses.asdict(cfg.fusion_settings), "calibrate": cfg.fusion["calibrate"]},
        "fleet": cfg.fleet,
        "bands": {**{b.key: [b.low, b.high, b.distribution] for b in cfg.bands},
                  "duty_cycle.duration_spread": cfg.duration_spread},
        # the phases as resolved (a value a phase inherits from [mixer] is its own here)
        "duty_cycle": ({**cfg.raw.get("duty_cycle", {}), "phases": [dataclasses.asdict(ph) for ph in cfg.cycle.phases]}
                       if cfg.cycle is not None else cfg.raw.get("duty_cycle", {})),
        "designs": cfg.raw.get("designs", {}),
        "report": cfg.raw.get("report", {}),
    }
    flat: dict = {}
    _flatten(tables, "", flat)
    return flat


def _flatten(obj, prefix: str, out: dict) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(obj, list) and obj and all(isinstance(x, dict) for x in obj):
        for i, v in enumerate(obj):
            _flatten(v, f"{prefix}[{i}]", out)
    else:
        out[prefix] = list(obj) if isinstance(obj, (list, tuple)) else obj


def select(flat: dict, keys: tuple) -> dict:
    """The entries of a flat definition under any of the dotted prefixes ``keys``."""
    def under(k, p):
        return k == p or k.startswith(p + ".") or k.startswith(p + "[")

    return {k: v for k, v in flat.items() if any(under(k, p) for p in keys)}
