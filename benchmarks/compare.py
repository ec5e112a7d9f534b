"""rockslide against other ways of computing the same rocking block: one table.

Case: the ``housner-block`` preset without slide (b = 0.7 m, h = 1.2 m) under
a horizontal sine of 7 m/s^2 at 1 Hz for 10 s: it lifts off once and rocks
with about 19 impacts, without overturning.  Rows, measured in the same
run:

(a) rockslide, adaptive (default tolerances);
(b) rockslide, ``rk4`` at the paper's fixed step of 1e-6 s;
(c) scipy ``solve_ivp`` (DOP853, events) on Housner's rocking equation with
    a Python right-hand side (:mod:`scipy_block`);
(d) MuJoCo (soft contact, 1e-4 s steps) when installed (``pip install ".[bench]"``).

Errors are against a tight reference, rockslide adaptive at rtol 1e-12
(itself checked against (c) at rtol 1e-12): the largest difference of the
impact times, taken as the pivot changes, and of the largest tilt.  Last,
the overturning time of the paper's case (``nozaki2009``, 11 m/s^2 at
0.5 Hz) at the default tolerance against rtol 1e-12.
Usage: python benchmarks/compare.py [--repeats N] [--duration T] [--skip-rk4]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import rockslide as rs

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scipy_block  # noqa: E402

A, F = 7.0, 1.0


def model():
    return rs.preset("housner-block", slide=False)


def timed(fn, repeats):
    fn()  # compile, load caches, warm up
    out, times = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def rockslide_run(duration, **kw):
    res = rs.simulate(model(), rs.Sine(A, F), duration, save_dt=-1, **kw)
    impacts = [e.t for e in res.events if e.kind == "impact"]
    return impacts, res.summary()["max_abs_theta"], res.summary()["n_steps"]


def scipy_run(duration, rtol):
    m = model()
    out = scipy_block.simulate(m.body.M, m.body.I, m.params["b"], m.params["h"], m.g, A, F, duration, rtol=rtol)
    return out["impacts"], out["max_abs_theta"], out["n_steps"]


def mujoco_run(duration, dt=1e-4):
    import mujoco

    m = model()
    b, h, M = m.params["b"], m.params["h"], m.body.M
    xml = f"""
    <mujoco>
      <option timestep="{dt}" gravity="0 0 {-m.g}" integrator="RK4"/>
      <worldbody>
        <geom name="ground" type="plane" size="10 10 0.1" friction="1 0.005 0.0001"/>
        <body name="block" pos="0 0 {h}">
          <freejoint/>
          <geom type="box" size="{b} 0.5 {h}" mass="{M}" friction="1 0.005 0.0001"/>
        </body>
      </worldbody>
    </mujoco>"""
    mm = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(mm)
    body = mm.body("block").id
    n = int(round(duration / dt))
    theta = np.empty(n)
    for i in range(n):
        # the base frame: gravity and the d'Alembert force of the base acceleration
        d.xfrc_applied[body, 0] = -M * A * math.sin(2.0 * math.pi * F * d.time)
        mujoco.mj_step(mm, d)
        w, x, y, z = d.qpos[3:7]
        theta[i] = 2.0 * math.atan2(y, w)  # rotation about the y axis (planar motion in x-z)
    t = dt * np.arange(1, n + 1)
    # impacts: the tilt changes sign (the pivot changes); ignore settling noise below 1e-4 rad
    s = np.sign(np.where(np.abs(theta) < 1e-4, 0.0, theta))
    nz = np.nonzero(s)[0]
    impacts = [float(t[nz[j]]) for j in range(1, len(nz)) if s[nz[j]] != s[nz[j - 1]]]
    return impacts, float(np.max(np.abs(theta))), n


def errors(out, ref):
    imp, th, _ = out
    rimp, rth, _ = ref
    k = min(len(imp), len(rimp))
    dt = max((abs(a - b) for a, b in zip(imp[:k], rimp[:k], strict=True)), default=math.nan)
    return dt, abs(th - rth), len(imp)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--skip-rk4", action="store_true")
    args = ap.parse_args()
    T = args.duration
    _, ref = timed(lambda: rockslide_run(T, rtol=1e-12), 1)
    _, scipy_tight = timed(lambda: scipy_run(T, 1e-12), 1)
    rows = []
    t, out = timed(lambda: rockslide_run(T), args.repeats)
    rows.append(("(a) rockslide adaptive", t, out))
    if not args.skip_rk4:
        t, out = timed(lambda: rockslide_run(T, method="rk4", dt=1e-6), 1)
        rows.append(("(b) rockslide rk4 1e-6 s", t, out))
    t, out = timed(lambda: scipy_run(T, 1e-9), max(1, args.repeats // 5))
    rows.append(("(c) scipy DOP853 + events", t, out))
    try:
        import mujoco  # noqa: F401
    except ImportError:
        rows.append(("(d) MuJoCo", None, None))
    else:
        t, out = timed(lambda: mujoco_run(T), 1)
        rows.append(("(d) MuJoCo 1e-4 s", t, out))
    base = rows[0][1]
    print(f"case: housner-block without slide, {A:g} m/s^2 at {F:g} Hz, {T:g} s; reference: rockslide rtol 1e-12 "
          f"({len(ref[0])} impacts, max |theta| {ref[1]:.9f} rad)")  # fmt: skip
    e = errors(scipy_tight, ref)
    print(f"reference check: scipy DOP853 at rtol 1e-12 differs by {e[0]:.2e} s in impact times, {e[1]:.2e} rad in max |theta|")
    print()
    print(
        f"| {'method':<26} | {'wall [ms]':>10} | {'/ (a)':>7} | {'steps':>9} | {'impacts':>7} | {'impact time err [s]':>19} | {'max theta err [rad]':>19} |"
    )
    print(f"|{'-' * 28}|{'-' * 11}:|{'-' * 8}:|{'-' * 10}:|{'-' * 8}:|{'-' * 20}:|{'-' * 20}:|")
    for name, t, out in rows:
        if out is None:
            print(f"| {name:<26} | {'not installed (pip install .[bench])':>10} |")
            continue
        dt, dth, n = errors(out, ref)
        print(f"| {name:<26} | {t * 1e3:>10.2f} | {t / base:>7.1f} | {out[2]:>9} | {n:>7} | {dt:>19.2e} | {dth:>19.2e} |")
    # the paper's case: the overturning time at 11 m/s^2 and 0.5 Hz against rtol 1e-12
    print()
    for slide in (False, True):
        m = rs.preset("nozaki2009", slide=slide)
        a = rs.simulate(m, rs.Sine(11.0, 0.5), 10.0, save_dt=-1)
        b = rs.simulate(m, rs.Sine(11.0, 0.5), 10.0, save_dt=-1, rtol=1e-12)
        print(f"nozaki2009 {'with' if slide else 'without'} slide, 11 m/s^2 at 0.5 Hz: overturns at {a.t_end:.10f} s "
              f"(rtol 1e-12: {b.t_end:.10f} s, difference {abs(a.t_end - b.t_end):.1e} s)")  # fmt: skip


if __name__ == "__main__":
    main()
