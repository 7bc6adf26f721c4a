"""Benchmark of issue 25: the first run a user makes, a forced rerun, a warm rerun, the Monte Carlo, --help.

CPU is user + sys of the whole process tree (the command and the pool workers it waited for), wall
beside it; medians of ``--repeats`` runs.  Each figure is printed beside the issue's target and beside
the reference measured in the same run:

* first run: a fresh numba cache (``NUMBA_CACHE_DIR`` an empty folder) and a fresh run folder, the
  reference is the forced rerun with the cache filled (their difference is the compile);
* forced rerun (``--force``, cache filled) and warm rerun (nothing changed): the reference is the first run;
* the Monte Carlo of 1000 tyre-law samples (the default definition's law) on ``--jobs`` processes, the
  study's set-up subtracted: the reference is 20 times 50 samples evaluated in one process (the floor);
* ``--help`` of every command: the reference is the interpreter importing click alone.

    python tests/benchmarks/bench_first_run.py [--repeats N] [--jobs N]
"""

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT = os.path.join(ROOT, "pipelines", "default.toml")


def measured(cmd, env=None):
    """(wall, CPU) [s] of one command, its waited-for descendants included."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def pipeline(*args):
    return [sys.executable, "-m", "feedmix.cli", "pipeline", "run", "-q", "--config", DEFAULT, *args]


def medians(pairs):
    return statistics.median(p[0] for p in pairs), statistics.median(p[1] for p in pairs)


def line(label, wall_cpu, target, ref=None, ref_label=""):
    wall, cpu = wall_cpu
    rel = f"   {cpu / ref[1]:5.2f}x the CPU of {ref_label}" if ref else ""
    print(f"{label:<44s} wall {wall:7.2f} s  CPU {cpu:7.2f} s  (target {target}){rel}")


MC = ("import sys\n"
      "from feedmix.config import load_config\n"
      "from feedmix.study import Study\n"
      "s = Study.from_config(load_config(sys.argv[1]))\n"
      "n, jobs = int(sys.argv[2]), int(sys.argv[3])\n"
      "s.compare()\n"                        # the default orbits (and the kernels loaded), in every mode
      "if jobs == 0:\n"                       # the per-sample floor: n samples evaluated here, no pool
      "    [s.evaluate(r) for r in s.draw_samples(n, 1).to_dict('records')]\n"
      "elif n:\n"
      "    s.monte_carlo(n, seed=1, jobs=jobs)\n")


def monte_carlo(n, jobs):
    """(wall, CPU) [s] of an n-sample Monte Carlo on ``jobs`` processes (0: here), the set-up subtracted."""
    measured([sys.executable, "-c", MC, DEFAULT, "0", "1"])  # numba's cache filled, whatever ran before
    base = measured([sys.executable, "-c", MC, DEFAULT, "0", "1"])
    run = measured([sys.executable, "-c", MC, DEFAULT, str(n), str(jobs)])
    return run[0] - base[0], run[1] - base[1]


def main(repeats=1, jobs=2):
    env = dict(os.environ)
    first, forced, warm = [], [], []
    for _ in range(repeats):
        cache = tempfile.mkdtemp(prefix="feedmix-numba-")
        out = tempfile.mkdtemp(prefix="feedmix-bench-")
        env["NUMBA_CACHE_DIR"] = cache
        try:
            first.append(measured(pipeline("--out", out, "--jobs", str(jobs)), env))
            forced.append(measured(pipeline("--out", out, "--jobs", str(jobs), "--force"), env))
            warm.append(measured(pipeline("--out", out, "--jobs", str(jobs)), env))
        finally:
            shutil.rmtree(out, ignore_errors=True)
            shutil.rmtree(cache, ignore_errors=True)
    f, r, w = medians(first), medians(forced), medians(warm)
    print(f"uptime: {os.getloadavg()[0]:.2f} load (1 min) at the end of the pipeline runs, {repeats} repeat(s)")
    line("first run (empty numba cache)", f, "<= 45 s CPU", r, "the forced rerun")
    line("forced rerun (--force, cache filled)", r, "<= 20 s CPU", f, "the first run")
    line("warm rerun (nothing changed)", w, "<= 1 s wall", f, "the first run")
    mc = medians([monte_carlo(1000, jobs) for _ in range(repeats)])
    floor = medians([monte_carlo(50, 0) for _ in range(repeats)])
    line(f"Monte Carlo, 1000 tyre-law samples, {jobs} jobs", mc, "<= 8 s CPU", (0.0, 20 * floor[1]),
         "1000 x one sample alone")
    cmds = [[], ["simulate"], ["paper"], ["ingest"], ["wear"], ["calibrate"], ["fuse"], ["report"], ["pipeline"],
            ["pipeline", "run"], ["pipeline", "list"], ["pipeline", "status"]]
    helps = [measured([sys.executable, "-m", "feedmix.cli", *c, "--help"]) for c in cmds for _ in range(3)]
    click = [measured([sys.executable, "-c", "import click"]) for _ in range(3 * len(cmds))]
    worst = max(statistics.median(helps[3 * i: 3 * i + 3][k][0] for k in range(3)) for i in range(len(cmds)))
    line("--help, median over every command", medians(helps), "<= 0.3 s wall", medians(click), "importing click")
    print(f"{'--help, the slowest command (median of 3)':<44s} wall {worst:7.2f} s")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    main(a.repeats, a.jobs)
