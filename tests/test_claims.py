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


def test_a_wait_on_a_kernel_runs_its_standby_work_once(claimed, other_process, monkeypatch):
    """While waiting on a kernel the other process holds, the work left for that wait is done, once;
    work for another kernel's wait, or that fails, changes nothing."""
    monkeypatch.setattr(claims, "_standby", {})
    inner, cache, folder = claimed
    cache.load_overload(SIG, None)
    path = _claim_file(folder)
    claims._release_all()
    path.write_text(str(other_process.pid))
    done = []

    def other_saves():
        time.sleep(0.3)
        inner.save_overload(SIG, "compiled there")
        path.unlink()

    def failing():
        done.append("failing")
        raise RuntimeError("a compilation that fails")

    def job():
        # it runs while the kernel is still held by the other process
        done.append(("job", path.exists()))

    claims.while_waiting_on("pkg.other", lambda: done.append("other"))
    claims.while_waiting_on("pkg.kernel", failing)
    claims.while_waiting_on("pkg.kernel", job)
    t = threading.Thread(target=other_saves)
    t.start()
    try:
        assert cache.load_overload(SIG, None) == "compiled there"
    finally:
        t.join()
    assert done == ["failing", ("job", True)]
    assert list(claims._standby) == ["pkg.other"]  # (its wait never came)
    # a second wait on it finds no work left
    inner.saved.clear()
    path.write_text(str(other_process.pid))
    t = threading.Thread(target=other_saves)
    t.start()
    assert cache.load_overload(SIG, None) == "compiled there"
    t.join()
    assert done == ["failing", ("job", True)]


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


def test_the_package_process_compiles_locate_first_while_it_waits_on_advance(monkeypatch):
    """The work the package's process leaves, as it starts the helper, for its wait on the helper's
    ``advance``: ``locate_first`` for the very types of the compiled loop's call, so that the loop
    then loads it (the kernel's cache holds one signature, the loop's)."""
    import rockslide as rs
    from rockslide import _compile_helper
    from rockslide.integrate import kernel as kn
    from rockslide.integrate.hybrid import _make_run

    # the compiled loop compiled (or loaded) first: its call of locate_first is in the kernel's cache
    rs.simulate(rs.preset("nozaki2009", slide=True), rs.Sine(11.0, 1.2), 1.0)
    monkeypatch.setattr(claims, "_standby", {})
    _compile_helper.share_the_chain()
    # the name it waits on is the one advance's claims go by (see claim_misses)
    f = kn.advance.py_func
    assert _compile_helper.ADVANCE == f"{f.__module__}.{f.__qualname__}"
    assert list(claims._standby) == ["rockslide.integrate.kernel.advance"]
    (job,) = claims._standby["rockslide.integrate.kernel.advance"]
    job()
    run = _make_run(rs.preset("nozaki2009"), rs.Sine(11.0, 1.2), 1.0, "adaptive", None, None, None, None, 0.01, 1e-6, 1e-12, "compiled", None, None, None, False)  # fmt: skip
    _, (kernel, args) = run.stepping_calls()
    assert kernel.py_func.__name__ == "locate_first"
    assert list(kernel.overloads) == [tuple(numba.typeof(a) for a in args)]
    saved = {key[0] for key in kernel._cache._cache_file._load_index()}
    assert saved == set(kernel.overloads)  # the job's types are the loop's: nothing new was saved
