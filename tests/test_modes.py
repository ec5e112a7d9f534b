"""Every mode of motion against closed forms and invariants (MODEL.md sections 4 and 8).

The references are in ``closed_forms.py`` (derived by hand, checked on their
own in ``test_closed_forms_selfcheck.py``): Shenton's initiation criteria,
Newmark's sliding block, the friction-limited corner impact, free flight.
"""

import math

import numpy as np
import pytest
from closed_forms import corner_impact, initiation_boundaries, initiation_mode, newmark_rectangular_pulse

import rockslide as rs

G = 9.81
MODE = {"seated": "rest", "sliding": "slide", "rocking-stick": "rock", "rocking-slip": "slide-rock"}


def step(ax=0.0, ay=0.0, until=None, end=20.0, ramp=1e-4):
    """Constant base acceleration from t = 0 (until ``until``, then zero after a short ramp)."""
    if until is None:
        return rs.Record(np.array([0.0, end]), np.array([ax, ax]), np.array([ay, ay]))
    t = np.array([0.0, until, until + ramp, end])
    return rs.Record(t, np.array([ax, ax, 0.0, 0.0]), np.array([ay, ay, 0.0, 0.0]))


def lowest_corner(model, res):
    """Height of the lowest corner of a block over the saved states (m)."""
    b, h = model.params["b"], model.params["h"]
    th, Y = res.series["theta"], res.series["Y"]
    return min(float(np.min(Y + np.sin(th) * sx * b - np.cos(th) * h)) for sx in (1, -1))


def started_mode(res):
    """The state chosen at t = 0 (the first saved state after the start)."""
    return MODE.get(res.series["state"][np.argmax(res.series["t"] > 0)], "other")


# --- mode initiation from rest (Shenton 1996) ---------------------------------------


def initiation_cases():
    cases = []
    for beta in (0.25, 0.5):
        for mu in (0.3, 0.6, 1.2):
            for mu0 in (mu, 1.3 * mu):
                bounds = initiation_boundaries(mu0, mu, beta, 1.0)
                pts = [0.5 * bounds[0], 1.5 * bounds[-1]] + [b * f for b in bounds for f in (0.99, 1.01)]
                cases += [(beta, mu, mu0, r) for r in pts]
    # mu <= b/h < mu0: rock and slide are both consistent; a site that can stick sticks
    cases += [(0.5, 0.45, 0.8, r) for r in (0.6, 0.85)]
    return cases


@pytest.mark.parametrize("beta, mu, mu0, r", initiation_cases())
def test_mode_initiation_from_rest_matches_the_closed_form(beta, mu, mu0, r):
    model = rs.preset("housner-block", b=beta, h=1.0, mu=mu, mu0=mu0)
    res = rs.simulate(model, step(r * G), 0.01)
    assert res.status == "completed"
    assert started_mode(res) == initiation_mode(r, mu0, mu, beta, 1.0)


def test_no_slide_model_never_slips():
    res = rs.simulate(rs.preset("housner-block", slide=False, mu=0.1, mu0=0.1), rs.Sine(8.0, 1.0), 3.0)
    assert set(res.series["state"]) <= {"seated", "rocking-stick", "free-flight"}
    assert res.t_first_slip is None and res.summary()["slip_distance"] == 0.0


# --- sliding on both sites ---------------------------------------------------------


def test_newmark_block_under_a_rectangular_pulse():
    """Slip and the time sticking returns against Newmark (1965); the pulse end is a breakpoint."""
    A, tp, mu = 5.0, 0.5, 0.3
    model = rs.preset("housner-block", b=1.0, h=0.5, mu=mu, mu0=mu)
    res = rs.simulate(model, rs.Pulse("rectangular", A, duration=tp), 2.0)
    ref = newmark_rectangular_pulse(A, tp, mu, G)
    assert res.status == "completed"
    assert [e.kind for e in res.events] == ["sliding", "slip-onset", "slip-onset", "slip-end", "seated"]
    assert res.events[0].t == 0.0
    assert res.series["X"][-1] == pytest.approx(ref["slip_X"], rel=1e-6)
    assert res.summary()["slip_distance"] == pytest.approx(ref["slip"], rel=1e-6)
    t_seat = next(e.t for e in res.events if e.kind == "seated")
    assert t_seat == pytest.approx(ref["t_stop"], abs=1e-6)
    sliding = res.series["state"] == "sliding"
    # both corners carry the weight while it slides: N_A + N_B = M g, and theta stays 0
    N = res.series["lam_n_A"][sliding] + res.series["lam_n_B"][sliding]
    assert np.allclose(N, model.body.M * G, rtol=1e-9)
    assert np.max(np.abs(res.series["theta"])) < 1e-12


