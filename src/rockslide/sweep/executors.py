"""Where the runs of a sweep execute: one process, local cores, or Dask.

An executor has one method, ``map_unordered(fn, tasks)``, yielding
``fn(task)`` for every task as the runs complete (in any order); the
executors here also have ``map_chunks(fn, tasks)``, yielding the results of
each chunk of tasks together, as it completes (see :func:`chunks_of`).
Runs are deterministic, so every executor gives the same rows.

Faults: a local worker process that dies is replaced and its runs are run
again (up to ``MAX_POOL_LOSSES`` losses in a sweep); the workers end with
the process that started them (killed, or stopped with Ctrl-C: ``close(abort=True)``
ends runs in progress).  A Dask cluster with no worker for
``NO_WORKER_TIMEOUT`` seconds, or a scheduler that stops answering, ends
the sweep with a :class:`~rockslide.errors.SweepError`; the rows finished
so far are kept by the caller's store.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import re
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, CancelledError, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import NamedTuple

from .._procs import frozen_for_fork
from ..errors import ParameterError, SweepError

#: runs per task sent to a worker at most: enough to make the cost of sending
#: a task and its rows small against the runs (with 8 the process that sends
#: them took 30 % of a core), few enough that results stream back steadily
#: (a chunk's rows return together: a killed worker loses the finished runs of
#: the chunk it was running, at most MAX_BATCH - 1, well under a second of work)
MAX_BATCH = 32


def batches(tasks: list, workers: int) -> list[list]:
    """Tasks in chunks: about eight chunks per worker, at most ``MAX_BATCH`` tasks each."""
    size = max(1, min(MAX_BATCH, len(tasks) // (8 * workers)))
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


class Chunked(NamedTuple):
    """A function ``one`` and ``many``, the same for a chunk of items (``many(chunk) ==
    [one(item) for item in chunk]``, made faster together): a task function, what
    :func:`run_batch` calls, or a callback of results that takes a chunk's together. Called,
    it is ``one`` (with all the arguments given)."""

    one: Callable
    many: Callable

    def __call__(self, *args):
        return self.one(*args)


def chunks_of(executor, fn, tasks):
    """``fn(task)`` for every task, by chunks as they complete (lists): the executor's ``map_chunks``,
    or its ``map_unordered`` one result at a time."""
    if hasattr(executor, "map_chunks"):
        yield from executor.map_chunks(fn, tasks)
    else:
        for result in executor.map_unordered(fn, tasks):
            yield [result]


def deliver(callback, results: list, star: bool = False) -> None:
    """A chunk's ``results`` to ``callback``: all at once to a :class:`Chunked` one (its
    ``many``), else one by one (each as the arguments with ``star``)."""
    if isinstance(callback, Chunked):
        callback.many(results)
    elif star:
        for result in results:
            callback(*result)
    else:
        for result in results:
            callback(result)


class _ByChunks:
    """``map_unordered`` of an executor's ``map_chunks``."""

    map_chunks: Callable[..., Iterator[list]]

    def map_unordered(self, fn, tasks):
        for results in self.map_chunks(fn, tasks):
            yield from results


def run_batch(fn, chunk: list) -> list:
    """``[fn(task) for task in chunk]``, by ``fn.many`` for a :class:`Chunked` ``fn`` (top level, so
    that any executor can ship it)."""
    if isinstance(fn, Chunked):
        return fn.many(chunk)
    return [fn(task) for task in chunk]


#: the work (s) a serial sweep puts in one chunk at most: a chunk's rows come when it completes
#: (its runs set up, run and read together, see Chunked), so a Ctrl-C loses the finished runs of
#: the chunk in progress and no more
SERIAL_CHUNK_SECONDS = 0.1


class SerialExecutor(_ByChunks):
    """Every run in this process, one chunk after the other (see :data:`SERIAL_CHUNK_SECONDS`)."""

    name = "serial"

    def start(self):
        pass

    def map_chunks(self, fn, tasks):
        tasks = list(tasks)
        i, size = 0, 1
        while i < len(tasks):
            chunk = tasks[i : i + size]
            i += len(chunk)
            t0 = time.perf_counter()
            results = run_batch(fn, chunk)
            per_task = (time.perf_counter() - t0) / len(chunk)
            yield results
            # as many runs as take SERIAL_CHUNK_SECONDS, at most twice as many as this chunk's
            fit = int(SERIAL_CHUNK_SECONDS / per_task) if per_task > 0 else MAX_BATCH
            size = max(1, min(MAX_BATCH, 2 * len(chunk), fit))

    def close(self, abort: bool = False):
        pass


