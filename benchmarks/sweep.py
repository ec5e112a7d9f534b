"""Throughput of a map sweep: runs per second, one process against all cores.

Prints two tables: runs per second of the same map (``nozaki2009`` with
slide, 0.3-1.5 Hz by 0.3, 5-30 m/s^2 by 0.5, thresholds to 0.01) on one
process and on all local cores, with every row written to a results store
as it completes; and the Python work per run (model, setup, result, row,
store) against the time of the run itself.
Usage: python benchmarks/sweep.py [--workers N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from rockslide.io import RunStore
from rockslide.sweep import LocalExecutor, SerialExecutor, SweepSpec, axis, frequency_amplitude_map
from rockslide.sweep.grid import run_point


def overhead(repeats=200):
    """Median wall time of run_point for a run of 1 ms (the Python work around a run) and of a store append."""
    task = ("nozaki2009", True, {}, 1.2, 11.0, 1e-3, "adaptive", None, None, "grid")
    run_point(task)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        row = run_point(task)
        times.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as d:
        store = RunStore(Path(d) / "s", {"bench": 1})
        t_store = []
        for i in range(repeats):
            row = dict(row, amplitude=float(i))
            t0 = time.perf_counter()
            store.append(row)
            t_store.append(time.perf_counter() - t0)
        store.close()
    return statistics.median(times), statistics.mean(t_store)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    args = ap.parse_args()
    spec = SweepSpec("nozaki2009", True, {}, axis(0.3, 1.5, 0.3, "f"), axis(5.0, 30.0, 0.5, "A"), tol=0.01)
    frequency_amplitude_map(SweepSpec("nozaki2009", True, {}, (1.0,), (6.0,), tol=1.0))  # compile
    rows = []
    for name, ex in (("serial", SerialExecutor()), (f"local x{args.workers}", LocalExecutor(args.workers))):
        with tempfile.TemporaryDirectory() as d:
            store = RunStore(Path(d) / "map", spec.inputs())
            t0 = time.perf_counter()
            res = frequency_amplitude_map(spec, ex, on_result=store.append)
            dt = time.perf_counter() - t0
            store.close()
        ex.close()
        rows.append((name, len(res.rows), dt, res))
    print(f"| {'executor':<12} | {'runs':>6} | {'wall [s]':>9} | {'runs/s':>8} |")
    print(f"|{'-' * 14}|{'-' * 7}:|{'-' * 10}:|{'-' * 9}:|")
    for name, n, dt, _ in rows:
        print(f"| {name:<12} | {n:>6} | {dt:>9.2f} | {n / dt:>8.1f} |")
    mean_run = statistics.mean(r["wall_time"] for r in rows[0][3].rows)
    t_py, t_store = overhead()
    print()
    print(f"| {'per run':<36} | {'ms':>7} |")
    print(f"|{'-' * 38}|{'-' * 8}:|")
    print(f"| {'mean run of the map (run_point)':<36} | {mean_run * 1e3:>7.3f} |")
    print(f"| {'Python work: run_point of a 1-ms run':<36} | {t_py * 1e3:>7.3f} |")
    print(f"| {'store append':<36} | {t_store * 1e3:>7.3f} |")
    print(f"| {'share of the run':<36} | {100 * (t_py + t_store) / mean_run:>6.1f}% |")


if __name__ == "__main__":
    main()
