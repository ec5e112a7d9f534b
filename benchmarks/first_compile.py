"""The first compilation: one run in a fresh copy of the package, with and without the compile helper.

Copies the package's sources to a temporary folder (no compiled kernels
with them), and times a whole process that imports it and runs the
``nozaki2009`` model with slide for 10 s: the first such process compiles
every kernel the run needs, on two cores with the compile helper (the
default on Linux) or on one (``ROCKSLIDE_COMPILE_HELPER=0``).  The runs
alternate between the two ways, and each starts from a cleared copy.  A
second process in the same copy then loads the cached kernels.
Usage: python benchmarks/first_compile.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rockslide

RUN = "import rockslide as rs; rs.simulate(rs.preset('nozaki2009', slide=True), rs.Sine(amplitude=11.0, frequency=1.2), duration=10.0)"


def _wait_for_helper(package: Path, limit: float = 300.0) -> None:
    """Until the copy's compile helper (if any) has ended, so that it takes no core from the next run."""
    pid_file = package / "__pycache__" / "rockslide-helper.pid"
    deadline = time.monotonic() + limit
    while pid_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)


def timed_run(root: Path, helper: bool) -> float:
    env = dict(os.environ, PYTHONPATH=str(root), ROCKSLIDE_COMPILE_HELPER="1" if helper else "0")
    env.pop("NUMBA_CACHE_DIR", None)  # the kernels are cached beside the copied sources
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", RUN], env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=1, help="first compilations of each kind (default 1)")
    args = ap.parse_args()
    source = Path(rockslide.__file__).resolve().parent
    times: dict[str, list[float]] = {"two processes (helper)": [], "one process": [], "cached (second process)": []}
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        package = root / "rockslide"
        for _ in range(args.repeats):
            for helper in (True, False):
                shutil.rmtree(package, ignore_errors=True)
                shutil.copytree(source, package, ignore=shutil.ignore_patterns("__pycache__"))
                times["two processes (helper)" if helper else "one process"].append(timed_run(root, helper))
                _wait_for_helper(package)
                times["cached (second process)"].append(timed_run(root, helper))
    print(f"first compilation of the kernels of one run ({sys.platform}, {os.cpu_count()} cores)\n")
    print(f"| {'compiled by':<24} | runs | median [s] | min [s] | max [s] |")
    print(f"|{'-' * 26}|-----:|-----------:|--------:|--------:|")
    for name, ts in times.items():
        print(f"| {name:<24} | {len(ts):4d} | {statistics.median(ts):10.1f} | {min(ts):7.1f} | {max(ts):7.1f} |")


if __name__ == "__main__":
    main()
