"""Sweeps: thresholds, islands, resumable store, executors, failures."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rockslide as rs
from rockslide.io import RunStore
from rockslide.io.store import journal_rows
from rockslide.study import run_map, run_maps
from rockslide.sweep import (
    LocalExecutor,
    SerialExecutor,
    SweepSpec,
    axis,
    classify,
    frequency_amplitude_map,
    key,
    run_point,
)

SPEC = SweepSpec("nozaki2009", False, {}, (0.7, 1.3), axis(5.0, 29.0, 3.0, "amplitude"), tol=0.02)


@pytest.fixture(scope="module")
def serial_map():
    return frequency_amplitude_map(SPEC, SerialExecutor())


def _direct(f, a):
    return classify(rs.simulate(rs.preset("nozaki2009", slide=False), rs.Sine(a, f), 10.0, save_dt=-1).summary())


def test_thresholds_agree_with_direct_runs(serial_map):
    for t in serial_map.thresholds:
        f = t["frequency"]
        for which, yes in (("rocking", ("rocking", "overturned")), ("overturning", ("overturned",))):
            thr, low = t[f"{which}_threshold"], t[f"{which}_lower"]
            assert thr is not None and low is not None
            assert 0 < thr - low <= SPEC.tol + 1e-12
            assert _direct(f, thr) in yes
            # the transition lies within [thr - tol, thr]: above it the class is
            # reached, at the bracket's lower end (>= thr - tol) it is not.  A
            # point further down can still overturn: overturning is not monotonic.
            assert _direct(f, low) not in yes


def test_grid_is_kept_and_islands_are_grid_points_that_do_not_overturn(serial_map):
    grid = serial_map.grid()
    assert grid.shape == (2, len(SPEC.amplitudes)) and (grid >= 0).all()
    for i, t in enumerate(serial_map.thresholds):
        first = next(j for j, c in enumerate(grid[i]) if c == 2)
        expected = [a for j, a in enumerate(SPEC.amplitudes) if j > first and grid[i, j] != 2]
        listed = [a for a in SPEC.amplitudes if any(lo <= a <= hi for lo, hi in t["islands"])]
        assert listed == expected
    # the static uplift limit g x0 / y0 bounds the rocking threshold from below
    for t in serial_map.thresholds:
        assert t["rocking_threshold"] >= 9.81 * 0.7 / 1.2 - 1e-9


def test_local_processes_and_dask_give_identical_results(serial_map):
    ex = LocalExecutor(workers=2)
    try:
        local = frequency_amplitude_map(SPEC, ex)
    finally:
        ex.close()
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0") as cl:
        with Client(cl) as client:
            dask = run_map(SPEC, scheduler=client)
            dask_addr = run_map(SPEC, scheduler=cl.scheduler_address)
    for other in (local, dask, dask_addr):
        assert other.thresholds == serial_map.thresholds
        a = {(r["frequency"], r["amplitude"]): r for r in serial_map.rows}
        b = {(r["frequency"], r["amplitude"]): r for r in other.rows}
        assert a.keys() == b.keys()
        for k in a:
            assert a[k]["class"] == b[k]["class"]
            for col in ("t_rock", "t_overturn", "t_first_slip", "max_abs_theta"):
                if a[k][col] is None:
                    assert b[k][col] is None
                else:
                    assert abs(a[k][col] - b[k][col]) <= 1e-12


def test_a_failed_run_is_recorded_and_the_sweep_goes_on(monkeypatch):
    row = run_point(("housner-block", True, {"b": -1.0}, 1.0, 5.0, 1.0, "adaptive", None, None, "grid"))
    assert row["status"] == "failed" and row["class"] == "failed" and "b" in row["message"]
    import rockslide.sweep.grid as grid
    from rockslide.integrate import hybrid, loop

    real_prepare, real_summarize = grid.prepare, hybrid.summarize
    summaries = []

    def flaky_prepare(model, exc, *a, **k):
        # the run prepared for a chunk's first task fails: the next task's run takes the chunk
        if abs(exc.amplitude - 5.0) < 1e-9:
            raise RuntimeError("injected failure in the set-up")
        return real_prepare(model, exc, *a, **k)

    class FlakySine(rs.Sine):
        def pack(self, duration):
            # an excitation the chunk's run cannot take
            if abs(self.amplitude - 11.0) < 1e-9:
                raise RuntimeError("injected failure in the excitation")
            return super().pack(duration)

    def flaky_summarize(*args):
        # the third summary read (the chunk's second run; the first is the prepared run's)
        summaries.append(args)
        if len(summaries) == 3:
            raise RuntimeError("injected failure in the reading")
        return real_summarize(*args)

    monkeypatch.setattr(grid, "prepare", flaky_prepare)
    monkeypatch.setattr(grid, "Sine", FlakySine)
    monkeypatch.setattr(hybrid, "summarize", flaky_summarize)
    monkeypatch.setattr(grid, "_KEPT", {})
    amplitudes = (5.0, 8.0, 11.0, 14.0, 17.0)
    rows = grid.run_points([("nozaki2009", False, {}, 0.5, a, 10.0, "adaptive", None, None, "grid") for a in amplitudes])
    assert [r["amplitude"] for r in rows] == list(amplitudes)
    for r, what in zip(rows[::2], ("set-up", "excitation", "reading"), strict=True):
        assert r["status"] == "failed" and r["class"] == "failed" and r["events"] == "[]"
        assert r["message"] == f"RuntimeError: injected failure in the {what}"
    monkeypatch.setattr(hybrid, "summarize", real_summarize)
    for r in rows[1::2]:
        res = rs.simulate(rs.preset("nozaki2009", slide=False), rs.Sine(r["amplitude"], 0.5), 10.0, save_dt=-1.0)
        assert {k: r[k] for k in res.summary(events=False)} == res.summary(events=False)
        assert r["events"] == res.events_json() and r["class"] in ("rocking", "overturned")
    # a task whose options cannot be read (overrides that are not JSON) is a failed row of its own,
    # and a chunk whose compiled call fails unexpectedly leaves each of its tasks a run of its own
    monkeypatch.setattr(grid, "prepare", real_prepare)
    monkeypatch.setattr(grid, "Sine", rs.Sine)

    def broken(*args):
        raise RuntimeError("injected failure in the chunk")

    monkeypatch.setattr(loop, "run_chunk", broken)
    tasks = [("nozaki2009", False, {}, 0.5, a, 10.0, "adaptive", None, None, "grid") for a in (8.0, 14.0)]
    bad = ("nozaki2009", False, {"mu": object()}, 0.5, 9.0, 10.0, "adaptive", None, None, "grid")
    again = grid.run_points([tasks[0], bad, *tasks, tasks[1]])
    assert again[1]["status"] == "failed" and "not JSON serializable" in again[1]["message"]
    for r, want in zip([again[0], *again[2:]], [rows[1], rows[1], rows[3], rows[3]], strict=True):
        assert {k: v for k, v in r.items() if k != "wall_time"} == {k: v for k, v in want.items() if k != "wall_time"}


def test_maps_run_together_equal_maps_run_alone_each_in_its_store(tmp_path):
    # the same frequencies and amplitudes for two models: each run must reach its own map and store
    specs = [SweepSpec("nozaki2009", slide, {}, (1.2,), axis(5.0, 14.0, 3.0, "amplitude"), tol=0.5) for slide in (False, True)]
    outs = [tmp_path / "no-slide.parquet", tmp_path / "slide.parquet"]
    together = run_maps(specs, outs, workers=2)
    for spec, out, res in zip(specs, outs, together, strict=True):
        alone = frequency_amplitude_map(spec, SerialExecutor())
        assert res.thresholds == alone.thresholds
        assert [(r["amplitude"], r["class"], r["t_overturn"], r["n_steps"]) for r in res.rows] == [
            (r["amplitude"], r["class"], r["t_overturn"], r["n_steps"]) for r in alone.rows
        ]
        df = pd.read_parquet(out)
        assert len(df) == len(alone.rows) and set(df["model_slide"]) == {spec.slide}
    # the slide and no-slide models part somewhere on this line, or the test shows nothing
    classes = [[r["class"] for r in res.rows] for res in together]
    assert classes[0] != classes[1] or together[0].thresholds != together[1].thresholds


def test_store_refuses_other_inputs_unless_overwrite(tmp_path):
    out = tmp_path / "m.parquet"
    spec = SweepSpec("nozaki2009", True, {}, (1.0,), axis(5.0, 8.0, 1.0, "amplitude"), tol=0.5)
    run_map(spec, out)
    other = SweepSpec("nozaki2009", True, {}, (1.0,), axis(5.0, 8.0, 0.5, "amplitude"), tol=0.5)
    with pytest.raises(rs.ParameterError, match="amplitudes"):
        run_map(other, out)
    res = run_map(other, out, overwrite=True)
    df = pd.read_parquet(out)
    assert len(df) == len(res.rows) and df["version"].iloc[0] == rs.__version__
    for col in ("frequency", "amplitude", "model_mu0", "model_impact", "duration", "method", "status", "t_rock",
                "t_overturn", "max_constraint_residual", "class", "events"):  # fmt: skip
        assert col in df.columns


def _cli_map(out, *extra):
    return [sys.executable, "-m", "rockslide.cli", "map", "--model", "slide", "--fmin", "0.6", "--fmax", "1.4",
            "--fstep", "0.2", "--amin", "5", "--amax", "25", "--astep", "0.5", "--tol", "0.05", "--workers", "1",
            "--out", str(out), *extra]  # fmt: skip


def test_killed_sweep_resumes_with_every_point_once(tmp_path):
    out = tmp_path / "killed.parquet"
    log = tmp_path / "stderr.txt"
    with open(log, "wb") as err:
        proc = subprocess.Popen(_cli_map(out, "--quiet"), stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if len(journal_rows(out)) >= 40:
            break
        if proc.poll() is not None:
            pytest.fail("the sweep ended before it could be killed: " + log.read_text())
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = RunStore.read(out)
    assert 40 <= len(before) < 5 * 41
    done = subprocess.run(_cli_map(out, "--json"), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    thresholds = json.loads(done.stdout)
    assert [t["frequency"] for t in thresholds] == [0.6, 0.8, 1.0, 1.2, 1.4]
    df = pd.read_parquet(out)
    keys = list(zip(df["frequency"].round(9), df["amplitude"].round(9), strict=True))
    assert len(keys) == len(set(keys))  # every point exactly once
    grid = {(round(f, 9), round(a, 9)) for f in axis(0.6, 1.4, 0.2, "f") for a in axis(5, 25, 0.5, "a")}
    assert grid <= set(keys)
    after = {(round(r["frequency"], 9), round(r["amplitude"], 9)): r for r in df.to_dict("records")}
    for r in before:
        new = after[(round(r["frequency"], 9), round(r["amplitude"], 9))]
        for k, v in r.items():
            w = new[k]
            if isinstance(v, float) and math.isnan(v) or v is None:
                assert w is None or (isinstance(w, float) and math.isnan(w)), k
            else:
                assert w == v, k
    # a clean restart has nothing left to run
    again = subprocess.run(_cli_map(out), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "0/0 runs" in again.stdout


def test_progress_lines_when_not_a_terminal(tmp_path):
    proc = subprocess.run(_cli_map(tmp_path / "p.parquet")[:-2] + ["--fmax", "0.6"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0
    assert "runs/s" in proc.stdout and "done after" in proc.stdout
    quiet = subprocess.run(_cli_map(tmp_path / "q.parquet", "--quiet", "--fmax", "0.6"), capture_output=True, text=True, timeout=600)
    assert quiet.returncode == 0 and quiet.stdout == ""


def test_batches_cover_every_task_once_in_order_and_stay_small():
    from rockslide.sweep.executors import MAX_BATCH, batches

    for n, workers in ((0, 2), (1, 2), (15, 2), (1000, 2), (1000, 64), (37, 1)):
        tasks = list(range(n))
        chunks = batches(tasks, workers)
        assert [t for c in chunks for t in c] == tasks
        assert all(1 <= len(c) <= MAX_BATCH for c in chunks)
        if n >= 8 * workers * MAX_BATCH:
            assert max(len(c) for c in chunks) == MAX_BATCH  # large sweeps send full chunks


def test_a_store_of_another_integrator_revision_is_not_resumed(tmp_path, monkeypatch):
    # its runs would mix two integrators' last digits (single points near a threshold differ)
    from rockslide import study

    out = tmp_path / "m.parquet"
    spec = SweepSpec("nozaki2009", True, {}, (1.0,), axis(5.0, 7.0, 1.0, "amplitude"), tol=0.5)
    first = run_map(spec, out)
    assert len(run_map(spec, out).rows) == len(first.rows)  # the same revision resumes
    monkeypatch.setattr(study, "NUMERICS", study.NUMERICS + 1)
    with pytest.raises(rs.ParameterError, match="numerics"):
        run_map(spec, out)
    assert len(run_map(spec, out, overwrite=True).rows) == len(first.rows)


def _result_with(events):
    """A Result holding ``events`` alone (what events_json reads)."""
    from rockslide.integrate.result import Result

    return Result("completed", "", 0.0, {}, events, {})


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e16, 0.1]),
            st.sampled_from(["impact", "uplift", "slip-onset", "overturn"]) | st.text(max_size=6),
            st.none() | st.sampled_from(["A", "B"]) | st.text(max_size=4),
        ),
        max_size=30,
    )
)
def test_events_text_of_a_row_is_what_json_writes(entries):
    """A sweep row's events text, made from a pattern per kind and site, is json.dumps's text to the byte
    (quotes, backslashes, % and non-ASCII in the names; negative zero, subnormal, large and non-finite times)."""
    from rockslide.integrate.eventlog import EventLog
    from rockslide.integrate.result import Event

    events = [Event(t, kind, site) for t, kind, site in entries]
    expected = json.dumps([{"t": t, "kind": kind, "site": site} for t, kind, site in entries])
    assert _result_with(events).events_json() == expected
    # a sweep's row: the text made in the log's digest call
    with_text = EventLog.of(events, text=True)
    assert with_text.json() == expected and np.array_equal(with_text._found, EventLog.of(events)._found, equal_nan=True)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=False, width=32),
            st.sampled_from(["impact", "uplift", "slip-onset", "overturn", "rocking", "no-such-kind"]),
            st.none() | st.floats(min_value=0.0, max_value=1e6, allow_nan=False) | st.just(math.nan),
        ),
        max_size=30,
    )
)
def test_a_summary_reads_the_event_log_as_a_scan_of_the_events_would(entries):
    """First times, counts and the impacts' energy of the log equal a plain scan of the Event tuples
    (a NaN time is a first time as any other; a NaN energy makes the sum NaN; None adds nothing)."""
    from rockslide.integrate.result import Event, EventLog

    events = [Event(t, kind, "A", energy_lost=lost) for t, kind, lost in entries]
    log = EventLog.of(events)
    for kind in ("impact", "uplift", "slip-onset", "overturn", "rocking", "seated", "no-such-kind", "never"):
        times = [e.t for e in events if e.kind == kind]
        first = log.first(kind)
        assert (first is None) == (not times)
        if times:
            assert first == times[0] or (math.isnan(first) and math.isnan(times[0]))
        assert log.count(kind) == len(times)
    total = 0.0
    for e in events:
        if e.kind == "impact" and e.energy_lost is not None:
            total += e.energy_lost
    assert log.impact_energy() == total or (math.isnan(total) and math.isnan(log.impact_energy()))


def test_event_rows_with_a_kind_or_site_outside_their_names_are_refused():
    from rockslide.integrate import loop
    from rockslide.integrate.result import EventRows

    for kind, site in ((1e9, 0), (math.nan, 0), (-1, 0), (len(loop.KINDS), 0), (1, 2), (1, -2), (1, math.nan)):
        rows = np.full((2, loop.LG_WIDTH), math.nan)
        rows[:, loop.LG_T] = (0.5, 1.0)
        rows[0, loop.LG_KIND], rows[0, loop.LG_SITE] = loop.K_UPLIFT, 0
        rows[1, loop.LG_KIND], rows[1, loop.LG_SITE] = kind, site
        with pytest.raises(ValueError, match="event row 1"):
            EventRows(rows, ("A", "B")).log()


def test_the_compiled_loops_rows_give_the_log_of_their_events():
    # the log read from the rows at once is that of the Event tuples made from them
    r = rs.simulate(rs.preset("housner-block", impact="housner"), rs.Sine(5.9, 1.5), 10.0, save_dt=-1.0)
    from rockslide.integrate.result import EventLog, EventRows

    assert isinstance(r.make_events, EventRows) and "events" not in r.__dict__
    direct = r.event_log
    assert direct.count("impact") > 300
    made = EventLog.of(r.events)
    assert direct.as_dicts() == made.as_dicts() == [{"t": e.t, "kind": e.kind, "site": e.site} for e in r.events]
    for kind in set(e.kind for e in r.events) | {"seated", "no-such-kind"}:
        times = [e.t for e in r.events if e.kind == kind]
        assert direct.first(kind) == made.first(kind) == (times[0] if times else None)
        assert direct.count(kind) == made.count(kind) == len(times)
    # (an event other than an impact has no energy: None in the tuple, NaN in the rows)
    total = 0.0
    for e in r.events:
        if e.kind == "impact":
            total += e.energy_lost
    assert direct.impact_energy() == made.impact_energy() == total > 0.0
    assert direct.json() == made.json() == json.dumps(direct.as_dicts())


def test_events_text_of_real_runs_is_their_summary_as_json():
    for model, exc in (
        (rs.preset("housner-block", impact="housner"), rs.Sine(5.9, 1.5)),  # hundreds of impacts
        (rs.preset("nozaki2009", slide=True), rs.Sine(11.0, 1.2)),
    ):
        r = rs.simulate(model, exc, 10.0, save_dt=-1.0)
        assert len(r.events) > 40
        assert r.events_json() == json.dumps(r.summary()["events"])
        # (a sweep's row takes the summary without its events list, and the events as this text)
        assert r.summary(events=False) == {k: v for k, v in r.summary().items() if k != "events"}


def test_forking_workers_freezes_the_collectors_objects_only_while_it_forks():
    import gc
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from rockslide._procs import frozen_for_fork

    assert gc.get_freeze_count() == 0
    with frozen_for_fork(), ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) as pool:
        assert pool.submit(gc.get_freeze_count).result() > 0  # the worker forked with them frozen
    assert gc.get_freeze_count() == 0  # unfrozen after
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        with frozen_for_fork():
            pass
        assert gc.get_freeze_count() >= frozen  # frozen before: left frozen
    finally:
        gc.unfreeze()


def test_a_sweep_row_is_the_summary_of_simulate_with_its_defaults():
    # a sweep prepares its runs apart from simulate (hybrid.prepare), with simulate's defaults
    from rockslide.integrate.hybrid import prepare
    from rockslide.sweep.grid import run_points

    tasks = [("nozaki2009", slide, {}, f, a, 10.0, "adaptive", None, None, "grid") for slide, f, a in
             ((True, 1.2, 11.0), (False, 1.2, 11.0), (True, 0.5, 7.0))]  # fmt: skip
    for task, row in zip(tasks, run_points(tasks), strict=True):
        res = rs.simulate(rs.preset("nozaki2009", slide=task[1]), rs.Sine(task[4], task[3]), 10.0, save_dt=-1.0)
        assert {k: row[k] for k in res.summary(events=False)} == res.summary(events=False)
        assert row["events"] == res.events_json()
    with pytest.raises(TypeError, match="rtoll"):
        prepare(rs.preset("nozaki2009"), rs.Sine(11.0, 1.2), 1.0, rtoll=1e-9)


def test_runs_kept_for_the_next_chunks_give_the_rows_of_runs_prepared_anew(monkeypatch):
    # a chunk's runs of one model and options run in one kept run, each from its start, and the
    # next chunks of the same model and options run in it again: their rows are those of runs
    # prepared for them, whatever ran in the kept run before (an overturning, a log filled and
    # emptied in pauses, which the run's own loop goes on with, another excitation's frequency)
    import rockslide.sweep.grid as grid
    from rockslide.integrate import hybrid, loop

    monkeypatch.setattr(hybrid, "LOG_ROWS", loop.LOG_MARGIN + 6)  # (the log fills and is flushed in pauses)
    points = [(True, 1.2, 11.0), (True, 0.5, 11.0), (False, 1.2, 11.0), (True, 0.3, 25.0), (False, 0.5, 7.0),
              (True, 1.5, 5.0), (False, 0.9, 30.0), (True, 0.7, 14.0)]  # fmt: skip
    tasks = [("nozaki2009", slide, {}, f, a, 10.0, "adaptive", None, None, "grid") for slide, f, a in points]

    def rows(chunks):
        out = [row for chunk in chunks for row in grid.run_points(chunk)]
        return sorted(({k: v for k, v in r.items() if k != "wall_time"} for r in out), key=lambda r: (r["model_slide"], r["frequency"]))

    monkeypatch.setattr(grid, "_KEPT", {})
    monkeypatch.setattr(grid, "KEPT_RUNS", 0)
    fresh = rows([[task] for task in tasks])  # (each a run prepared for it)
    assert not any(grid._KEPT.values())
    monkeypatch.setattr(grid, "KEPT_RUNS", 64)
    taken_over = []
    real_take_over = hybrid._Run._take_over

    def take_over(run, exc, *args):
        taken_over.append(exc.amplitude)
        return real_take_over(run, exc, *args)

    monkeypatch.setattr(hybrid._Run, "_take_over", take_over)
    by_model = sorted(tasks, key=lambda t: t[1])
    first = rows([by_model[:5], by_model[5:]])  # (the first chunk has both models, each run in a chunk)
    kept = grid._KEPT[("nozaki2009", True, "{}", 10.0, "adaptive", None, None)]
    assert len(kept) == 1 and len(grid._KEPT[("nozaki2009", False, "{}", 10.0, "adaptive", None, None)]) == 1
    assert all(not r.log_rows and not r.rows for r in kept)  # (a kept run holds its arrays only)
    # in the kept runs, in other orders, with room for one full log in a chunk's buffers (read and
    # emptied between runs: loop.CHUNK_FULL)
    monkeypatch.setattr(hybrid, "CHUNK_LOGS", 1)
    for run in (*kept, *grid._KEPT[("nozaki2009", False, "{}", 10.0, "adaptive", None, None)]):
        del run._chunk_logs
    reads = []
    real_read = hybrid._Run._read_chunk
    monkeypatch.setattr(hybrid._Run, "_read_chunk", lambda run, ch, *a: reads.append(a[-2:]) or real_read(run, ch, *a))
    again = rows([tasks[::-1], by_model[1::2], by_model[::2]])
    assert any(start > 0 for start, _ in reads)  # (read in parts)
    assert len(kept) == 1
    assert {r["class"] for r in fresh} == {"rest", "rocking", "overturned"} and max(r["n_impacts"] for r in fresh) > 20
    assert first == fresh
    assert again == sorted(fresh + fresh, key=lambda r: (r["model_slide"], r["frequency"]))
    assert len(taken_over) >= 2  # (runs the compiled chunk left to their run's loop at a full log)


def test_a_chunk_gives_the_excitations_it_does_not_take_to_its_caller_or_to_recycle_and_never_stalls(monkeypatch):
    # in a chunk's run: a record (sampled: another default method) is left to the caller (None), a
    # pulse (another kind, the same method) is run by recycle, the sines by the compiled chunk;
    # buffers asked for no room at all still hold one full log (else no run would start)
    import rockslide.sweep.grid as grid
    from rockslide.integrate import hybrid

    model = rs.preset("housner-block")
    run = hybrid.prepare(model, rs.Sine(3.0, 1.0), 4.0, save_dt=-1.0)
    run.execute()
    monkeypatch.setattr(hybrid, "CHUNK_LOGS", 0)
    t = np.arange(0.0, 4.0, 0.01)
    excitations = [rs.Sine(4.0, 1.0), rs.Record(t, 3.0 * np.sin(2 * np.pi * t)), rs.Pulse("one-sine", 4.0, 1.0), rs.Sine(5.0, 1.0)]
    out = run.run_chunk(excitations)
    assert out[1] is None
    for exc, got in zip(excitations[::2] + excitations[3:], (out[0], out[2], out[3]), strict=True):
        res = rs.simulate(model, exc, 4.0, save_dt=-1.0)
        assert got[0] == res.summary(events=False) and got[1].json() == res.events_json()
    rows = grid.run_points([("housner-block", True, {}, 1.0, a, 4.0, "adaptive", None, None, "grid") for a in (3.0, 4.0, 5.0)])
    assert [r["status"] for r in rows] == ["completed"] * 3


def test_a_run_is_recycled_only_as_a_compiled_run_that_saves_no_states_started_inside_its_tipping_angle():
    from rockslide.integrate.hybrid import prepare, result_of

    model, sine = rs.preset("nozaki2009"), rs.Sine(11.0, 1.2)
    run = prepare(model, sine, 2.0, save_dt=-1.0)
    run.execute()
    run.recycle(rs.Sine(9.0, 0.8))  # from its start again, under the other excitation
    assert run.outcome is None and run.exc.amplitude == 9.0 and not run.log_rows
    run.execute()
    other = rs.simulate(model, rs.Sine(9.0, 0.8), 2.0, save_dt=-1.0)
    assert result_of(run).summary() == other.summary()
    tilted = prepare(model, sine, 2.0, save_dt=-1.0, theta0=0.1, omega0=-0.2)  # (a start of its own, kept)
    tilted.execute()
    tilted.recycle(rs.Sine(9.0, 0.8))
    tilted.execute()
    assert result_of(tilted).summary() == rs.simulate(model, rs.Sine(9.0, 0.8), 2.0, save_dt=-1.0, theta0=0.1, omega0=-0.2).summary()
    for other in (
        prepare(model, sine, 2.0),  # it saves states
        prepare(model, sine, 2.0, save_dt=-1.0, engine="python"),
        prepare(model, sine, 2.0, save_dt=-1.0, theta0=0.8, overturned_start=True),  # overturned at t = 0
    ):
        assert not other.recyclable()
        with pytest.raises(ValueError, match="recycle"):
            other.recycle(sine)
    record = rs.Record(np.linspace(0.0, 1.0, 201), np.zeros(201))  # sampled: the default method is another
    with pytest.raises(ValueError, match="default adaptive method"):
        run.recycle(record)
    # an excitation the fixed step cannot resolve is refused before anything changes
    fixed = prepare(model, rs.Sine(20.0, 1.5), 2.0, method="rk4", dt=1e-3, save_dt=-1.0)
    fixed.execute()
    before = result_of(fixed).summary()
    with pytest.raises(rs.ParameterError, match="dt"):
        fixed.recycle(rs.Sine(5.0, 100.0))
    assert fixed.exc.frequency == 1.5 and fixed.recyclable() and result_of(fixed).summary() == before
    fixed.recycle(rs.Sine(5.0, 1.0))
    fixed.execute()
    assert result_of(fixed).summary() == rs.simulate(model, rs.Sine(5.0, 1.0), 2.0, method="rk4", dt=1e-3, save_dt=-1.0).summary()


def test_a_stored_sweep_takes_rows_one_by_one_as_well_as_a_chunks_together(tmp_path):
    # run_stored's callback stores a row given by itself (on_result(row)) and a chunk's (its many)
    from rockslide.study import run_stored

    def run(executor, cache, on_result, add_total):
        add_total(3)
        on_result({"frequency": 1.0, "amplitude": 1.0, "x": 1.5})
        on_result.many([{"frequency": 1.0, "amplitude": a, "x": 2.5} for a in (2.0, 3.0)])
        return "ran"

    out = tmp_path / "s.parquet"
    assert run_stored({"s": 1}, out, ("frequency", "amplitude"), lambda r: key(r["frequency"], r["amplitude"]), run, "serial") == "ran"
    assert RunStore.read(out) == [{"frequency": 1.0, "amplitude": a, "x": x} for a, x in ((1.0, 1.5), (2.0, 2.5), (3.0, 2.5))]


def test_a_sweep_runs_events_are_read_by_its_loop_as_it_ends_as_a_log_made_of_its_rows_would_be(monkeypatch):
    # a run that saves no states has its events' digest and text made by the compiled loop as it
    # ends (loop.Log); the log is the one made of its rows afterwards, and a run whose log was
    # emptied in a pause (the loop saw its last rows only), or that saves states, is read as before
    from rockslide.integrate import hybrid, loop
    from rockslide.integrate.eventlog import KINDS, EventLog

    model = rs.preset("nozaki2009")
    for sine in (rs.Sine(11.0, 1.2), rs.Sine(7.0, 0.5), rs.Sine(0.5, 1.0)):  # rocking, overturning, rest
        run = hybrid.prepare(model, sine, 10.0, save_dt=-1.0)
        run.execute()
        events = run.make_events()
        read = events.read
        assert read is not None
        rows = events.rows if run.log_rows else np.zeros((0, loop.LG_WIDTH))
        made = EventLog(rows, KINDS, (*run.site_names, None), text=True)
        assert read.json() == made.json() == rs.simulate(model, sine, 10.0).events_json()
        assert np.array_equal(read._found, made._found, equal_nan=True)
        assert hybrid.summary_of(run)[0] == rs.simulate(model, sine, 10.0).summary(events=False)
    assert read.json() == "[]"  # (the last: at rest, no events)
    saving = hybrid.prepare(model, rs.Sine(11.0, 1.2), 10.0)
    saving.execute()
    assert saving.make_events().read is None
    monkeypatch.setattr(hybrid, "LOG_ROWS", loop.LOG_MARGIN + 6)
    paused = hybrid.prepare(model, rs.Sine(11.0, 1.2), 10.0, save_dt=-1.0)
    paused.execute()
    assert len(paused.log_rows) > 1 and paused.make_events().read is None
    assert paused.lg.read[0] == loop.EMPTIED  # (its loop read nothing at the end: only the last rows were left)
    assert hybrid.summary_of(paused)[1].json() == rs.simulate(model, rs.Sine(11.0, 1.2), 10.0).events_json()
