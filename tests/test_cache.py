"""The on-disk kernel cache: kept fresh, and compiled on two cores the first time."""

import subprocess
import sys

import rockslide._cache as cache


def test_compile_helper_runs_the_reference_loop_and_ends():
    # (the kernels are cached by now: the helper loads them and its reference run ends at once)
    proc = subprocess.run([sys.executable, "-m", "rockslide._compile_helper"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""


def test_no_helper_when_asked_for_none_or_one_core(monkeypatch):
    started = []
    monkeypatch.setattr(cache.subprocess, "Popen", lambda *a, **k: started.append(a))
    monkeypatch.setenv("ROCKSLIDE_COMPILE_HELPER", "0")
    cache._start_compile_helper()
    monkeypatch.setenv("ROCKSLIDE_COMPILE_HELPER", "1")
    monkeypatch.setattr(cache.os, "cpu_count", lambda: 1)
    cache._start_compile_helper()
    assert started == []
    monkeypatch.setattr(cache.os, "cpu_count", lambda: 2)
    cache._start_compile_helper()
    assert len(started) == 1 and started[0][0][1:] == ["-m", "rockslide._compile_helper"]


def test_a_fresh_stamp_starts_no_helper(monkeypatch):
    started = []
    monkeypatch.setattr(cache.subprocess, "Popen", lambda *a, **k: started.append(a))
    cache.ensure_fresh_cache()  # the stamp matches the sources: nothing is cleared or started
    assert started == []
