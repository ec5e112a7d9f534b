"""The compiled hybrid loop against the Python loop (the reference path), and
the compiled impact laws against the Python ones.

The two loops take the same decisions in the same order; they differ in
round-off (the compiled impact laws solve their small systems by their own
elimination, not LAPACK).  On runs that are not chaotic both must give the
same status, the same sequence of events (kind and site) at the same times,
the same impacts and the same summary, to tolerances well above round-off
and far below any physical difference.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rockslide as rs
from rockslide.contact.impact import Housner, Newton, Ratio, contact_frames
from rockslide.contact.impact_kernels import O_PN, O_PT, O_REGIME, O_SEATED, apply_law, new_impact_work

SINE = rs.Sine(11.0, 1.2)

CASES = {
    # the paper's model with slide: slip onsets and impacts in slide
    "nozaki-slide": (rs.preset("nozaki2009", slide=True), SINE, 6.0, {}),
    # without slide: overturns
    "nozaki-no-slide": (rs.preset("nozaki2009", slide=False), SINE, 4.0, {}),
    # a bilateral pivot that pulls (logged once)
    "nozaki-bilateral": (rs.preset("nozaki2009", slide=False, pivot="bilateral"), rs.Sine(7.0, 0.8), 4.0, {}),
    # corners on flat ground, Housner's law; fixed steps
    "housner": (rs.preset("housner-block"), rs.Sine(7.0, 1.0), 6.0, {}),
    "housner-rk4": (rs.preset("housner-block"), rs.Sine(7.0, 1.0), 2.0, {"method": "rk4", "dt": 1e-4}),
    # the ratio law, a fall angle: the static limit passed, then the fall
    "ratio-fall": (rs.preset("housner-block", impact="ratio:1", overturn="fall"), rs.Sine(8.0, 0.7), 6.0, {}),
    "housner-fall": (rs.preset("housner-block", overturn="fall"), rs.Sine(9.0, 0.5), 6.0, {}),
    # Newton with restitution and friction: bounces, sliding impacts
    "newton-slide": (rs.preset("nozaki2009", impact="newton:0.3"), SINE, 4.0, {}),
    # sliding on both sites, seated again
    "newton-sliding": (rs.preset("housner-block", impact="newton:0.3", mu=0.4, mu0=0.45), rs.Sine(7.0, 1.0), 4.0, {}),
    # Newton, plastic: Zeno series ended on both sites
    "newton-plastic-free": (rs.preset("housner-block", impact="newton:0.3"), rs.Sine(0.0, 1.0), 3.0, {"theta0": 0.1}),
    # rounded corners sliding on both sites
    "rounded-sliding": (rs.preset("rounded-block", mu=0.2, mu0=0.2), rs.Sine(4.0, 1.0), 3.0, {}),
    # vertical excitation: free flight and landing
    "flight": (
        rs.preset("housner-block", impact="newton:0.2"),
        rs.Sine(3.0, 2.0, vertical_amplitude=12.0, vertical_frequency=2.0, vertical_phase=math.pi),
        2.0,
        {},
    ),  # fmt: skip
}


#: cases whose landings end in a series of impacts microseconds apart (a Zeno series): within
#: one, round-off decides the order of the events (an impact, or a slip onset and end at once),
#: so the engines' events are compared up to the first place they part, which must lie in such
#: a series, and the motion after it by the summary
CHATTER = {"flight"}
CHATTER_DT = 1e-5


def _agreeing(ec_all, ep_all):
    """The events both engines give alike (kind, site, time to 1e-7 s), up to the first that differ."""
    n = 0
    for ec, ep in zip(ec_all, ep_all, strict=False):
        if (ec.kind, ec.site) != (ep.kind, ep.site) or abs(ec.t - ep.t) > 1e-7:
            break
        n += 1
    return ec_all[:n], ep_all[:n]


def _in_series(events, i):
    """Whether event i lies in a Zeno series (it follows the one before within CHATTER_DT)."""
    return 0 < i < len(events) and events[i].t - events[i - 1].t < CHATTER_DT


def both(model, exc, duration, kw):
    return [rs.simulate(model, exc, duration, engine=e, **kw) for e in ("compiled", "python")]


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_loop_equals_python_loop(name):
    model, exc, duration, kw = CASES[name]
    rc, rp = both(model, exc, duration, kw)
    assert rc.status == rp.status, (rc.message, rp.message)
    assert rc.t_end == pytest.approx(rp.t_end, abs=1e-7)
    ev_c, ev_p = rc.events, rp.events
    if name in CHATTER:
        ev_c, ev_p = _agreeing(ev_c, ev_p)
        n = len(ev_c)
        if n < max(len(rc.events), len(rp.events)):
            # they part within a series (or one has events the other has not), after all of
            # the flight before it
            assert all(_in_series(r.events, n) for r in (rc, rp) if n < len(r.events)), n
            assert n >= 100
    assert [(e.kind, e.site) for e in ev_c] == [(e.kind, e.site) for e in ev_p]
    assert len(ev_c) >= 3
    for i, (ec, ep) in enumerate(zip(ev_c, ev_p, strict=True)):
        assert ec.t == pytest.approx(ep.t, abs=1e-7), (ec, ep)
        # (within a Zeno series an impact at a crawl may stick in one engine and slide in the other)
        if ec.kind == "impact" and not (name in CHATTER and _in_series(ev_c, i)):
            # (long bouncing series carry round-off to some 1e-8 here)
            assert ec.regime == ep.regime
            assert ec.omega_after == pytest.approx(ep.omega_after, abs=1e-6)
            assert ec.impulse == pytest.approx(ep.impulse, abs=1e-6 * model.body.M)
            assert ec.energy_lost == pytest.approx(ep.energy_lost, rel=1e-6, abs=1e-6 * model.body.M)
    sc, sp = rc.summary(), rp.summary()
    for key, vp in sp.items():
        vc = sc[key]
        if (
            isinstance(vp, float)
            and math.isfinite(vp)
            and key not in ("energy_residual", "max_constraint_residual", "max_penetration", "t_max_abs_theta")
        ):
            assert vc == pytest.approx(vp, rel=1e-6, abs=1e-8), key
        elif key == "t_max_abs_theta":
            # (a periodic motion reaches its largest tilt at several times alike)
            continue
        elif key in ("n_steps", "n_rejected"):
            # round-off may change a step size after a switch
            assert abs(vc - vp) <= 0.02 * vp + 2, key
        elif key == "n_impacts" and name in CHATTER:
            assert abs(vc - vp) <= 0.01 * vp + 2, key
        elif key not in ("events", "energy_residual", "max_constraint_residual", "max_penetration"):
            assert vc == vp, key
    # the saved states: round-off may change a step size after a switch, not the motion
    assert abs(len(rc.t) - len(rp.t)) <= 0.01 * len(rp.t) + 2
    assert rc.theta[-1] == pytest.approx(rp.theta[-1], abs=1e-6)
    assert rc.X[-1] == pytest.approx(rp.X[-1], abs=1e-6)


def test_the_cases_cover_every_kind_of_switch():
    kinds = set()
    regimes = set()
    for model, exc, duration, kw in CASES.values():
        r = rs.simulate(model, exc, duration, **kw)
        kinds |= {e.kind for e in r.events}
        regimes |= {e.regime for e in r.events if e.kind == "impact"}
    assert {"uplift", "rocking", "impact", "slip-onset", "slip-end", "overturn", "static-limit", "seated", "lift-off",
            "sliding"} <= kinds, kinds  # fmt: skip
    assert regimes == {"stick", "slide"}


def test_an_impact_law_written_in_python_runs_in_the_python_loop():
    class Half(Housner):
        """A user law: half Housner's angular velocity after."""

        def apply(self, qd, frames, j, pivot, Mdiag, mu, mu0):
            out = super().apply(qd, frames, j, pivot, Mdiag, mu, mu0)
            return type(out)(out.v * 0.5, out.impulse, out.energy_lost, out.regime, out.impulses, out.seated)

    model = rs.preset("housner-block", impact=Half())
    assert model.impact.kernel() is None
    r = rs.simulate(model, rs.Sine(7.0, 1.0), 3.0)
    ref = rs.simulate(rs.preset("housner-block"), rs.Sine(7.0, 1.0), 3.0)
    first = next(e for e in r.events if e.kind == "impact")
    first_ref = next(e for e in ref.events if e.kind == "impact")
    assert first.t == pytest.approx(first_ref.t, abs=1e-9)
    assert first.omega_after == pytest.approx(0.5 * first_ref.omega_after, rel=1e-9)
    with pytest.raises(rs.ParameterError, match="engine"):
        rs.simulate(model, rs.Sine(7.0, 1.0), 1.0, engine="compiled")
    with pytest.raises(rs.ParameterError, match="engine"):
        rs.simulate(model, rs.Sine(7.0, 1.0), 1.0, engine="fortran")


