"""A finished run folder for readers outside feedmix: its tables for a spreadsheet, two runs side by side.

:func:`export_tables` writes the tyre table and, for a fleet run, the fleet's machine and tyre tables
as CSV files or one xlsx workbook, each header with its unit (``life_hours [h]``), values as
stored (SI, dates as dates); :func:`diff_runs` sets two run folders' definitions and headline
numbers side by side.  Both only read the run folders (through the catalog).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd

from .errors import FeedmixError
from .pipeline.catalog import CATALOG, CatalogError

#: The tables exported, in order: (catalog name, required).  A run without a fleet has no fleet tables.
EXPORTED = (("tyres", True), ("fleet_machines", False), ("fleet_tyres", False))


class ExportError(FeedmixError, ValueError):
    """A run folder cannot be exported or compared (not a run folder, an extra missing)."""


def _header(column: str, unit: str) -> str:
    """``life_hours [h]``; a fraction ``gain [-]``; text without brackets."""
    if not unit:
        return column
    return f"{column} [{'-' if unit == '1' else unit}]"


def _table(run: Path, name: str) -> pd.DataFrame | None:
    entry = CATALOG[name]
    if not entry.exists(run):
        return None
    df = entry.load(run)
    units = df.attrs.get("units", {})
    return df.rename(columns={c: _header(c, units.get(c, "")) for c in df.columns})


def export_tables(run, out, fmt: str = "csv") -> list[Path]:
    """Write the run's tables with units in the headers into ``out``; return the files written.

    Parameters
    ----------
    run : path
        A finished run folder (``feedmix pipeline run --out RUN``).
    out : path
        Folder for ``<table>.csv`` (``fmt="csv"``) or ``<run name>.xlsx`` with one sheet per table.
    fmt : {"csv", "xlsx"}
        xlsx needs openpyxl (``pip install "feedmix[xlsx]"``).
    """
    from .datasets import atomic_path

    run, out = Path(run), Path(out)
    if not (run / CATALOG["wear_summary"].path).is_file():
        raise ExportError(f"{run}: not a finished run folder (no {CATALOG['wear_summary'].path}); "
                          "run `feedmix pipeline run --out RUN` first")
    if fmt == "xlsx":
        try:
            import openpyxl  # noqa: F401
        except ImportError:
            raise ExportError('--format xlsx needs openpyxl: pip install "feedmix[xlsx]" (or use --format csv)') from None
    tables = {}
    for name, required in EXPORTED:
        df = _table(run, name)
        if df is None and required:
            raise CatalogError(f"{CATALOG[name].location(run)}: missing; run `feedmix pipeline run` first")
        if df is not None:
            tables[name] = df
    if fmt == "csv":
        paths = []
        for name, df in tables.items():
            with atomic_path(out / f"{name}.csv", ".csv") as tmp:
                df.to_csv(tmp, index=False)
            paths.append(out / f"{name}.csv")
        return paths
    path = out / f"{run.resolve().name}.xlsx"
    with atomic_path(path, ".xlsx") as tmp:
        with pd.ExcelWriter(tmp, engine="openpyxl") as writer:
            for name, df in tables.items():
                df.to_excel(writer, sheet_name=name[:31], index=False)
    return [path]


# ------------------------------------------------------------------------------------------------ diff

def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, f"{key}."))
        else:
            out[key] = v
    return out


def _definition(run: Path) -> dict:
    from .pipeline.store import DEFINITION_COPY

    path = run / DEFINITION_COPY
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ExportError(f"{path}: missing; {run} is not a feedmix run folder") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ExportError(f"{path}: cannot be read ({exc})") from None


def headline(run) -> dict:
    """A run's headline numbers by name: G at the defaults, the Monte Carlo's median and 5-95 %, the fleet's rungs.

    Fractions [-]; missing entries (a run without a fleet) are left out.
    """
    run = Path(run)
    ws, gs = CATALOG["wear_summary"].load(run), CATALOG["gain_summary"].load(run)
    c = ws["comparison"]
    out = {"gain at the defaults": c["gain"], "mixer share s": c["share"], "slip ratio r": c["ratio"],
           "gain median (model)": gs["median"], "gain p05 (model)": gs["p05"], "gain p95 (model)": gs["p95"],
           "share of samples in the claim band (model)": gs.get("fraction_in_claim"), "Monte Carlo n": gs["n"]}
    from .verdict import claim_verdict

    if CATALOG["gain"].exists(run):
        v = claim_verdict(CATALOG["gain"].load(run)["gain"], c["claim"])
        out[f"P(G >= {c['claim'][0]:.0%}) (model)"] = v.p_at_least
        out["claim verdict (model)"] = v.word
    if ws.get("gain_calibrated") is not None:
        out["gain with the calibrated k_a"] = ws["gain_calibrated"]
    if CATALOG["fleet_summary"].exists(run):
        for rung, r in (CATALOG["fleet_summary"].load(run).get("rungs") or {}).items():
            for stat in ("median", "p05", "p95"):
                if isinstance(r, dict) and r.get(stat) is not None:
                    out[f"gain {stat} (fleet: {rung})"] = r[stat]
    return {k: v for k, v in out.items() if v is not None}


def diff_runs(run_a, run_b) -> dict:
    """What differs between two run folders: ``definition`` and ``headline`` as ``{key: [a, b]}``.

    ``definition`` holds the keys of the runs' validated definitions (``config.toml``) whose values
    differ (None where one run lacks the key); ``headline`` every headline number of either run
    (:func:`headline`), equal or not, so the answer's change is read beside its causes.
    """
    a, b = Path(run_a), Path(run_b)
    da, db = _flat(_definition(a)), _flat(_definition(b))
    definition = {k: [da.get(k), db.get(k)] for k in sorted(set(da) | set(db)) if da.get(k) != db.get(k)}
    ha, hb = headline(a), headline(b)
    return {"run_a": str(a), "run_b": str(b), "definition": definition,
            "headline": {k: [ha.get(k), hb.get(k)] for k in [*ha, *(k for k in hb if k not in ha)]}}
