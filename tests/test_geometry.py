"""Profile geometry, gaps and constraint Jacobians against finite differences."""

import math

import numpy as np
import pytest

import rockslide as rs
from rockslide.contact.geometry import body_point, closest_contact, profile_eval
from rockslide.contact.jacobians import constraint_terms, n_rows, rolling_terms
from rockslide.model import Arc, Line, Point, Site


def _sites():
    noz = rs.preset("nozaki2009")
    blk = rs.preset("housner-block")
    return {
        "line-on-arc": noz.sites[0].pack()[0],
        "point-on-line": blk.sites[1].pack()[0],
        "point-on-arc": Site("p", Point(0.3, -1.0), Arc(0.3, -0.05, 0.05)).pack()[0],
        "arc-on-line": Site("a", Arc(0.5, -0.9, 0.1), Line(0, 0, 1, 0)).pack()[0],
        "arc-on-arc": Site("aa", Arc(0.5, -0.9, 0.1), Arc(0.5, -0.2, 0.05)).pack()[0],
    }


SITES = _sites()


def _C(site, q, s):
    C = np.empty(3)
    Cq = np.empty((3, 3))
    Cs = np.empty((3, 2))
    gam = np.empty(3)
    constraint_terms(site, q, s, np.zeros(3), np.zeros(2), C, Cq, Cs, gam)
    return C[: n_rows(site)].copy(), Cq[: n_rows(site)].copy(), Cs[: n_rows(site)].copy()


@pytest.mark.parametrize("name", list(SITES))
def test_jacobians_match_finite_differences(name, rng):
    site = SITES[name]
    point = int(site[0]) == 0
    for _ in range(5):
        q = np.array([rng.normal(0, 0.1), 1.0 + rng.normal(0, 0.1), rng.normal(0, 0.3)])
        s = np.array([0.0 if point else rng.normal(0, 0.5), rng.normal(1.0, 0.5)])
        _, Cq, Cs = _C(site, q, s)
        eps = 1e-6
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = eps
            fd = (_C(site, q + dq, s)[0] - _C(site, q - dq, s)[0]) / (2 * eps)
            np.testing.assert_allclose(Cq[:, j], fd, atol=1e-8)
        cols = [1] if point else [0, 1]
        for c, j in enumerate(cols):
            ds = np.zeros(2)
            ds[j] = eps
            fd = (_C(site, q, s + ds)[0] - _C(site, q, s - ds)[0]) / (2 * eps)
            np.testing.assert_allclose(Cs[:, c], fd, atol=1e-8)


@pytest.mark.parametrize("name", list(SITES))
def test_gamma_is_the_quadratic_part_of_the_second_derivative(name, rng):
    """``C'' = Cq q'' + Cs s'' - gamma``: along a path of zero accelerations ``C'' = -gamma``."""
    site = SITES[name]
    point = int(site[0]) == 0
    q0 = np.array([0.05, 1.0, 0.2])
    s0 = np.array([0.0 if point else 0.1, 1.2])
    qd = np.array([0.3, -0.2, 0.7])
    sd = np.array([0.0 if point else 0.4, -0.5])
    C = np.empty(3)
    Cq = np.empty((3, 3))
    Cs = np.empty((3, 2))
    gam = np.empty(3)
    constraint_terms(site, q0, s0, qd, sd, C, Cq, Cs, gam)
    h = 1e-4
    Cp = _C(site, q0 + h * qd, s0 + h * sd)[0]
    Cm = _C(site, q0 - h * qd, s0 - h * sd)[0]
    C0 = _C(site, q0, s0)[0]
    second = (Cp - 2 * C0 + Cm) / h**2
    np.testing.assert_allclose(second, -gam[: n_rows(site)], atol=2e-6)


def test_rolling_row_is_the_tangential_material_velocity(rng):
    site = SITES["line-on-arc"]
    q = np.array([0.01, 1.2, 0.1])
    s = np.array([0.0, 2.1])
    qd = np.array([0.2, 0.1, -0.4])
    B = np.empty(3)
    rolling_terms(site, q, s, qd, np.zeros(2), B)
    _, _, ax, ay = body_point(site, q[0], q[1], q[2], s[0])
    v = np.array([qd[0] - qd[2] * ay, qd[1] + qd[2] * ax])
    n_here = np.array([math.cos(s[1]), math.sin(s[1])])
    t_here = np.array([n_here[1], -n_here[0]])
    assert B @ qd == pytest.approx(t_here @ v, abs=1e-14)


def test_profiles_points_and_derivatives():
    ux, uy, dux, duy, ddux, dduy = profile_eval(np.array([2.0, 1.0, 2.0, 0.5, 0, 0, 0]), 1, math.pi / 2)
    assert (ux, uy) == pytest.approx((1.0, 2.5))
    assert (dux, duy) == pytest.approx((-0.5, 0.0))
    assert (ddux, dduy) == pytest.approx((0.0, -0.5))
    ux, uy, dux, duy, _, _ = profile_eval(np.array([1.0, 1.0, 2.0, 0.6, 0.8, 0, 0]), 1, 2.0)
    assert (ux, uy, dux, duy) == pytest.approx((2.2, 3.6, 0.6, 0.8))


def test_gaps_of_the_presets_at_rest_and_tilted():
    blk = rs.preset("housner-block")
    A = blk.sites[0].pack()[0]
    gap, _, s2, nx, ny = closest_contact(A, 0.0, 1.2, 0.0)
    assert gap == pytest.approx(0.0, abs=1e-15) and s2 == pytest.approx(0.7) and (nx, ny) == (0.0, 1.0)
    # tilt about B by +0.1 rad: corner A rises by 2b sin(0.1)
    th = 0.1
    X = -0.7 + math.cos(th) * 0.7 - math.sin(th) * 1.2
    Y = math.sin(th) * 0.7 + math.cos(th) * 1.2
    gap, *_ = closest_contact(A, X, Y, th)
    assert gap == pytest.approx(1.4 * math.sin(th), rel=1e-12)
    noz = rs.preset("nozaki2009")
    for site in noz.sites:
        gap, s1, s2, _, _ = closest_contact(site.pack()[0], 0.0, 1.2, 0.0)
        assert abs(gap) < 1e-15 and abs(s1) < 1e-15
    # MODEL.md: the base parameter at rest is the angle of the line's inward normal
    _, _, s2, _, _ = closest_contact(noz.sites[0].pack()[0], 0.0, 1.2, 0.0)
    assert s2 == pytest.approx(0.5 + math.pi / 2)
