"""Kernels claimed one by one, so that two processes compiling afresh never compile the same one.

On a first compilation (a cleared cache, two cores) the package's process
and its compile helper (:mod:`rockslide._compile_helper`) walk the call
graph of the kernels in different orders.  Numba compiles a kernel's
callees while it types the kernel, and looks for a callee in the on-disk
cache only as it starts on it: without coordination each process would
compile whatever the other had not saved yet, and both would compile much
the same kernels.  Here a process that misses a kernel in the cache claims
it (a file made exclusively, holding its process id) and compiles it; the
other process, meeting the claim, waits until the kernel is saved (the
claim released) and loads it.

A claim is on a kernel, whatever its signature: Numba rewrites a kernel's
cache index when it saves any signature of it, and two processes saving
two signatures at once could lose one.  The call graph has no cycles, so
the two processes never wait on each other: a process waits only on a
kernel below the ones it is compiling, and the holder of that claim needs
nothing above it.  A claim whose holder has gone is taken over, and no
wait lasts longer than :data:`WAIT_LIMIT`: past it the waiting process
compiles the kernel itself, as without claims.  Nothing here changes what
is compiled, only which process compiles it.
"""

from __future__ import annotations

import atexit
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numba.core import event as ev

from ._procs import pid_alive

#: the longest wait (s) for a kernel the other process claimed
WAIT_LIMIT = 300.0
#: how often (s) a waiting process looks again
POLL = 0.02

#: the claims this process holds, by kernel name
_held: dict[str, Path] = {}
#: work to do while waiting on a kernel the other process holds: by kernel name, jobs run
#: once each (see :func:`while_waiting_on`)
_standby: dict[str, list[Callable[[], Any]]] = {}


def while_waiting_on(name: str, job: Callable[[], Any]) -> None:
    """Run ``job`` (once) if this process comes to wait on kernel ``name`` held by the other.

    The wait is otherwise idle: the package's process waits on the head of the
    helper's chain (``advance``) while the helper compiles it, and can compile
    a kernel the helper would compile next (``locate_first``) meanwhile.  A job
    compiles as any first compilation does (its own misses are claimed); one
    that fails leaves its kernel to be compiled when it is met.  The job runs
    while this process holds the claims of the kernels it is compiling, so it
    must need no kernel that calls one of those: the other process, compiling
    that kernel, would wait on this one, which waits on it (the no-cycle rule
    above).  ``locate_first`` calls nothing that calls the compiled loop.
    """
    _standby.setdefault(name, []).append(job)


def _run_standby(name: str) -> None:
    jobs = _standby.pop(name, [])
    for job in jobs:
        try:
            job()
        except Exception:  # nothing here is needed for correctness: the kernel compiles when met
            pass


def _holder(path: Path) -> int | None:
    """The process id in a claim file (0: being written), None if there is none (released)."""
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    try:
        return int(text) if text else 0
    except ValueError:
        return -1


def _try_claim(path: Path) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return False
    try:
        os.write(fd, str(os.getpid()).encode())
    finally:
        os.close(fd)
    return True


def _release(name: str) -> None:
    path = _held.pop(name, None)
    if path is not None:
        path.unlink(missing_ok=True)


@atexit.register
def _release_all() -> None:
    for name in list(_held):
        _release(name)


class ClaimedCache:
    """A kernel's Numba cache (``dispatcher._cache``) whose misses are claimed in ``folder``."""

    def __init__(self, cache: Any, name: str, folder: Path) -> None:
        self._cache = cache
        self._name = name
        self._folder = folder

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._cache, attr)

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        cres = self._cache.load_overload(sig, target_context)
        if cres is not None or self._name in _held:
            return cres  # (held: a signature of this kernel compiled inside another's, by this process)
        path = self._folder / self._name
        deadline = time.monotonic() + WAIT_LIMIT
        waited = False
        try:
            while not _try_claim(path):
                pid = _holder(path)
                if pid is None:
                    continue  # released meanwhile: claim it, or meet the next claim
                if pid == -1 or (pid > 0 and (pid == os.getpid() or not pid_alive(pid))):
                    path.unlink(missing_ok=True)  # its holder has gone: take it over
                    continue
                if time.monotonic() > deadline:
                    return None  # compile it here, unclaimed
                waited = True
                if self._name in _standby:
                    _run_standby(self._name)
                    continue  # (the kernel may have been saved meanwhile)
                time.sleep(POLL)
                cres = self._cache.load_overload(sig, target_context)
                if cres is not None:
                    return cres
        except OSError:
            return None  # no claims possible here (the folder went): compile as without them
        _held[self._name] = path
        if waited:
            # saved and released between the last look and the claim
            cres = self._cache.load_overload(sig, target_context)
            if cres is not None:
                _release(self._name)
        return cres

    def save_overload(self, sig: Any, data: Any) -> None:
        try:
            self._cache.save_overload(sig, data)
        finally:
            _release(self._name)


class _FailedCompiles(ev.Listener):
    """A kernel whose compilation failed (or is retried with other types) gives its claim back."""

    def on_start(self, event: Any) -> None:
        pass

    def on_end(self, event: Any) -> None:
        disp = event.data["dispatcher"]
        cache = getattr(disp, "_cache", None)
        # a compilation that succeeded has added its overload, and releases when it is saved
        if isinstance(cache, ClaimedCache) and tuple(event.data["args"]) not in disp.overloads:
            _release(cache._name)


_listener: _FailedCompiles | None = None


def claim_misses(dispatcher: Any, folder: Path, suffix: str = "") -> None:
    """Have ``dispatcher`` (its cache enabled) claim its misses in ``folder``; ``suffix``: of the
    claim's name, for a second kernel of the same function (an ``"apart"`` kernel's entries)."""
    global _listener
    if _listener is None:
        _listener = _FailedCompiles()
        ev.register("numba:compile", _listener)
    f = dispatcher.py_func
    dispatcher._cache = ClaimedCache(dispatcher._cache, f"{f.__module__}.{f.__qualname__}{suffix}", folder)
