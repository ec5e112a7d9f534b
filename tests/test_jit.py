"""Kernels with declared signatures: compiled or loaded for them when first needed, then frozen,
as Numba's eager kernels are."""

import os
import subprocess
import sys

import numba
import pytest


@pytest.mark.parametrize("compiling_afresh", [True, False], ids=["claims", "no-claims"])
def test_a_kernel_with_declared_signatures_is_compiled_for_them_when_first_needed(numba_cache, monkeypatch, compiling_afresh):
    from rockslide import _cache, _jit

    monkeypatch.setattr(_cache, "claims_folder", numba_cache if compiling_afresh else None)

    def half(x):
        return 0.5 * x

    kernel = _jit.njit("f8(f8)", cache=True)(half)
    assert kernel.signatures == []  # nothing compiled at import
    outer = numba.njit(lambda: kernel(3))  # an integer constant: converted, as for an eager kernel

    assert outer() == 1.5
    assert kernel.signatures == [(numba.float64,)]
    assert kernel(4) == 2.0 and isinstance(kernel(4), float)
    with pytest.raises(TypeError):
        kernel("four")  # no signature of it takes a string, and none is compiled for one
    assert kernel.signatures == [(numba.float64,)]
    assert list(numba_cache.iterdir()) == []  # its claim released once it was saved
    again = _jit.njit("f8(f8)", cache=True)(half)  # the kernel as a later process makes it
    assert again.signatures == []
    assert again(1) == 0.5
    # loaded from the cache when first needed, not compiled
    assert sum(again.stats.cache_hits.values()) == 1 and not again.stats.cache_misses

    def third(x):
        return x / 3.0

    first_from_python = _jit.njit("f8(f8)", cache=True)(third)
    assert first_from_python(6) == 2.0  # an integer, converted as for an eager kernel
    assert first_from_python.signatures == [(numba.float64,)]


