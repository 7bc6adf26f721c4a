"""The orchestrator: decides which stages are out of date, runs them, commits their outputs.

A stage is up to date when its record in the lock file matches: the same
feedmix version, the same values of the config keys it declares, the same
content of its input files, the same outputs of the stages it reads, and
its own outputs still as recorded.  Otherwise it re-runs, and the reasons
are what :func:`status` prints (``changed input: data/x.csv``,
``parameter wear.k_a 0.0001 -> 0.0002``, ``missing output: datasets/wear``).

Crash safety: a stage writes into a staging folder; only a finished stage's
outputs are moved into place (:func:`feedmix.pipeline.store.commit`), and
only then is its record written.  A run killed at any moment leaves the
previous good outputs and records; the next run repairs what an interrupted
commit left (:func:`feedmix.pipeline.store.recover`) and re-runs what is
not recorded as done.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..config import (Config, ConfigError, bundled_dir, dump_toml, find_definition, input_file, load_config,
                      relative_path, resolved_definition)
from . import store
from ..compiled import FIRST_RUN_NOTE, kernels_cached
from ..terminal import Echo
from .executors import make_executor
from .catalog import CATALOG, CatalogError
from .stages import STAGE_NAMES, STAGES, ConfigSlice, Context, effective_config, select


@dataclass
class StagePlan:
    """Whether a stage must run, and why."""

    name: str
    enabled: bool
    reasons: list = field(default_factory=list)

    @property
    def up_to_date(self) -> bool:
        return self.enabled and not self.reasons


def _fmt(v) -> str:
    return json.dumps(v, default=str) if isinstance(v, (list, dict)) else (repr(v) if isinstance(v, str) else f"{v}")


def _display(path: Path) -> str:
    """A path as the user typed it would read: relative below the current folder, else absolute."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(Path(path).resolve()) if rel.startswith("..") else rel


def stage_inputs(stage, cfg: Config, flat: dict, logs, lock: store.LockFile) -> dict:
    """What a stage's record is compared on: parameters, file hashes, upstream output hashes, version.

    Input files are keyed by their path relative to the definition's folder (not the working
    directory) and compared by content, so the same definition run from anywhere is up to date.
    """
    files = {relative_path(p, cfg.base_dir): store.hash_path(p) for p in stage.files(cfg, logs)}
    upstream = {u: (lock.get(u) or {}).get("outputs_hash") for u in stage.upstream}
    return {"version": __version__, "params": select(flat, stage.keys), "files": files, "upstream": upstream}


def _changes(old: dict, new: dict, say: dict) -> list[str]:
    """One message per key removed, added or changed between two records (``say`` formats them)."""
    out = []
    for key in sorted(set(old) | set(new)):
        if key not in new:
            out.append(say["removed"](key, old[key], None))
        elif key not in old:
            out.append(say["added"](key, None, new[key]))
        elif old[key] != new[key]:
            out.append(say["changed"](key, old[key], new[key]))
    return out


def reasons_for(stage, record: dict | None, inputs: dict, root: Path, cfg: Config, logs) -> list[str]:
    """Why a stage is out of date (empty when it is up to date)."""
    if record is None:
        return ["never run"]
    out = []
    if record.get("version") != inputs["version"]:
        out.append(f"feedmix version {record.get('version')} -> {inputs['version']}")
    out += _changes(record.get("params", {}), inputs["params"], {
        "removed": lambda k, o, n: f"parameter {k} removed (was {_fmt(o)})",
        "added": lambda k, o, n: f"parameter {k} added ({_fmt(n)})",
        "changed": lambda k, o, n: f"parameter {k} {_fmt(o)} -> {_fmt(n)}"})
    out += _changes(record.get("files", {}), inputs["files"], {
        "removed": lambda k, o, n: f"input removed: {k}",
        "added": lambda k, o, n: f"new input: {k}",
        "changed": lambda k, o, n: f"missing input: {k}" if n is None else f"changed input: {k}"})
    for up, h in inputs["upstream"].items():
        if record.get("upstream", {}).get(up) != h:
            out.append(f"output of stage {up} changed")
    for rel in stage.outputs(cfg, logs):
        recorded = record.get("outputs", {}).get(rel, "absent")
        current = store.hash_path(root / rel)
        if current is None and recorded not in (None, "absent"):
            out.append(f"missing output: {rel}")
        elif current is not None and current != recorded:
            out.append(f"output changed since the run: {rel}")
    return out


