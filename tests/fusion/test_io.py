"""fusion.parquet as written by feedmix.fusion.io.write_outputs: the result's columns, units and provenance."""

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from feedmix.datasets import read_metadata
from feedmix.fusion import io as fio
from feedmix.fusion.result import COLUMNS, FusionResult


def _result(n, seed=0):
    rng = np.random.default_rng(seed)
    seg = np.repeat(np.arange(3, dtype=np.int32), -(-n // 3))[:n]
    return FusionResult(t=np.arange(n) * 0.01, x=rng.normal(size=(n, 11)), std=rng.random((n, 9)),
                        slip_power=rng.normal(size=(n, 2)), slip_power_std=rng.random((n, 2)),
                        unbalance_force=rng.random(n), unbalance_force_std=rng.random(n),
                        omega=np.full(n, 3.14), nis=rng.random(n), summary={"stage": "fusion", "n": n},
                        mixture_mass=rng.random(n), mixture_mass_std=rng.random(n), segment=seg,
                        auger_on=seg != 1)


def test_write_outputs_round_trips_the_result_row_group_by_row_group(tmp_path, monkeypatch):
    # Three row groups (the last one short); every column equal to the result's table, in COLUMNS' order, with its
    # unit; the provenance and the summary in the files; dictionary encoding only in the segment index (on the floats
    # it saved nothing and cost most of an 8 h log's writing time).
    monkeypatch.setattr(fio, "ROW_GROUP", 1000)
    res = _result(2_345)
    pq_path, js_path = fio.write_outputs(res, tmp_path, {"log": "x.parquet"})
    back = pd.read_parquet(pq_path)
    pd.testing.assert_frame_equal(back, res.to_pandas(), check_exact=True)
    assert list(back.columns) == list(COLUMNS)
    f = pq.ParquetFile(pq_path)
    assert f.metadata.num_row_groups == 3
    schema = f.schema_arrow
    assert all(schema.field(c).metadata[b"unit"].decode() == u for c, u in COLUMNS.items())
    md = read_metadata(pq_path)
    assert md["log"] == "x.parquet" and md["stage"] == "fusion" and md["units"] == COLUMNS
    rg = f.metadata.row_group(0)
    dictionary = {rg.column(i).path_in_schema for i in range(rg.num_columns)
                  if any("DICTIONARY" in e for e in rg.column(i).encodings)}
    assert dictionary == set(fio.DICTIONARY_COLUMNS)
    assert json.loads(js_path.read_text())["n"] == 2_345


def test_fuse_file_leaves_the_allocator_alone_and_restores_numpys_switch(tmp_path, monkeypatch):
    """A library call does not change the process: mallopt is the command's (`feedmix fuse`), not fuse_file's."""
    import pytest

    from feedmix.errors import FeedmixError

    def no(*a, **k):
        raise AssertionError("fuse_file changed the C allocator's thresholds")

    monkeypatch.setattr(fio, "large_allocations_by_mmap", no)
    before = fio._huge_pages(True)  # read the switch (and set it on)
    with pytest.raises((FeedmixError, OSError)):
        fio.fuse_file(tmp_path / "missing.parquet", None, None, None, tmp_path / "out")
    assert fio._huge_pages(before) in (True, None)  # on again after the call, as it was before it
