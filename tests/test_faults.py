"""Faults injected into real sweeps: workers killed by their PID, the sweep
killed or stopped with Ctrl-C, a Dask cluster that loses its workers or its
scheduler, a scheduler address that never answers.

Whatever happens, the rows finished are kept, the sweep ends with one clean
line (never a traceback, never a hang), and the same command resumes.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from rockslide.io import RunStore
from rockslide.io.store import journal_rows
from rockslide.sweep import axis

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc for worker PIDs")


def _map_cmd(out, *extra, fmax="1.2"):
    return [sys.executable, "-m", "rockslide.cli", "map", "--model", "slide", "--fmin", "0.6", "--fmax", fmax,
            "--fstep", "0.2", "--amin", "5", "--amax", "25", "--astep", "0.5", "--tol", "0.05",
            "--out", str(out), *extra]  # fmt: skip


def _children(pid):
    """PIDs of the worker processes of ``pid`` (its children running the same command line)."""
    try:
        me = Path(f"/proc/{pid}/cmdline").read_bytes()
        kids = []
        for task in Path(f"/proc/{pid}/task").iterdir():
            kids += [int(k) for k in (task / "children").read_text().split()]
    except FileNotFoundError:
        return []
    return [k for k in kids if _cmdline(k) == me]


def _cmdline(pid):
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except FileNotFoundError:
        return b""


def _gone(pid):
    """The process has ended (a zombie left to a parent that does not reap it counts as ended)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in status or "State:\tX" in status


def _wait_rows(proc, out, n, timeout=120):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rows = len(journal_rows(out))
        if rows >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended (status {proc.returncode}) before the fault: {proc.stderr.read()}")
        time.sleep(0.02)
    pytest.fail("the sweep wrote too few rows")


def _workers(proc, n, timeout=30):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        kids = _children(proc.pid)
        if len(kids) >= n:
            return kids
        time.sleep(0.05)
    pytest.fail(f"expected {n} worker processes, found {_children(proc.pid)}")


def _keys(path):
    return [(round(r["frequency"], 9), round(r["amplitude"], 9)) for r in RunStore.read(path)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The same map run without faults: its thresholds."""
    out = tmp_path_factory.mktemp("ref") / "ref.parquet"
    proc = subprocess.run(_map_cmd(out, "--json", "--quiet", "--workers", "2"), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_a_killed_local_worker_is_replaced_and_its_runs_done_again(tmp_path, reference):
    out = tmp_path / "m.parquet"
    proc = subprocess.Popen(_map_cmd(out, "--json", "--quiet", "--workers", "2"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    _wait_rows(proc, out, 20)
    victim = _workers(proc, 2)[0]
    os.kill(victim, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert json.loads(stdout) == reference
    keys = _keys(out)
    assert len(keys) == len(set(keys))  # every point once, the lost chunk's included
    grid = {(round(f, 9), round(a, 9)) for f in axis(0.6, 1.2, 0.2, "f") for a in axis(5, 25, 0.5, "a")}
    assert grid <= set(keys)


def test_workers_end_with_a_killed_sweep(tmp_path):
    out = tmp_path / "m.parquet"
    proc = subprocess.Popen(_map_cmd(out, "--quiet", "--workers", "2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    _wait_rows(proc, out, 10)
    workers = _workers(proc, 2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    proc.stderr.close()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not all(_gone(w) for w in workers):
        time.sleep(0.05)
    assert all(_gone(w) for w in workers), [w for w in workers if not _gone(w)]
    n = len(RunStore.read(out))
    assert n >= 10
    # resumable: the same command finishes with every point once
    again = subprocess.run(_map_cmd(out, "--quiet", "--workers", "2"), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    keys = _keys(out)
    assert len(keys) == len(set(keys)) > n


def test_ctrl_c_stops_a_sweep_whose_runs_are_long(tmp_path):
    # 5e5 s of shaking per run (16-17.6 million seated steps, within max_steps): each run takes
    # 9-25 s, and the 9 runs on 2 workers far longer than the 15 s the test allows after its
    # Ctrl-C, so that a Ctrl-C lost is a failure, not a sweep done
    out = tmp_path / "long.parquet"
    cmd = [sys.executable, "-m", "rockslide.cli", "map", "--preset", "housner-block", "--fmin", "2", "--fmax", "2.2",
           "--fstep", "0.1", "--amin", "3", "--amax", "4", "--astep", "0.5", "--duration", "5e5", "--workers", "2",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    workers = _workers(proc, 2, timeout=60)
    time.sleep(1.0)  # the workers are inside their first runs
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    try:
        stdout, stderr = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # (a sweep that ignored its Ctrl-C leaves nothing running)
        proc.communicate()
        pytest.fail("the sweep went on for 30 s after its Ctrl-C")
    assert time.monotonic() - t0 < 15
    assert proc.returncode == 130
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1].startswith("rockslide: stopped (Ctrl-C)")
    assert "stopped after" in stdout and "done" not in stdout
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not all(_gone(w) for w in workers):
        time.sleep(0.05)
    assert all(_gone(w) for w in workers)


# --- Dask ----------------------------------------------------------------------


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster():
    """A scheduler and one worker without a nanny (a killed worker stays dead), on 127.0.0.1."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port",
                              str(port), "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny", "--nthreads",
                               "1", "--no-dashboard", "--host", "127.0.0.1"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)  # fmt: skip
    from distributed import Client

    deadline = time.monotonic() + 60
    while True:
        try:
            with Client(address, timeout="5s") as c:
                if sum(c.nthreads().values()) >= 1:
                    break
        except OSError:
            pass
        if time.monotonic() > deadline:
            pytest.fail("the Dask cluster did not start")
        time.sleep(0.5)
    yield address, sched, worker
    for p in (worker, sched):
        p.kill()
        p.wait()


