"""The one place the kernels are compiled from: Numba's ``njit``.

A wrapper, not a new decorator: it passes every argument on (but its own
``python``, below), with three
defaults of Numba's options (the first two private) kept here, outside the
type checker's view of Numba's public signature: ``_nrt=False`` where a kernel asks for it
(a kernel that allocates nothing on the heap, compiled without Numba's
reference counting: a third of the run time otherwise), ``no_cfunc_wrapper=True``
(no kernel is called through a C function pointer, and the wrapper costs
about a tenth of a first compilation) and ``forceinline=False``.

Two ways of inlining.  ``forceinline=True`` marks the kernels of a step's
hot path that would otherwise be calls (the stages and their sums, the
rates, the event values and samples, the projection, the geometry and the
Jacobian rows they call): each is compiled once, and LLVM inlines it at
every call, where a call would pass each array argument as its parts
(5 + 2 ndim words).  In the runs of ``benchmarks/`` (two versions
alternated) the runs take 0.48-0.64 of the time they took with the calls,
for some 1.2 times the first compilation.  The small helpers keep Numba's
own ``inline="always"`` (their IR typed again in each caller): made
``forceinline`` they would each be a kernel of their own, compiled once
per constant argument value, for a third more compilation and slower
runs (the slide run 0.78 of the calls' time, against 0.64).  The stack
allocators of :mod:`rockslide._alloc` and the work arrays made with them
need ``inline="always"``: their arrays live in the caller's frame.  Numba
inherits ``forceinline`` into the callees it compiles while compiling a
kernel that has it, and would inline the switches and impact laws such a
kernel reaches into every caller (twice the compilation): the explicit
default ``forceinline=False`` stops that.

A kernel that only other kernels call is marked ``python=False``: it is
compiled without Numba's Python entry (the wrapper that unboxes a call's
arguments from Python objects, lowered and optimised with every kernel:
a first compilation in one process took 0.95 of its time without the 70
such entries, both versions compiled at once, three times), and a call
from Python is refused (:class:`_NoEntry`).

A cached kernel with declared signatures is compiled (or loaded from the
cache) for them when it is first needed, not at import: a process loads
only the kernels it calls from Python (a run loads four: the compiled loop,
whose cached code holds every kernel below it, and three of its set-up; its
summary and events text two more), and a warm start is about 0.04 s shorter.
While the package's process and its compile helper compile afresh
(:data:`rockslide._cache.claims_folder` is set), each cached kernel also
claims its cache misses (:mod:`rockslide._claims`), so that the two
processes share the work instead of doing it twice.
"""

import gc
from typing import Any

from numba import njit as _njit
from numba.core import event, typeinfer
from numba.core.compiler_lock import global_compiler_lock
from numba.core.registry import CPUDispatcher

from . import _cache

#: the cyclic collector's youngest-generation threshold while Numba compiles a
#: kernel (CPython's default is 700)
COMPILING_GC_THRESHOLD = 20_000


class _FewerCollections(event.Listener):
    """While Numba compiles a kernel (its ``numba:compile`` event, inside its
    compiler lock), the cyclic collector runs every ``COMPILING_GC_THRESHOLD``
    allocations instead of every 700; the thresholds as they were come back
    when the outermost compilation ends.

    A compilation makes millions of short-lived objects, and many that last:
    with the default threshold the collections took 7-11 s of a first
    compilation in one process (most of it in full collections), with this
    one about half that (5.0-5.2 s where the default took 10.7 s), for some
    10 % more memory at its peak (452 MB against 412).  Thresholds switched
    off (0) are left so, and thresholds that other code sets meanwhile are
    not undone.
    """

    # (both events come inside the compiler lock: one thread at a time, nested compilations in order)
    def __init__(self) -> None:
        self._inside = 0
        self._saved: tuple[int, int, int] | None = None

    def on_start(self, event: Any) -> None:
        if self._inside == 0:
            saved = gc.get_threshold()
            if 0 < saved[0] < COMPILING_GC_THRESHOLD:
                self._saved = saved
                gc.set_threshold(COMPILING_GC_THRESHOLD, saved[1], saved[2])
        self._inside += 1

    def on_end(self, event: Any) -> None:
        if self._inside == 0:
            return  # (an end whose start another listener's failure cut short)
        self._inside -= 1
        if self._inside == 0 and self._saved is not None:
            if gc.get_threshold() == (COMPILING_GC_THRESHOLD, *self._saved[1:]):
                gc.set_threshold(*self._saved)
            self._saved = None


