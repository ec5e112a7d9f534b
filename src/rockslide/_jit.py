"""The one place the kernels are compiled from: Numba's ``njit``.

A wrapper, not a new decorator: it passes every argument on, with two
defaults of Numba's private options kept here, outside the type checker's
view of Numba's public signature: ``_nrt=False`` where a kernel asks for it
(a kernel that allocates nothing, compiled without Numba's reference
counting: a third of the run time otherwise), and ``no_cfunc_wrapper=True``
(no kernel is called through a C function pointer, and the wrapper costs
about a tenth of a first compilation).

While the package's process and its compile helper compile afresh
(:data:`rockslide._cache.claims_folder` is set), each cached kernel claims
its cache misses (:mod:`rockslide._claims`), so that the two processes
share the work instead of doing it twice.
"""

from typing import Any

from numba import njit as _njit
from numba.core import typeinfer

from . import _cache


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(*args, **kwargs)``."""
    kwargs.setdefault("no_cfunc_wrapper", True)
    folder = _cache.claims_folder
    if folder is None or not kwargs.get("cache"):
        return _njit(*args, **kwargs)
    from ._claims import claim_misses

    func = args[0] if args and callable(args[0]) else None
    sigs = None if func is not None or not args else args[0]

    def make(f: Any) -> Any:
        # made lazy, then compiled for the signatures given, as Numba makes an eager kernel,
        # so that the claims are in place before its first compilation
        disp = _njit(**kwargs)(f)
        claim_misses(disp, folder)
        if sigs is not None:
            # (registered while it compiles, as Numba does: a kernel may call itself)
            with typeinfer.register_dispatcher(disp):
                for sig in sigs if isinstance(sigs, list) else [sigs]:
                    disp.compile(sig)
                disp.disable_compile()
        return disp

    return make(func) if func is not None else make
