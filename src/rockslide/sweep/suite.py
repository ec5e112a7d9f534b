"""A suite of ground-motion records times intensity levels (the runs of a fragility analysis)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from .._version import __version__
from ..errors import ParameterError, check_positive

MEASURES = ("pga", "scale")


def record_files(paths) -> list[str]:
    """Record files from files and folders (``.AT2``, ``.txt``, ``.csv`` in a folder), sorted, absolute."""
    out = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix.lower() in (".at2", ".txt", ".csv"))
            if not found:
                raise ParameterError("--records", str(p), "a folder with .AT2, .txt or .csv record files")
            out += [str(q.resolve()) for q in found]
        elif p.is_file():
            out.append(str(p.resolve()))
        else:
            raise ParameterError("--records", str(p), "existing record files or folders")
    if not out:
        raise ParameterError("--records", list(map(str, paths)), "at least one record")
    names = [Path(q).name for q in out]
    if len(set(names)) != len(names):
        raise ParameterError("--records", "two records with the same file name", "records with distinct names")
    return out


@dataclass(frozen=True)
class SuiteSpec:
    """Every record of ``records`` at every level of ``levels``.

    ``measure``: ``"pga"`` (each record scaled to the level, m/s^2) or
    ``"scale"`` (the level is a factor on the record).  ``duration``: run
    length (default: each record's length plus 5 s).  ``units``: of the
    record files (``None``: each format's default).
    """

    preset: str
    slide: bool
    overrides: dict
    records: tuple
    levels: tuple
    measure: str = "pga"
    duration: float | None = None
    units: str | None = None
    method: str = "adaptive"

    def __post_init__(self):
        if self.measure not in MEASURES:
            raise ParameterError("measure", self.measure, "pga or scale")
        if not self.levels:
            raise ParameterError("levels", self.levels, "at least one intensity level")
        for v in self.levels:
            check_positive("--pga" if self.measure == "pga" else "--scale", v)
        if self.duration is not None:
            check_positive("duration", self.duration)

    def inputs(self) -> dict:
        """What identifies the suite's results (a store refuses other inputs)."""
        return {
            "kind": "fragility", "preset": self.preset, "slide": self.slide, "overrides": dict(self.overrides),
            "records": [Path(r).name for r in self.records], "levels": list(self.levels), "measure": self.measure,
            "duration": self.duration, "units": self.units, "method": self.method,
        }  # fmt: skip

    def tasks(self) -> list[tuple]:
        return [
            (self.preset, self.slide, dict(self.overrides), r, float(lv), self.measure, self.duration, self.units,
             self.method)
            for r in self.records for lv in self.levels
        ]  # fmt: skip


def suite_key(record: str, level: float) -> tuple[str, float]:
    return (Path(record).name, round(float(level), 9))


@lru_cache(maxsize=64)
def _read(path, units):
    from ..excitation import Record

    return Record.read(path, units=units)


def run_record_point(task: tuple) -> dict:
    """One run of a suite: a plain dict row; exception-safe, so any executor can ship it."""
    from ..integrate import simulate
    from ..integrate.result import SUMMARY_KEYS
    from ..model import preset

    name, slide, overrides, path, level, measure, duration, units, method = task
    row = {"record": Path(path).name, "level": level, "measure": measure}
    t0 = time.perf_counter()
    try:
        rec = _read(path, units)
        rec = rec.scaled(pga=level) if measure == "pga" else rec.scaled(level)
        model = preset(name, slide=slide, **overrides)
        T = rec.t[-1] + 5.0 if duration is None else duration
        res = simulate(model, rec, T, method=method, save_dt=-1.0)
        s = res.summary(events=False)  # (its keys are SUMMARY_KEYS)
        row["pga"] = rec.pga
        row.update(s)
        row["alpha"] = tipping_angle(model)
    except Exception as exc:  # a failed run is recorded, never stops a suite
        row.update({"pga": math.nan, "alpha": math.nan})
        row.update({k: None for k in SUMMARY_KEYS})
        row["status"] = "failed"
        row["message"] = f"{type(exc).__name__}: {exc}"
    row["version"] = __version__
    row["wall_time"] = time.perf_counter() - t0
    return row


def tipping_angle(model) -> float:
    """Smallest static tipping angle of the seated body (rad): G over a contact point."""
    from .spectrum import rocking_parameters

    return rocking_parameters(model)[1]


@dataclass
class SuiteResult:
    spec: SuiteSpec
    rows: list = field(default_factory=list)

    def dataframe(self):
        import pandas as pd

        return pd.DataFrame(self.rows)


def run_suite(spec: SuiteSpec, executor, cache=None, on_result=None, add_total=None) -> SuiteResult:
    """Every (record, level) of the suite: those in ``cache`` are reused, the others run."""
    from .executors import run_missing

    tasks = spec.tasks()
    rows = run_missing(tasks, lambda t: suite_key(t[3], t[4]), run_record_point, executor, cache, on_result, add_total)
    order = {suite_key(t[3], t[4]): i for i, t in enumerate(tasks)}
    rows.sort(key=lambda r: order.get(suite_key(r["record"], r["level"]), 0))
    return SuiteResult(spec, rows)