#: worker processes lost (died) in one sweep before it gives up
MAX_POOL_LOSSES = 5
#: seconds a Dask sweep waits with no worker in the cluster, or with no answer from its scheduler
NO_WORKER_TIMEOUT = 60.0
#: seconds between checks of a worker's parent and of a Dask cluster
WATCH_EVERY = 0.5


def _warm():
    # compile (or load from the cache) the kernels once per worker
    from .grid import run_point

    run_point(("housner-block", True, {}, 1.0, 1.0, 0.05, "adaptive", None, None, "warm"))


def _end_with_parent():
    """End this worker when the process that started it ends (killed or not).

    Linux: the kernel sends SIGKILL when the parent dies (``PR_SET_PDEATHSIG``).
    Everywhere: a thread checks the parent every ``WATCH_EVERY`` s (it runs
    between a worker's runs, and each run's guards bound those).
    """
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass

    def watch():
        while os.getppid() == parent:
            time.sleep(WATCH_EVERY)
        os._exit(1)

    parent = os.getppid()  # this process, or the fork server that started the worker
    threading.Thread(target=watch, daemon=True, name="rockslide-parent-watch").start()


def _worker_init(warm: bool):
    # a Ctrl-C reaches the whole process group: the parent handles it and ends the workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _end_with_parent()
    if warm:
        _warm()


