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

The call graph has no cycles, so the two processes never wait on each
other: a process waits only on a kernel below the ones it is compiling,
and the holder of that claim needs nothing above it.  A claim whose holder
has gone is taken over, and no wait lasts longer than :data:`WAIT_LIMIT`:
past it the waiting process compiles the kernel itself, as without claims.
Nothing here changes what is compiled, only which process compiles it.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import time
from pathlib import Path
from typing import Any

from numba.core import event as ev
from numba.core import sigutils

#: the longest wait (s) for a kernel the other process claimed
WAIT_LIMIT = 300.0
#: how often (s) a waiting process looks again
POLL = 0.02

_held: dict[tuple[str, str], Path] = {}


def _holder_alive(path: Path) -> bool:
    """Whether the process named in a claim file runs (an empty file: it is being written)."""
    try:
        text = path.read_text().strip()
    except OSError:
        return False  # released meanwhile
    if not text:
        return True
    try:
        os.kill(int(text), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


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


def _release(key: tuple[str, str]) -> None:
    path = _held.pop(key, None)
    if path is not None:
        path.unlink(missing_ok=True)


@atexit.register
def _release_all() -> None:
    for key in list(_held):
        _release(key)


class ClaimedCache:
    """A kernel's Numba cache (``dispatcher._cache``) whose misses are claimed in ``folder``."""

    def __init__(self, cache: Any, name: str, folder: Path) -> None:
        self._cache = cache
        self._name = name
        self._folder = folder

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._cache, attr)

    def _key(self, sig: Any) -> tuple[str, str]:
        args, _ = sigutils.normalize_signature(sig)
        return self._name, hashlib.sha1(str(tuple(args)).encode()).hexdigest()[:16]

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        cres = self._cache.load_overload(sig, target_context)
        if cres is not None:
            return cres
        key = self._key(sig)
        path = self._folder / f"{key[0]}-{key[1]}"
        deadline = time.monotonic() + WAIT_LIMIT
        try:
            while not _try_claim(path):
                if not _holder_alive(path):
                    path.unlink(missing_ok=True)  # its holder has gone: take it over
                    continue
                if time.monotonic() > deadline:
                    return None  # compile it here, unclaimed
                time.sleep(POLL)
                cres = self._cache.load_overload(sig, target_context)
                if cres is not None:
                    return cres
        except OSError:
            return None  # no claims possible here (the folder went): compile as without them
        _held[key] = path
        return None

    def save_overload(self, sig: Any, data: Any) -> None:
        try:
            self._cache.save_overload(sig, data)
        finally:
            _release(self._key(sig))


class _FailedCompiles(ev.Listener):
    """A kernel whose compilation failed (or is retried with other types) gives its claim back."""

    def on_start(self, event: Any) -> None:
        pass

    def on_end(self, event: Any) -> None:
        exc = getattr(event, "_exc_details", None)  # (Numba's is_failed says the opposite)
        cache = getattr(event.data["dispatcher"], "_cache", None)
        if exc and exc[0] is not None and isinstance(cache, ClaimedCache):
            _release(cache._key(tuple(event.data["args"])))


_listener: _FailedCompiles | None = None


def claim_misses(dispatcher: Any, folder: Path) -> None:
    """Have ``dispatcher`` (its cache enabled) claim its misses in ``folder``."""
    global _listener
    if _listener is None:
        _listener = _FailedCompiles()
        ev.register("numba:compile", _listener)
    f = dispatcher.py_func
    dispatcher._cache = ClaimedCache(dispatcher._cache, f"{f.__module__}.{f.__qualname__}", folder)
