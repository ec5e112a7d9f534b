"""Wall time of one 10-s run (A = 11 m/s^2, f = 1.2 Hz), after compilation.

Prints a table: median over repeats for the adaptive method, one run for
rk4 at 1e-6 s (the paper's method; ten million steps).
Usage: python benchmarks/single_run.py [--repeats N] [--skip-rk4]
"""

from __future__ import annotations

import argparse
import statistics
import time

import rockslide as rs


def timed(model, method, repeats, **kw):
    exc = rs.Sine(11.0, 1.2)
    rs.simulate(model, exc, 0.5, method=method, save_dt=-1, **kw)  # compile / load cache
    times = []
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = rs.simulate(model, exc, 10.0, method=method, save_dt=-1, **kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--skip-rk4", action="store_true")
    args = ap.parse_args()
    rows = []
    for slide in (True, False):
        model = rs.preset("nozaki2009", slide=slide)
        name = "slide" if slide else "no-slide"
        t, res = timed(model, "adaptive", args.repeats)
        rows.append((name, "adaptive", args.repeats, t, res))
        if not args.skip_rk4:
            t, res = timed(model, "rk4", 1, dt=1e-6)
            rows.append((name, "rk4 1e-6 s", 1, t, res))
    print(f"{'model':<9} {'method':<11} {'runs':>4} {'median [ms]':>12} {'steps':>9} {'status':<11} {'t_end [s]':>9}")
    for name, method, n, t, res in rows:
        s = res.summary()
        print(f"{name:<9} {method:<11} {n:>4} {t * 1e3:>12.2f} {s['n_steps']:>9} {s['status']:<11} {s['t_end']:>9.4f}")


if __name__ == "__main__":
    main()