def plan(cfg: Config, root: Path, logs=(), force: bool = False, from_stage: str | None = None,
         lock: store.LockFile | None = None) -> list[StagePlan]:
    """The status of every stage, as :func:`run` would see it before starting."""
    lock = lock or store.LockFile(root)
    flat = effective_config(cfg)
    start = STAGE_NAMES.index(from_stage) if from_stage else len(STAGE_NAMES)
    plans, rerun = [], set()
    for i, st in enumerate(STAGES):
        if not st.enabled(cfg, logs):
            plans.append(StagePlan(st.name, False, [f"skipped: {st.skipped}"]))
            continue
        reasons = reasons_for(st, lock.get(st.name), stage_inputs(st, cfg, flat, logs, lock), root, cfg, logs)
        reasons += [f"stage {u} re-runs first" for u in st.upstream if u in rerun and
                    not any(r.startswith(f"output of stage {u}") for r in reasons)]
        if force:
            reasons.insert(0, "forced (--force)")
        elif i >= start:
            reasons.insert(0, f"forced (--from {from_stage})")
        if reasons:
            rerun.add(st.name)
        plans.append(StagePlan(st.name, True, reasons))
    return plans


@dataclass
class RunResult:
    """What a run did: per stage 'ran', 'up to date' or 'skipped', with times [s]."""

    root: Path
    stages: list
    seconds: float


def prepare_config(config, sets) -> Config:
    """The definition ``config`` names (a file or a bundled name; the default when None) with the overrides."""
    return load_config(find_definition(config), sets)