LAWS = [Housner(), Ratio(0.0), Ratio(0.85), Ratio(1.0), Newton(0.0), Newton(0.5), Newton(1.0)]


@settings(max_examples=300, deadline=None)
@given(
    law=st.sampled_from(LAWS),
    theta=st.floats(-0.3, 0.3),
    v=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 0.0), st.floats(-3.0, 3.0)),
    mu=st.floats(0.05, 1.0),
    extra=st.floats(0.0, 0.5),
    both_touch=st.booleans(),
)
def test_compiled_impact_laws_equal_python_laws(law, theta, v, mu, extra, both_touch):
    b, h = 0.3, 1.0
    model = rs.preset("housner-block", b=b, h=h)
    _, S = model.pack()
    # the block on corner A (theta < 0 rocks on A) or, with both_touch, flat on both corners
    th = 0.0 if both_touch else theta
    q = np.array([0.0, h, th]) if both_touch else None
    if q is None:
        k = 0 if th < 0 else 1
        cx = -b if k == 0 else b
        # G above the pivot corner k, rotated by th about it
        c, s = math.cos(th), math.sin(th)
        q = np.array([cx + c * (-cx) - s * h, s * (-cx) + c * h, th])
    frames = contact_frames(model, S, q)
    touching = [i for i, f in enumerate(frames) if f.touching]
    if not touching:
        return
    j = touching[-1]
    qd = np.array(v, dtype=float)
    if float(frames[j].N() @ qd) >= 0.0:
        return  # no approach: no impact
    pivot = (1 - j) if frames[1 - j].touching else None
    Md = np.array([model.body.M, model.body.M, model.body.I])
    mu0 = mu + extra
    ref = law.apply(qd, frames, j, pivot, Md, mu, mu0)
    fr = np.array([[*f.r, *f.n, 0.0 if f.touching else 1.0] for f in frames])
    code, par = law.kernel()
    out = np.empty(7)
    apply_law(code, np.array(par + (0.0,)), qd, Md, fr, j, -1 if pivot is None else pivot, mu, mu0, out, new_impact_work())
    scale = 1.0 + np.max(np.abs(qd))
    np.testing.assert_allclose(out[:3], ref.v, rtol=0, atol=1e-9 * scale)
    pscale = model.body.M * scale
    np.testing.assert_allclose(out[[O_PN, O_PT]], ref.impulse, rtol=0, atol=1e-9 * pscale)
    assert out[O_REGIME] == (1.0 if ref.regime == "slide" else 0.0)
    assert bool(out[O_SEATED]) == ref.seated


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_site_resting_after_its_gap_closes_does_not_impact(engine):
    # rk4 at the paper's 1e-6 s: one step after the uplift the released site's gap
    # is ~1e-12 m and closes again; it rests on the base (its normal velocity
    # removed), and the zero-to-round-off velocity left is no approach
    model = rs.preset("nozaki2009", slide=False)
    r = rs.simulate(model, SINE, 0.15, method="rk4", dt=1e-6, save_dt=-1, engine=engine)
    assert [(e.kind, e.site) for e in r.events] == [("uplift", "B")]
    assert r.status == "completed"


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_saved_states_every_save_dt_up_to_each_event(engine):
    # the dense output fills the saved times of every step, the one ending at an event too
    r = rs.simulate(rs.preset("housner-block"), rs.Sine(0.0, 1.0), 3.0, theta0=0.1, save_dt=5e-3, engine=engine)
    assert len([e for e in r.events if e.kind == "impact"]) >= 10
    assert np.max(np.diff(r.t)) <= 5e-3 * (1 + 1e-9)
    assert len(r.t) >= 3.0 / 5e-3


