"""The run folder's catalog: every dataset and summary a run writes, where it lives, how it is stored.

One entry per output (kedro's ``DataCatalog``): its name, its path relative
to the run folder, its kind, its partition keys, its units and the stage that
writes it.  Nothing else in feedmix spells a run-folder path: the stages'
outputs, the report's inputs and the stage order are derived from here, and
only the runner (and the per-log tasks it hands to workers) saves through it.

Kinds
-----
``table``        one Parquet file ``<path>/part-0.parquet`` (a DataFrame)
``partitioned``  hive-partitioned Parquet ``<path>/<key>=<value>/.../part-0.parquet``;
                 data is ``{key tuple: (DataFrame, extra metadata)}``
``json``         one JSON file (a dict)
``keyed_json``   one JSON file per partition value, ``<path>/<value><suffix>``;
                 data is ``{value: dict}``
``files``        files under the run folder written as bytes; data is ``{relative path: bytes}``

Examples
--------
>>> CATALOG["tyres"].path, CATALOG["tyres"].stage
('datasets/tyres', 'wear')
>>> outputs_of("gain")
['datasets/gain', 'datasets/sensitivity', 'gain_summary.json']
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Mapping

import pandas as pd

from ..datasets import atomic_path, jsonable, write_parquet
from ..errors import FeedmixError

PART = "part-0.parquet"


class CatalogError(FeedmixError, FileNotFoundError):
    """A dataset of the run folder is missing or unreadable."""


class Partitions(Mapping):
    """A partitioned dataset, read lazily: ``{key tuple: DataFrame}``, with :meth:`path` per key."""

    def __init__(self, folders: dict):
        self._folders = dict(folders)

    def __getitem__(self, key):
        return _read_table(self.path(key))

    def __iter__(self):
        return iter(self._folders)

    def __len__(self):
        return len(self._folders)

    def path(self, key) -> Path:
        """The Parquet file of one partition."""
        return self._folders[key] / PART


class Written:
    """Marker returned by a stage for a partitioned output its tasks saved themselves (through the catalog)."""

    def __init__(self, keys=()):
        self.keys = list(keys)


@dataclass(frozen=True)
class Dataset:
    """One entry of the catalog (see the module docstring for the kinds)."""

    name: str
    path: str
    kind: str
    stage: str
    description: str
    partition: tuple = ()
    units: Mapping | None = None
    suffix: str = ".json"
    #: Files of a ``files`` entry, relative to the run folder (what the stage records and may replace).
    members: tuple = field(default=())
    #: Parquet dictionary encoding (off for long float logs: it costs time and saves nothing there).
    dictionary: bool = True
    #: The declaration of a JSON entry's keys (:data:`feedmix.outputs.DOCUMENTS`), checked when it is read;
    #: ``schema_depth`` levels of mappings hold the documents (fleet/fusion.json: machine, then log).
    schema: str = ""
    schema_depth: int = 0

    # -------------------------------------------------------------------------------- locations
    def location(self, root: Path) -> Path:
        return Path(root) / self.path

    def partition_dir(self, root: Path, key) -> Path:
        """Folder of one partition (``key`` a value or a tuple of values, in :attr:`partition` order)."""
        key = key if isinstance(key, tuple) else (key,)
        d = self.location(root)
        for name, value in zip(self.partition, key):
            d = d / f"{name}={value}"
        return d

    def keyed_path(self, root: Path, key: str) -> Path:
        return self.location(root) / f"{key}{self.suffix}"

    def exists(self, root: Path) -> bool:
        return self.location(root).exists() if self.kind != "files" else all(
            (Path(root) / m).exists() for m in self.members)

    # ------------------------------------------------------------------------------------ save
    def _units(self, df: pd.DataFrame) -> dict:
        """The columns' units: the entry's own (or the study's), a frame's ``attrs["units"]`` taking precedence
        (a unit only the run knows, e.g. the fleet's L_bg in km or h)."""
        if self.units is None:
            from ..study import units_for

            base = units_for(df)
        else:
            base = {c: self.units.get(c, "") for c in df.columns}
        known = df.attrs.get("units") or {}
        return {c: known.get(c) or base[c] for c in df.columns}

    def save(self, root: Path, data, provenance: dict) -> None:
        """Write ``data`` under ``root`` (a staging folder) in this entry's layout."""
        prov = {**provenance, "dataset": self.name}
        if self.kind == "table":
            write_parquet(data, self.location(root) / PART, self._units(data), prov)
        elif self.kind == "partitioned":
            if isinstance(data, Written):
                return
            for key, (df, extra) in data.items():
                self.save_partition(root, key, df, {**prov, **extra})
        elif self.kind == "json":
            _write_json(self.location(root), self._stamped(data, self.schema_depth))
        elif self.kind == "keyed_json":
            for key, doc in data.items():
                self.save_key(root, key, doc)
        elif self.kind == "files":
            for rel, blob in data.items():
                with atomic_path(Path(root) / rel, Path(rel).suffix or ".tmp") as tmp:
                    tmp.write_bytes(blob)
        else:  # pragma: no cover - the catalog below uses only the kinds above
            raise ValueError(f"unknown dataset kind {self.kind!r}")

    def save_partition(self, root: Path, key, df: pd.DataFrame, provenance: dict) -> Path:
        """Write one partition (also from a worker task, into the stage's staging folder)."""
        key = key if isinstance(key, tuple) else (key,)
        meta = {**provenance, "dataset": self.name, **dict(zip(self.partition, key))}
        return write_parquet(df, self.partition_dir(root, key) / PART, self._units(df), meta,
                             dictionary=self.dictionary)

    def _stamped(self, doc, depth: int):
        """A document (or, ``depth`` levels down, each) with its version and schema reference (outputs.stamp)."""
        if not self.schema or not isinstance(doc, dict):
            return doc
        from ..outputs import stamp

        return {k: self._stamped(v, depth - 1) for k, v in doc.items()} if depth else stamp(self.schema, doc)

    def save_key(self, root: Path, key: str, doc: dict) -> Path:
        path = self.keyed_path(root, key)
        _write_json(path, self._stamped(doc, self.schema_depth))
        return path

    # ------------------------------------------------------------------------------------ load
    def load(self, root: Path):
        """Read this entry from the run folder ``root``; :class:`CatalogError` when it is missing."""
        loc = self.location(root)
        if self.kind == "table":
            return _read_table(loc / PART)
        if self.kind == "partitioned":
            return Partitions(self.partitions(root))
        if self.kind == "json":
            return self._checked(loc, _read_json(loc), self.schema_depth)
        if self.kind == "keyed_json":
            if not loc.is_dir():
                return {}
            return {p.name[:-len(self.suffix)]: self._checked(p, _read_json(p), self.schema_depth)
                    for p in sorted(loc.glob(f"*{self.suffix}")) if p.is_file()}
        raise CatalogError(f"{self.name}: files are not read back")

    def _checked(self, path: Path, doc, depth: int):
        """``doc`` when it has every key its declaration always writes; else one line naming the file and key."""
        if not self.schema:
            return doc
        from ..outputs import check

        if not isinstance(doc, dict):
            raise CatalogError(f"{path}: not a JSON object; expected feedmix's {self.name}")
        for inner in (doc.values() if depth else [doc]):
            if depth:
                self._checked(path, inner, depth - 1)
                continue
            missing = [p for p in check(self.schema, inner) if ": missing key " in p]
            if missing:
                raise CatalogError(f"{path}: {missing[0].split(': ', 1)[1]}"
                                   + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
                                   + "; it was not written by this feedmix version: run `feedmix pipeline run "
                                     "--force` to write it again")
        return doc

    def partitions(self, root: Path) -> dict:
        """``{key tuple: folder}`` of the partitions present under ``root``."""
        out = {(): self.location(root)}
        for name in self.partition:
            nxt = {}
            for key, folder in out.items():
                if not folder.is_dir():
                    continue
                for sub in sorted(folder.iterdir()):
                    if sub.is_dir() and sub.name.startswith(f"{name}="):
                        nxt[(*key, sub.name.split("=", 1)[1])] = sub
            out = nxt
        return {k: v for k, v in out.items() if (v / PART).is_file()}

    def keys(self, root: Path) -> list:
        """Partition keys (``partitioned``) or names (``keyed_json``) present under ``root``."""
        if self.kind == "partitioned":
            return list(self.partitions(root))
        if self.kind == "keyed_json":
            return list(self.load(root))
        return []


def _write_json(path: Path, data) -> None:
    with atomic_path(path, ".json") as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=jsonable) + "\n", encoding="utf-8")