def test_onset_of_sliding_on_both_sites_is_located():
    res = rs.simulate(rs.preset("housner-block", mu=0.3, mu0=0.3), rs.Sine(4.0, 1.0), 1.0)
    onset = next(e for e in res.events if e.kind == "sliding")
    assert onset.t == pytest.approx(math.asin(0.3 * G / 4.0) / (2 * math.pi), abs=1e-9)
    assert res.summary()["slid_on_both"] and res.status == "completed"


def test_the_paper_body_slides_on_both_lines_on_arcs():
    """Without friction the seated body turns on both arcs (the one motion left with both closed)."""
    model = rs.preset("nozaki2009", mu=0.0, mu0=0.0)
    res = rs.simulate(model, rs.Sine(3.0, 1.0), 3.0)
    assert res.status == "completed" and res.summary()["slid_on_both"]
    sl = res.series["state"] == "sliding"
    assert sl.sum() > 20
    assert np.all(res.series["lam_n_A"][sl] > 0) and np.all(res.series["lam_n_B"][sl] > 0)
    # with both sites closed the body turns: theta moves while both gaps stay shut
    assert np.ptp(res.series["theta"][sl]) > 1e-3
    assert res.summary()["max_constraint_residual"] < 1e-10
    assert res.summary()["energy_residual"] < 1e-7


def test_sliding_on_both_sites_uplifts_into_slide_rock():
    model = rs.preset("nozaki2009", mu=0.0, mu0=0.0)
    res = rs.simulate(model, rs.Sine(11.0, 1.2), 2.0)
    kinds = [e.kind for e in res.events]
    assert kinds[0] == "sliding"
    i = kinds.index("uplift")
    assert "rocking-slip" in set(res.series["state"][res.series["t"] > res.events[i].t])
    assert res.summary()["max_penetration"] < 1e-9


# --- invariants over grids -----------------------------------------------------------

GRID = [
    (kw, f, A)
    for kw in (
        {"mu": 0.3, "mu0": 0.7},
        {"mu": 0.15, "mu0": 0.2},
        {"mu": 0.3, "mu0": 0.4, "b": 0.25, "h": 1.0},
        {"mu": 0.8, "mu0": 0.9, "impact": "newton:0.3"},
    )
    for f in (0.3, 1.1, 2.5)
    for A in (3.0, 10.0, 20.0)
]


@pytest.mark.parametrize("kw, f, A", GRID)
def test_no_corner_below_the_base_and_energy_balanced_over_a_grid(kw, f, A):
    model = rs.preset("housner-block", **kw)
    res = rs.simulate(model, rs.Sine(A, f), 5.0)
    s = res.summary()
    assert res.status in ("completed", "overturned"), res.message
    assert lowest_corner(model, res) > -1e-9
    assert s["max_penetration"] < 1e-9
    assert s["energy_residual"] < 1e-6
    # the forces of every closed site push (free-flight pivot)
    for site in ("A", "B"):
        ln = res.series[f"lam_n_{site}"]
        assert np.all(ln[np.isfinite(ln)] >= -1e-6 * model.body.M * G)


@pytest.mark.parametrize("a_over_g", [0.3, 0.6, 1.0])
def test_step_of_base_acceleration_on_a_slender_block(a_over_g):
    model = rs.preset("housner-block", b=0.25, h=1.0, mu=0.2, mu0=0.2)
    res = rs.simulate(model, step(a_over_g * G), 1.0)
    assert res.status in ("completed", "overturned")
    assert lowest_corner(model, res) > -1e-9
    # theta never turns the block about its pivot the wrong way: it tips away from the push
    assert np.min(res.series["theta"]) > -1e-12


def test_friction_never_adds_energy_and_impacts_never_add_energy():
    res = rs.simulate(rs.preset("housner-block", mu=0.3, mu0=0.4, impact="newton:0.5"), rs.Sine(9.0, 1.5), 5.0)
    Df, Di = res.series["D_friction"], res.series["D_impact"]
    assert np.all(np.diff(Df) >= -1e-9) and Df[-1] > 0.0
    assert np.all(np.diff(Di) >= -1e-9)
    assert all(e.energy_lost >= -1e-9 for e in res.events if e.kind == "impact")
    assert res.summary()["energy_residual"] < 1e-6


