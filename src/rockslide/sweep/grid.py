"""Frequency x amplitude maps: classification, thresholds, mixed bands, islands.

Every point of the grid is classified as ``rest``, ``rocking`` or
``overturned`` within the run length.  Per frequency the grid interval
where a class (rocking, overturning) first appears is scanned at the
tolerance step: the threshold is the lowest amplitude at which the class
was seen.  Near a threshold the outcome need not be monotone in the
amplitude (a bisection would find one crossing among several), so nothing
assumes it: the whole grid is kept, each class's mixed band runs from its
threshold to the highest change of class, and the grid amplitudes above
the first overturning one that rest or rock are the "safe islands".
"""

from __future__ import annotations

import functools
import json
import math
import threading
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .._version import __version__
from ..errors import ParameterError, check_positive
from ..excitation import Sine
from ..integrate.hybrid import prepare, summary_of
from ..integrate.result import SUMMARY_KEYS

CLASSES = ("rest", "rocking", "overturned")


def classify(summary: dict) -> str:
    """``overturned``, ``rocking`` (|theta| reached the rocking angle) or ``rest``."""
    if summary.get("status") == "failed":
        return "failed"
    if summary["overturned"]:
        return "overturned"
    return "rocking" if summary["rocked"] else "rest"


def axis(lo: float, hi: float, step: float, name: str) -> tuple[float, ...]:
    """Grid values ``lo, lo + step, ..., hi`` (inclusive, rounded to 1e-9)."""
    check_positive(f"{name} step", step)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi >= lo):
        raise ParameterError(f"{name} range", (lo, hi), "finite bounds with max >= min")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return tuple(round(lo + i * step, 9) for i in range(n))


def key(f: float, a: float) -> tuple[float, float]:
    return (round(float(f), 9), round(float(a), 9))


@dataclass(frozen=True)
class SweepSpec:
    """What a map sweeps: a preset model over frequencies and amplitudes."""

    preset: str = "nozaki2009"
    slide: bool = True
    overrides: dict = field(default_factory=dict)
    frequencies: tuple = axis(0.1, 1.5, 0.05, "frequency")
    amplitudes: tuple = axis(5.0, 30.0, 0.1, "amplitude")
    tol: float = 0.01
    duration: float = 10.0
    method: str = "adaptive"
    rtol: float | None = None
    dt: float | None = None

    def __post_init__(self):
        from ..model import preset

        preset(self.preset, slide=self.slide, **self.overrides)  # validates the model
        check_positive("tol", self.tol)
        check_positive("duration", self.duration)
        if not self.frequencies or not self.amplitudes:
            raise ParameterError("grid", (len(self.frequencies), len(self.amplitudes)), "at least one frequency and amplitude")
        for f in self.frequencies:
            check_positive("frequency", f)
        if self.method not in ("adaptive", "rk4"):
            raise ParameterError("method", self.method, "'adaptive' or 'rk4'")

    def inputs(self) -> dict:
        """Plain description, used to recognise the same sweep on resume."""
        d = asdict(self)
        d["frequencies"] = list(self.frequencies)
        d["amplitudes"] = list(self.amplitudes)
        d["overrides"] = {k: self.overrides[k] for k in sorted(self.overrides)}
        return json.loads(json.dumps(d))

    def task(self, f: float, a: float, kind: str) -> tuple:
        return (self.preset, self.slide, dict(self.overrides), float(f), float(a), self.duration, self.method,
                self.rtol, self.dt, kind)  # fmt: skip


def _overrides_key(overrides: dict) -> str:
    """A sweep's model overrides as the key of :func:`_model_of` (JSON, sorted)."""
    if not overrides:
        return "{}"  # the usual case, without encoding
    return json.dumps(overrides, sort_keys=True)


