"""Throughput of a map sweep: runs per second, one process against all cores.

Prints two tables: runs per second of the same map (``nozaki2009`` with
slide, 0.3-1.5 Hz by 0.3, 5-30 m/s^2 by 0.5, thresholds to 0.01) on one
process and on all local cores, with every row written to a results store
as it completes (a chunk's rows together); and the Python work per run
(model, setup, result, row, store) against the time of the run itself: a
third of the map's runs again in chunks as a sweep's workers run them,
their time outside the compiled loops, the parts of it that are timed on
their own (the set-up and the reading of a chunk's runs in the run kept
for them) and the store appends of their rows.
The second table is measured ``--repeats`` times, one column each (the
machine's speed drifts from minute to minute), with the median share.
Usage: python benchmarks/sweep.py [--workers N] [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from rockslide.integrate import hybrid, loop
from rockslide.io import RunStore
from rockslide.sweep import LocalExecutor, SerialExecutor, SweepSpec, axis, frequency_amplitude_map
from rockslide.sweep.executors import MAX_BATCH, Chunked
from rockslide.sweep.grid import run_points

#: the parts of a run's Python work timed on their own: (name, owner, attribute)
PARTS = (
    ("set-up of a chunk's runs", hybrid._Run, "_chunk"),
    ("reading of a chunk's runs", hybrid._Run, "_read_chunk"),
)


def _timed(owner, name, total, key):
    """Replace ``owner.name`` by a wrapper adding its time to ``total[key]``; returns the original."""
    fn = getattr(owner, name)

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            total[key] += time.perf_counter() - t0

    setattr(owner, name, timed)
    return fn


def overhead(spec, rows, step=3):
    """The Python work around a run against the run itself, in the runs of the map.

    Every ``step``-th run of the map again, in chunks of ``MAX_BATCH`` as a
    sweep's workers run them (``grid.run_points``), the time inside the
    compiled loops (``loop.run_chunk`` and ``loop.run_hybrid``, timed around each call) taken from
    the chunk's whole time (models, setups, the loops, results, rows), then
    a store append of each row:
    the Python work and the run it serves are measured in the same moment
    (this machine's speed drifts from minute to minute).  The parts of
    :data:`PARTS` are timed as well.  Returns the mean run, the mean Python
    work, the mean store append and the mean time of each part (s).
    """
    total = dict.fromkeys(["loop", *(name for name, _, _ in PARTS)], 0.0)
    originals = [(loop, name, _timed(loop, name, total, "loop")) for name in ("run_hybrid", "run_chunk")]
    originals += [(owner, attr, _timed(owner, attr, total, name)) for name, owner, attr in PARTS]
    t_run = t_py = t_store = 0.0
    try:
        with tempfile.TemporaryDirectory() as d:
            store = RunStore(Path(d) / "s", {"bench": 1})
            tasks = [spec.task(r["frequency"], r["amplitude"], r["kind"]) for r in rows[::step]]
            for i in range(0, len(tasks), MAX_BATCH):
                # in chunks, as a sweep's workers run them (grid.run_points)
                chunk = tasks[i : i + MAX_BATCH]
                inside = total["loop"]
                t0 = time.perf_counter()
                out = run_points(chunk)
                t1 = time.perf_counter()
                store.extend(out)  # (a chunk's rows, written together as a sweep's store does)
                t2 = time.perf_counter()
                t_run += t1 - t0
                t_py += t1 - t0 - (total["loop"] - inside)
                t_store += t2 - t1
            store.close()
    finally:
        for owner, attr, fn in originals:
            setattr(owner, attr, fn)
    n = len(tasks)
    parts = {name: total[name] / n for name, _, _ in PARTS}
    return t_run / n, t_py / n, t_store / n, parts


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--repeats", type=int, default=3, help="measurements of the Python work around a run (default 3)")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error(f"--repeats: {args.repeats} given, at least 1 allowed")
    spec = SweepSpec("nozaki2009", True, {}, axis(0.3, 1.5, 0.3, "f"), axis(5.0, 30.0, 0.5, "A"), tol=0.01)
    frequency_amplitude_map(SweepSpec("nozaki2009", True, {}, (1.0,), (6.0, 7.0), tol=1.0))  # compile (and load a chunk's kernel)
    rows = []
    for name, ex in (("serial", SerialExecutor()), (f"local x{args.workers}", LocalExecutor(args.workers))):
        with tempfile.TemporaryDirectory() as d:
            store = RunStore(Path(d) / "map", spec.inputs())
            t0 = time.perf_counter()
            # (each chunk's rows appended together, as rockslide's sweeps store them)
            res = frequency_amplitude_map(spec, ex, on_result=Chunked(store.append, store.extend))
            dt = time.perf_counter() - t0
            store.close()
        ex.close()
        rows.append((name, len(res.rows), dt, res))
    print(f"| {'executor':<12} | {'runs':>6} | {'wall [s]':>9} | {'runs/s':>8} |")
    print(f"|{'-' * 14}|{'-' * 7}:|{'-' * 10}:|{'-' * 9}:|")
    for name, n, dt, _ in rows:
        print(f"| {name:<12} | {n:>6} | {dt:>9.2f} | {n / dt:>8.1f} |")
    measured = [overhead(spec, rows[0][3].rows) for _ in range(args.repeats)]
    shares = [100 * (t_py + t_store) / mean_run for mean_run, t_py, t_store, _ in measured]
    names = list(measured[0][3])

    def line(label, values, fmt="{:>7.3f}"):
        print(f"| {label:<40} | " + " | ".join(fmt.format(v) for v in values) + " |")

    print()
    print(f"| {'per run':<40} | " + " | ".join(f"{f'ms ({i + 1})':>7}" for i in range(len(measured))) + " |")
    print(f"|{'-' * 42}|" + "|".join(f"{'-' * 8}:" for _ in measured) + "|")
    line("mean run of the map (run_points)", [m[0] * 1e3 for m in measured])
    line("Python work around a run", [m[1] * 1e3 for m in measured])
    for name in names:
        line("  of it: " + name, [m[3][name] * 1e3 for m in measured])
    line("  of it: the rest (run, result, row)", [(m[1] - sum(m[3].values())) * 1e3 for m in measured])
    line("store append", [m[2] * 1e3 for m in measured])
    line("share of the run", shares, "{:>6.1f}%")
    print(f"\nshare of the run, median of {len(shares)}: {statistics.median(shares):.1f}%")


if __name__ == "__main__":
    main()