def test_energy_is_conserved_when_nothing_dissipates():
    res = rs.simulate(rs.preset("housner-block", mu=0.0, mu0=0.0, impact="newton:1"), rs.Sine(0.0, 1.0), 3.0, theta0=0.1)
    impacts = [e for e in res.events if e.kind == "impact"]
    assert len(impacts) >= 5
    assert all(abs(e.energy_lost) < 1e-9 * res.model.body.M for e in impacts)
    T, V = res.series["T"], res.series["V"]
    E = T + V
    assert np.ptp(E) / np.max(np.abs(V - V[0])) < 1e-7
    assert res.summary()["energy_residual"] < 1e-7


def test_the_energy_audit_balances_a_forced_run():
    res = rs.simulate(rs.preset("housner-block", mu=0.4, mu0=0.5), rs.Sine(8.0, 1.2), 4.0)
    s = res.series
    E = s["T"] + s["V"] - s["W_base"] + s["D_friction"] + s["D_impact"]
    scale = max(np.max(s["T"]), np.max(np.abs(s["V"] - s["V"][0])), np.max(np.abs(s["W_base"])))
    assert np.max(np.abs(E - E[0])) / scale < 1e-7
    assert res.summary()["energy_residual"] < 1e-7


# --- flight --------------------------------------------------------------------------


def test_flight_and_landing_under_a_vertical_base_acceleration_below_minus_g():
    """Relative to the base the block rises at -(g + a_Y) = g/2 for 0.2 s, then falls at g."""
    res = rs.simulate(rs.preset("housner-block"), step(ay=-1.5 * G, until=0.2), 1.0)
    assert res.events[0].kind == "lift-off" and res.events[0].t == 0.0
    land = next(e for e in res.events if e.kind == "impact")
    v, d = 0.5 * G * 0.2, 0.25 * G * 0.2**2
    expected = 0.2 + (v + math.sqrt(v * v + 2 * G * d)) / G
    assert land.t == pytest.approx(expected, abs=2e-4)
    fl = (res.series["state"] == "free-flight") & (res.series["t"] < 0.2)
    t = res.series["t"][fl]
    np.testing.assert_allclose(res.series["Y"][fl] - 1.2, 0.25 * G * t**2, atol=1e-9)


# --- impacts -------------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.05, 0.2, 1.0])
def test_friction_limited_corner_impact_matches_the_closed_form(mu):
    b, h, w = 0.5, 1.0, -1.3
    model = rs.preset("housner-block", b=b, h=h, mu=mu, mu0=mu, impact="newton:0")
    out = rs.impact(model, (0.0, h, 0.0), (-h * w, b * w, w), "A")
    ref = corner_impact(b, h, mu, mu)
    assert out.regime == ref["regime"]
    assert out.v[2] / w == pytest.approx(ref["ratio"], rel=1e-12)
    np.testing.assert_allclose(out.v[:2] / w, ref["vG_over_omega"], rtol=1e-12, atol=1e-15)
    T0 = 0.5 * model.body.M * (h * h + b * b) * w * w + 0.5 * model.body.I * w * w
    assert out.energy_lost / T0 == pytest.approx(ref["energy_loss"], rel=1e-12)
    assert out.impulse[0] > 0.0 and abs(out.impulse[1]) <= mu * out.impulse[0] * (1 + 1e-12)


def test_newton_zero_with_enough_friction_equals_housner():
    b, h, w = 0.7, 1.2, -0.8
    q, v = (0.0, h, 0.0), (-h * w, b * w, w)
    hous = rs.impact(rs.preset("housner-block", mu0=5.0, mu=5.0), q, v, "A", law="housner")
    newt = rs.impact(rs.preset("housner-block", mu0=5.0, mu=5.0), q, v, "A", law="newton:0")
    np.testing.assert_allclose(newt.v, hous.v, rtol=1e-12, atol=1e-14)
    assert newt.regime == "stick"


