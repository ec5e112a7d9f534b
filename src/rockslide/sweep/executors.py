"""Where the runs of a sweep execute: one process, local cores, or Dask.

An executor has one method, ``map_unordered(fn, tasks)``, yielding
``fn(task)`` for every task as the runs complete (in any order).  Runs are
deterministic, so every executor gives the same rows.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import re
import sys
import threading
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from ..errors import ParameterError


#: runs per task sent to a worker at most: enough to make the cost of sending
#: a task small against the runs, few enough that results stream back steadily
#: (a chunk's rows return together: a killed worker loses the finished runs of
#: the chunk it was running, at most MAX_BATCH - 1, well under a second of work)
MAX_BATCH = 8


def batches(tasks: list, workers: int) -> list[list]:
    """Tasks in chunks: about eight chunks per worker, at most ``MAX_BATCH`` tasks each."""
    size = max(1, min(MAX_BATCH, len(tasks) // (8 * workers)))
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def run_batch(fn, chunk: list) -> list:
    """``[fn(task) for task in chunk]`` (top level, so that any executor can ship it)."""
    return [fn(task) for task in chunk]


class SerialExecutor:
    """Every run in this process, one after the other."""

    name = "serial"

    def start(self):
        pass

    def map_unordered(self, fn, tasks):
        for task in tasks:
            yield fn(task)

    def close(self):
        pass


def _warm():
    # compile (or load from the cache) the kernels once per worker
    from .grid import run_point

    run_point(("housner-block", True, {}, 1.0, 1.0, 0.05, "adaptive", None, None, "warm"))


class LocalExecutor:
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
            init = None if method == "fork" else _warm
            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context(method), initializer=init)
        return self._pool

    def map_unordered(self, fn, tasks):
        tasks = list(tasks)
        if not tasks:
            return
        pool = self.start()
        pending = set()
        it = iter(batches(tasks, self.workers))
        # keep a bounded number in flight so that results stream back steadily
        for chunk in it:
            pending.add(pool.submit(run_batch, fn, chunk))
            if len(pending) >= 4 * self.workers:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield from fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(pool.submit(run_batch, fn, nxt))

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """Runs on an existing Dask distributed cluster (a Client or its address)."""

    name = "dask"

    def __init__(self, scheduler):
        from distributed import Client

        if isinstance(scheduler, Client):
            self.client, self._own = scheduler, False
        elif isinstance(scheduler, str) and re.fullmatch(r"(tcp|tls)://[^\s/:]+:\d{1,5}", scheduler.strip()):
            try:
                self.client, self._own = Client(scheduler.strip(), timeout="10s"), True
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError("scheduler", scheduler, f"the address of a running Dask scheduler ({type(exc).__name__})") from None
        else:
            raise ParameterError("scheduler", scheduler, "a dask.distributed.Client or an address like tcp://HOST:PORT")

    def start(self):
        pass

    def map_unordered(self, fn, tasks):
        from distributed import as_completed

        tasks = list(tasks)
        if not tasks:
            return
        # the threads of all workers run tasks at once: about eight chunks for each
        slots = max(1, sum(self.client.nthreads().values()))
        chunks = batches(tasks, slots)
        futures = self.client.map(run_batch, [fn] * len(chunks), chunks, pure=False)
        for fut in as_completed(futures):
            yield from fut.result()
            fut.release()

    def close(self):
        if self._own:
            self.client.close()


def make_executor(scheduler=None, workers: int | None = None):
    """``None``/``"local"``: local processes; ``"serial"``; a Dask Client or address."""
    if scheduler is None or scheduler == "local":
        return LocalExecutor(workers)
    if scheduler == "serial":
        return SerialExecutor()
    return DaskExecutor(scheduler)


def run_missing(tasks, task_key, fn, executor, cache=None, on_result=None, add_total=None) -> list:
    """Rows of every task: those whose ``task_key(task)`` is in ``cache`` reused, the others run by ``fn``."""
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
    for row in executor.map_unordered(fn, todo):
        rows.append(row)
        if on_result is not None:
            on_result(row)
    return rows
