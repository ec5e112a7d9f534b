"""Claims on kernels: two processes compiling afresh compile each kernel once between them."""

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numba
import pytest
from numba.core import event as ev

import rockslide._claims as claims
from rockslide._procs import pid_alive

SIG = (numba.float64, numba.int64)


class FakeCache:
    """A Numba cache that holds what is saved in it (by signature)."""

    def __init__(self):
        self.saved = {}

    def load_overload(self, sig, target_context):
        return self.saved.get(str(sig))

    def save_overload(self, sig, data):
        self.saved[str(sig)] = data


@pytest.fixture
def claimed(tmp_path):
    inner = FakeCache()
    yield inner, claims.ClaimedCache(inner, "pkg.kernel", tmp_path), tmp_path
    claims._release_all()


def _claim_file(folder):
    (path,) = folder.iterdir()
    return path


@pytest.fixture
def other_process():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    yield proc
    proc.kill()
    proc.wait()


def test_a_miss_is_claimed_until_the_kernel_is_saved(claimed):
    inner, cache, folder = claimed
    assert cache.load_overload(SIG, None) is None  # compile it here
    assert _claim_file(folder).read_text() == str(os.getpid())
    cache.save_overload(SIG, "compiled")
    assert list(folder.iterdir()) == [] and inner.saved == {str(SIG): "compiled"}
    assert cache.load_overload(SIG, None) == "compiled"  # a hit claims nothing
    assert list(folder.iterdir()) == []


def test_a_kernel_claimed_by_a_running_process_is_waited_for_and_loaded(claimed, other_process):
    inner, cache, folder = claimed
    assert cache.load_overload(SIG, None) is None
    path = _claim_file(folder)
    claims._release_all()
    path.write_text(str(other_process.pid))  # the other process claims it

    def other_saves():
        time.sleep(0.3)
        inner.save_overload(SIG, "compiled there")
        path.unlink()

    t = threading.Thread(target=other_saves)
    t0 = time.monotonic()
    t.start()
    assert cache.load_overload(SIG, None) == "compiled there"
    waited = time.monotonic() - t0
    t.join()
    assert 0.25 < waited < 5.0
    assert list(folder.iterdir()) == []  # nothing claimed by this process


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a zombie is told by /proc")
def test_a_claim_whose_holder_has_gone_or_died_unreaped_is_taken_over(claimed):
    _, cache, folder = claimed
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    cache.load_overload(SIG, None)
    path = _claim_file(folder)
    claims._release_all()
    path.write_text(str(dead.pid))
    t0 = time.monotonic()
    assert cache.load_overload(SIG, None) is None  # compile it here, at once
    assert time.monotonic() - t0 < 1.0
    assert path.read_text() == str(os.getpid())
    claims._release_all()
    # a child that ended and was not waited for (a zombie) is gone too
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])
    deadline = time.monotonic() + 30.0
    while pid_alive(zombie.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert Path(f"/proc/{zombie.pid}/stat").exists()  # not reaped yet
    path.write_text(str(zombie.pid))
    t0 = time.monotonic()
    assert cache.load_overload(SIG, None) is None
    assert time.monotonic() - t0 < 1.0 and path.read_text() == str(os.getpid())
    zombie.wait()


def test_no_wait_lasts_past_the_limit(claimed, other_process, monkeypatch):
    _, cache, folder = claimed
    monkeypatch.setattr(claims, "WAIT_LIMIT", 0.2)
    cache.load_overload(SIG, None)
    path = _claim_file(folder)
    claims._release_all()
    path.write_text(str(other_process.pid))  # held, and never released
    t0 = time.monotonic()
    assert cache.load_overload(SIG, None) is None
    assert 0.2 <= time.monotonic() - t0 < 2.0
    assert path.read_text() == str(other_process.pid)  # still the other's


@pytest.fixture
def numba_cache(tmp_path, monkeypatch):
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "numba"))
    claims_dir = tmp_path / "claims"
    claims_dir.mkdir()
    return claims_dir


def test_a_kernel_that_fails_to_compile_gives_its_claim_back(numba_cache):
    def bad(x):
        return x.no_such_attribute

    disp = numba.njit(cache=True)(bad)
    claims.claim_misses(disp, numba_cache)
    with pytest.raises(numba.TypingError):
        disp(1.0)
    assert list(numba_cache.iterdir()) == []


def test_a_claimed_kernel_compiles_and_runs_as_without_claims(numba_cache):
    def twice(x):
        return 2.0 * x

    disp = numba.njit(cache=True)(twice)
    claims.claim_misses(disp, numba_cache)
    seen = []

    class Watch(ev.Listener):
        def on_start(self, event):
            seen.append([(p.name, p.read_text()) for p in numba_cache.iterdir()])

        def on_end(self, event):
            pass

    with ev.install_listener("numba:compile", Watch()):
        assert disp(1.5) == 3.0
    name = f"{twice.__module__}.{twice.__qualname__}"
    assert seen == [[(name, str(os.getpid()))]]  # claimed while it compiled
    assert list(numba_cache.iterdir()) == []  # then saved and released
    assert disp.stats.cache_misses[(numba.float64,)] == 1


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


def test_the_package_imports_with_numba_s_jit_disabled(tmp_path):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", ROCKSLIDE_COMPILE_HELPER="0", NUMBA_CACHE_DIR=str(tmp_path))
    code = "import rockslide._jit as j; f = j.njit('f8(f8)', cache=True)(lambda x: 2.0 * x); print(f(2))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "4.0"
