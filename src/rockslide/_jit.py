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

Where a kernel's machine code is made.  Numba optimises a kernel's module
and emits its machine code as the kernel is compiled, then links that module
into each caller and optimises and emits it again there: the code of a
kernel deep in the compiled loop went through LLVM once per level above it.
The kernels that only kernels call (``python=False``) and those that kernels
call and Python calls too (``python="apart"``: the reference loop's and the
tests' calls, see :class:`_Apart`) are compiled into a
:class:`_LinkedLibrary`: IR that the callers link, optimised and emitted once
in the kernel called from Python at the top (the compiled loop).  A first
compilation in one process took 0.76-0.77 of the time it took with Numba's
libraries (both versions compiled at once, twice: 57 s against 75 s, 69 s
against 89 s), and the runs' times and values are the same.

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

from llvmlite import binding as ll
from numba import njit as _njit
from numba.core import cgutils, event, typeinfer
from numba.core.caching import CompileResultCacheImpl, FunctionCache
from numba.core.codegen import JITCodeLibrary
from numba.core.compiler import Compiler
from numba.core.compiler_lock import global_compiler_lock, require_global_compiler_lock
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


#: the name prefix of Numba's environment globals (one per compiled function)
_ENV_PREFIX = "_ZN08NumbaEnv"


class _LinkedLibrary(JITCodeLibrary):
    """The code of a kernel that kernels run (``python=False`` or ``"apart"``): LLVM IR that its
    callers link, with no machine code of its own.

    Numba optimises each kernel's module and emits its machine code as the kernel
    is compiled, then links that module into each caller and optimises and emits
    it again there: the code of a kernel deep in the loop went through LLVM once
    per level above it.  This library links its callees' modules and runs the
    cheap module passes over them (the inlining that the callers' optimisation
    builds on: without them the runs took 1.7 times as long), and nothing more;
    the kernel called from Python at the top (the compiled loop) optimises and
    emits the whole once.  Its only machine code holds the environment pointers
    that Numba sets as it compiles or loads a kernel.
    """

    def finalize(self) -> None:
        require_global_compiler_lock()
        self._raise_if_finalized()
        for library in dict.fromkeys(self._linking_libraries):
            self._reload_init.update(library._reload_init)
            self._final_module.link_in(library._get_module_for_linking(), preserve=True)
        cg = self._codegen
        mpm, mpb = cg._module_pass_manager(
            loop_vectorize=cg._loopvect, slp_vectorize=False, opt=cg._opt_level, cost="cheap"
        )  # fmt: skip
        mpm.run(self._final_module, mpb)
        self._final_module.verify()
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        cg._add_module(self._environments())
        cg._engine.finalize_object()
        self._finalized = True

    def _environments(self) -> Any:
        """A module of the environment globals of this library's functions alone."""
        module = self._codegen._create_empty_module(self.name + ".environments")
        for gv in self._final_module.global_variables:
            if gv.name.startswith(_ENV_PREFIX) and not gv.is_declaration:
                env = cgutils.add_global_variable(module, cgutils.voidptr_t, gv.name)
                env.linkage = "common"
                env.initializer = cgutils.get_null_value(cgutils.voidptr_t)
        return ll.parse_assembly(str(module))

    def get_pointer_to_function(self, name: str) -> int:
        self._ensure_finalized()
        return 0  # (no machine code here: the kernel has no entry of its own)

    def serialize_using_object_code(self) -> Any:
        # as Numba's, with the environments' object code for the kernel's
        self._ensure_finalized()
        obj = self._codegen._tm.emit_object(self._environments())
        return (self.name, "object", (obj, self._get_module_for_linking().as_bitcode()))


class _LinkedCompiler(Compiler):
    """Numba's compiler, with a :class:`_LinkedLibrary` for the kernel's code."""

    def compile_extra(self, func: Any) -> Any:
        if self.state.library is None:
            library = _LinkedLibrary(self.state.targetctx.codegen(), func.__qualname__)
            library.enable_object_caching()  # (as Numba's lowering does: the library is cached)
            self.state.library = library
        return super().compile_extra(func)


class _EntryCacheImpl(CompileResultCacheImpl):
    def get_filename_base(self, fullname: str, abiflags: str) -> str:
        return super().get_filename_base(fullname + ".entry", abiflags)


class _EntryCache(FunctionCache):
    """The on-disk cache of an ``"apart"`` kernel's Python entries: files of their own
    (``<module>.<name>.entry-<line>...``), beside the kernel's."""

    _impl_class = _EntryCacheImpl


class _Apart(CPUDispatcher):
    """A kernel that kernels call, and Python too (the reference loop, the tests):
    ``njit(..., python="apart")``.

    Its compiled versions are the kernels' (:class:`_LinkedLibrary`, no entry).
    A call from Python goes to a second kernel of the same function, with
    Numba's Python entry and a cache of its own, compiled (or loaded) on the
    first such call for the call's types: its entries are then this kernel's
    too, and later calls of those types go straight to them.
    """

    #: the kernel of the Python entries, made on the first call from Python
    _entry: Any = None

    def add_overload(self, cres: Any) -> None:
        self.overloads[tuple(cres.signature.args)] = cres  # (no entry to offer a call from Python)

    def _compile_for_args(self, *args: Any, **kws: Any) -> Any:
        # (Numba's dispatcher calls this for a call no entry matches, and calls what it returns)
        with global_compiler_lock:
            if self._entry is None:
                self._entry = self._entry_kernel()
            entry = self._entry._compile_for_args(*args, **kws)
            offered = self.__dict__.setdefault("_offered", set())
            for sig, cres in self._entry.overloads.items():
                if sig not in offered:
                    self._insert([a._code for a in sig], cres.entry_point, cres.objectmode)  # type: ignore[attr-defined]
                    offered.add(sig)
        return entry

    def _entry_kernel(self) -> Any:
        """The kernel of the same function and options, with Numba's Python entry and a cache of its own
        (made from the kernel itself: an unpickled kernel makes it as the original does)."""
        options = {k: v for k, v in self.targetoptions.items() if k not in ("nopython", "no_cpython_wrapper")}
        entry = _njit(cache=True, **options)(self.py_func)
        entry._cache = _EntryCache(self.py_func)
        folder = _cache.claims_folder
        if folder is not None:
            from ._claims import claim_misses

            claim_misses(entry, folder, ".entry")
        return entry


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit(*args, **kwargs)``; ``python=False``: a kernel that only other kernels call,
    compiled without a Python entry (see :class:`_NoEntry`); ``python="apart"``: a kernel that
    kernels call, and Python too, with its Python entries compiled apart (see :class:`_Apart`)."""
    kwargs.setdefault("no_cfunc_wrapper", True)
    kwargs.setdefault("forceinline", False)  # (set, so that no callee inherits it: see above)
    python = kwargs.pop("python", True)
    if python not in (True, False, "apart"):
        raise ValueError(f"njit(python={python!r}): python must be True, False or 'apart'")
    if python is not True:
        if not kwargs.get("cache"):
            raise ValueError(f"njit(python={python!r}) needs cache=True (a kernel compiled lazily, without an entry)")
        kwargs["no_cpython_wrapper"] = True
        kwargs["pipeline_class"] = _LinkedCompiler
    folder = _cache.claims_folder
    func = args[0] if args and callable(args[0]) else None
    sigs = None if func is not None or not args else args[0]
    if python == "apart" and sigs is not None:
        raise ValueError("njit(python='apart') takes no signatures (its Python entries are compiled for the calls' types)")
    if python is True and (not kwargs.get("cache") or (folder is None and sigs is None)):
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
        if python == "apart":
            disp.__class__ = _Apart
        elif sigs is not None:
            # compiled for its signatures when first needed, not here: most are only ever
            # called by other kernels, and on a first compilation the two processes would
            # both meet every such kernel at import, in the same order, one waiting on the other
            disp.__class__ = _Deferred if python else _InternalDeferred
        elif not python:
            disp.__class__ = _Internal
        if sigs is not None:
            disp._declared = sigs if isinstance(sigs, list) else [sigs]  # type: ignore[attr-defined]
        return disp

    return make(func) if func is not None else make