def test_every_impact_in_a_run_carries_impulse_and_energy():
    res = rs.simulate(rs.preset("housner-block", impact="newton:0.2"), rs.Sine(8.0, 1.0), 4.0)
    impacts = [e for e in res.events if e.kind == "impact"]
    assert len(impacts) > 10
    for e in impacts:
        assert e.impulse is not None and e.impulse[0] >= 0.0 and e.energy_lost >= -1e-9 and e.regime in ("stick", "slide")
    assert res.summary()["energy_lost_impacts"] == pytest.approx(res.series["D_impact"][-1], rel=1e-9)


# --- overturning criteria ------------------------------------------------------------


def one_sine(A, wp):
    t = np.linspace(0.0, 2 * math.pi / wp, 2001)
    return rs.Record(np.append(t, 20.0), np.append(A * np.sin(wp * t), 0.0))


def test_slender_block_passes_its_static_limit_and_comes_back_with_fall():
    b, h = 0.2, 1.0
    alpha, p = math.atan(b / h), math.sqrt(3 * G / (4 * math.hypot(b, h)))
    exc = one_sine(9.0 * G * math.tan(alpha), 6.0 * p)
    static = rs.simulate(rs.preset("housner-block", b=b, h=h), exc, 6.0)
    fall = rs.simulate(rs.preset("housner-block", b=b, h=h, overturn="fall"), exc, 6.0)
    assert static.status == "overturned"
    s = fall.summary()
    assert fall.status == "completed" and s["t_static_limit"] == pytest.approx(static.t_overturn, abs=1e-9)
    assert s["max_abs_theta"] > alpha + 0.02
    assert "static-limit" in [e.kind for e in fall.events]


def test_fall_angle_ends_the_run():
    model = rs.preset("housner-block", b=0.2, h=1.0, overturn="fall", fall_angle=1.0)
    res = rs.simulate(model, step(6.0), 5.0)
    assert res.status == "overturned"
    assert res.summary()["max_abs_theta"] == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(rs.ParameterError, match="overturn"):
        rs.preset("housner-block", overturn="sideways")


def test_overturned_block_reports_the_tipping_angle_reached():
    """max |theta| includes the last partial step: at overturning it is alpha."""
    res = rs.simulate(rs.preset("housner-block"), rs.Sine(12.0, 0.5), 5.0)
    assert res.status == "overturned"
    assert res.summary()["max_abs_theta"] == pytest.approx(math.atan(0.7 / 1.2), abs=1e-9)


# --- bodies --------------------------------------------------------------------------


def test_outline_of_a_rectangle_is_the_housner_block():
    b, h, M = 0.7, 1.2, 18e3
    model = rs.Body.from_outline([(b, -h), (b, h), (-b, h), (-b, -h)], M=M, mu=1.0, mu0=1.0, impact="housner")
    ref = rs.preset("housner-block", b=b, h=h, M=M)
    assert model.body.I == pytest.approx(ref.body.I, rel=1e-12)
    exc = rs.Sine(8.0, 1.0)
    r1, r0 = rs.simulate(model, exc, 3.0), rs.simulate(ref, exc, 3.0)
    assert [e.kind for e in r1.events] == [e.kind for e in r0.events]
    assert r1.t_rock == pytest.approx(r0.t_rock, abs=1e-9)
    with pytest.raises(rs.ParameterError, match="points"):
        rs.Body.from_outline([(0, 0), (1, 1), (1, 0)], M=1.0)  # clockwise


def test_outline_with_density_and_shifted_centroid():
    # a trapezoid, wider at the bottom, given with its base on y = 0
    pts = [(-1.0, 0.0), (1.0, 0.0), (0.5, 2.0), (-0.5, 2.0)]
    model = rs.Body.from_outline(pts, density=100.0)
    area = 3.0
    assert model.body.M == pytest.approx(100.0 * area)
    # centroid height of a trapezoid of height H, top a, bottom b: H (2a + b) / (3 (a + b))
    yc = 2.0 * (2 * 1.0 + 2.0) / (3 * (1.0 + 2.0))
    assert model.rest[1] == pytest.approx(yc, rel=1e-12)
    res = rs.simulate(model, rs.Sine(12.0, 1.0), 2.0)
    assert res.status in ("completed", "overturned") and res.summary()["max_penetration"] < 1e-9