class LocalExecutor(_ByChunks):
    """A pool of worker processes on this machine (default: all cores)."""

    name = "local"

    def __init__(self, workers: int | None = None):
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise ParameterError("workers", workers, "a whole number >= 1")
        self.workers = workers or os.cpu_count() or 1
        self._pool = None

    def start(self):
        """Start the workers (before any thread, such as a progress bar's, exists)."""
        if self._pool is None:
            # fork shares the parent's compiled kernels, but only a single-threaded
            # process forks safely; otherwise the workers load them from the cache
            if sys.platform.startswith("linux"):
                method = "fork" if threading.active_count() == 1 else "forkserver"
            else:
                method = "spawn"
            if method == "fork":
                _warm()  # compiled once here, inherited by every worker
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=mp.get_context(method), initializer=_worker_init, initargs=(method != "fork",)
            )
            if method == "fork":
                # a forking pool forks all its workers at its first task: here, while this is the only thread
                with frozen_for_fork():
                    self._pool.submit(os.getpid).result()
        return self._pool

    def map_chunks(self, fn, tasks):
        tasks = list(tasks)
        if not tasks:
            return
        chunks = batches(tasks, self.workers)
        queue = deque(range(len(chunks)))
        losses = 0
        while queue:
            pool = self.start()
            pending = {}
            broken = False
            # keep a bounded number in flight so that results stream back steadily
            while (queue and not broken) or pending:
                while queue and not broken and len(pending) < 4 * self.workers:
                    i = queue.popleft()
                    try:
                        pending[pool.submit(run_batch, fn, chunks[i])] = i
                    except BrokenProcessPool:
                        # a worker died since the last chunk was sent: this one is run by the next pool
                        broken = True
                        queue.appendleft(i)
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    try:
                        rows = fut.result()
                    except BrokenProcessPool:
                        # a worker died: every chunk in flight is lost with the pool; run them again
                        broken = True
                        queue.appendleft(i)
                        continue
                    yield rows
            if broken:
                losses += 1
                self.close(abort=True)
                if losses >= MAX_POOL_LOSSES:
                    raise SweepError(
                        f"worker processes died {losses} times in this sweep (out of memory, or killed?); "
                        f"{sum(len(chunks[i]) for i in queue)} runs were not run; run the same command again to resume"
                    )

    def close(self, abort: bool = False):
        """Stop the workers; ``abort``: end runs in progress at once (on Ctrl-C or an error)."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            if abort:
                for proc in list(getattr(pool, "_processes", {}).values()):
                    try:
                        proc.kill()
                    except (OSError, AttributeError):
                        pass
            pool.shutdown(wait=not abort, cancel_futures=True)


class DaskExecutor(_ByChunks):
    """Runs on an existing Dask distributed cluster (a Client or its address)."""

    name = "dask"

    def __init__(self, scheduler, timeout: float = NO_WORKER_TIMEOUT):
        from distributed import Client

        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
            raise ParameterError("timeout", timeout, "a time in seconds > 0")
        self.timeout = float(timeout)

        if isinstance(scheduler, Client):
            self.client, self._own = scheduler, False
        elif isinstance(scheduler, str) and re.fullmatch(r"(tcp|tls)://[^\s/:]+:\d{1,5}", scheduler.strip()):
            self.client, self._own = self._connect(Client, scheduler.strip()), True
        else:
            raise ParameterError("scheduler", scheduler, "a dask.distributed.Client or an address like tcp://HOST:PORT")

    def _connect(self, Client, address):
        """A client of the scheduler at ``address``, or an error naming it within the timeout.

        The connection is made in a thread: a server that accepts it but never
        speaks Dask's protocol would otherwise hold the caller for ever.
        """
        wait_s = min(self.timeout, 30.0)
        box: dict = {}

        def connect():
            try:
                box["client"] = Client(address, timeout=f"{wait_s:g}s")
            except Exception as exc:  # any failure to connect is reported below, by name
                box["error"] = exc

        thread = threading.Thread(target=connect, daemon=True, name="rockslide-dask-connect")
        thread.start()
        thread.join(wait_s + 5.0)
        if "client" in box:
            return box["client"]
        why = type(box["error"]).__name__ if "error" in box else f"no answer within {wait_s + 5.0:g} s"
        raise ParameterError("scheduler", address, f"the address of a running Dask scheduler ({why})")

    def start(self):
        pass

    def _threads(self) -> int | None:
        """Worker threads in the cluster now; ``None`` if the scheduler does not answer."""
        try:
            return sum(self.client.nthreads().values()) if self.client.status == "running" else None
        except (OSError, TimeoutError, RuntimeError):
            return None

    def map_chunks(self, fn, tasks):
        from distributed import wait as dask_wait

        tasks = list(tasks)
        if not tasks:
            return
        # the threads of all workers run tasks at once: about eight chunks for each
        slots = max(1, self._threads() or 1)
        chunks = batches(tasks, slots)
        pending = set(self.client.map(run_batch, [fn] * len(chunks), chunks, pure=False))
        since = time.monotonic()  # the last time a chunk finished or a worker was seen
        try:
            while pending:
                results = []
                try:
                    done, pending = dask_wait(pending, timeout=4 * WATCH_EVERY, return_when="FIRST_COMPLETED")
                    for fut in done:
                        try:
                            results.append((fut, fut.result(timeout=4 * WATCH_EVERY)))
                        except TimeoutError:
                            # its result was on a worker that is lost: Dask computes it again
                            pending.add(fut)
                except TimeoutError:
                    pass
                except (CancelledError, OSError):
                    # the client lost its scheduler: Dask cancels every future, or the gather's stream closes
                    raise SweepError(
                        "the Dask scheduler was lost; the finished runs are kept; run the same command again to resume"
                    ) from None
                for fut, rows in results:
                    yield rows
                    fut.release()
                now = time.monotonic()
                if results or self._threads():
                    since = now
                elif now - since > self.timeout:
                    what = "its scheduler did not answer" if self.client.status != "running" else "it had no worker"
                    raise SweepError(
                        f"the Dask cluster could not run the sweep: {what} for {self.timeout:g} s; "
                        f"{sum(len(c) for c in chunks)} runs in all, those finished are kept; run the same command again to resume"
                    )
        finally:
            for fut in pending:
                fut.release()

    def close(self, abort: bool = False):
        if self._own:
            self.client.close(timeout=5 if abort else None)


def make_executor(scheduler=None, workers: int | None = None, timeout: float | None = None):
    """``None``/``"local"``: local processes; ``"serial"``; a Dask Client or address (``timeout``:
    seconds to wait with no worker or no answer, default ``NO_WORKER_TIMEOUT``); an executor as it is."""
    if hasattr(scheduler, "map_unordered"):
        return scheduler
    if scheduler is None or scheduler == "local":
        return LocalExecutor(workers)
    if scheduler == "serial":
        return SerialExecutor()
    return DaskExecutor(scheduler, NO_WORKER_TIMEOUT if timeout is None else timeout)


def run_missing(tasks, task_key, fn, executor, cache=None, on_result=None, add_total=None) -> list:
    """Rows of every task: those whose ``task_key(task)`` is in ``cache`` reused, the others run by ``fn``
    (``on_result(row)`` as each completes, or a chunk's rows together to a :class:`Chunked` one's ``many``)."""
    cache = cache or {}
    rows, todo = [], []
    for task in tasks:
        row = cache.get(task_key(task))
        if row is not None:
            rows.append(row)
        else:
            todo.append(task)
    if add_total is not None:
        add_total(len(todo))
    for done in chunks_of(executor, fn, todo):
        rows += done
        if on_result is not None:
            deliver(on_result, done)
    return rows