def _read_json(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CatalogError(f"{path}: missing; run `feedmix pipeline run` first") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CatalogError(f"{path}: cannot be read as JSON ({exc})") from None


def _read_table(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path)
    except FileNotFoundError:
        raise CatalogError(f"{path}: missing; run `feedmix pipeline run` first") from None
    except (OSError, ValueError) as exc:
        raise CatalogError(f"{path}: cannot be read as Parquet ({exc})") from None




def _entries():
    from ..fusion import COLUMNS as FUSION_COLUMNS
    from ..sensors import UNITS as LOG_UNITS
    from ..breakaway import MARGIN_UNITS
    from ..simulate import COLUMNS as SIM_COLUMNS
    from ..study import ROW_UNIT

    from ..fleet.units import UNITS as FLEET_UNITS

    return (
        Dataset("timeseries", "datasets/timeseries", "partitioned", "simulate",
                "simulated series: the paper's run from rest (phase=paper) and each phase's steady-state window",
                ("design", "phase"), SIM_COLUMNS),
        Dataset("windows", "datasets/windows", "table", "simulate",
                "per example series: the mass, speed and law it was computed at, peaks, mean slip power"),
        Dataset("slip", "datasets/slip", "table", "simulate",
                "slip energy and wear work per design, phase and wheel per day [J]"),
        Dataset("reproduction", "datasets/reproduction", "table", "simulate", "the paper reproduction table",
                units={"paper": ROW_UNIT, "feedmix": ROW_UNIT, "deviation": "1"}),
        Dataset("simulate_summary", "simulate_summary.json", "json", "simulate",
                "day slip energy per design, the reproduction's deviations, the example series' settings",
                schema="simulate_summary"),
        Dataset("wear", "datasets/wear", "table", "wear", "tread loss per design, phase and tyre per day"),
        Dataset("tyres", "datasets/tyres", "table", "wear",
                "per design and tyre: slip energy, tread loss, life [h, d], mixer share, gain"),
        Dataset("wear_summary", "wear_summary.json", "json", "wear",
                "the comparison's headline numbers, the claim check, the calibration, the assumptions",
                schema="wear_summary"),
        Dataset("gain", "datasets/gain", "table", "gain", "Monte Carlo samples of the gain"),
        Dataset("sensitivity", "datasets/sensitivity", "table", "gain", "one-at-a-time sensitivity (tornado)"),
        Dataset("gain_summary", "gain_summary.json", "json", "gain", "median and 5-95 % interval of the gain",
                schema="gain_summary"),
        Dataset("contact_laws", "datasets/contact_laws", "table", "contact",
                "per contact law: gain, mixer share, slip-work ratio, slip energy per tyre and day, standstill share"),
        Dataset("breakaway", "datasets/breakaway", "table", "contact",
                "per design and phase: peak tyre force, mu N, margin, breakaway friction, auger speed, mass",
                units={"design": "", "phase": "", **MARGIN_UNITS}),
        Dataset("gain_map", "datasets/gain_map", "table", "contact",
                "gain, share and ratio over a grid of friction coefficient and auger speed"),
        Dataset("breakaway_lines", "datasets/breakaway_lines", "table", "contact",
                "breakaway friction coefficient against auger speed per design and standstill phase"),
        Dataset("contact_summary", "contact_summary.json", "json", "contact",
                "the contact laws' gains, the smallest breakaway margins, the gain map's law and grid",
                schema="contact_summary"),
        Dataset("logs", "datasets/logs", "partitioned", "ingest", "normalised field logs", ("log",), LOG_UNITS,
                dictionary=False),
        Dataset("ingest_reports", "ingest", "keyed_json", "ingest", "one ingestion report per log",
                suffix=".ingest.json"),
        Dataset("fusion", "datasets/fusion", "partitioned", "fuse",
                "Kalman-smoothed states, slip power, unbalance per log", ("log",), FUSION_COLUMNS, dictionary=False),
        Dataset("fusion_summaries", "fusion", "keyed_json", "fuse", "fusion summary with diagnostics per log",
                schema="fusion"),
        Dataset("fleet_fusion", "fleet/fusion.json", "json", "fleet_fuse",
                "fusion summary of every fleet log, by machine and log", schema="fusion", schema_depth=2),
        Dataset("fleet_machines", "datasets/fleet_machines", "table", "fleet",
                "per machine: measured duty cycle, slip energy per auger hour, life and retrofit gain",
                units=FLEET_UNITS),
        Dataset("fleet_tyres", "datasets/fleet_tyres", "table", "fleet",
                "per tyre: fitted depth at the last reading, remaining life and its date", units=FLEET_UNITS),
        Dataset("fleet_posterior", "datasets/fleet_posterior", "table", "fleet",
                "posterior samples of the wear law (k_a, L_bg, c, variant) and the fleet gain of each",
                units=FLEET_UNITS),
        Dataset("fleet_prior", "datasets/fleet_prior", "table", "fleet",
                "samples of the wear law from the study bands and the fleet gain of each", units=FLEET_UNITS),
        Dataset("fleet_segments", "datasets/fleet_segments", "table", "fleet",
                "every fused segment of every fleet log (the measured duty cycles)", units=FLEET_UNITS),
        Dataset("fleet_gain_map", "datasets/fleet_gain_map", "table", "fleet",
                "the fleet gain over k_a x L_bg with the posterior density", units=FLEET_UNITS),
        Dataset("fleet_summary", "fleet_summary.json", "json", "fleet",
                "the evidence ladder's measured rungs, the wear-law fit, variants and warnings",
                schema="fleet_summary"),
        Dataset("report", "report.html", "files", "report", "the wear comparison report",
                members=("report.html", "report.md", "figures")),
    )


class _Catalog(Mapping):
    """``{name: Dataset}``, built on first use (the units come from modules that import numba)."""

    def __init__(self):
        self._entries = None

    def _all(self) -> dict:
        if self._entries is None:
            self._entries = {e.name: e for e in _entries()}
        return self._entries

    def __getitem__(self, name):
        return self._all()[name]

    def __iter__(self):
        return iter(self._all())

    def __len__(self):
        return len(self._all())


CATALOG: Mapping[str, Dataset] = _Catalog()


def entries_of(stage: str) -> list[Dataset]:
    """The catalog entries a stage writes, in catalog order."""
    return [e for e in CATALOG.values() if e.stage == stage]


def outputs_of(stage: str) -> list[str]:
    """Paths (relative to the run folder) a stage writes and records in the lock file."""
    out = []
    for e in entries_of(stage):
        out.extend(e.members if e.kind == "files" else (e.path,))
    return out