event.register("numba:compile", _FewerCollections())


class _Deferred(CPUDispatcher):
    """A kernel with declared signatures, compiled for them (then frozen, as Numba freezes an
    eager kernel) when it is first used: typed in a caller, called from Python, compiled
    for another signature, pickled or asked for its compiled form."""

    def _compile_declared(self) -> None:
        with global_compiler_lock:
            # (taken before compiling: a kernel that calls itself meets this again while it compiles)
            sigs = self.__dict__.pop("_declared", None)
            if not sigs:
                return
            try:
                # (registered while it compiles, as Numba does: a kernel may call itself)
                with typeinfer.register_dispatcher(self):
                    for sig in sigs:
                        self.compile(sig)
            except BaseException:
                self._declared = sigs  # still to compile: an interrupted or failed compilation is no freeze
                raise
            self.disable_compile()

    def get_call_template(self, args: Any, kws: Any) -> Any:
        self._compile_declared()
        return super().get_call_template(args, kws)

    def _compile_for_args(self, *args: Any, **kws: Any) -> Any:
        self._compile_declared()
        if not self._can_compile:  # type: ignore[attr-defined]
            return self  # called again: among its signatures now, as an eager kernel is
        return super()._compile_for_args(*args, **kws)  # type: ignore[misc]

    # every other way in meets the kernel as Numba's eager one would be: compiled and frozen
    def compile(self, sig: Any) -> Any:
        self._compile_declared()
        return super().compile(sig)

    def disable_compile(self, val: bool = True) -> None:
        self._compile_declared()
        super().disable_compile(val)

    def get_compile_result(self, sig: Any) -> Any:
        self._compile_declared()
        return super().get_compile_result(sig)

    def get_function_type(self) -> Any:
        self._compile_declared()
        return super().get_function_type()

    def _reduce_states(self) -> Any:
        self._compile_declared()
        return super()._reduce_states()  # type: ignore[misc]


class _NoEntry:
    """A kernel compiled without Numba's Python entry (``njit(..., python=False)``): called by
    other kernels only.  Its compiled versions are not offered to a call from Python (which
    would find no entry there): such a call is refused with :class:`TypeError`."""

    def add_overload(self, cres: Any) -> None:
        self.overloads[tuple(cres.signature.args)] = cres  # type: ignore[attr-defined]

    def _compile_for_args(self, *args: Any, **kws: Any) -> Any:
        name = self.py_func.__qualname__  # type: ignore[attr-defined]
        raise TypeError(f"{name} is a kernel called by other kernels only (compiled with python=False)")

    # (what Numba's dispatcher calls for a frozen kernel that no compiled version matches)
    _explain_matching_error = _compile_for_args


class _Internal(_NoEntry, CPUDispatcher):
    pass


class _InternalDeferred(_NoEntry, _Deferred):
    pass


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(*args, **kwargs)``; ``python=False``: a kernel that only other kernels call,
    compiled without a Python entry (see :class:`_NoEntry`)."""
    kwargs.setdefault("no_cfunc_wrapper", True)
    kwargs.setdefault("forceinline", False)  # (set, so that no callee inherits it: see above)
    python = kwargs.pop("python", True)
    if not python:
        if not kwargs.get("cache"):
            raise ValueError("njit(python=False) needs cache=True (a kernel compiled lazily, without an entry)")
        kwargs["no_cpython_wrapper"] = True
    folder = _cache.claims_folder
    func = args[0] if args and callable(args[0]) else None
    sigs = None if func is not None or not args else args[0]
    if python and (not kwargs.get("cache") or (folder is None and sigs is None)):
        return _njit(*args, **kwargs)

    def make(f: Any) -> Any:
        # made lazy, then compiled for the signatures given, as Numba makes an eager kernel,
        # so that the claims are in place before its first compilation
        disp = _njit(**kwargs)(f)
        if not isinstance(disp, CPUDispatcher):
            return disp  # NUMBA_DISABLE_JIT: the Python function itself
        if folder is not None:
            from ._claims import claim_misses

            claim_misses(disp, folder)
        if sigs is not None:
            # compiled for its signatures when first needed, not here: most are only ever
            # called by other kernels, and on a first compilation the two processes would
            # both meet every such kernel at import, in the same order, one waiting on the other
            disp.__class__ = _Deferred if python else _InternalDeferred
            disp._declared = sigs if isinstance(sigs, list) else [sigs]  # type: ignore[attr-defined]
        elif not python:
            disp.__class__ = _Internal
        return disp

    return make(func) if func is not None else make
