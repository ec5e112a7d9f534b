"""Throughput of a map sweep: runs per second, one process against all cores.

Prints a table. Usage: python benchmarks/sweep.py [--workers N]
"""

from __future__ import annotations

import argparse
import os
import time

from rockslide.sweep import LocalExecutor, SerialExecutor, SweepSpec, axis, frequency_amplitude_map


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    args = ap.parse_args()
    spec = SweepSpec("nozaki2009", True, {}, axis(0.3, 1.5, 0.3, "f"), axis(5.0, 30.0, 0.5, "A"), tol=0.01)
    frequency_amplitude_map(SweepSpec("nozaki2009", True, {}, (1.0,), (6.0,), tol=1.0))  # compile
    rows = []
    for name, ex in (("serial", SerialExecutor()), (f"local x{args.workers}", LocalExecutor(args.workers))):
        t0 = time.perf_counter()
        res = frequency_amplitude_map(spec, ex)
        dt = time.perf_counter() - t0
        ex.close()
        rows.append((name, len(res.rows), dt))
    print(f"{'executor':<12} {'runs':>6} {'wall [s]':>9} {'runs/s':>8}")
    for name, n, dt in rows:
        print(f"{name:<12} {n:>6} {dt:>9.2f} {n / dt:>8.1f}")


if __name__ == "__main__":
    main()
