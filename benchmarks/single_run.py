"""Wall time of one run, after compilation: the cases of the performance targets.

Prints a table: the median and the fastest over repeats for the adaptive
method (a virtual machine's speed drifts: the fastest shows the code's
own), one run for rk4 at 1e-6 s (the paper's method; ten million steps per 10 s).
Cases: ``nozaki2009`` with and without slide and ``housner-block``, 10 s of
11 m/s^2 at 1.2 Hz; ``housner-block`` for 40 s under the shipped
synthetic soft-soil record scaled to a PGA of 0.6 g (30 s of record and 10 s
after it).
Usage: python benchmarks/single_run.py [--repeats N] [--skip-rk4]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import rockslide as rs

RECORD = Path(__file__).resolve().parents[1] / "examples" / "records" / "synthetic-soft.AT2"


def timed(model, exc, duration, method, repeats, **kw):
    rs.simulate(model, exc, min(duration, 0.5), method=method, save_dt=-1, **kw)  # compile / load cache
    times = []
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = rs.simulate(model, exc, duration, method=method, save_dt=-1, **kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--skip-rk4", action="store_true")
    args = ap.parse_args()
    sine = rs.Sine(11.0, 1.2)
    record = rs.Record.read(RECORD).scaled(pga=0.6 * 9.81)
    cases = [
        ("nozaki2009 slide", rs.preset("nozaki2009", slide=True), sine, 10.0),
        ("nozaki2009 no-slide", rs.preset("nozaki2009", slide=False), sine, 10.0),
        ("housner-block", rs.preset("housner-block"), sine, 10.0),
        ("housner-block record", rs.preset("housner-block"), record, 40.0),
    ]
    rows = []
    for name, model, exc, duration in cases:
        t, t_min, res = timed(model, exc, duration, "adaptive", args.repeats)
        rows.append((name, "adaptive", args.repeats, t, t_min, res))
    # the fixed-step runs after all adaptive ones: their ten million steps leave the
    # process slower for a while (measured: the next short run took 70 % longer)
    for name, model, exc, duration in cases:
        if not args.skip_rk4 and name.startswith("nozaki"):
            t, t_min, res = timed(model, exc, duration, "rk4", 1, dt=1e-6)
            at = next(i for i, r in enumerate(rows) if r[0] == name)
            rows.insert(at + 1, (name, "rk4 1e-6 s", 1, t, t_min, res))
    print(
        f"| {'case':<21} | {'method':<10} | {'runs':>4} | {'median [ms]':>11} | {'min [ms]':>9} | {'steps':>8} | {'events':>6} | {'status':<10} | {'t_end [s]':>9} |"
    )
    print(f"|{'-' * 23}|{'-' * 12}|{'-' * 5}:|{'-' * 12}:|{'-' * 10}:|{'-' * 9}:|{'-' * 7}:|{'-' * 12}|{'-' * 10}:|")
    for name, method, n, t, t_min, res in rows:
        s = res.summary()
        print(
            f"| {name:<21} | {method:<10} | {n:>4} | {t * 1e3:>11.2f} | {t_min * 1e3:>9.2f} | {s['n_steps']:>8} | {len(res.events):>6} | {s['status']:<10} | {s['t_end']:>9.4f} |"
        )


if __name__ == "__main__":
    main()