def test_a_declared_kernel_met_in_any_other_way_first_is_compiled_and_frozen(numba_cache, tmp_path):
    import pickle

    from rockslide import _jit

    def halve(x):
        return 0.5 * x

    # pickled before any use, rebuilt in another process: compiled for its signature there, and frozen
    pickled = tmp_path / "kernel.pickle"
    pickled.write_bytes(pickle.dumps(_jit.njit("f8(f8)", cache=True)(halve)))
    code = (
        "import pickle, sys, rockslide._jit; k = pickle.loads(open(sys.argv[1], 'rb').read()); "
        "print(repr(k(3)), k.signatures, k._can_compile)"
    )
    env = dict(os.environ, ROCKSLIDE_COMPILE_HELPER="0", NUMBA_CACHE_DIR=str(tmp_path / "other"))
    out = subprocess.run([sys.executable, "-c", code, str(pickled)], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1.5", "[(float64,)]", "False"]

    other = _jit.njit("f8(f8)", cache=True)(halve)
    with pytest.raises(RuntimeError, match="compilation disabled"):
        other.compile("i8(i8)")  # as for an eager kernel: only its declared signatures
    assert other.signatures == [(numba.float64,)]
    assert str(_jit.njit("f8(f8)", cache=True)(halve).get_function_type()) == "FunctionType[float64(float64)]"


def test_an_interrupted_first_compilation_leaves_the_kernel_to_compile_for_its_signatures(numba_cache, monkeypatch):
    from numba.core.registry import CPUDispatcher

    from rockslide import _jit

    def double(x):
        return 2.0 * x

    kernel = _jit.njit("f8(f8)", cache=True)(double)
    compile_once = CPUDispatcher.compile

    def interrupted(self, sig):
        monkeypatch.setattr(CPUDispatcher, "compile", compile_once)
        raise KeyboardInterrupt

    monkeypatch.setattr(CPUDispatcher, "compile", interrupted)
    with pytest.raises(KeyboardInterrupt):
        kernel(1.0)
    assert kernel(1) == 2.0 and isinstance(kernel(1), float)  # its signature, not the argument's (int)
    assert kernel.signatures == [(numba.float64,)]


@pytest.mark.parametrize("declared", [True, False], ids=["signature", "lazy"])
def test_a_kernel_without_a_python_entry_serves_kernels_and_refuses_a_call_from_python(numba_cache, declared):
    from rockslide import _jit

    def twice(x):
        return 2.0 * x

    args = ("f8(f8)",) if declared else ()
    inner = _jit.njit(*args, cache=True, python=False)(twice)
    outer = _jit.njit(cache=True)(lambda x: inner(x) + 1.0)
    assert outer(3.0) == 7.0  # (compiled, with its callee, for a float)
    with pytest.raises(TypeError, match="twice is a kernel called by other kernels only"):
        inner(3.0)  # (its compiled version has no Python entry: refused, not called)
    again = _jit.njit(*args, cache=True, python=False)(twice)  # as a later process makes it: from the cache
    assert _jit.njit(cache=True)(lambda x: again(x) - 1.0)(3.0) == 5.0
    with pytest.raises(TypeError, match="called by other kernels only"):
        again(1.0)
    with pytest.raises(ValueError, match="cache=True"):
        _jit.njit(python=False)(twice)


def test_an_apart_kernel_serves_kernels_linked_only_and_python_from_entries_of_its_own(numba_cache, monkeypatch):
    import pickle

    from rockslide import _cache, _jit

    monkeypatch.setattr(_cache, "claims_folder", numba_cache)  # (claimed as on a first compilation)

    def cube(x):
        return x * x * x

    kernel = _jit.njit(cache=True, python="apart")(cube)
    outer = _jit.njit(cache=True)(lambda x: kernel(x) + 1.0)
    assert outer(2.0) == 9.0
    # the kernels' version: the code its caller linked, with no machine code of its own
    ((sig, cres),) = kernel.overloads.items()
    assert sig == (numba.float64,) and isinstance(cres.library, _jit._LinkedLibrary)
    assert cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name) == 0
    # (nor in Numba's engine: its function was never emitted as machine code there)
    assert not cres.library.codegen._engine.is_symbol_defined(cres.fndesc.llvm_func_name)
    assert outer.overloads[(numba.float64,)].library.codegen._engine.is_symbol_defined(
        outer.overloads[(numba.float64,)].fndesc.llvm_func_name
    )  # (the caller's, which holds its code, is)
    # from Python: an entry of its own for each call's types, offered by the kernel itself after
    assert kernel(3.0) == 27.0 and kernel(2) == 8 and isinstance(kernel(2), int)
    assert sorted(map(str, kernel._entry.signatures)) == ["(float64,)", "(int64,)"]
    assert list(kernel.overloads) == [sig]  # (the kernels' versions are not the entries)
    assert sum(kernel._entry.stats.cache_misses.values()) == 2
    assert kernel(4.0) == 64.0 and sum(kernel._entry.stats.cache_misses.values()) == 2
    with pytest.raises(numba.core.errors.TypingError):
        kernel("four")  # typed for Python's call as any kernel is: no such product of strings
    assert list(numba_cache.iterdir()) == []  # no claim left behind
    # as a later process makes it: both versions from their own cache files
    again = _jit.njit(cache=True, python="apart")(cube)
    assert _jit.njit(cache=True)(lambda x: again(x) - 1.0)(2.0) == 7.0
    assert again(5.0) == 125.0
    assert sum(again.stats.cache_hits.values()) == 1 and not again.stats.cache_misses
    assert sum(again._entry.stats.cache_hits.values()) == 1 and not again._entry.stats.cache_misses
    # pickled, rebuilt in another process: called from Python there as here
    pickled = numba_cache.parent / "apart.pickle"
    pickled.write_bytes(pickle.dumps(_jit.njit(cache=True, python="apart")(cube)))
    code = "import pickle, sys, rockslide._jit; k = pickle.loads(open(sys.argv[1], 'rb').read()); print(repr(k(3.0)), k(2))"
    env = dict(os.environ, ROCKSLIDE_COMPILE_HELPER="0", NUMBA_CACHE_DIR=str(numba_cache.parent / "other"))
    out = subprocess.run([sys.executable, "-c", code, str(pickled)], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["27.0", "8"]
    with pytest.raises(ValueError, match="takes no signatures"):
        _jit.njit("f8(f8)", cache=True, python="apart")(cube)
    assert _jit.njit(cube, cache=True, python="apart")(2.0) == 8.0  # (the function itself is no signature)
    with pytest.raises(ValueError, match="python must be True, False or 'apart'"):
        _jit.njit(cache=True, python="both")(cube)


def test_the_package_imports_with_numba_s_jit_disabled(tmp_path):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", ROCKSLIDE_COMPILE_HELPER="0", NUMBA_CACHE_DIR=str(tmp_path))
    code = "import rockslide._jit as j; f = j.njit('f8(f8)', cache=True)(lambda x: 2.0 * x); print(f(2))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "4.0"


def test_while_numba_compiles_the_collector_runs_less_often_and_its_thresholds_come_back():
    import gc

    from numba.core import event

    from rockslide import _jit

    seen = []
    set_meanwhile = []

    class Seen(event.Listener):
        def on_start(self, ev):
            seen.append(gc.get_threshold())
            if set_meanwhile:
                gc.set_threshold(*set_meanwhile)

        def on_end(self, ev):
            pass

    before = gc.get_threshold()
    listener = Seen()
    event.register("numba:compile", listener)
    try:
        assert numba.njit(lambda x: x + 1)(1) == 2
        assert seen[0] == (_jit.COMPILING_GC_THRESHOLD, *before[1:])  # (as the compilation starts)
        assert gc.get_threshold() == before
        gc.set_threshold(0)  # the thresholds switched off: left so
        assert numba.njit(lambda x: x + 2)(1) == 3
        assert seen[-1][0] == 0 and gc.get_threshold()[0] == 0
        gc.set_threshold(*before)
        set_meanwhile.extend((1234, 5, 6))  # thresholds set by other code while compiling: kept
        assert numba.njit(lambda x: x + 3)(1) == 4
        assert gc.get_threshold() == (1234, 5, 6)
    finally:
        event.unregister("numba:compile", listener)
        gc.set_threshold(*before)
