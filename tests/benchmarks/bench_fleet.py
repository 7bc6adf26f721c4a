"""Fleet assessment: the fleet example's whole command cold and warm, and the joint fit with 1000 posterior samples.

    python tests/benchmarks/bench_fleet.py [--cold-repeats N]

References measured in the same run:

* the whole command: ``feedmix pipeline run`` of the bundled default (what a user runs without a fleet), cold
  and warm, side by side with ``--config fleet-example`` (wall time and peak memory of the child process);
* the fit: the textbook evaluation of the same grid posterior, one least-squares solve with the tyres'
  intercept columns per grid point (numpy.linalg.lstsq), timed on a slice of the grid and scaled to it.

Targets (issue 14): fleet example cold <= 90 s, warm <= 2 s, calibration and posterior of 1000 samples <= 20 s.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).parent))
from _timing import median_time  # noqa: E402


def command(args, out):
    """Wall time [s] and peak RSS [MB] of one ``feedmix`` child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "feedmix.cli", *args, "--out", str(out), "-q"], check=True, cwd=ROOT)
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return dt, max(peak, before) / 1024


def fit_reference(exp, area, usable, k_band, l_band, c_std, points=400):
    """The textbook evaluation: per grid point, least squares of the intercepts with explicit columns [s/point]."""
    n_t = len(exp.tyre_keys)
    x = np.zeros((len(exp.depth), n_t))
    x[np.arange(len(exp.depth)), exp.tyre] = 1.0
    ks = np.exp(np.linspace(np.log(k_band[0]), np.log(k_band[1]), 20))
    ls = np.linspace(*l_band, 20)
    slip = next(iter(exp.slip.values()))
    t0 = time.perf_counter()
    done = 0
    for k in ks:
        for L in ls:
            y = exp.depth + k * 1e-9 * slip / area + usable / L * exp.background
            coef, res, *_ = np.linalg.lstsq(x, y, rcond=None)
            done += 1
            if done >= points:
                return (time.perf_counter() - t0) / done
    return (time.perf_counter() - t0) / done


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cold-repeats", type=int, default=1, help="cold runs of each command (median)")
    a = ap.parse_args(argv)
    print("fleet benchmark (2-core machine; medians)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = {}
        for name, args in (("default", ["pipeline", "run"]), ("fleet-example", ["pipeline", "run", "--config",
                                                                                "fleet-example"])):
            cold = [command(args, tmp / f"{name}-{i}") for i in range(a.cold_repeats)]
            warm = [command(args, tmp / f"{name}-0")[0] for _ in range(5)]
            rows[name] = (statistics.median(c[0] for c in cold), max(c[1] for c in cold), statistics.median(warm))
            lock = json.loads((tmp / f"{name}-0" / "feedmix.lock.json").read_text())["stages"]
            stages = {k: round(v["seconds"], 1) for k, v in lock.items()}  # of the last cold run
            print(f"  {name:<14s} cold {rows[name][0]:6.1f} s (peak {rows[name][1]:5.0f} MB)   warm "
                  f"{rows[name][2]:5.2f} s   stages: {stages}")
        d, f = rows["default"], rows["fleet-example"]
        print(f"  fleet-example / default: cold {f[0] / d[0]:.2f}x, warm {f[2] / d[2]:.2f}x "
              f"(targets: cold <= 90 s -> {'met' if f[0] <= 90 else 'NOT met'}, warm <= 2 s -> "
              f"{'met' if f[2] <= 2 else 'NOT met'})")
        # ------------------------------------------------------------------------- the fit alone
        from feedmix import wear as wm
        from feedmix.config import load_config
        from feedmix.fleet import assess_fleet
        from feedmix.fleet.tables import read_machines, read_tread, read_usage
        from feedmix.fleet.wearfit import GRID, exposures
        from feedmix.study import Study

        cfg = load_config(ROOT / "pipelines" / "fleet-example.toml")
        study = Study.from_config(cfg, True)
        fused = json.loads((tmp / "fleet-example-0" / "fleet" / "fusion.json").read_text())
        machines = read_machines(cfg.resolve(cfg.fleet["machines"]), cfg.designs)
        tread = read_tread(cfg.resolve(cfg.fleet["tread"]), machines)
        usage = read_usage(cfg.resolve(cfg.fleet["usage"]), machines)
        t_fit, _ = median_time(lambda: assess_fleet(study, machines, fused, tread, usage, n_samples=1000), 3)
        res = assess_fleet(study, machines, fused, tread, usage, n_samples=1000)
        w = study.wear
        per_point = fit_reference(
            exposures(tread, {m: {"v": [r["slip_per_auger_hour"]] * 2} for m, r in
                              res.machines.set_index("machine").iterrows()},
                      dict(zip(res.machines["machine"], res.machines["auger_share"])),
                      dict(zip(res.machines["machine"], res.machines["km_per_hour"])), "distance"),
            wm.tread_area(w), wm.usable_depth(w), (1e-5, 1e-3), (5000.0, 40000.0), 0.1)
        grid_points = GRID[0] * GRID[1] * GRID[2] * len(res.summary["variants"])
        ref = per_point * grid_points
        print(f"  joint fit + answer, 1000 posterior samples: {t_fit:.2f} s (target <= 20 s: "
              f"{'met' if t_fit <= 20 else 'NOT met'}); textbook per-point least squares on the same grid "
              f"({grid_points:,} points): {ref:.1f} s -> {ref / t_fit:.0f}x")


if __name__ == "__main__":
    main()