def _dask_map(address, out, timeout="5"):
    return _map_cmd(out, "--quiet", "--scheduler", address, "--timeout", timeout)


def _lose(victim, address, out):
    """Run a Dask map, kill ``victim`` (a process of the cluster) once rows come: ``(status, stderr lines, seconds)``."""
    proc = subprocess.Popen(_dask_map(address, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _wait_rows(proc, out, 10)
    victim.kill()
    t0 = time.monotonic()
    _, stderr = proc.communicate(timeout=120)
    assert "Traceback" not in stderr
    return proc.returncode, stderr.strip().splitlines(), time.monotonic() - t0


def test_all_dask_workers_lost_ends_with_one_clean_error(tmp_path, dask_cluster):
    address, _, worker = dask_cluster
    out = tmp_path / "d.parquet"
    code, lines, seconds = _lose(worker, address, out)
    assert code == 4 and seconds < 60
    assert len(lines) == 1 and "no worker for 5 s" in lines[0]
    kept = _keys(out)
    assert len(kept) >= 10 and len(kept) == len(set(kept))


def test_a_lost_dask_scheduler_ends_with_one_clean_error(tmp_path, dask_cluster):
    address, sched, _ = dask_cluster
    out = tmp_path / "d.parquet"
    code, lines, _ = _lose(sched, address, out)
    assert code == 4
    assert len(lines) == 1 and "scheduler" in lines[0]
    assert len(_keys(out)) >= 10


def test_a_scheduler_that_never_answers_is_a_clean_error_within_the_timeout(tmp_path):
    # a server that accepts connections and says nothing
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []

    def accept():
        while True:
            try:
                conns.append(srv.accept())
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    t0 = time.monotonic()
    proc = subprocess.run(_dask_map(address, tmp_path / "x.parquet", timeout="3"), capture_output=True, text=True, timeout=120)
    srv.close()
    assert proc.returncode == 2 and time.monotonic() - t0 < 60
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "--scheduler" in proc.stderr or "scheduler" in proc.stderr
    assert not (tmp_path / "x.parquet").exists()


def test_a_pool_found_broken_when_a_chunk_is_sent_is_replaced_and_every_task_run_once():
    # the pool breaks between two chunks (a worker died): the chunk being sent goes to the next pool
    from concurrent.futures.process import BrokenProcessPool

    from rockslide.sweep import LocalExecutor

    class BreaksOnce:
        """A pool whose third submit finds it broken, as after a worker's death."""

        def __init__(self, pool):
            self.pool, self.sent, self._processes = pool, 0, pool._processes

        def submit(self, *args):
            self.sent += 1
            if self.sent == 3:
                raise BrokenProcessPool("a child process terminated abruptly")
            return self.pool.submit(*args)

        def shutdown(self, **kw):
            self.pool.shutdown(**kw)

    ex = LocalExecutor(2)
    ex.start()
    flaky = ex._pool = BreaksOnce(ex._pool)
    tasks = list(range(-200, 0))
    try:
        rows = list(ex.map_unordered(abs, tasks))
        replaced = ex._pool is not None and ex._pool is not flaky
    finally:
        ex.close()
    assert flaky.sent == 3 and replaced  # the broken pool was left for a new one
    assert sorted(rows) == sorted(abs(t) for t in tasks)  # each task once: none lost, none twice
