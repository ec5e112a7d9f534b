"""Guards: every run ends, and one stopped by a guard says which and when.

A guard stops a run at a count of steps or events or at a wall time; the
run is ``failed``, its message names the guard and the time reached, and
what it computed up to there is kept.  Pausing the loops to check the
guards must not change a run.
"""

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

import rockslide as rs
from rockslide.integrate import guards

SINE = rs.Sine(11.0, 1.2)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_max_steps_stops_at_the_count(nozaki, engine):
    full = rs.simulate(nozaki[True], SINE, 10.0, engine=engine)
    res = rs.simulate(nozaki[True], SINE, 10.0, engine=engine, max_steps=100)
    assert full.status == "completed" and full.stats["n_steps"] > 150
    assert res.status == "failed" and not res.success
    assert "max_steps = 100" in res.message and f"t = {res.t_end:.9g} s" in res.message
    assert res.stats["n_steps"] + res.stats["n_rejected"] == 100
    assert 0.0 < res.t_end < 10.0
    # what it computed is kept: the events up to there, as in the full run
    n = len(res.events)
    assert n > 5
    assert [(e.kind, e.site) for e in res.events] == [(e.kind, e.site) for e in full.events[:n]]
    assert np.allclose([e.t for e in res.events], [e.t for e in full.events[:n]], rtol=0, atol=1e-12)
    assert res.series["t"][-1] == pytest.approx(res.t_end, abs=1e-12)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_max_events_stops_at_the_count(nozaki, engine):
    res = rs.simulate(nozaki[True], SINE, 10.0, engine=engine, max_events=10)
    assert res.status == "failed" and "max_events = 10" in res.message
    # ten located events.  A switch may log more than one row (an impact and a slip onset), or
    # none: a root within the consistency tolerance keeps the state, and is located again at once
    full = rs.simulate(nozaki[True], SINE, 10.0, engine=engine)
    n = len(res.events)
    assert 5 <= n < len(full.events)
    assert [(e.kind, e.site) for e in res.events] == [(e.kind, e.site) for e in full.events[:n]]
    assert np.allclose([e.t for e in res.events], [e.t for e in full.events[:n]], rtol=0, atol=1e-12)
    # it stopped at the switch of its last row, and far before the full run's next one
    assert res.t_end == pytest.approx(res.events[-1].t, abs=1e-9)
    assert full.events[n].t - res.t_end > 1e-3


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_max_wall_ends_a_long_run(block, engine):
    # 1e5 s of shaking is some two million steps: far more than 0.5 s of work
    t0 = time.monotonic()
    res = rs.simulate(block, rs.Sine(3.0, 2.0), 1e5, engine=engine, max_wall=0.5, save_dt=-1)
    wall = time.monotonic() - t0
    assert res.status == "failed" and "max_wall = 0.5 s" in res.message
    assert 0.0 < res.t_end < 1e5
    # the check comes every CHECK_STEPS steps (at most some 0.3 s of work)
    assert wall < 5.0


def test_pausing_for_the_guards_changes_nothing(nozaki, monkeypatch):
    ref = rs.simulate(nozaki[True], SINE, 10.0)
    monkeypatch.setattr(guards, "CHECK_STEPS", 7)
    monkeypatch.setattr(guards, "CHECK_EVENTS", 3)
    for engine in ("compiled", "python"):
        res = rs.simulate(nozaki[True], SINE, 10.0, engine=engine)
        assert res.status == ref.status
        assert [(e.kind, e.site) for e in res.events] == [(e.kind, e.site) for e in ref.events]
        assert np.allclose([e.t for e in res.events], [e.t for e in ref.events], rtol=0, atol=1e-11)
        assert res.stats["n_steps"] == ref.stats["n_steps"]
        assert res.stats["max_abs_theta"] == pytest.approx(ref.stats["max_abs_theta"], abs=1e-12)


def test_fixed_step_default_covers_the_run():
    # the paper's rk4 at 1e-6 s over 10 s is 1e7 steps; the default guard is beyond twice that
    g = guards.Guard.make(fixed_steps=guards.fixed_steps(30.0, 1e-6))
    assert g.max_steps >= 6e7
    assert guards.Guard.make().max_steps == guards.MAX_STEPS


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"max_steps": 0}, "max_steps"),
        ({"max_steps": 2.5}, "max_steps"),
        ({"max_steps": True}, "max_steps"),
        ({"max_steps": "10"}, "max_steps"),
        ({"max_events": -1}, "max_events"),
        ({"max_events": math.nan}, "max_events"),
        ({"max_wall": 0.0}, "max_wall"),
        ({"max_wall": -3}, "max_wall"),
        ({"max_wall": math.nan}, "max_wall"),
    ],
)
def test_bad_guards_are_refused(block, kwargs, name):
    with pytest.raises(rs.ParameterError, match=name):
        rs.simulate(block, SINE, 1.0, **kwargs)


def test_cli_guard(tmp_path):
    cmd = [sys.executable, "-m", "rockslide.cli", "simulate", "--json", "--max-steps", "60"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    # a failed run: status 1, its summary printed
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "failed" and "max_steps = 60" in out["message"]
    bad = subprocess.run([*cmd[:-1], "0.5"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--max-steps" in bad.stderr and "Traceback" not in bad.stderr


def test_each_run_of_a_sweep_chunk_has_its_own_wall_time(monkeypatch):
    # a sweep sets up a chunk's runs before it runs any: each run's max_wall counts from its own loop
    from rockslide.sweep.grid import run_point, run_points

    tasks = [("housner-block", True, {}, 1.0, 2.0 + 0.01 * i, 1.0, "rk4", None, 1e-5, "grid") for i in range(8)]
    run_point(tasks[0])  # compiled
    t0 = time.perf_counter()
    alone = [run_point(t) for t in tasks]
    total = time.perf_counter() - t0
    assert all(r["status"] == "completed" for r in alone)
    # about five runs' time: each run is far inside it, the eight together well beyond it
    monkeypatch.setattr(guards, "MAX_WALL", 0.6 * total)
    rows = run_points(tasks)
    assert [r["status"] for r in rows] == ["completed"] * 8, [r["message"] for r in rows]
    assert [r["max_abs_theta"] for r in rows] == [r["max_abs_theta"] for r in alone]


def test_a_serial_sweep_puts_a_tenth_of_a_second_of_runs_in_a_chunk_at_most():
    from rockslide.sweep.executors import MAX_BATCH, SERIAL_CHUNK_SECONDS, Chunked, SerialExecutor

    chunks = []

    def many(tasks):
        chunks.append(len(tasks))
        time.sleep(0.02 * len(tasks))  # a run of 20 ms each
        return list(tasks)

    out = list(SerialExecutor().map_unordered(Chunked(lambda t: t, many), range(40)))
    assert out == list(range(40))  # every task once, in order
    # chunks grow from one run, doubling at most, to what fits in SERIAL_CHUNK_SECONDS (5 runs of
    # 20 ms or more), and no further
    assert chunks[:2] == [1, 2] and 3 <= max(chunks) <= min(MAX_BATCH, int(SERIAL_CHUNK_SECONDS / 0.02))
    assert sum(chunks) == 40