@functools.lru_cache(maxsize=64)
def _model_of(name: str, slide: bool, overrides: str):
    """The model of a sweep's runs and its columns in a row, made once per process (models are immutable)."""
    from ..model import preset

    model = preset(name, slide=slide, **json.loads(overrides))
    columns = {f"model_{k}": (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in model.describe().items()}
    return model, columns


def run_point(task: tuple) -> dict:
    """One run of a sweep: a plain dict row (inputs, summary, class, version).

    Top-level and exception-safe so that any executor can ship it; a run
    that fails is returned with its message.
    """
    return run_points([task])[0]


def _failed(row: dict, exc: Exception) -> None:
    """A failed run's row: its summary undefined, its message the exception's."""
    row.update({k: None for k in SUMMARY_KEYS})
    row["status"] = "failed"
    row["message"] = f"{type(exc).__name__}: {exc}"
    row["events"] = "[]"
    row["class"] = "failed"


#: runs kept by this process for the chunks to come, per model and options (see :func:`run_points`)
_KEPT: dict = {}
#: models and options whose runs are kept at most (the oldest go first), and runs kept for each
KEPT_OPTIONS = 8
KEPT_RUNS = 64


_KEPT_LOCK = threading.Lock()


def _kept(options: tuple) -> list:
    """The runs this process keeps for ``options``: taken (``pop``) while a chunk uses them and
    given back after it, so that chunks run at once (in threads) never share one."""
    runs = _KEPT.get(options)
    if runs is None:
        with _KEPT_LOCK:  # (chunks in threads may add options at once)
            runs = _KEPT.get(options)
            if runs is None:
                if len(_KEPT) >= KEPT_OPTIONS:
                    del _KEPT[next(iter(_KEPT))]
                runs = _KEPT[options] = []
    return runs


def run_points(tasks: list) -> list[dict]:
    """The rows of :func:`run_point` for a chunk of tasks, in order.

    Consecutive tasks of one model and options run as one chunk of a run
    kept by this process (:meth:`~rockslide.integrate.hybrid._Run.run_chunk`:
    the compiled loops one after the other, each from the run's start, and
    their rows read together); the first chunk of a model and options
    prepares that run for its first task.  Runs are kept for the next
    chunks of the same model and options; two chunks running at once (in
    threads) never share one.  A row's ``wall_time`` is its share of its
    chunk's time, by its steps.
    """
    groups: list[tuple] = []  # (options, consecutive tasks of them), or (the error, its task)
    for task in tasks:
        try:
            key = _options_of(task)
        except Exception as exc:  # a failed run is recorded, never stops a sweep (overrides not JSON, say)
            groups.append((exc, [task]))
            continue
        if groups and groups[-1][0] == key:
            groups[-1][1].append(task)
        else:
            groups.append((key, [task]))
    rows: list[dict] = []
    for key, group in groups:
        rows += [_row(group[0], {}, key, 0.0)] if isinstance(key, Exception) else _run_group(group, key)
    return rows


def _options_of(task: tuple) -> tuple:
    """What a run kept for a task depends on: the model and the run's options (all but the excitation)."""
    name, slide, overrides, _, _, duration, method, rtol, dt, _ = task
    return (name, slide, _overrides_key(overrides), duration, method, rtol, dt)


def _run_group(tasks: list, options: tuple) -> list[dict]:
    """The rows of tasks of one model and options (see :func:`run_points`)."""
    name, slide, overrides, duration, method, rtol, dt = options
    t0 = time.perf_counter()
    try:
        model, columns = _model_of(name, slide, overrides)
    except Exception as exc:  # (the group's model: every run of it fails)
        return [_row(task, {}, exc, 0.0) for task in tasks]
    results: list = [None] * len(tasks)
    excitations: list = [None] * len(tasks)
    for k, task in enumerate(tasks):
        try:
            excitations[k] = Sine(task[4], task[3])
        except Exception as exc:  # a failed run is recorded, never stops a sweep
            results[k] = exc
    todo = [k for k in range(len(tasks)) if results[k] is None]
    try:
        run = _kept(options).pop()
    except IndexError:
        run = None
    while todo and run is None:
        # a run of its own for the first task, then the run of the others
        k = todo.pop(0)
        run, results[k] = _prepared(model, excitations[k], duration, method, rtol, dt)
        run = run if run is not None and run.recyclable() else None
    if todo:
        try:
            chunk = run.run_chunk([excitations[k] for k in todo])
        except Exception:  # (unexpected: the run is not kept, and each task gets a run of its own)
            chunk, run = [None] * len(todo), None
        for k, result in zip(todo, chunk, strict=True):
            # (None: the run could not take it, one of its own)
            results[k] = result if result is not None else _prepared(model, excitations[k], duration, method, rtol, dt)[1]
    if run is not None:
        kept = _kept(options)
        if len(kept) < KEPT_RUNS and run.recyclable():
            run.park()
            kept.append(run)
    failed_seconds = (time.perf_counter() - t0) / len(tasks)  # (a failed run's wall time: an equal share)
    return [
        _row(task, columns, result, failed_seconds if isinstance(result, Exception) else result[2])
        for task, result in zip(tasks, results, strict=True)
    ]


def _row(task: tuple, columns: dict, result, wall: float) -> dict:
    """A task's row: its inputs, the model's columns, the run's summary, events and class (or its
    failure, ``result`` an exception), its options and version, and its ``wall`` time."""
    row = {"frequency": task[3], "amplitude": task[4], "kind": task[9], **columns}
    if isinstance(result, Exception):
        _failed(row, result)
    else:
        s, log, _ = result
        row.update(s)  # (its keys are SUMMARY_KEYS)
        row["events"] = log.json()
        row["class"] = classify(s)
    duration, method, rtol, dt = task[5:9]
    row.update({"duration": duration, "method": method, "rtol": rtol, "dt": dt, "version": __version__})
    row["wall_time"] = wall
    return row


def _prepared(model, exc, duration, method, rtol, dt) -> tuple:
    """A run prepared for ``exc`` and executed: ``(run, (summary, log, seconds))``, or ``(None, the
    exception that ended it)``."""
    t0 = time.perf_counter()
    try:
        run = prepare(model, exc, duration, method=method, rtol=rtol, dt=dt, save_dt=-1.0)
        run.execute()
        summary, log = summary_of(run)
    except Exception as error:  # a failed run is recorded, never stops a sweep
        return None, error
    return run, (summary, log, time.perf_counter() - t0)


def _rocks(row) -> bool:
    return row["class"] in ("rocking", "overturned")


def _overturns(row) -> bool:
    return row["class"] == "overturned"


@dataclass
class MapResult:
    """All runs of a map and the per-frequency thresholds, mixed bands and islands.

    Per frequency: ``{which}_threshold`` (``which`` = ``rocking`` or
    ``overturning``), the lowest amplitude at which the class was seen (the
    grid bracket where it first appears scanned at the tolerance step);
    ``{which}_lower``, the run just below it without the class;
    ``{which}_band``, ``[lowest, highest]`` amplitude between which the
    class changes more than once (``None``: monotone); ``islands``, grid
    amplitudes above the overturning threshold that do not overturn.
    """

    spec: SweepSpec
    rows: list
    thresholds: list

    def dataframe(self):
        import pandas as pd

        return pd.DataFrame(self.rows)

    def runs(self) -> dict:
        """Runs by purpose: ``grid`` (the classification grid) and ``scan`` (what the thresholds cost beyond it)."""
        scan = sum(1 for r in self.rows if r.get("kind") == "refine")
        return {"grid": len(self.rows) - scan, "scan": scan}

    def grid(self) -> np.ndarray:
        """Class index (0 rest, 1 rocking, 2 overturned, -1 failed) per (frequency, amplitude)."""
        index = {key(r["frequency"], r["amplitude"]): r for r in self.rows}
        out = np.full((len(self.spec.frequencies), len(self.spec.amplitudes)), -1, dtype=int)
        for i, f in enumerate(self.spec.frequencies):
            for j, a in enumerate(self.spec.amplitudes):
                r = index.get(key(f, a))
                if r is not None and r["class"] in CLASSES:
                    out[i, j] = CLASSES.index(r["class"])
        return out

    def threshold(self, frequency: float, which: str = "overturning") -> float | None:
        for t in self.thresholds:
            if abs(t["frequency"] - frequency) < 1e-9:
                return t[f"{which}_threshold"]
        raise ParameterError("frequency", frequency, "a frequency of the map")

    def to_json(self) -> list:
        return [dict(t) for t in self.thresholds]


def scan_points(lo: float, hi: float, tol: float) -> list:
    """Amplitudes strictly between ``lo`` and ``hi``, upwards, at a step of at most ``tol``.

    ``lo`` and ``hi`` are grid amplitudes (already run); the step is
    ``(hi - lo) / n`` with the least ``n`` that makes it ``tol`` or less.
    """
    n = max(1, math.ceil((hi - lo) / tol * (1 - 1e-9)))
    return [round(lo + (hi - lo) * j / n, 9) for j in range(1, n)]


def mixed_band(line: list, pred, threshold):
    """``[lowest, highest]`` amplitude of a frequency's runs between which the class changes more than once.

    ``line``: the runs of one frequency by amplitude (grid and scans);
    ``threshold``: the lowest amplitude at which ``pred`` holds.  The band
    runs from it to the highest amplitude at which ``pred`` changes between
    neighbouring runs; ``None`` where the class, once seen, holds at every
    run above (outcomes monotone in the amplitude).
    """
    if threshold is None:
        return None
    line = [r for r in line if r["class"] != "failed"]  # a failed run is no class
    top = None
    for r0, r1 in zip(line, line[1:], strict=False):
        if r1["amplitude"] > threshold + 1e-12 and pred(r0) != pred(r1):
            top = r1["amplitude"]
    return None if top is None else [threshold, top]


def _islands(rows, amps) -> list:
    """Safe islands: grid amplitudes above the first overturning one that rest or rock, as ``[start, end]``.

    A failed run is no class: it is no island, and it ends one.
    """
    islands: list[list[float]] = []
    io = _first(rows, _overturns)
    if io is None:
        return islands
    start: float | None = None
    end = 0.0
    for j in range(io + 1, len(amps)):
        if rows[j]["class"] in ("rest", "rocking"):
            start = amps[j] if start is None else start
            end = amps[j]
        elif start is not None:
            islands.append([start, end])
            start = None
    if start is not None:
        islands.append([start, end])
    return islands


def _first(rows, pred):
    for i, r in enumerate(rows):
        if pred(r):
            return i
    return None


def frequency_amplitude_map(spec: SweepSpec, executor=None, cache: dict | None = None, on_result=None, on_total=None):
    """Run (or complete) a map; returns a :class:`MapResult`.

    ``executor``: an object with ``map_unordered(fn, tasks)`` (default: one
    process).  ``cache``: rows already done, by :func:`key`; they are not run
    again (the new rows are added to it).  ``on_result(row)`` is called as
    each new run completes (a :class:`~rockslide.sweep.executors.Chunked`
    one's ``many(rows)`` with a chunk's rows together) and ``on_total(n)``
    when ``n`` more runs are scheduled.
    """
    caches = None if cache is None else [cache]
    each = None if on_result is None else _of_map_zero(on_result)
    return frequency_amplitude_maps([spec], executor, caches, each, on_total)[0]


def _of_map_zero(on_result):
    """``on_result(row)`` (or a :class:`Chunked` one) as the callback of the rows of map 0 of several."""
    from .executors import Chunked

    def one(_, row):
        on_result(row)

    if isinstance(on_result, Chunked):
        return Chunked(one, lambda items: on_result.many([row for _, row in items]))
    return one


def run_indexed(item: tuple) -> tuple:
    """``(i, run_point(task))`` for ``item = (i, task)``: a run that names the map it belongs to."""
    i, task = item
    return i, run_point(task)


def run_indexed_many(items: list) -> list[tuple]:
    """:func:`run_indexed` of a chunk of items, by :func:`run_points`."""
    rows = run_points([task for _, task in items])
    return [(i, row) for (i, _), row in zip(items, rows, strict=True)]


def frequency_amplitude_maps(specs, executor=None, caches=None, on_result=None, on_total=None) -> list:
    """Run (or complete) several maps together; returns their :class:`MapResult` in order.

    As :func:`frequency_amplitude_map`, with one cache per map (``caches``)
    and ``on_result(i, row)`` for a new run of map ``i`` (a
    :class:`~rockslide.sweep.executors.Chunked` one gets the ``(i, row)`` of
    a chunk's runs together, in its ``many``).  The runs of all
    the maps go to the executor in two rounds, the grids and then the
    threshold scans: the workers stay busy from one map to the next (a
    round waits for its last run).
    """
    from .executors import Chunked, SerialExecutor, chunks_of, deliver

    specs = list(specs)
    executor = executor or SerialExecutor()
    caches = [{} for _ in specs] if caches is None else caches

    def run(points):
        """Run ``points[i]`` (``(f, a, kind)``) of each map ``i`` not in its cache."""
        todo = []
        for i, (spec, cache) in enumerate(zip(specs, caches, strict=True)):
            seen = set()
            for f, a, kind in points[i]:
                k = key(f, a)
                if k not in cache and k not in seen:
                    seen.add(k)
                    todo.append((i, spec.task(k[0], k[1], kind)))
        if on_total and todo:
            on_total(len(todo))
        for done in chunks_of(executor, Chunked(run_indexed, run_indexed_many), todo):
            for i, row in done:
                caches[i][key(row["frequency"], row["amplitude"])] = row
            if on_result:
                deliver(on_result, done, star=True)  # (a Chunked one's: a store writes them at once)

    run([[(f, a, "grid") for f in spec.frequencies for a in spec.amplitudes] for spec in specs])
    plans = [_scan_plan(spec, cache) for spec, cache in zip(specs, caches, strict=True)]
    # the grid interval where a class first appears, scanned at the tolerance step
    # (all intervals of all maps in one round): the lowest amplitude at which it is
    # seen, and whether it changes again inside (outcomes need not be monotone in the
    # amplitude, and a bisection could step over the first one)
    run([[(f, a, "refine") for (f, _), (pts, _) in scans.items() for a in pts] for _, scans in plans])
    return [_map_result(spec, cache, *plan) for spec, cache, plan in zip(specs, caches, plans, strict=True)]


def _scan_plan(spec: SweepSpec, cache: dict):
    """From a map's grid runs: per frequency the grid thresholds and islands, and the intervals to scan.

    Returns ``(result, scans)``: ``result[f]`` the frequency's entries so far,
    ``scans[(f, which)] = (amplitudes to run, predicate)``.
    """
    amps = spec.amplitudes
    scans = {}
    result = {}
    for f in spec.frequencies:
        rows = [cache[key(f, a)] for a in amps]
        res = {"frequency": f}
        for which, pred in (("rocking", _rocks), ("overturning", _overturns)):
            i = _first(rows, pred)
            res[f"{which}_threshold"] = None if i is None else amps[i]
            res[f"{which}_lower"] = None if i is None or i == 0 else amps[i - 1]
            if i is not None and i > 0:
                scans[(f, which)] = (scan_points(amps[i - 1], amps[i], spec.tol), pred)
        res["islands"] = _islands(rows, amps)
        result[f] = res
    return result, scans


def _map_result(spec: SweepSpec, cache: dict, result: dict, scans: dict) -> MapResult:
    """The map once its scans are run: thresholds from the scans, mixed bands from every run of a frequency."""
    for (f, which), (points, pred) in scans.items():
        for a in points:
            if pred(cache[key(f, a)]):
                result[f][f"{which}_threshold"] = a
                break
            result[f][f"{which}_lower"] = a
    # the rows of each frequency's line, gathered in one pass over the runs (by their keys)
    lines: dict = {key(f, 0.0)[0]: [] for f in spec.frequencies}
    for (fk, _), r in cache.items():
        if fk in lines:
            lines[fk].append(r)
    for f in spec.frequencies:
        line = sorted(lines[key(f, 0.0)[0]], key=lambda r: r["amplitude"])
        for which, pred in (("rocking", _rocks), ("overturning", _overturns)):
            result[f][f"{which}_band"] = mixed_band(line, pred, result[f][f"{which}_threshold"])
    rows = sorted(cache.values(), key=lambda r: (r["frequency"], r["amplitude"]))
    return MapResult(spec, rows, [result[f] for f in spec.frequencies])
