"""The paper's reported outcomes (MODEL.md section 7), each read as one check.

One table, :data:`CLAIMS`, used by ``report.md`` (:func:`rockslide.study.paper_checks`)
and by the tests.  A claim on the direct runs (``needs = "runs"``) sees
``runs[(slide, f)]``, the 10-s runs at 11 m/s^2 for ``f`` = 0.5 and 1.2 Hz;
a claim on the maps (``needs = "maps"``) sees ``maps[(variant, slide)]``
and the threshold tolerance.  Each check returns whether it holds and the
sentence that says what was measured.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: "around t = 1.0 s" (0.5 Hz), read as within 0.2 s
T_OVERTURN_05 = (0.8, 1.2)
#: "from about t = 0.5 s" (1.2 Hz, slide), read as a first slip within 0.35-0.7 s ...
T_FIRST_SLIP_12 = (0.35, 0.7)
#: ... and "markedly" as more than 5 cm of slip
SLIP_MARKED = 0.05
#: "almost the same" angular displacement over 0-0.5 s: within 1e-3 rad
SAME_THETA = 1e-3
#: "rises steeply": the 1.5-Hz overturning amplitude more than twice the 0.5-Hz one
STEEP_RATIO = 2.0
#: "nearly coincide" at the lowest frequency: overturning within 5 % above rocking
COINCIDE = 0.05


@dataclass(frozen=True)
class Claim:
    """One outcome the paper reports and the check that reads it."""

    key: str
    needs: str  # "runs" or "maps"
    check: Callable[..., tuple[bool, str]]


def _fmt(t):
    return None if t is None else round(t, 4)


def _no_slide_at_05(runs, maps=None, tol=None):
    s = runs[(True, 0.5)].summary()
    return not s["slipped"], (
        f"0.5 Hz, 11 m/s^2: no slide occurs even in the slide model "
        f"(first slip: {s['t_first_slip']}, slip distance {s['slip_distance']:.3g} m)."
    )


def _overturns_near_one_second(slide):
    def check(runs, maps=None, tol=None):
        t = runs[(slide, 0.5)].t_overturn
        lo, hi = T_OVERTURN_05
        name = "with" if slide else "without"
        return t is not None and lo <= t <= hi, f"0.5 Hz: the body {name} slide overturns around t = 1.0 s (measured {_fmt(t)} s)."

    return check


def _no_slide_overturns_at_12(runs, maps=None, tol=None):
    t = runs[(False, 1.2)].t_overturn
    return t is not None and t < 10.0, f"1.2 Hz: the body without slide overturns (at {_fmt(t)} s)."


def _slide_keeps_rocking_at_12(runs, maps=None, tol=None):
    s = runs[(True, 1.2)].summary()
    return not s["overturned"] and s["rocked"], (
        f"1.2 Hz: with slide the body keeps rocking for the whole 10 s (status {s['status']}, max |theta| {s['max_abs_theta']:.3f} rad)."
    )


def _slides_from_half_a_second(runs, maps=None, tol=None):
    s = runs[(True, 1.2)].summary()
    tf = s["t_first_slip"]
    lo, hi = T_FIRST_SLIP_12
    ok = tf is not None and lo <= tf <= hi and s["slip_distance"] > SLIP_MARKED
    return ok, (
        f"1.2 Hz: the contact point slides markedly from about t = 0.5 s (first slip {_fmt(tf)} s, slip distance {s['slip_distance']:.3f} m)."
    )


def _same_theta_until_half_a_second(runs, maps=None, tol=None):
    ns, sl = runs[(False, 1.2)], runs[(True, 1.2)]
    tt = np.linspace(0.0, 0.5, 201)
    d = float(np.max(np.abs(np.interp(tt, ns.t, ns.theta) - np.interp(tt, sl.t, sl.theta))))
    return d < SAME_THETA, (
        f"1.2 Hz: from 0 to 0.5 s the angular displacement is almost the same with and without slide (largest difference {d:.2e} rad)."
    )


def _moment_fig5(runs, maps=None, tol=None):
    ns, sl = runs[(False, 1.2)], runs[(True, 1.2)]
    t_end = ns.t_overturn or 10.0
    m_ns = float(np.nanmax(np.abs(ns.moment[ns.t <= t_end])))
    m_sl = float(np.nanmax(np.abs(sl.moment[sl.t <= t_end])))
    return m_ns > m_sl, (
        f"Fig. 5: the moment about G of the constraint force without slide exceeds that of the friction with slide "
        f"(peak {m_ns / 1e3:.1f} vs {m_sl / 1e3:.1f} kN m over 0-{t_end:.2f} s)."
    )


def _overturning(mp) -> dict:
    return {t["frequency"]: t["overturning_threshold"] for t in mp.thresholds}


def _slide_needs_more(runs, maps, tol):
    # each threshold is the lowest amplitude at which overturning was seen (scanned at
    # the tolerance): the two models are compared to that tolerance at every frequency
    th_ns, th_sl = _overturning(maps[("preset", False)]), _overturning(maps[("preset", True)])
    big = 1e9
    diffs = [(f, (th_sl[f] or big) - (th_ns[f] or big)) for f in th_ns]
    worst_f, worst = min(diffs, key=lambda x: x[1])
    best_f, best = max(diffs, key=lambda x: x[1])
    return worst >= -tol and best > 1.0, (
        f"Overturning needs a larger amplitude with slide than without: slide minus no-slide threshold is at least {worst:.3f} m/s^2 "
        f"(at {worst_f:g} Hz, allowed down to -{tol:g}) and at most {best:.2f} m/s^2 (at {best_f:g} Hz)."
    )


def _rises_steeply(runs, maps, tol):
    th = _overturning(maps[("preset", True)])
    f_hi = max(th)
    a05 = next((a for f, a in th.items() if abs(f - 0.5) < 1e-9), None)
    a15 = th[f_hi]
    ok = a05 is not None and a15 is not None and a15 > STEEP_RATIO * a05
    ratio = (a15 or np.nan) / (a05 or np.nan)
    return ok, (
        f"The overturning amplitude rises steeply with frequency: with slide {a15} m/s^2 at {f_hi:g} Hz against {a05} m/s^2 "
        f"at 0.5 Hz (ratio {ratio:.2f} > {STEEP_RATIO:g})."
    )


def _coincide_at_low_frequency(slide):
    def check(runs, maps, tol):
        mp = maps[("preset", slide)]
        t0 = min(mp.thresholds, key=lambda t: t["frequency"])
        r, o = t0["rocking_threshold"], t0["overturning_threshold"]
        ok = r is not None and o is not None and (o - r) <= COINCIDE * r
        name = "with" if slide else "without"
        return ok, f"At {t0['frequency']:g} Hz ({name} slide) rocking and overturning thresholds nearly coincide ({r} and {o} m/s^2)."

    return check


CLAIMS: tuple[Claim, ...] = (
    Claim("no-slide-at-0.5Hz", "runs", _no_slide_at_05),
    Claim("overturns-near-1s-without-slide", "runs", _overturns_near_one_second(False)),
    Claim("overturns-near-1s-with-slide", "runs", _overturns_near_one_second(True)),
    Claim("no-slide-model-overturns-at-1.2Hz", "runs", _no_slide_overturns_at_12),
    Claim("slide-model-keeps-rocking-at-1.2Hz", "runs", _slide_keeps_rocking_at_12),
    Claim("slides-markedly-from-0.5s", "runs", _slides_from_half_a_second),
    Claim("same-theta-until-0.5s", "runs", _same_theta_until_half_a_second),
    Claim("fig5-moment", "runs", _moment_fig5),
    Claim("slide-needs-larger-amplitude", "maps", _slide_needs_more),
    Claim("overturning-rises-steeply", "maps", _rises_steeply),
    Claim("thresholds-coincide-at-low-f-without-slide", "maps", _coincide_at_low_frequency(False)),
    Claim("thresholds-coincide-at-low-f-with-slide", "maps", _coincide_at_low_frequency(True)),
)
