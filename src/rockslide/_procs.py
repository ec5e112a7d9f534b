"""Processes: whether one runs (the one check behind the store's lock and the kernels'
claims), and forking worker processes from this one."""

from __future__ import annotations

import gc
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` runs; a zombie (a child that ended and was not waited for) does not."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's
    try:
        # /proc/<pid>/stat: "pid (name) state ...", the name in parentheses may hold spaces
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True  # no /proc (not Linux): it answered the signal


@contextmanager
def frozen_for_fork() -> Iterator[None]:
    """The cyclic collector's objects frozen while worker processes are forked from this one.

    As Python's documentation of ``gc.freeze`` advises for a fork without exec:
    the children's collections then never walk the objects they inherit, so
    they neither spend the time nor touch (and copy) those pages.  The garbage
    is collected first (so that none of it is frozen).  Unfrozen afterwards,
    unless objects were frozen before: unfreezing would undo that freeze too,
    so everything then stays frozen.
    """
    frozen_before = gc.get_freeze_count()
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        if not frozen_before:
            gc.unfreeze()