def test_a_fixed_step_cut_at_a_breakpoint_is_full_again_after_it():
    # a pulse ends at a breakpoint; rk4 takes its full step again after the cut one
    dt, duration = 1e-4, 1.0
    r = rs.simulate(rs.preset("housner-block"), rs.Pulse("one-sine", 3.0, 3.0), duration, method="rk4", dt=dt)
    assert r.summary()["n_steps"] <= duration / dt + 3


def test_many_saved_states_in_one_step_fill_the_buffer_in_turns():
    # the seated block takes long steps; 1 us spacing puts thousands of saved states
    # into each, across many buffer refills, and onto the stretched last step
    save_dt, duration = 1e-6, 0.0415
    r = rs.simulate(rs.preset("housner-block"), rs.Sine(0.0, 1.0), duration, save_dt=save_dt)
    assert r.status == "completed"
    d = np.diff(r.t)
    assert np.all(d > 0) and np.max(d) <= save_dt * (1 + 1e-6)
    assert len(r.t) == pytest.approx(duration / save_dt, abs=3)
    np.testing.assert_array_equal(r.theta, 0.0)


def test_a_save_spacing_beyond_the_rows_a_run_keeps_is_refused():
    with pytest.raises(rs.ParameterError, match="save_dt"):
        rs.simulate(rs.preset("housner-block"), rs.Sine(1.0, 1.0), 10.0, save_dt=1e-9)


