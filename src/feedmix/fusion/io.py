"""File edge of the fusion: read a field-log Parquet, write ``fusion.parquet``/``fusion.json``, the CLI's stage."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..datasets import atomic_path, jsonable, to_table
from ..errors import InputFileError
from .orchestrate import fuse
from .result import COLUMNS, FusionResult
from .settings import FusionSettings


#: Rows per Parquet row group of fusion.parquet (the project's datasets use 256 000).
ROW_GROUP = 256_000
#: Columns of fusion.parquet written with dictionary encoding (few distinct values; ``auger_on`` is boolean,
#: bit-packed anyway).  The float columns are not: on their distinct values a dictionary saves nothing (an
#: 8 h log's file was 418 MiB with it, 363 MiB without) and cost 2.7 s of the 4.4 s its writing took.
DICTIONARY_COLUMNS = ("segment",)


def read_log(path) -> pd.DataFrame:
    """A normalised field log from a Parquet file (:class:`InputFileError` when it cannot be read)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..userfiles import check_file

    path = Path(path)
    check_file(path, 1 << 62)  # a regular file (a pipe would hang the reader); its size bounds nothing here
    try:
        return pq.read_table(path).to_pandas()
    except FileNotFoundError:
        raise InputFileError(path, "file not found") from None
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputFileError(path, f"not a readable Parquet file: {exc}") from None


def write_outputs(result: FusionResult, out_dir, provenance: dict | None = None):
    """Write ``fusion.parquet`` and ``fusion.json`` into ``out_dir`` (atomically); return their paths."""
    import pyarrow as pa

    from ..outputs import stamp
    import pyarrow.parquet as pq

    out_dir = Path(out_dir)
    prov = {"stage": "fusion", **(provenance or {})}
    pq_path = out_dir / "fusion.parquet"
    # the schema (units, provenance, pandas metadata) from the first row; the row groups straight from the
    # result's arrays, one at a time: an 8 h log's frame would hold 0.6 GB at once, and a DataFrame per row
    # group cost 1.3 s of copies there
    schema = to_table(result.to_pandas(0, 1), COLUMNS, prov).schema
    with atomic_path(pq_path, ".parquet") as tmp:
        with pq.ParquetWriter(tmp, schema, compression="zstd", use_dictionary=list(DICTIONARY_COLUMNS)) as writer:
            for a in range(0, max(len(result.t), 1), ROW_GROUP):
                cols = result.columns(a, a + ROW_GROUP)
                writer.write_table(pa.Table.from_arrays([pa.array(np.ascontiguousarray(cols[f.name]), type=f.type)
                                                         for f in schema], schema=schema))
    js_path = out_dir / "fusion.json"
    with atomic_path(js_path, ".json") as tmp:
        tmp.write_text(json.dumps(stamp("fusion", {**result.summary, "provenance": prov}), indent=2, default=jsonable))
    return pq_path, js_path


#: Allocations of at least this many bytes are served by mmap (and go back to the system when freed).
MMAP_THRESHOLD = 16 << 20
#: Free memory glibc keeps at the top of its heap before returning it.
TRIM_THRESHOLD = 16 << 20


def large_allocations_by_mmap(threshold: int = MMAP_THRESHOLD, trim: int = TRIM_THRESHOLD):
    """Fix glibc's mmap and trim thresholds (M_MMAP_THRESHOLD, M_TRIM_THRESHOLD, mallopt(3)) for a long log.

    By default glibc raises its mmap threshold to the size of each freed mmapped block (up to
    32 MiB), after which a long log's (N,) temporaries (23 MB at 8 h) come from the heap and stay
    resident when freed: about 0.1 GB of an 8 h fusion's peak.  Fixed thresholds turn that
    adjustment off: arrays of 16 MiB and more go back to the system when freed, smaller ones
    (chunks of the quadratures and spectra, a short log's arrays) are reused from the heap instead
    of being faulted in again page by page.  Measured on an 8 h log at 100 Hz against a 1 MiB
    threshold: 2.07 M -> 1.67 M page faults complete, 2.41 M -> 1.71 M with 15 gaps, peak memory
    1350 -> 1359 MiB.  A 64 MiB threshold (the (N,) arrays from the heap as well) cut the faults
    to 0.5 M but its heap's holes raised the gapped log's peak to 1471 MiB, over 1.5 GB.  No
    effect where the C library has no mallopt.
    """
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c"))
        libc.mallopt(-3, int(threshold))  # M_MMAP_THRESHOLD
        libc.mallopt(-1, int(trim))       # M_TRIM_THRESHOLD
    except (OSError, AttributeError, TypeError):
        pass


def _huge_pages(enabled: bool) -> bool | None:
    """Whether NumPy asks for transparent huge pages for its large arrays; returns the previous setting.

    NumPy advises the kernel (madvise MADV_HUGEPAGE) to back every array of 4 MiB and more with
    huge pages.  Where the kernel then compacts memory at the first touch (transparent_hugepage
    defrag ``madvise``, the usual default), a fresh 250 MB array (one (N, 11) array of an 8 h log)
    took 0.6 s to first write against 0.09 s with ordinary pages, and a fusion's largest arrays are
    fresh memory (:func:`large_allocations_by_mmap`).  Interleaved runs of the 8 h command (load
    2-3): 14.0 and 15.7 s with huge pages, 13.6 and 14.0 s without (16.3 and 16.5 s against 13.7 and
    14.7 s with every array mmapped).  Later passes over the arrays ran as fast either way.  None
    (nothing changed) where NumPy has no such switch.
    """
    core = getattr(np, "_core", None) or getattr(np, "core", None)  # NumPy 2 / 1
    try:
        return bool(core.multiarray._set_madvise_hugepage(bool(enabled)))
    except AttributeError:
        return None


def fuse_file(log_path, params, design, settings: FusionSettings, out_dir, calibrate: bool = False
              ) -> tuple[FusionResult, tuple]:
    """Read a field-log Parquet file, fuse it and write ``fusion.parquet`` and ``fusion.json`` (the CLI's job).

    Parameters
    ----------
    log_path : path
        A normalised log (``feedmix ingest``).
    params : MixerParams
    design : Design
    settings : FusionSettings
    out_dir : path
    calibrate : bool
        Fit C2 and f by maximum likelihood first.

    Nothing is written when the input is bad (a :class:`FeedmixError` is raised first).  The
    process's settings are left as they were: NumPy's huge-page switch is restored, and the C
    allocator's thresholds, which mallopt cannot read back, are not touched (``feedmix fuse``, whose
    process is its own, sets them first: :func:`large_allocations_by_mmap`).
    """
    huge = _huge_pages(False)
    try:
        log = read_log(log_path)
        result = fuse(log, params, design, settings, calibrate=calibrate)
        prov = {"log": str(log_path), "design": design.name, "params": params.to_dict(),
                "settings": dataclasses.asdict(settings), "calibrate": calibrate}
        paths = write_outputs(result, out_dir, prov)
    finally:
        if huge is not None:
            _huge_pages(huge)
    return result, paths