def test_rounded_block_rocks_slides_and_keeps_its_invariants():
    """Arcs on a line: uplift, slide-rock, impacts, sliding on both, seated again."""
    model = rs.preset("rounded-block", rc=0.05, mu=0.5, mu0=0.6)
    res = rs.simulate(model, rs.Sine(9.0, 1.2), 4.0)
    assert res.status in ("completed", "overturned"), res.message
    kinds = {e.kind for e in res.events}
    assert {"uplift", "slip-onset", "impact", "sliding", "seated"} <= kinds
    assert res.summary()["energy_residual"] < 1e-6
    assert res.summary()["max_penetration"] < 1e-9
    # rocking starts when a_X exceeds g (b - rc) / h: the arc's ground contact is the pivot
    up = next(e for e in res.events if e.kind == "uplift")
    assert up.t == pytest.approx(math.asin(G * 0.65 / 1.2 / 9.0) / (2 * math.pi * 1.2), abs=1e-6)


def test_finite_faces_stop_the_paper_body_sliding_off_its_lines():
    model = rs.preset("nozaki2009", mu0=0.0, mu=0.0)
    res = rs.simulate(model, rs.Sine(11.0, 1.2), 10.0)
    assert res.status in ("completed", "overturned", "failed")
    assert res.status != "completed" or res.summary()["max_penetration"] < 1e-9
    s1 = res.series["s1"]
    assert np.nanmax(np.abs(s1[np.isfinite(s1)])) <= model.params["face"] + 1e-9
    assert np.max(np.abs(res.series["X"])) < 5.0


def test_newton_impacts_never_make_energy(rng):
    """Random approach velocities of a block's corner, sticking and sliding, E from 0 to 1."""
    worst = math.inf
    hits = 0
    for _ in range(200):
        E, mu = rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.5)
        model = rs.preset("housner-block", mu=mu, mu0=mu * rng.uniform(1.0, 1.3), impact=f"newton:{E}")
        theta = rng.uniform(-0.3, 0.0)  # tilted onto A: only A touches
        # corner A on the ground: Y = h cos(theta) - b sin(theta)
        q = (0.0, 1.2 * math.cos(theta) - 0.7 * math.sin(theta), theta)
        v = rng.uniform(-2.0, 2.0, 3)
        out = rs.impact(model, q, v, "A")
        if out.impulse == (0.0, 0.0):  # A was not approaching the base
            assert np.array_equal(out.v, v)
            continue
        hits += 1
        T = 0.5 * model.body.M * (v[0] ** 2 + v[1] ** 2) + 0.5 * model.body.I * v[2] ** 2
        worst = min(worst, out.energy_lost / T)
    assert hits > 50 and worst >= -1e-9


def test_no_slide_model_keeps_its_energy_balance_with_newton_impacts():
    res = rs.simulate(rs.preset("housner-block", slide=False, impact="newton:0.5"), rs.Sine(8.0, 1.0), 4.0)
    assert res.status in ("completed", "overturned") and res.t_first_slip is None
    assert res.summary()["energy_residual"] < 1e-6
    assert all(e.regime == "stick" for e in res.events if e.kind == "impact")


def test_outline_stands_on_its_outermost_bottom_corners():
    model = rs.Body.from_outline([(-1.0, 0.0), (0.2, 0.0), (1.0, 0.0), (1.0, 2.0), (-1.0, 2.0)], M=100.0)
    assert [s.body.x for s in model.sites] == pytest.approx([1.0, -1.0])


def test_the_gap_is_continuous_past_the_end_of_a_face():
    from rockslide.contact.geometry import nearest_feature

    model = rs.preset("nozaki2009", face=0.05)
    _, S = model.pack()
    X0, Y0 = model.rest
    ux, uy = math.cos(0.5), math.sin(0.5)  # along face A
    gaps = []
    for shift in np.linspace(0.0, 0.1, 401):
        # slide the body along face A and press it 0.02 m into the arc
        f, gap, *_ = nearest_feature(S, 0, X0 - shift * ux + 0.02 * uy, Y0 - shift * uy - 0.02 * ux, 0.0)
        gaps.append(gap)
    assert np.max(np.abs(np.diff(gaps))) < 1e-3  # no jump where the face ends (at 0.05)


def test_no_consistent_state_ends_failed_naming_the_touching_site():
    """No-slide model with a free-flight pivot: the rolling pivot's normal force vanishes while it needs friction."""
    res = rs.simulate(rs.preset("nozaki2009", slide=False, pivot="free-flight"), rs.Sine(7.2, 0.3), 10.0, save_dt=-1)
    assert res.status == "failed"
    assert "No consistent contact state" in res.message and "(touching: B)" in res.message
