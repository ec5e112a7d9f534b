"""Property-based tests over random bodies, parameters and excitations.

Each run must end in a defined state, and a run that did not fail must
have kept the model's invariants, checked here on its saved states, not
on the quantities the integrator tracks for itself:

- the constraint residual below 1e-8;
- no site below the base (its gap from the geometry of each saved pose);
- no contact pulling: ``lam_n >= 0`` at every closed unilateral site
  (the free-flight pivot);
- friction within its static cone while a pivot sticks (the slide model);
- the energy balance closed (``energy_residual``);
- without excitation, the mechanical energy ``T + V`` never rises.
"""

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import rockslide as rs
from rockslide.contact.geometry import nearest_feature

STATUSES = {"completed", "overturned", "failed"}


@st.composite
def bodies(draw):
    name = draw(st.sampled_from(["housner-block", "rounded-block", "nozaki2009"]))
    slide = draw(st.booleans())
    mu0 = draw(st.floats(0.2, 1.2))
    params = {"mu0": mu0, "mu": mu0 * draw(st.floats(0.5, 1.0))}
    if name == "nozaki2009":
        params["impact"] = draw(st.sampled_from(["ratio:1", "ratio:0.8", "housner", "newton:0.3"]))
        params["pivot"] = "free-flight"
        params["phi"] = draw(st.floats(0.0, 0.9))
    else:
        params["b"] = draw(st.floats(0.2, 1.0))
        params["h"] = draw(st.floats(0.4, 2.5))
        params["impact"] = draw(st.sampled_from(["housner", "ratio:0.9", "newton:0.2", "newton:0"]))
    return rs.preset(name, slide=slide, **params), f"{name} slide={slide} {params}"


@st.composite
def excitations(draw):
    A = draw(st.floats(0.0, 15.0))
    f = draw(st.floats(0.3, 3.0))
    kind = draw(st.sampled_from(["sine", "pulse", "vertical"]))
    if kind == "pulse":
        return rs.Pulse("one-sine", A, f)
    if kind == "vertical":
        return rs.Sine(A, f, vertical_amplitude=draw(st.floats(0.0, 5.0)), vertical_frequency=draw(st.floats(0.3, 3.0)))
    return rs.Sine(A, f)


def _closed(res, site):
    """Rows where site ``site`` is in contact: seated, sliding on both, or pivoting on it."""
    s = res.series
    both = np.isin(s["state"], ["seated", "sliding"])
    return both | (s["pivot"] == site)


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(body=bodies(), exc=excitations())
def test_random_runs_keep_the_invariants(body, exc):
    model, what = body
    res = rs.simulate(model, exc, 3.0, save_dt=2e-3, max_wall=20.0)
    event(f"status {res.status}")
    assert res.status in STATUSES, what
    if res.status == "failed":
        assert res.message, what
        return
    s = res.series
    Mg = model.body.M * model.g
    assert res.stats["max_constraint_residual"] < 1e-8, what
    # no site below the base: each site's gap from the geometry of the saved pose
    _, S = model.pack()
    for x, yg, th in zip(s["X"], s["Y"], s["theta"], strict=True):
        for k in range(len(model.sites)):
            gap = nearest_feature(S, k, float(x), float(yg), float(th))[1]
            assert gap > -1e-8, (what, k, gap)
    assert res.stats["energy_residual"] < 1e-6, (what, res.stats["energy_residual"])
    for site in ("A", "B"):
        closed = _closed(res, site)
        lam_n, lam_t = s[f"lam_n_{site}"], s[f"lam_t_{site}"]
        ok = closed & np.isfinite(lam_n)  # the seated body's forces are indeterminate (NaN)
        # a unilateral contact never pulls
        assert np.all(lam_n[ok] >= -1e-8 * Mg), (what, site, float(np.min(lam_n[ok])))
        if model.slide:
            stick = ok & (s["state"] == "rocking-stick") & (s["pivot"] == site)
            excess = np.abs(lam_t[stick]) - model.mu0 * lam_n[stick]
            assert np.all(excess <= 1e-8 * Mg), (what, site, float(np.max(excess)) if excess.size else 0.0)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(body=bodies(), tilt=st.floats(0.05, 0.9), omega0=st.floats(-1.0, 1.0))
def test_without_excitation_the_energy_never_rises(body, tilt, omega0):
    model, what = body
    alpha = _tipping_angle(model)
    theta0 = tilt * alpha  # inside the tipping angle
    res = rs.simulate(model, rs.Sine(0.0, 1.0), 3.0, theta0=theta0, omega0=omega0, save_dt=1e-3, max_wall=20.0)
    event(f"status {res.status}")
    assert res.status in STATUSES, what
    if res.status == "failed":
        return
    s = res.series
    E = s["T"] + s["V"]
    # dissipation only: each saved state has no more energy than any before it, to the
    # integration's accuracy (rtol 1e-10 of the positions: of V = M g Y, about M g Y 1e-9
    # over a run's impacts) and a millionth of the energy exchanged
    exchanged = float(np.max(np.abs(E - E[0])))
    tol = 1e-8 * model.body.M * model.g * float(np.max(np.abs(s["Y"]))) + 1e-6 * exchanged
    rise = float(np.max(E - np.minimum.accumulate(E)))
    assert rise <= tol, (what, theta0, omega0, rise, tol)


def _tipping_angle(model):
    from rockslide.sweep.spectrum import rocking_parameters

    return rocking_parameters(model)[1]
