"""MODEL.md section 8: checks that hold exactly."""

import math

import numpy as np
import pytest

import rockslide as rs

b, h, M = 0.7, 1.2, 18e3
I = M * (b * b + h * h) / 3.0
R = math.hypot(b, h)
IO = I + M * R * R
alpha = math.atan(b / h)


@pytest.fixture(scope="module")
def free_rocking():
    # steps of at most 5 ms: enough saved states between impacts to see a drift
    return rs.simulate(rs.preset("housner-block"), rs.Sine(0.0, 1.0), 3.0, theta0=0.15, solver=rs.Dop853(rtol=1e-11, max_step=5e-3))


def energy(res):
    s = res.series
    return 0.5 * M * (s["Xd"] ** 2 + s["Yd"] ** 2) + 0.5 * I * s["thetad"] ** 2 + M * 9.81 * s["Y"]


def test_energy_conserved_between_impacts(free_rocking):
    res = free_rocking
    E = energy(res)
    t = res.t
    cuts = [0.0] + [e.t for e in res.events if e.kind == "impact"][:6]
    assert len(cuts) == 7
    for a, c in zip(cuts[:-1], cuts[1:], strict=True):
        seg = (t > a) & (t < c)
        assert seg.sum() > 5
        drift = np.ptp(E[seg]) / E[seg][0]
        assert drift < 1e-8, (a, c, drift)


def test_housner_impact_ratio_at_every_impact(free_rocking):
    ratio = 1.0 - M * R * R * (1.0 - math.cos(2 * alpha)) / IO
    assert ratio == pytest.approx(1.0 - 1.5 * math.sin(alpha) ** 2)  # uniform block form
    impacts = [e for e in free_rocking.events if e.kind == "impact"]
    assert len(impacts) >= 10
    for e in impacts:
        assert e.omega_after / e.omega_before == pytest.approx(ratio, abs=1e-9)


def test_zeno_series_returns_to_seated(free_rocking):
    kinds = [e.kind for e in free_rocking.events]
    assert "seated" in kinds
    assert free_rocking.status == "completed"
    assert free_rocking.series["state"][-1] == "seated"
    assert free_rocking.summary()["max_constraint_residual"] < 1e-12


@pytest.mark.parametrize("A, f", [(8.0, 1.0), (6.0, 2.5), (12.0, 0.3)])
def test_uplift_when_excitation_first_exceeds_g_b_over_h(A, f):
    res = rs.simulate(rs.preset("housner-block"), rs.Sine(A, f), 1.0 / f)
    up = [e for e in res.events if e.kind == "uplift"][0]
    expected = math.asin(9.81 * b / h / A) / (2 * math.pi * f)
    assert up.t == pytest.approx(expected, abs=1e-6)
    assert up.site == "B"  # the base accelerates right, the body tips left


def test_huge_friction_slide_model_equals_no_slide_model():
    exc = rs.Sine(11.0, 1.2)
    r1 = rs.simulate(rs.preset("nozaki2009", slide=True, mu=1e6, mu0=1e6), exc, 10.0)
    r0 = rs.simulate(rs.preset("nozaki2009", slide=False), exc, 10.0)
    assert r1.t_first_slip is None
    assert r1.t_overturn == pytest.approx(r0.t_overturn, abs=1e-9)
    t = np.linspace(0.0, r0.t_overturn, 400)
    assert np.max(np.abs(np.interp(t, r1.t, r1.theta) - np.interp(t, r0.t, r0.theta))) < 1e-9


def test_adaptive_and_rk4_agree_on_overturning_time():
    model = rs.preset("nozaki2009", slide=False)
    exc = rs.Sine(11.0, 0.5)
    ra = rs.simulate(model, exc, 1.2)
    rk = rs.simulate(model, exc, 1.2, method="rk4", dt=1e-6)
    assert ra.status == rk.status == "overturned"
    assert ra.t_overturn == pytest.approx(rk.t_overturn, abs=1e-5)
    assert rk.summary()["max_constraint_residual"] < 1e-12


def test_constraint_residuals_at_round_off_with_slip():
    res = rs.simulate(rs.preset("nozaki2009"), rs.Sine(11.0, 1.2), 10.0)
    assert res.summary()["max_constraint_residual"] < 1e-12


def test_a_solver_with_a_tableau_of_its_own_is_stepped_with_it():
    # the kernels' tableau is kept per solver class: an instance whose tableau
    # differs (here a weight vector of its own) must not be given the class's
    from rockslide.integrate.solvers import Dop853

    class Halved(Dop853):
        @property
        def b(self):
            return Dop853.b * 0.5

    base = Dop853().tableau()
    assert Dop853(rtol=1e-8).tableau() is base
    own = Halved().tableau()
    np.testing.assert_array_equal(own.b, Dop853.b * 0.5)
    np.testing.assert_array_equal(Dop853().tableau().b, Dop853.b)


def test_dop853s_absolute_tolerance_follows_its_relative_one():
    from rockslide.integrate.solvers import Dop853

    assert Dop853().atol == Dop853().rtol == 1e-10
    assert Dop853(rtol=1e-12).atol == 1e-12
    assert Dop853(rtol=1e-12, atol=1e-9).atol == 1e-9
    with pytest.raises(rs.ParameterError, match="atol"):
        Dop853(atol=-1.0)
    # The block released from rest at theta0 rocks on its corner until theta = 0; the time is
    # the energy integral int dtheta / |theta'|, with |theta'|^2 = 4 p^2 sin(alpha - theta0 + x)
    # sin(x), theta = theta0 - u^2, x = u^2 / 2 (no cancellation), by 40-point Gauss-Legendre
    # (smooth in u).  Rocking on its corner the run steps the tilt alone (dynamics.pivot), whose
    # error is far below either tolerance here: the impact lands within the event tolerance
    # xtol of the exact time, and with xtol 1e-14 within 3e-13 s (the integration's own error).
    M, I, g, b, h, th0 = 18000.0, 11580.0, 9.81, 0.7, 1.2, 0.15
    R, alpha = math.hypot(b, h), math.atan2(b, h)
    p2 = M * g * R / (I + M * R * R)
    x, w = np.polynomial.legendre.leggauss(40)
    u = 0.5 * math.sqrt(th0) * (x + 1.0)
    speed = np.sqrt(4.0 * p2 * np.sin(alpha - th0 + 0.5 * u * u) * np.sin(0.5 * u * u)) / u
    t_exact = 0.5 * math.sqrt(th0) * float(np.dot(w, 2.0 / speed))
    model = rs.preset("housner-block")
    d = model.describe()
    assert (d["M"], d["I"], d["g"], d["b"], d["h"]) == (M, I, g, b, h)
    for xtol, bound in ((1e-12, 1e-12), (1e-14, 3e-13)):
        for rtol in (None, 1e-12):
            r = rs.simulate(model, rs.Sine(0.0, 1.0), 0.5, theta0=th0, save_dt=-1, rtol=rtol, xtol=xtol)
            t_impact = next(e.t for e in r.events if e.kind == "impact")
            assert abs(t_impact - t_exact) < bound, (xtol, rtol, t_impact - t_exact)
