"""Benchmark of `feedmix fuse`: the whole command on an 8 h 100 Hz log against filterpy (issue 13, scale).

Run:  python tests/benchmarks/bench_fusion.py [--hours 8] [--gap-every 1800] [--repeats 3] [--ref-samples 5000]

(the documented figures: ``--hours 8`` (a 1 s gap every 30 min) and ``--hours 1 --gap-every 1200`` (2 gaps)).

Measured side by side in the same run, medians of ``--repeats`` runs:

* ``feedmix fuse`` as a subprocess (reading the Parquet log, the speed track,
  segments, contact linearisation, filter and smoother, the model-form and
  parameter fusions, writing fusion.parquet and fusion.json), wall time and
  peak resident memory (``ru_maxrss`` of the child);
* the same with a gap of ``--gap-length`` s (1 s) every ``--gap-every`` s (30 min), at
  each multiple of it that leaves the gap inside the log;
* the reference: one filterpy ``KalmanFilter`` predict/update loop plus
  ``rts_smoother`` of the same state size (11 states, 1 channel) on
  ``--ref-samples`` samples, scaled per sample to the log; one run after each
  pair of ``feedmix fuse`` runs, so that the machine's load (shared) hits both
  sides of the ratio alike.

Requirements: the whole command >= 25x faster than the reference scaled to the
log, peak memory < 1.5 GB, gaps costing <= 20 %.  Not collected by pytest (the
project's config ignores tests/benchmarks).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _timing import median_time  # noqa: E402

from feedmix.datasets import write_parquet  # noqa: E402
from feedmix.fusion import FusionSettings, kalman  # noqa: E402
from feedmix.fusion import statespace as ss  # noqa: E402
from feedmix.fusion.inputs import prepare  # noqa: E402
from feedmix.fusion.smoothing import RunSchedule, run_pass  # noqa: E402
from feedmix.fusion.synthetic import AccelNoise, synthetic_log  # noqa: E402
from feedmix.params import MixerParams  # noqa: E402


def _fuse_command(log_path: Path, out: Path) -> tuple[float, float, int, float]:
    """Wall time [s], peak RSS [MiB], exit code and filter-smoother time [s] of one `feedmix fuse` subprocess."""
    # the benchmark's log is the sine law's (synthetic_log's default): fused with it, as the reference pass is
    cmd = [sys.executable, "-m", "feedmix.cli", "fuse", str(log_path), "--design", "baseline",
           "--sensor-height", "0.5", "--contact", "sine", "--out", str(out)]
    t0 = time.perf_counter()
    # a fresh child per run: ru_maxrss of RUSAGE_CHILDREN is the largest child so far, so run each in a
    # wrapper that reports its own child's peak
    wrapper = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
               "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")
    res = subprocess.run([sys.executable, "-c", wrapper, *cmd], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak_kb = int(res.stdout.strip().splitlines()[-1])
    try:  # the filter and smoother's share, as the command timed it (fusion.json timing_s)
        kernel = float(json.loads((out / "fusion.json").read_text())["timing_s"]["filter_smoother"])
    except (OSError, KeyError, ValueError):
        kernel = float("nan")
    return wall, peak_kb / 1024.0, res.returncode, kernel


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=8.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ref-samples", type=int, default=5000)
    ap.add_argument("--gap-every", type=float, default=1800.0, help="seconds between gaps in the gapped copy")
    ap.add_argument("--gap-length", type=float, default=1.0, help="length of each gap [s]")
    a = ap.parse_args(argv)
    params = MixerParams()
    rate = 100.0
    t0 = time.perf_counter()
    log, truth = synthetic_log(params, "baseline", a.hours * 3600, rate=rate, sensor_height=0.5, seed=1,
                               noise=AccelNoise(dropout=0.0))
    n = len(log)
    work = Path(tempfile.mkdtemp(prefix="bench_fusion_"))
    full = work / "log.parquet"
    write_parquet(log, full, {"t": "s", "acc_lat": "m s^-2"})
    gapped = log.copy()
    z = gapped["acc_lat"].to_numpy().copy()
    gap_every, gap_len = int(round(a.gap_every * rate)), int(round(a.gap_length * rate))
    starts = list(range(gap_every, n - gap_len, gap_every))
    for s in starts:
        z[s:s + gap_len] = np.nan
    gapped["acc_lat"] = z
    gap_path = work / "log_gaps.parquet"
    write_parquet(gapped, gap_path, {"t": "s", "acc_lat": "m s^-2"})
    print(f"log: {n} samples ({a.hours:g} h at {rate:g} Hz), made in {time.perf_counter() - t0:.1f} s; "
          f"{len(starts)} gaps of {gap_len} samples in the gapped copy (every {a.gap_every:g} s); "
          f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")

    # the reference: filterpy on the same state size (the filter model of this log), scaled per sample
    settings = FusionSettings(sensor_height=0.5)
    prep = prepare(log.iloc[:60_000], params, "baseline", settings)
    sched = RunSchedule.constant(len(prep.z), prep.omega, prep.contact_law.damping(), settings.unbalance)
    model, _, (x0, P0) = run_pass(prep, sched, settings, slice(0, 60_000), smooth=True)
    T = ss.filter_coordinates(P0)
    zz = log["acc_lat"].to_numpy()[: a.ref_samples, None]

    def reference():
        kalman.reference_filter_smoother(model.F, model.Q, model.H, prep.R, zz, x0, P0, transform=T,
                                         update_first=True)

    _fuse_command(full, work / "warm")  # compile and cache the kernels (not timed)
    runs, runs_g, runs_r = [], [], []
    for i in range(a.repeats):  # interleaved: a change of the machine's load hits all three alike
        runs.append(_fuse_command(full, work / f"out{i}"))
        runs_g.append(_fuse_command(gap_path, work / f"outg{i}"))
        runs_r.append(median_time(reference, 1, warmup=0)[0])
    med = statistics.median(r[0] for r in runs)
    med_g = statistics.median(r[0] for r in runs_g)
    med_ref = statistics.median(runs_r)
    peak = max(r[1] for r in runs + runs_g)
    codes = sorted({r[2] for r in runs + runs_g})
    ref_full = med_ref / a.ref_samples * n

    print(f"feedmix fuse (whole command), complete log: median {med:.2f} s "
          f"({', '.join(f'{r[0]:.2f}' for r in runs)})")
    print(f"feedmix fuse (whole command), {len(starts)} gaps of {a.gap_length:g} s: median {med_g:.2f} s "
          f"({', '.join(f'{r[0]:.2f}' for r in runs_g)})")
    print(f"filterpy KalmanFilter + rts_smoother: median {med_ref:.2f} s for {a.ref_samples} samples "
          f"({', '.join(f'{r:.2f}' for r in runs_r)}; {med_ref / a.ref_samples * 1e6:.1f} us/sample) "
          f"-> {ref_full:.0f} s scaled to {n} samples")
    print(f"ratio filterpy / feedmix fuse: {ref_full / med:.1f}x (complete log), {ref_full / med_g:.1f}x (with gaps)"
          f"   [requirement >= 25x: {'met' if ref_full / med >= 25 else 'NOT met'}]")
    print(f"gaps cost: {med_g / med - 1:+.1%}   [requirement <= 20 %: {'met' if med_g / med <= 1.2 else 'NOT met'}]")
    k, k_g = (statistics.median(r[3] for r in rr) for rr in (runs, runs_g))
    print(f"of which the main filter and smoother (fusion.json timing_s.filter_smoother): median {k:.2f} s complete, "
          f"{k_g:.2f} s with gaps ({k_g / k - 1:+.1%})")
    peak_c = max(r[1] for r in runs)
    peak_g = max(r[1] for r in runs_g)
    # ru_maxrss is in KiB: MiB here, and the requirement's 1.5 GB read strictly as 1.5e9 bytes (1430 MiB)
    print(f"peak memory of feedmix fuse: {peak_c:.0f} MiB complete, {peak_g:.0f} MiB with gaps "
          f"({peak * 2**20 / 1e9:.3f} GB)   [requirement < 1.5 GB: {'met' if peak * 2**20 < 1.5e9 else 'NOT met'}]; "
          f"exit codes {codes}; "
          f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
