"""Write the stored reference of the default run (tests/pipeline/test_regression.py).

Run from the repository root on a finished run of the frozen definition (default/definition.toml:
the default definition the reference was made with, the paper's sine law):

    feedmix pipeline run --config tests/data/reference/default/definition.toml --out /tmp/ref
    python tests/data/reference/make_reference.py /tmp/ref

It keeps the headline summaries, the study's tables (Parquet, exact) and, for the large
datasets (time series, fused log), a few statistics per partition and column, so the
reference stays small.  Regenerate it only when a change of the numbers is intended, and
say why in the commit.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent / "default"
TABLES = ("slip", "wear", "tyres", "gain", "sensitivity", "reproduction")
SUMMARIES = ("wear_summary.json", "gain_summary.json")


def stats(df: pd.DataFrame) -> dict:
    """Row count and, per numeric column, mean and largest magnitude."""
    num = df.select_dtypes("number")
    return {"rows": int(len(df)), "mean": {c: float(num[c].mean()) for c in num},
            "absmax": {c: float(num[c].abs().max()) for c in num}}


def series_stats(root: Path, name: str) -> dict:
    out = {}
    for f in sorted((root / "datasets" / name).rglob("part-0.parquet")):
        key = "/".join(p for p in f.relative_to(root / "datasets" / name).parts[:-1])
        out[key] = stats(pd.read_parquet(f))
    return out


def main(run: Path) -> None:
    definition = (HERE / "definition.toml").read_bytes()  # the frozen definition stays
    if HERE.exists():
        shutil.rmtree(HERE)
    HERE.mkdir(parents=True)
    (HERE / "definition.toml").write_bytes(definition)
    for s in SUMMARIES:
        shutil.copy(run / s, HERE / s)
    for t in TABLES:
        pd.read_parquet(run / "datasets" / t).to_parquet(HERE / f"{t}.parquet")
    doc = {"timeseries": series_stats(run, "timeseries"), "fusion": series_stats(run, "fusion"),
           "fusion_summaries": {p.stem: json.loads(p.read_text())["slip_energy_J"]
                                for p in sorted((run / "fusion").glob("*.json"))}}
    (HERE / "series_stats.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
