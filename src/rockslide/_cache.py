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
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
STAMP = ROOT / "__pycache__" / "rockslide-kernels.stamp"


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
        for pattern in ("*.nbi", "*.nbc"):
            for f in ROOT.rglob(pattern):
                f.unlink(missing_ok=True)
        STAMP.parent.mkdir(exist_ok=True)
        STAMP.write_text(fp)
    except OSError:
        # a read-only install: Numba then uses its user-wide cache directory
        return
    _start_compile_helper()


def _start_compile_helper() -> None:
    """Start the process that compiles the kernels the first run needs last (a cleared cache, two cores)."""
    if os.environ.get("ROCKSLIDE_COMPILE_HELPER", "1") == "0" or (os.cpu_count() or 1) < 2:
        return
    env = dict(os.environ, ROCKSLIDE_COMPILE_HELPER="0")  # it starts no helper of its own
    try:
        subprocess.Popen(
            [sys.executable, "-m", "rockslide._compile_helper"], env=env, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
    except OSError:
        return  # no second process: the first run compiles everything itself
