"""The one place the kernels are compiled from: Numba's ``njit``.

A wrapper, not a new decorator: it passes every argument on.  It exists so
that the private ``_nrt=False`` (compile a kernel that allocates nothing
without Numba's reference counting, a third of the run time otherwise) has
one home, outside the type checker's view of Numba's public signature.
"""

from typing import Any

from numba import njit as _njit


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(*args, **kwargs)``."""
    return _njit(*args, **kwargs)