def run(config=None, out=None, sets=(), sensors=(), force=False, from_stage=None, jobs=None, verbosity=0,
        executor="local", scheduler=None, echo: Echo | None = None, only=None) -> RunResult:
    """Run the pipeline (see the module docstring).

    Parameters
    ----------
    config : path, optional
        Pipeline definition; ``pipelines/default.toml`` or the bundled default.
    out : path, optional
        Run folder; ``reports/<config name>`` when omitted.
    sets : iterable of str
        ``a.b=value`` overrides.
    sensors : iterable of path
        Field logs in addition to the config's.
    force, from_stage
        Re-run everything, or every stage from the named one on.
    jobs : int, optional
        Worker processes.
    verbosity : int
        -1 quiet, 0 normal, 1 verbose.
    executor, scheduler
        ``local`` or ``dask`` (and a Dask scheduler address).
    only : iterable of str, optional
        Run just these stages (``feedmix wear`` runs the study stages); the others are left as they are.
    """
    started = time.perf_counter()
    echo = echo or Echo(verbosity)
    if from_stage is not None and from_stage not in STAGE_NAMES:
        raise ConfigError(f"--from {from_stage!r}: no such stage; stages: {', '.join(STAGE_NAMES)}")
    cfg = prepare_config(config, sets)
    sensors = sensor_paths(sensors)
    root = Path(out) if out else Path("reports") / cfg.path.stem
    pool = make_executor(executor, jobs, scheduler)  # refuses a missing Dask before anything is written
    results = []
    with store.RunLock(root), pool:  # the lock creates the run folder, or refuses it (store.claim)
        # said once the folder is ours: a refused run prints its one error line only
        echo.line(f"feedmix: definition {_display(cfg.path)}"
                  + (" (bundled with feedmix)" if cfg.path.resolve().is_relative_to(bundled_dir().resolve()) else "")
                  + f", run folder {_display(root)}")
        for note in store.recover(root):
            echo.detail(note)
        for note in cfg.notes:
            echo.line(f"feedmix: note: {note}")
        _write_run_files(root, cfg, sets, sensors)
        lock = store.LockFile(root)
        flat = effective_config(cfg)
        plans = {p.name: p for p in plan(cfg, root, sensors, force, from_stage, lock)}
        chosen = [st for st in STAGES if only is None or st.name in only]
        n = len(chosen)
        said_compiling = False
        for i, st in enumerate(chosen, start=1):
            prefix = f"[{i}/{n}] {st.name}"
            p = plans[st.name]
            if not p.enabled:
                _drop_stage(root, st, lock)
                echo.line(f"{prefix} ... skipped ({st.skipped})")
                results.append((st.name, "skipped", 0.0))
                continue
            inputs = stage_inputs(st, cfg, flat, sensors, lock)
            reasons = reasons_for(st, lock.get(st.name), inputs, root, cfg, sensors)
            forced = [r for r in p.reasons if r.startswith("forced")]
            if not reasons and not forced:
                echo.line(f"{prefix} ... up to date")
                results.append((st.name, "up to date", 0.0))
                continue
            if not said_compiling and st.name != "report" and not kernels_cached():  # the report runs no kernel
                echo.line(FIRST_RUN_NOTE)
                said_compiling = True
            echo.line(f"{prefix} ... {st.description}")
            echo.detail(f"why: {'; '.join(forced + reasons)}")
            t0 = time.perf_counter()
            tmp = store.staging_dir(root, st.name)
            try:
                run_stage(st, cfg, root, tmp, sensors, jobs, pool, echo, prefix)
                outputs = st.outputs()
                store.commit(tmp, root, outputs)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            hashes = {rel: store.hash_path(root / rel) for rel in outputs}
            lock.set(st.name, {**inputs, "outputs": hashes, "outputs_hash": _outputs_hash(hashes),
                               "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                               "seconds": round(time.perf_counter() - t0, 3)})
            dt = time.perf_counter() - t0
            echo.line(f"{prefix} ... done {dt:.1f} s")
            results.append((st.name, "ran", dt))
    total = time.perf_counter() - started
    echo.line(f"feedmix: {sum(1 for r in results if r[1] == 'ran')} stage(s) ran, "
              f"{sum(1 for r in results if r[1] == 'up to date')} up to date, in {total:.1f} s -> {root}")
    answer = headline(root)
    if answer:
        echo.line(answer)
    return RunResult(root, results, total)


def sensor_paths(sensors) -> list[Path]:
    """``--sensors`` files, each of which must exist (as ``run`` and ``status`` both check)."""
    paths = [Path(s) for s in sensors]
    for s in paths:
        input_file(s, f"--sensors {s}")
    return paths


def _drop_stage(root: Path, st, lock: store.LockFile) -> None:
    """A stage the definition no longer enables (no field logs): its outputs and record go.

    Left in place they would be read by the report as if they belonged to this definition.
    Only feedmix's own files go (:func:`feedmix.pipeline.store.commit` of an empty staging folder).
    """
    if lock.get(st.name) is None and not any((root / rel).exists() for rel in st.outputs()):
        return
    tmp = store.staging_dir(root, st.name)
    try:
        store.commit(tmp, root, st.outputs())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if lock.stages.pop(st.name, None) is not None:
        lock.save()


def definition_conflicts(stages: dict) -> list[str]:
    """Where the recorded stages of a run folder come from different definitions or earlier outputs.

    Two records that hold the same key with different values were run with different
    definitions; a record whose upstream output hash is not that stage's current one was
    computed from an earlier output (a run killed part-way, or stages run on their own).
    The report's own record is left out: it is what gets rebuilt.
    """
    out, seen = [], {}
    for name in STAGE_NAMES:
        rec = stages.get(name)
        if not rec or name == "report":
            continue
        # the definition's own keys first: a study band follows its parameter, so it differs with it
        for key, value in sorted((rec.get("params") or {}).items(), key=lambda kv: (kv[0].startswith("bands."),
                                                                                    kv[0])):
            if key in seen and seen[key][1] != value:
                out.append(f"stage {name} ran with {key} = {_fmt(value)}, stage {seen[key][0]} with "
                           f"{_fmt(seen[key][1])}")
            seen.setdefault(key, (name, value))
        for up, h in sorted((rec.get("upstream") or {}).items()):
            now = (stages.get(up) or {}).get("outputs_hash")
            if now is not None and h != now:
                out.append(f"stage {name} was computed from an earlier output of stage {up}")
    return out


def changed_outputs(root: Path, stages: dict) -> list[str]:
    """The recorded outputs (but the report's) whose content no longer matches the lock file, one line each.

    What ``feedmix pipeline status`` reports as ``output changed since the run``: a flipped bit in
    a dataset would otherwise be rendered next to the unchanged numbers of the other stages.
    """
    out = []
    for name in STAGE_NAMES:
        rec = stages.get(name)
        if not rec or name == "report":
            continue
        for rel, h in sorted((rec.get("outputs") or {}).items()):
            if h is not None and store.hash_path(Path(root) / rel) != h:
                out.append(f"{rel} changed since stage {name} wrote it (its content no longer matches "
                           f"{store.LOCK_NAME})")
    return out


def rebuild_report(root, progress=None) -> list[Path]:
    """``feedmix report --out DIR``: the report of a finished run folder, written as the report stage would.

    Under the run lock; refused (:class:`feedmix.report.ReportInputError`) when the folder's
    stages come from different definitions (:func:`definition_conflicts`) or an output changed
    since its stage wrote it (:func:`changed_outputs`); committed through
    the store, so only feedmix's own figures are replaced or removed.  The report's record
    in the lock file, when there is one, is brought up to date.
    """
    from ..report import ReportInputError
    from .catalog import outputs_of

    root = Path(root)
    if not root.is_dir():
        raise ReportInputError(f"{root}: no such run folder; run `feedmix pipeline run --out {root}` first")
    with store.RunLock(root):
        store.recover(root)
        lock = store.LockFile(root)
        conflicts = definition_conflicts(lock.stages)
        if conflicts:
            more = f" (and {len(conflicts) - 1} more)" if len(conflicts) > 1 else ""
            raise ReportInputError(f"{root}: its outputs come from different definitions: {conflicts[0]}{more}; "
                                   f"run `feedmix pipeline run --out {root}` to bring them in line")
        changed = changed_outputs(root, lock.stages)
        if changed:
            more = f" (and {len(changed) - 1} more)" if len(changed) > 1 else ""
            raise ReportInputError(f"{root}: {changed[0]}{more}; the report would show numbers no run computed: run "
                                   f"`feedmix pipeline run --out {root}` to compute them again")
        outputs = outputs_of("report")
        tmp = store.staging_dir(root, "report")
        try:
            written = build_report(root, tmp, progress=progress)
            store.commit(tmp, root, outputs)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        rec = lock.get("report")
        if rec is not None:
            hashes = {rel: store.hash_path(root / rel) for rel in outputs}
            lock.set("report", {**rec, "outputs": hashes, "outputs_hash": _outputs_hash(hashes),
                                "upstream": {u: (lock.get(u) or {}).get("outputs_hash")
                                             for u in rec.get("upstream", {})},
                                "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
    return [root / p.relative_to(tmp) for p in written]


def _outputs_hash(hashes: dict) -> str:
    return hashlib.sha256(json.dumps(hashes, sort_keys=True).encode()).hexdigest()


def headline(root: Path) -> str | None:
    """The run's answer in one line: the gain with its interval, and where the report is."""
    from ..pipeline.catalog import CATALOG

    try:
        g, w = CATALOG["gain_summary"].load(root), CATALOG["wear_summary"].load(root)
    except CatalogError:
        return None
    c = w["comparison"]
    def pc(x):
        return f"{x * 100:+.1f} %"

    def verdict(table: str) -> str:
        """The claim verdict on a table's gain samples, as the report's answer says it (feedmix.verdict)."""
        from ..verdict import claim_verdict

        try:
            v = claim_verdict(CATALOG[table].load(root)["gain"], c["claim"])
        except (CatalogError, KeyError):
            return ""
        return f"; claim G >= {c['claim'][0] * 100:.0f} %: {v.word} (P = {v.p_at_least * 100:.0f} %)"

    text = (f"durability gain of {c['improved']} over {c['baseline']}: median {pc(g['median'])}, 5-95 % "
            f"{pc(g['p05'])} to {pc(g['p95'])} (Monte Carlo, n = {g['n']}); {pc(c['gain'])} at the defaults"
            + verdict("gain"))
    if CATALOG["fleet_summary"].exists(root):
        f = CATALOG["fleet_summary"].load(root)
        top, what = (f["rungs"]["tread"], "measured duty cycles and tread readings") if "tread" in f["rungs"] else (
            f["rungs"]["duty_cycles"], "measured duty cycles, wear law from the bands")
        text += (f"\nfleet of {f['machines']} machines ({what}): median {pc(top['median'])}, 5-95 % "
                 f"{pc(top['p05'])} to {pc(top['p95'])}"
                 + verdict("fleet_posterior" if "tread" in f["rungs"] else "fleet_prior"))
    report = root / CATALOG["report"].path
    return text + (f" -> {report}" if report.is_file() else "")


def provenance(cfg: Config, stage: str, sources=()) -> dict:
    """What every output of a stage carries: stage, definition, its hash, source files."""
    return {"stage": stage, "config": str(cfg.path), "config_hash": cfg.section_hash(*cfg.raw),
            "source_files": [str(s) for s in sources]}


def run_files(root: Path) -> dict:
    """The run's name (its folder's) and the bookkeeping files the report shows: lock record, definition, run.json."""
    lock, cfg, info = root / store.LOCK_NAME, root / store.DEFINITION_COPY, root / store.RUN_INFO

    def _json(p):
        try:
            return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return None

    return {"lock": _json(lock), "config_text": cfg.read_text(encoding="utf-8", errors="replace")
            if cfg.is_file() else None, "run_info": _json(info), "name": root.resolve().name,
            "stage_order": list(STAGE_NAMES)}


def report_inputs(root) -> tuple[dict, dict]:
    """The report stage's inputs of a finished run folder (through the catalog) and its bookkeeping files.

    Raises :class:`feedmix.report.ReportInputError` naming what is missing when the folder is not a run.
    """
    from ..report import ReportInputError
    from .stages import OPTIONAL_READS, get_stage

    root = Path(root)
    if not root.is_dir():
        raise ReportInputError(f"{root}: no such run folder; run `feedmix pipeline run --out {root}` first")
    reads = get_stage("report").reads
    missing = [CATALOG[n].path for n in reads if n not in OPTIONAL_READS and not CATALOG[n].exists(root)]
    if missing:
        raise ReportInputError(f"{root}: not a finished feedmix run (missing {', '.join(missing)}); "
                               f"run `feedmix pipeline run --out {root}` first")
    try:
        inputs = load_inputs(reads, root)
    except CatalogError as exc:
        raise ReportInputError(str(exc)) from None
    return inputs, run_files(root)


def read_run(root):
    """A finished run folder as the report's :class:`feedmix.report.build.Run` (:func:`report_inputs`)."""
    from ..report.build import Run

    return Run.from_inputs(*report_inputs(root))


def build_report(results, out, progress=None) -> list[Path]:
    """Build the report of a finished run folder into ``out`` (``feedmix report`` writes through the store).

    Parameters
    ----------
    results : str or Path
        The run folder (read only).
    out : str or Path
        Folder to write ``report.html``, ``report.md`` and ``figures/*.png`` into (created;
        may be ``results``). Every file is written atomically; PNGs in ``out/figures``
        that this report does not contain are removed.
    progress : callable, optional
        Called with (figures done, figures total) as figures are rendered.

    Returns
    -------
    list of Path
        The files written: the figures, then ``report.md`` and ``report.html``.

    Raises
    ------
    feedmix.report.ReportInputError
        When ``results`` is not a finished run (a required input is missing or unreadable).
    """
    from ..report import render_report

    files = render_report(*report_inputs(results), progress=progress)
    out = Path(out)
    CATALOG["report"].save(out, files, {})
    for stale in (out / "figures").glob("*.png"):
        if f"figures/{stale.name}" not in files:
            stale.unlink()
    return [out / rel for rel in files]


def load_inputs(names, root: Path) -> dict:
    """The datasets ``names`` of the run folder, through the catalog (an optional input that is absent: None)."""
    from .stages import OPTIONAL_READS

    return {name: (None if name in OPTIONAL_READS and not CATALOG[name].exists(root) else CATALOG[name].load(root))
            for name in names}


def run_stage(st, cfg: Config, root: Path, staging: Path, sensors, jobs, pool, echo, prefix: str) -> None:
    """Run one stage's node on its config slice and inputs; save its outputs through the catalog."""
    ctx = Context(sensors, jobs, pool, staging, lambda stage, sources=(): provenance(cfg, stage, sources),
                  log=echo.detail, warn=echo.warn, progress=lambda done, total: echo.progress(prefix, done, total),
                  run_files=run_files(root) if st.name == "report" else {})
    try:
        inputs = load_inputs(st.reads, root)
    except CatalogError as exc:
        raise ConfigError(f"stage {st.name}: {exc}") from None
    outputs = st.node(ConfigSlice(cfg, st.keys, st.name), inputs, ctx)
    missing = set(st.writes) - set(outputs)
    if missing:  # a node that does not return what the catalog says it writes is a bug
        raise RuntimeError(f"stage {st.name} returned no {', '.join(sorted(missing))}")
    prov = provenance(cfg, st.name, st.files(cfg, sensors))
    for name in st.writes:
        CATALOG[name].save(staging, outputs[name], prov)


#: First lines of the definition a run folder keeps (``config.toml``).
DEFINITION_HEADER = ("# The definition of this run as feedmix {version} validated it: its base merged, the -S overrides\n"
                     "# and --sensors applied, file paths relative to this folder. To reproduce the run:\n"
                     "#     feedmix pipeline run --config config.toml --out OTHER_FOLDER    (from this folder)\n")


def _write_run_files(root: Path, cfg: Config, sets, sensors) -> None:
    """The merged, resolved definition (``config.toml``) and the run's command-line settings, for provenance."""
    from ..datasets import atomic_path

    for path, text in ((root / store.DEFINITION_COPY, DEFINITION_HEADER.format(version=__version__) + "\n"
                        + dump_toml(resolved_definition(cfg, root, sensors))),
                       (root / store.RUN_INFO, json.dumps({"config": str(cfg.path.resolve()), "overrides": list(sets),
                                                       "sensors": [str(s) for s in sensors],
                                                       "feedmix_version": __version__}, indent=2) + "\n")):
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            with atomic_path(path, path.suffix) as tmp:
                tmp.write_text(text, encoding="utf-8")


def status(config=None, out=None, sets=(), sensors=()) -> tuple[Path, list[StagePlan]]:
    """Per stage: up to date, or why not (the same checks of the definition and ``--sensors`` as :func:`run`)."""
    cfg = prepare_config(config, sets)
    sensors = sensor_paths(sensors)
    root = Path(out) if out else Path("reports") / cfg.path.stem
    return root, plan(cfg, root, sensors)
