"""Where a run's time goes, by compiled function: a sampled profile of repeated runs.

Needs Linux and ``perf`` (its software clock: no hardware counters).  The
kernels are compiled afresh into a temporary cache (a minute or so), so
that the address of every compiled function is known; they are written to
perf's map of this process (``/tmp/perf-PID.map``), ``perf record`` samples
repeated runs of one case, and the table gives each function's share of
the samples (its own time: the functions Numba inlined are part of their
caller), then the shares of the maths library, of Python and of the rest.
Usage: python benchmarks/profile_kernels.py [--case slide|no-slide|housner|record] [--impact LAW]
    [--amplitude A] [--frequency F] [--runs N] [--top N]
(``--case no-slide --impact housner --amplitude 5.9 --frequency 1.5``: the
small rocking of the study's rest runs, some 700 impacts in 10 s.)
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _qualname(symbol: str) -> str:
    """``a.b.c`` from an Itanium-mangled name ``_ZN1a1b1cE...`` (Numba's), else the symbol itself."""
    m = re.match(r"_ZN((?:\d+[^\d]\S*?)+)E", symbol)
    if not m:
        return symbol
    body, parts, i = m.group(1), [], 0
    while i < len(body) and body[i].isdigit():
        j = i
        while body[j].isdigit():
            j += 1
        n = int(body[i:j])
        parts.append(body[j : j + n])
        i = j + n
    return ".".join(p for p in parts if p) or symbol


def _compiled_functions():
    """``(address, name)`` of every function compiled for the loaded rockslide kernels."""
    from numba.core.registry import CPUDispatcher

    seen, out = set(), []
    for name, mod in list(sys.modules.items()):
        if not name.startswith("rockslide") or mod is None:
            continue
        for obj in vars(mod).values():
            if not isinstance(obj, CPUDispatcher) or id(obj) in seen:
                continue
            seen.add(id(obj))
            for cres in obj.overloads.values():
                lib = cres.library
                for fn in lib.get_defined_functions():
                    addr = lib.get_pointer_to_function(fn.name)
                    if addr:
                        out.append((addr, fn.name))
    return sorted(set(out))


def _write_perf_map(functions) -> Path:
    path = Path(f"/tmp/perf-{os.getpid()}.map")
    with path.open("w") as f:
        for (addr, name), nxt in zip(functions, functions[1:] + [(functions[-1][0] + 4096, "")], strict=True):
            size = min(nxt[0] - addr, 1 << 20)
            f.write(f"{addr:x} {size:x} {_qualname(name)}\n")
    return path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", choices=("slide", "no-slide", "housner", "record"), default="slide")
    ap.add_argument("--impact", default=None, help="the model's impact law (default: the preset's)")
    ap.add_argument("--amplitude", type=float, default=11.0, help="m/s^2")
    ap.add_argument("--frequency", type=float, default=1.2, help="Hz")
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args()
    if shutil.which("perf") is None:
        sys.exit("perf is not installed (Debian: linux-perf)")
    cache = tempfile.mkdtemp(prefix="rockslide-profile-cache-")
    os.environ["NUMBA_CACHE_DIR"] = cache  # a fresh compilation: every function's code is at hand
    os.environ["ROCKSLIDE_COMPILE_HELPER"] = "0"
    import rockslide as rs

    name, options = {
        "slide": ("nozaki2009", {"slide": True}),
        "no-slide": ("nozaki2009", {"slide": False}),
        "housner": ("housner-block", {}),
        "record": ("housner-block", {}),
    }[args.case]
    if args.impact is not None:
        options["impact"] = args.impact
    model = rs.preset(name, **options)
    exc = rs.Sine(args.amplitude, args.frequency)
    duration = 10.0
    if args.case == "record":
        # single_run.py's record case: 40 s under the soft synthetic record scaled to 0.6 g
        exc = rs.Record.read(Path(__file__).resolve().parents[1] / "examples/records/synthetic-soft.AT2").scaled(pga=0.6 * 9.81)
        duration = 40.0
    t0 = time.perf_counter()
    rs.simulate(model, exc, 0.5, save_dt=-1)
    print(f"compiled in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    functions = _compiled_functions()
    perf_map = _write_perf_map(functions)
    data = Path(cache) / "perf.data"
    perf = subprocess.Popen(
        ["perf", "record", "-q", "-e", "cpu-clock", "-F", "4000", "-p", str(os.getpid()), "-o", str(data)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    time.sleep(1.0)  # perf attaches
    t0 = time.perf_counter()
    for _ in range(args.runs):
        rs.simulate(model, exc, duration, save_dt=-1)
    wall = time.perf_counter() - t0
    perf.send_signal(signal.SIGINT)
    perf.wait(timeout=60)
    report = subprocess.run(
        ["perf", "report", "-i", str(data), "--no-children", "--sort", "dso,sym", "-g", "none", "--stdio"],
        capture_output=True, text=True,
    ).stdout  # fmt: skip
    perf_map.unlink(missing_ok=True)
    shutil.rmtree(cache, ignore_errors=True)
    rows, groups = [], {"compiled kernels": 0.0, "maths library (libm)": 0.0, "Python": 0.0, "other": 0.0}
    for line in report.splitlines():
        # (perf names the compiled code's pseudo-library "[JIT] tid N")
        m = re.match(r"\s*([\d.]+)%\s+(\[JIT\] tid \d+|\S+)\s+\[[.k]\]\s+(.*)$", line)
        if not m:
            continue
        share, dso, sym = float(m.group(1)), m.group(2), m.group(3).strip()
        if dso.startswith("[JIT]") or dso.startswith("perf-"):
            group = "compiled kernels"
        elif dso.startswith("libm"):
            group = "maths library (libm)"
        elif dso.startswith("libpython") or dso.startswith("python"):
            group = "Python"
        else:
            group = "other"
        groups[group] += share
        rows.append((share, group, sym))
    if not rows:
        sys.exit("perf recorded no samples (is /proc/sys/kernel/perf_event_paranoid above 1? run as root or lower it)")
    law = "" if args.impact is None else f", {args.impact} impacts"
    print(
        f"{args.runs} runs of the {args.case} case{law}, 10 s of {args.amplitude:g} m/s^2 at {args.frequency:g} Hz: "
        f"{wall / args.runs * 1e3:.3f} ms a run"
    )
    print()
    print(f"| {'share':>6} | {'where':<22} | function |")
    print(f"|{'-' * 7}:|{'-' * 24}|----------|")
    for share, group, sym in rows[: args.top]:
        print(f"| {share:>5.1f}% | {group:<22} | {sym} |")
    print()
    print(f"| {'share':>6} | part |")
    print(f"|{'-' * 7}:|------|")
    for group, share in groups.items():
        print(f"| {share:>5.1f}% | {group} |")


if __name__ == "__main__":
    main()
