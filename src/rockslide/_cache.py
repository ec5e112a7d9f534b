"""Keep Numba's on-disk cache consistent with the package sources.

Numba invalidates a cached kernel when its own source file changes, not when
a module it takes constants or functions from does.  Before any kernel is
loaded, the cached files are dropped whenever any source file of the
package has changed since they were written.
"""

from __future__ import annotations

import hashlib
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
