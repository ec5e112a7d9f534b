"""Each kind of event, triggered in a real run."""

import math

import numpy as np
import pytest

import rockslide as rs

G = 9.81


def kinds(res):
    return [(e.kind, e.site) for e in res.events]


def drop(amplitude):
    # the base drops: a_Y = -amplitude sin(2 pi 2 t)
    return rs.Sine(0.0, 1.0, vertical_amplitude=amplitude, vertical_frequency=2.0, vertical_phase=math.pi)


def test_seated_body_lifts_off_when_the_base_falls_faster_than_g_then_lands():
    res = rs.simulate(rs.preset("housner-block"), drop(1.5 * G), 1.0)
    t_expected = math.asin(1.0 / 1.5) / (2 * math.pi * 2.0)
    assert res.events[0].kind == "lift-off" and res.events[0].t == pytest.approx(t_expected, abs=1e-9)
    landing = [e for e in res.events if e.kind == "impact"]
    assert landing and landing[0].t > res.events[0].t
    assert res.status == "completed"


def test_pivot_lift_off_free_flight_and_bilateral_pull():
    exc = drop(2.0 * G)
    free = rs.simulate(rs.preset("housner-block"), exc, 0.6, theta0=0.1)
    lift = next(e for e in free.events if e.kind == "lift-off")
    assert lift.site == "B"
    # the corner needs a tangential force that does not vanish with lam_n, so
    # the shrinking cone lets it slip just before it lifts off
    before = [e for e in free.events if e.t < lift.t]
    assert all(e.kind == "slip-onset" and lift.t - e.t < 1e-4 for e in before)
    assert free.summary()["t_first_negative_lam_n"] == pytest.approx(lift.t)
    bil = rs.simulate(rs.preset("housner-block", pivot="bilateral"), exc, 0.6, theta0=0.1)
    assert bil.events[0].kind == "lam_n-negative"
    assert bil.summary()["t_first_negative_lam_n"] == pytest.approx(lift.t, abs=1e-5)
    assert "lift-off" not in [k for k, _ in kinds(bil)]


def test_slip_onset_and_slip_end_while_rocking():
    # mu0 above b/h: the block rocks first and its pivot slips as the excitation grows
    model = rs.preset("housner-block", mu=0.65, mu0=0.65)
    # steps of at most 2 ms, for the finite differences below
    res = rs.simulate(model, rs.Sine(10.0, 1.5), 3.0, solver=rs.Dop853(max_step=2e-3))
    k = [x for x, _ in kinds(res)]
    assert k[0] == "uplift" and "slip-onset" in k and "slip-end" in k
    s = res.summary()
    assert s["slipped"] and s["slip_distance"] > 0.0
    slip = res.series["state"] == "rocking-slip"
    assert slip.sum() > 10
    # Newton's law for G from finite differences of the saved velocities (adaptive steps: 2 %): the contact force
    # is M (a_G + a_b) + M g e_Y; on flat ground lam_t is its X part and lam_n its Y part
    t, Xd, Yd = res.t, res.Xd, res.Yd
    inner = slip & np.roll(slip, 1) & np.roll(slip, -1)
    dt = t[2:] - t[:-2]
    ok = inner[1:-1] & (dt > 0)
    aX_G = ((Xd[2:] - Xd[:-2]) / np.where(dt > 0, dt, 1.0))[ok]
    aY_G = ((Yd[2:] - Yd[:-2]) / np.where(dt > 0, dt, 1.0))[ok]
    M = model.body.M
    fx = M * (aX_G + res.aX[1:-1][ok])
    fy = M * (aY_G + G + res.aY[1:-1][ok])
    assert np.allclose(fx, res.lam_t[1:-1][ok], rtol=2e-2, atol=1e-2 * M * G)
    assert np.allclose(fy, res.lam_n[1:-1][ok], rtol=2e-2, atol=1e-2 * M * G)
    # and the slip is at the dynamic limit, against the slip velocity
    assert np.allclose(np.abs(fx), 0.65 * fy, rtol=2e-2, atol=1e-2 * M * G)
    assert np.all(np.sign(fx) == -np.sign(res.slip_velocity[1:-1][ok]))
    # while sticking, the static cone holds
    stick = res.series["state"] == "rocking-stick"
    assert all(abs(res.series["lam_t"][stick]) <= 0.65 * abs(res.series["lam_n"][stick]) * (1 + 1e-9) + 1e-6)


def test_rocking_overturn_and_impacts_logged():
    res = rs.simulate(rs.preset("nozaki2009", slide=False), rs.Sine(11.0, 1.2), 10.0)
    k = kinds(res)
    assert k[0] == ("uplift", "B")
    assert ("rocking", "B") in k and ("impact", "A") in k
    assert k[-1][0] == "overturn" and res.status == "overturned"
    assert res.summary()["n_impacts"] == sum(1 for x, _ in k if x == "impact")
    assert res.t_rock < res.t_overturn


def test_ratio_one_keeps_the_angular_velocity_through_impacts():
    res = rs.simulate(rs.preset("nozaki2009", slide=False), rs.Sine(11.0, 1.2), 10.0)
    for e in res.events:
        if e.kind == "impact":
            assert e.omega_after == pytest.approx(e.omega_before, rel=1e-12)


def test_the_seat_of_the_paper_body_holds():
    # the normals of the two lines meet near G: a horizontal push has almost no
    # moment about that point, so the seated body does not slide on both arcs
    noz = rs.simulate(rs.preset("nozaki2009"), rs.Sine(11.0, 1.2), 10.0)
    assert not noz.summary()["slid_on_both"]
    ns = rs.simulate(rs.preset("housner-block", slide=False, mu0=0.3), rs.Sine(4.0, 1.0), 2.0)
    assert not ns.summary()["slid_on_both"] and ns.events == []
