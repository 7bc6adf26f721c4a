"""Benchmark of issue 23: the fast day against the transient day across the friction and auger-speed bands.

The fast day splits each mass ramp where the tyres break loose and refines the pieces where they slide
(:func:`feedmix.dutycycle.phase_mean_power`); the reference is the full transient integration of the same
day, in the same run.  Target: G within 1 % (relative) of the transient day's at every point of
f in [0.15, 0.8] x omega in {2.5, 3.14, 4.0} rad/s (the study's band of omega), the fast day pair still
many times faster.  Prints each point, the worst difference and the median times.

    python tests/benchmarks/bench_ramps.py [--quick]

``--quick`` takes three points (f = 0.2, 0.3, 0.5 at 3.14 rad/s).
"""

import dataclasses
import os
import statistics
import sys
import time

from feedmix.config import load_config
from feedmix.dutycycle import steady_power
from feedmix.study import Study

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
F = (0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.65, 0.8)
OMEGA = (2.5, 3.14, 4.0)


def main():
    quick = "--quick" in sys.argv
    cfg = load_config(os.path.join(ROOT, "pipelines", "default.toml"))
    points = [(3.14, f) for f in (0.2, 0.3, 0.5)] if quick else [(w, f) for w in OMEGA for f in F]
    base = Study.from_config(cfg)
    base.compare()  # compile / load the kernels
    worst, t_fast, t_full = 0.0, [], []
    print(f"{'omega':>6s} {'f':>5s} {'G fast':>10s} {'G transient':>12s} {'difference':>11s} {'fast s':>7s} "
          f"{'transient s':>11s}")
    for w, f in points:
        st = base.at_point(f, w)
        steady_power.cache_clear()
        t0 = time.perf_counter()
        g = st.compare().gain
        t1 = time.perf_counter()
        ref = dataclasses.replace(st, method="transient").compare().gain
        t2 = time.perf_counter()
        t_fast.append(t1 - t0)
        t_full.append(t2 - t1)
        rel = (g - ref) / abs(ref)
        worst = max(worst, abs(rel))
        print(f"{w:6.2f} {f:5.2f} {g:+10.4%} {ref:+12.4%} {rel:+11.3%} {t1 - t0:7.2f} {t2 - t1:11.1f}", flush=True)
    mf, mt = statistics.median(t_fast), statistics.median(t_full)
    print(f"worst |G fast / G transient - 1| = {worst:.3%} (target <= 1 %) over {len(points)} points")
    print(f"median time per point: fast pair {mf:.2f} s, transient pair {mt:.1f} s ({mt / mf:.0f}x)")


if __name__ == "__main__":
    main()
