"""Keep Numba's on-disk cache consistent with the package sources.

Numba invalidates a cached kernel when its own source file changes, not when
a module it takes constants or functions from does.  Before any kernel is
loaded, the cached files are dropped whenever any source file of the
package has changed since they were written.  The kernels are then compiled
afresh, on two cores where there are two: see :mod:`rockslide._compile_helper`
(``ROCKSLIDE_COMPILE_HELPER=0`` compiles in the one process).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
STAMP = ROOT / "__pycache__" / "rockslide-kernels.stamp"
#: the process id of a compile helper that may be running (see :mod:`rockslide._compile_helper`)
HELPER_PID = ROOT / "__pycache__" / "rockslide-helper.pid"
#: a helper's process id file younger than this (s) is taken as a helper being started
HELPER_STARTING = 5.0
#: where the package's process and its helper claim the kernels they compile (:mod:`rockslide._claims`)
CLAIMS = ROOT / "__pycache__" / "rockslide-claims"
#: the claims this process takes part in: set in both processes of a first compilation, else None
claims_folder: Path | None = Path(os.environ["ROCKSLIDE_CLAIMS"]) if os.environ.get("ROCKSLIDE_CLAIMS") else None


def _fingerprint() -> str:
    h = hashlib.sha1()
    for p in sorted(ROOT.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(ROOT)}:{st.st_size}:{st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def ensure_fresh_cache() -> None:
    try:
        fp = _fingerprint()
        if STAMP.exists() and STAMP.read_text() == fp:
            return
        # a helper still compiling the sources it loaded would write stale kernels after the clearing
        _stop_helper()
        for pattern in ("*.nbi", "*.nbc"):
            for f in ROOT.rglob(pattern):
                f.unlink(missing_ok=True)
        shutil.rmtree(CLAIMS, ignore_errors=True)
        STAMP.parent.mkdir(exist_ok=True)
        STAMP.write_text(fp)
    except OSError:
        # a read-only install: Numba then uses its user-wide cache directory
        return
    _start_compile_helper()


def _pid_in_file() -> int:
    """The process id the helper's file names (0: no file, or none in it yet)."""
    try:
        return int(HELPER_PID.read_text().strip() or "0")
    except (OSError, ValueError):
        return 0


def _helper_pid() -> int:
    """The process id of a running compile helper, 0 if none (Linux: checked against its command line)."""
    pid = _pid_in_file()
    try:
        return pid if pid > 0 and b"rockslide._compile_helper" in Path(f"/proc/{pid}/cmdline").read_bytes() else 0
    except OSError:
        return 0


def _stop_helper() -> None:
    """End a running compile helper, and wait until it can write no more (5 s at most)."""
    pid = _helper_pid()
    if pid and pid != os.getpid():
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
        deadline = time.monotonic() + 5.0
        while _helper_pid() == pid and time.monotonic() < deadline:
            time.sleep(0.01)
    HELPER_PID.unlink(missing_ok=True)


def helper_done() -> None:
    """Called by the helper as it ends: its process id file goes (if it is still its own)."""
    if _pid_in_file() == os.getpid():
        HELPER_PID.unlink(missing_ok=True)


def _start_compile_helper() -> None:
    """Start the process that compiles the kernels the first run needs last (a cleared cache, two cores).

    On Linux only, where a helper can be recognised and stopped; one at a time.
    """
    global claims_folder
    if os.environ.get("ROCKSLIDE_COMPILE_HELPER", "1") == "0" or (os.cpu_count() or 1) < 2:
        return
    if not sys.platform.startswith("linux"):
        return
    try:
        fd = os.open(HELPER_PID, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        try:
            starting = time.time() - HELPER_PID.stat().st_mtime < HELPER_STARTING
        except OSError:
            starting = False
        if starting or _helper_pid():
            return  # another process has started one
        HELPER_PID.unlink(missing_ok=True)
        try:
            fd = os.open(HELPER_PID, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except OSError:
            return
    except OSError:
        return
    # it starts no helper of its own, imports this very package and claims what it compiles
    path = os.pathsep.join(p for p in (str(ROOT.parent), os.environ.get("PYTHONPATH", "")) if p)
    env = dict(os.environ, ROCKSLIDE_COMPILE_HELPER="0", PYTHONPATH=path, ROCKSLIDE_CLAIMS=str(CLAIMS))
    try:
        CLAIMS.mkdir(exist_ok=True)
        proc = subprocess.Popen(
            [sys.executable, "-m", "rockslide._compile_helper"], env=env, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        os.write(fd, str(proc.pid).encode())
        claims_folder = CLAIMS
        from ._compile_helper import share_the_chain

        share_the_chain()
    except OSError:
        HELPER_PID.unlink(missing_ok=True)  # no second process: the first run compiles everything itself
    finally:
        os.close(fd)
