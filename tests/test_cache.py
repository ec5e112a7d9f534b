"""The on-disk kernel cache: kept fresh, and compiled on two cores the first time."""

import os
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

import rockslide._cache as cache

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="helpers run on Linux only")


@pytest.fixture
def pid_file(tmp_path, monkeypatch):
    path = tmp_path / "helper.pid"
    monkeypatch.setattr(cache, "HELPER_PID", path)
    monkeypatch.setattr(cache, "CLAIMS", tmp_path / "claims")
    monkeypatch.setattr(cache, "claims_folder", None)
    return path


def _fake_popen(started):
    def popen(args, **kwargs):
        started.append((args, kwargs))
        return types.SimpleNamespace(pid=424242)

    return popen


def test_compile_helper_runs_and_ends():
    # (the kernels are cached by now: the helper loads them and ends at once)
    proc = subprocess.run([sys.executable, "-m", "rockslide._compile_helper"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""


@linux
def test_no_helper_when_asked_for_none_or_one_core(monkeypatch, pid_file):
    started = []
    monkeypatch.setattr(cache.subprocess, "Popen", _fake_popen(started))
    monkeypatch.setenv("ROCKSLIDE_COMPILE_HELPER", "0")
    cache._start_compile_helper()
    monkeypatch.setenv("ROCKSLIDE_COMPILE_HELPER", "1")
    monkeypatch.setattr(cache.os, "cpu_count", lambda: 1)
    cache._start_compile_helper()
    assert started == [] and not pid_file.exists() and cache.claims_folder is None
    monkeypatch.setattr(cache.os, "cpu_count", lambda: 2)
    cache._start_compile_helper()
    ((args, kwargs),) = started
    assert args[1:] == ["-m", "rockslide._compile_helper"]
    # it imports this package and starts no helper of its own
    assert kwargs["env"]["ROCKSLIDE_COMPILE_HELPER"] == "0"
    assert kwargs["env"]["PYTHONPATH"].split(":")[0] == str(cache.ROOT.parent)
    assert pid_file.read_text() == "424242"
    # both processes claim the kernels they compile, in one folder
    assert kwargs["env"]["ROCKSLIDE_CLAIMS"] == str(cache.CLAIMS) and cache.claims_folder == cache.CLAIMS
    assert cache.CLAIMS.is_dir()
    # one at a time: a second start while the first is starting starts nothing
    cache._start_compile_helper()
    assert len(started) == 1


@linux
def test_clearing_ends_a_running_helper_and_nothing_else(pid_file):
    sleeper = [sys.executable, "-c", "import time; time.sleep(60)"]
    helper = subprocess.Popen([*sleeper, "rockslide._compile_helper"])
    other = subprocess.Popen(sleeper)
    # (until a child has exec'd its program, its command line is this process's)
    deadline = time.monotonic() + 10.0
    while b"rockslide._compile_helper" not in Path(f"/proc/{helper.pid}/cmdline").read_bytes():
        assert time.monotonic() < deadline, "the helper's stand-in never started"
        time.sleep(0.01)
    try:
        pid_file.write_text(str(other.pid))  # a stale file naming another process: left alone
        assert cache._helper_pid() == 0
        cache._stop_helper()
        assert other.poll() is None and not pid_file.exists()
        pid_file.write_text(str(helper.pid))
        assert cache._helper_pid() == helper.pid
        cache._stop_helper()
        assert helper.wait(timeout=5) != 0 and not pid_file.exists()
    finally:
        for p in (helper, other):
            p.kill()
            p.wait()


def test_a_fresh_stamp_starts_no_helper(monkeypatch, pid_file):
    started = []
    monkeypatch.setattr(cache.subprocess, "Popen", _fake_popen(started))
    cache.ensure_fresh_cache()  # the stamp matches the sources: nothing is cleared or started
    assert started == [] and not pid_file.exists()


def test_the_helper_compiles_the_stepping_kernels_for_the_types_the_reference_loop_calls_them_with():
    # in a process of its own: the kernels' signatures there are those it loaded or compiled;
    # the helper's model is not the run's (the types do not depend on the model)
    code = (
        "import rockslide as rs\n"
        "from rockslide._compile_helper import compile_longest_chain\n"
        "from rockslide.integrate import kernel as kn\n"
        "compile_longest_chain(rs.preset('nozaki2009'), rs.Sine(11.0, 1.2))\n"
        "print(len(kn.advance.signatures), len(kn.locate_first.signatures))\n"
        "r = rs.simulate(rs.preset('nozaki2009', slide=True), rs.Sine(11.0, 1.2), 3.0, engine='python')\n"
        "print(len(kn.advance.signatures), len(kn.locate_first.signatures), len(r.events) > 5)\n"
        "print(kn.advance._entry.signatures == kn.advance.signatures, kn.locate_first._entry.signatures == kn.locate_first.signatures)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    # compiled (or loaded) once each for the kernels that call them; the run's calls from
    # Python went to their entries (python="apart"), of the same types: no second signature
    assert proc.stdout.split() == ["1", "1", "1", "1", "True", "True", "True"]


def test_importing_the_package_loads_no_kernel_and_a_run_loads_few():
    # in a process of its own, with a warm cache: a kernel is loaded when first needed, and a
    # run needs the compiled loop and a few kernels of its set-up
    code = (
        "import sys\n"
        "from numba.core.registry import CPUDispatcher\n"
        "import rockslide as rs\n"
        "def loaded():\n"
        "    mods = [m for n, m in list(sys.modules.items()) if n.startswith('rockslide') and m is not None]\n"
        "    kernels = {id(v): v for m in mods for v in vars(m).values() if isinstance(v, CPUDispatcher)}\n"
        "    return sum(len(k.overloads) for k in kernels.values())\n"
        "print(loaded())\n"
        "rs.simulate(rs.preset('nozaki2009', slide=True), rs.Sine(11.0, 1.2), 1.0, save_dt=-1)\n"
        "print(loaded())\n"
    )
    env = {**os.environ, "ROCKSLIDE_COMPILE_HELPER": "0"}
    for _ in range(2):  # the first fills the cache if it is empty (the second is the one measured)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
        assert proc.returncode == 0, proc.stderr
    at_import, after_run = map(int, proc.stdout.split())
    assert at_import == 0
    assert 1 <= after_run <= 8  # the loop (its cached code holds every kernel below it) and its set-up's