def test_a_smooth_switch_goes_on_with_its_step():
    from rockslide.dynamics.state import NQ, NY, OPEN, SLIP, STICK
    from rockslide.integrate.kernel import restart_step

    y_e = np.linspace(0.1, 1.8, NY)
    rock_a, slip_a, rock_b = (np.array(c, dtype=np.int64) for c in ((STICK, OPEN), (SLIP, OPEN), (OPEN, STICK)))
    seated = np.array((STICK, STICK), dtype=np.int64)
    # a slip onset on the pivot: the velocities as they were, to round-off
    y = y_e.copy()
    y[NQ] += 1e-15
    assert restart_step(1e-4, 0.05, rock_a, slip_a, y_e, y) == 0.05
    # an impact (the velocities jump), a new pivot, an uplift: a new state's first step
    y[NQ + 2] = -0.5 * y_e[NQ + 2]
    assert restart_step(1e-4, 0.05, rock_a, slip_a, y_e, y) == -1e-4
    assert restart_step(1e-4, 0.05, rock_a, rock_b, y_e, y_e.copy()) == -1e-4
    assert restart_step(1e-4, 0.05, seated, rock_a, y_e, y_e.copy()) == -1e-4


def test_a_log_filled_many_times_gives_the_events_of_one_fill(monkeypatch):
    # the loop pauses whenever its event log is nearly full and goes on where it stopped:
    # a log of 30 rows (a pause after every 6 to 30 events) gives the run of the default log
    from rockslide.integrate import hybrid, loop

    model, duration = rs.preset("nozaki2009", slide=True), 10.0
    whole = rs.simulate(model, SINE, duration)
    monkeypatch.setattr(hybrid, "LOG_ROWS", loop.LOG_MARGIN + 6)
    calls = []
    run_hybrid = loop.run_hybrid
    # (the log is the call's eleventh argument, as a plain tuple of its fields)
    monkeypatch.setattr(loop, "run_hybrid", lambda *a: calls.append(loop.Log(*a[10]).buf.shape[0]) or run_hybrid(*a))
    pieces = rs.simulate(model, SINE, duration)
    assert len(calls) >= len(whole.events) // 30 and set(calls) == {loop.LOG_MARGIN + 6}
    assert len(whole.events) > 40
    assert pieces.events == whole.events
    assert pieces.summary() == whole.summary()
    # a sweep's way: the loop, then (apart) its finish, and a second loop call that does nothing
    run = hybrid.prepare(model, SINE, duration)
    with pytest.raises(RuntimeError, match="loop has not run"):
        run.finish()
    run.run_loop()
    run.run_loop()
    run.finish()
    apart = hybrid.result_of(run)
    assert apart.events == whole.events
    assert apart.summary() == whole.summary()
