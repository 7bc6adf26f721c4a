"""Benchmark of issue 3: the paired default day and a 1,000-sample Monte Carlo.

feedmix: the periodic-steady-state shortcut per phase (Newton-shot orbits, quasi-static
mass ramps), Monte Carlo on all cores.  References, in the same run: the full transient
integration of the same day (the compiled RK4 kernel through every step), and the
Monte Carlo on one process.
"""

import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _timing import median_time, row  # noqa: E402

from feedmix.designs import DESIGNS  # noqa: E402
from feedmix.dutycycle import day_slip_energy, steady_power  # noqa: E402
from feedmix.study import Study  # noqa: E402
from feedmix.config import load_config  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def pair(cfg, method):
    steady_power.cache_clear()  # no help from earlier runs
    return [day_slip_energy(cfg.params, DESIGNS[d], cfg.cycle, contact="sine", method=method) for d in ("baseline", "two-way")]


def main():
    cfg = load_config(os.path.join(ROOT, "pipelines", "default.toml"))
    print(f"default day: {len(cfg.cycle.phases)} phases, {cfg.cycle.operating_seconds_per_day / 3600:.2f} h "
          "of operation, both designs")
    pair(cfg, "fast")  # compile / load the kernels
    t_fast, _ = median_time(lambda: pair(cfg, "fast"), 5)
    t_full, _ = median_time(lambda: pair(cfg, "transient"), 3, warmup=0)
    print(row("reference: full transient day pair", t_full))
    print(row("feedmix fast day pair (target <= 2 s)", t_fast, t_full))
    fast, full = pair(cfg, "fast"), pair(cfg, "transient")
    for f, t in zip(fast, full):
        print(f"  {f.design:<9s} slip energy/day fast {f.slip_energy[0] / 1e6:.4f} MJ, transient "
              f"{t.slip_energy[0] / 1e6:.4f} MJ, difference {f.slip_energy[0] / t.slip_energy[0] - 1:+.3%}")

    n = 1000
    jobs = os.cpu_count() or 1
    runs = []
    for _ in range(3):
        steady_power.cache_clear()
        t0 = time.perf_counter()
        mc = Study.from_config(cfg).monte_carlo(n=n, seed=1, jobs=jobs)
        runs.append(time.perf_counter() - t0)
    t_mc = sorted(runs)[1]
    steady_power.cache_clear()
    t0 = time.perf_counter()
    Study.from_config(cfg).monte_carlo(n=200, seed=1, jobs=1)
    t_one = (time.perf_counter() - t0) * n / 200
    print(row(f"reference: {n}-sample Monte Carlo on 1 process (200 timed, scaled)", t_one))
    print(row(f"feedmix {n}-sample Monte Carlo on {jobs} processes (target <= 60 s)", t_mc, t_one))
    s = mc.summary()
    print(f"  gain median {s['median']:+.1%}, 5-95 % [{s['p05']:+.1%}, {s['p95']:+.1%}]")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"benchmark wall time {time.perf_counter() - t0:.1f} s")
