"""The eliminated solve of the integrator against the dense augmented solve (the reference path).

Both are evaluated on the states that real runs visit (rocking in stick and
in slip, sliding on both sites, free flight; lines on arcs, corners on a
flat base, rounded corners), and the eliminated solve is checked against
the constraint rows written out here: ``Cq q'' + Cs s'' = gamma`` at every
closed site, and Newton-Euler about G.
"""

import numpy as np
import pytest

import rockslide as rs
from rockslide.contact.geometry import n_params
from rockslide.contact.jacobians import constraint_terms, n_rows, rolling_terms
from rockslide.dynamics.augmented import contact_moment
from rockslide.dynamics.rates import accelerations, accelerations_full
from rockslide.dynamics.reduced import lever_x, new_work
from rockslide.dynamics.state import IW, NQ, NSITE, NY, OPEN, P_G, P_M, s_index
from rockslide.excitation import exc_eval
from rockslide.integrate import kernel as kn
from rockslide.integrate.hybrid import _Run
from rockslide.integrate.solvers import Dopri5

CASES = [
    ("nozaki2009", True, {}, rs.Sine(11.0, 1.2), 6.0),
    ("nozaki2009", False, {}, rs.Sine(11.0, 1.2), 2.5),
    ("housner-block", True, {"mu": 0.3, "mu0": 0.35}, rs.Sine(6.0, 2.0), 3.0),
    ("rounded-block", True, {"mu": 0.4, "mu0": 0.4}, rs.Sine(8.0, 1.5), 3.0),
    ("housner-block", True, {"mu": 0.2, "mu0": 0.2}, rs.Sine(4.0, 1.0), 2.0),
]


def visited_states(name, slide, over, exc, duration):
    model = rs.preset(name, slide=slide, **over)
    run = _Run(model, exc, duration, Dopri5(), 0.0, 0.01, 1e-6, 1e-12)
    run.run(0.0, 0.0)
    rows = np.vstack(run.rows)
    return model, run, rows


def saved_state(run, row):
    """A saved row of a run as ``(t, y, cs, sig, feat, aX, aY)``."""
    t, y = row[0], row[1 : 1 + NY].copy()
    cs = row[kn.COL_CS : kn.COL_CS + NSITE].astype(np.int64)
    sig = row[kn.COL_SIG : kn.COL_SIG + NSITE].copy()
    feat = row[kn.COL_FEAT : kn.COL_FEAT + NSITE].astype(np.int64)
    aX, aY = exc_eval(t, run.ekind, run.epar, run.etab)
    return t, y, cs, sig, feat, aX, aY


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}-{c[1]}-{i}" for i, c in enumerate(CASES)])
def test_eliminated_solve_equals_dense_solve(case):
    model, run, rows = visited_states(*case)
    P, S = run.P, run.S
    wk = new_work()
    modes = set()
    worst = 0.0
    for row in rows:
        t, y, cs, sig, feat, aX, aY = saved_state(run, row)
        yd1, lam1 = np.empty(NY), np.empty((NSITE, 2))
        yd2, lam2 = np.empty(NY), np.empty((NSITE, 2))
        accelerations(cs, sig, feat, y, aX, aY, P, S, yd1, lam1, wk)
        accelerations_full(cs, sig, feat, y, aX, aY, P, S, yd2, lam2)
        modes.add(tuple(cs))
        scale_a = 1.0 + np.max(np.abs(yd2[NQ : 2 * NQ]))
        scale_f = model.body.M * model.g
        worst = max(worst, np.max(np.abs(yd1[: 2 * NQ] - yd2[: 2 * NQ])) / scale_a)
        np.testing.assert_allclose(yd1[: 2 * NQ], yd2[: 2 * NQ], rtol=0, atol=1e-9 * scale_a)
        np.testing.assert_allclose(np.nan_to_num(lam1), np.nan_to_num(lam2), rtol=0, atol=1e-9 * scale_f)
    assert len(modes) >= 2, modes


@pytest.mark.parametrize("case", CASES[:4], ids=[f"{c[0]}-{c[1]}-{i}" for i, c in enumerate(CASES[:4])])
def test_eliminated_solve_satisfies_constraint_rows_and_newton_euler(case):
    model, run, rows = visited_states(*case)
    P, S = run.P, run.S
    M, I, g = model.body.M, model.body.I, model.g
    wk = new_work()
    checked = 0
    for row in rows:
        t, y, cs, sig, feat, aX, aY = saved_state(run, row)
        if np.all(cs != OPEN) and not np.all(cs == 2):
            continue  # seated: nothing moves
        yd, lam = np.empty(NY), np.empty((NSITE, 2))
        accelerations(cs, sig, feat, y, aX, aY, P, S, yd, lam, wk)
        qdd = yd[NQ : NQ + 3]
        force = np.array([-M * aX, -M * (g + aY)])
        moment = 0.0
        for k in range(NSITE):
            if cs[k] == OPEN:
                continue
            site = S[k, feat[k]]
            i0 = s_index(k)
            C, Cq, Cs, gam = np.empty(3), np.empty((3, 3)), np.empty((3, 2)), np.empty(3)
            constraint_terms(site, y[0:3], y[i0 : i0 + 2], y[NQ : NQ + 3], y[NQ + i0 : NQ + i0 + 2], C, Cq, Cs, gam)
            nr, ns = n_rows(site), n_params(site)
            sdd = yd[NQ + i0 : NQ + i0 + 2] if ns == 2 else yd[NQ + i0 + 1 : NQ + i0 + 2]
            resid = Cq[:nr] @ qdd + Cs[:nr, :ns] @ sdd - gam[:nr]
            assert np.max(np.abs(resid)) < 1e-9 * (1.0 + np.max(np.abs(gam[:nr]))), resid
            # the contact force from (lam_n, lam_t) along the base normal and tangent
            nx, ny = _normal(site, y, k)
            force += lam[k, 0] * np.array([nx, ny]) + lam[k, 1] * np.array([ny, -nx])
            moment += contact_moment(site, y, k, lam[k, 0], lam[k, 1])
        np.testing.assert_allclose(M * qdd[:2], force, rtol=0, atol=1e-9 * M * g)
        assert abs(I * qdd[2] - moment) < 1e-9 * M * g * model.params.get("h", 1.0)
        checked += 1
    assert checked > 20


def _normal(site, y, k):
    from rockslide.contact.geometry import base_normal

    nx, ny, _, _, _, _ = base_normal(site, y[s_index(k) + 1])
    return nx, ny


@pytest.mark.parametrize("pair", ["corner on a line", "line on an arc"])
def test_pivot_closed_forms_equal_the_general_elimination_to_the_bit(pair):
    """The closed forms of a rocking body (``pivot_rates``) drop only factors that are exactly
    0 or 1: on every visited state of a Housner block (corners on flat ground) and of the
    paper's body (its face on rounded supports) they give the rates, forces, lever and slip
    velocity of the general elimination (``solve_rates``) to the bit."""
    from rockslide.dynamics.reduced import pivot_rates, solve_rates, tangential_velocity

    used = slipping = 0
    rocking = {
        "corner on a line": [
            ("housner-block", True, {}, rs.Sine(11.0, 1.2), 4.0),  # rocking in stick
            ("housner-block", True, {"mu": 0.6, "mu0": 0.6}, rs.Sine(10.0, 1.5), 4.0),  # and in slip
        ],
        "line on an arc": [
            ("nozaki2009", True, {}, rs.Sine(11.0, 1.2), 4.0),  # stick and slip
            ("nozaki2009", False, {}, rs.Sine(11.0, 1.2), 2.7),
        ],
    }[pair]
    for case in rocking:
        model, run, rows = visited_states(*case)
        P, S = run.P, run.S
        for row in rows:
            t, y, cs, sig, feat, aX, aY = saved_state(run, row)
            wk1, wk2 = new_work(), new_work()
            yd1, lam1 = np.zeros(NY), np.empty((NSITE, 2))
            yd2, lam2 = np.zeros(NY), np.empty((NSITE, 2))
            if not pivot_rates(cs, sig, feat, y, aX, aY, P, S, yd1, lam1, wk1):
                continue
            solve_rates(cs, sig, feat, y, aX, aY, P, S, yd2, lam2, wk2)
            k = int(np.flatnonzero(cs != OPEN)[0])
            assert np.array_equal(yd1[NQ : 2 * NQ], yd2[NQ : 2 * NQ]), (t, yd1 - yd2)
            assert np.array_equal(lam1, lam2)
            assert lever_x(wk1, k) == lever_x(wk2, k)
            assert tangential_velocity(wk1, k, y) == tangential_velocity(wk2, k, y)
            used += 1
            slipping += int(cs[k] == 2)
    assert used > 500 and slipping > 40, (used, slipping)


def _pivot_states():
    """``(run, t, y, cs, sig, feat, aX, aY, pair)`` of the visited states rocking on a sticking
    corner on flat ground or face on a rounded support."""
    from rockslide.dynamics import pivot as pv

    for case in (CASES[0], CASES[1], CASES[2], ("housner-block", False, {}, rs.Sine(11.0, 1.2), 4.0)):
        _, run, rows = visited_states(*case)
        for row in rows:
            t, y, cs, sig, feat, aX, aY = saved_state(run, row)
            pair = pv.pivot_kind(cs, feat, run.S)
            if pair != pv.PIVOT_NONE:
                yield run, t, y, cs, sig, feat, aX, aY, pair


def model_weight(run):
    return run.P[P_M] * run.P[P_G]


def test_one_degree_of_freedom_equation_equals_the_elimination_on_the_constraints():
    """Rocking on a sticking corner on flat ground or face on a rounded support, the tilt's
    equation of :mod:`rockslide.dynamics.pivot` (the augmented system projected on the one motion
    the constraints allow) gives the elimination's theta'' (:mod:`rockslide.dynamics.reduced`) at
    every such visited state, to round-off; the state it makes of ``theta, theta'`` is the visited
    one, and keeps every constraint row and the rolling row, in positions and in velocities."""
    from rockslide.dynamics import pivot as pv

    checked = {pv.POINT_ON_LINE: 0, pv.LINE_ON_ARC: 0}
    anc = np.empty(pv.AN_WIDTH)
    for run, t, y, cs, sig, feat, aX, aY, pair in _pivot_states():
        P, S = run.P, run.S
        k = int(np.flatnonzero(cs != OPEN)[0])
        site = S[k, feat[k]]
        pv.anchor(pair, k, site, y, P, anc)
        on = y.copy()
        pv.pivot_state(anc, y[2], y[NQ + 2], on)
        np.testing.assert_allclose(on[: 2 * NQ], y[: 2 * NQ], rtol=0, atol=1e-9 * (1.0 + np.max(np.abs(y[: 2 * NQ]))))
        # the constraints, written out by contact.jacobians, at a tilt the anchor has not seen
        th = y[2] + 0.01
        pv.pivot_state(anc, th, y[NQ + 2], on)
        i0 = s_index(k)
        C, Cq, Cs, gam = np.empty(3), np.empty((3, 3)), np.empty((3, 2)), np.empty(3)
        constraint_terms(site, on[:3], on[i0 : i0 + 2], on[NQ : NQ + 3], on[NQ + i0 : NQ + i0 + 2], C, Cq, Cs, gam)
        nr, ns = n_rows(site), n_params(site)
        sd = on[NQ + i0 : NQ + i0 + 2] if ns == 2 else on[NQ + i0 + 1 : NQ + i0 + 2]
        assert np.max(np.abs(C[:nr])) < 1e-12 and np.max(np.abs(Cq[:nr] @ on[NQ : NQ + 3] + Cs[:nr, :ns] @ sd)) < 1e-12
        B = np.empty(3)
        rolling_terms(site, on[:3], on[i0 : i0 + 2], on[NQ : NQ + 3], on[NQ + i0 : NQ + i0 + 2], B)
        assert abs(B @ on[NQ : NQ + 3]) < 1e-12
        # the velocity of G the tilt makes (the work's rate below is the d'Alembert force's power on it)
        Awx, Awy = pv._arm(anc, on[2])[4:]
        assert (Awy * on[NQ + 2], -Awx * on[NQ + 2]) == (on[NQ], on[NQ + 1])
        # theta'' of the tilt's equation and of the elimination, the work's rate, the contact
        # force and the contact point's offset from G: under the run's base acceleration and
        # under one with a vertical part too
        for bX, bY in ((aX, aY), (aX - 2.0, 1.5)):
            thdd, w_rate = pv.tilt_rates(anc, on[2], on[NQ + 2], bX, bY)
            yd, lam, wk = np.empty(NY), np.empty((NSITE, 2)), new_work()
            accelerations(cs, sig, feat, on, bX, bY, P, S, yd, lam, wk)
            assert abs(thdd - yd[NQ + 2]) <= 1e-12 * (1.0 + abs(yd[NQ + 2])), (t, thdd, yd[NQ + 2])
            assert abs(w_rate - yd[IW]) <= 1e-12 * (1.0 + abs(yd[IW]))
            thdd2, w_rate2, lam_n, lam_t, lever = pv.pivot_forces(anc, on[2], on[NQ + 2], bX, bY)
            assert (thdd2, w_rate2) == (thdd, w_rate)
            np.testing.assert_allclose([lam_n, lam_t], lam[k], rtol=0, atol=1e-9 * model_weight(run))
            assert abs(lever - lever_x(wk, k)) < 1e-12
        checked[pair] += 1
    assert min(checked.values()) > 100, checked


def test_coordinate_errors_are_the_derivatives_of_the_state():
    """The errors the step control gives the coordinates made of the tilt
    (:func:`~rockslide.dynamics.pivot.coordinate_errors`) are the derivatives of
    :func:`~rockslide.dynamics.pivot.pivot_state` by the tilt and by its rate (central differences)."""
    from rockslide.dynamics import pivot as pv

    anc = np.empty(pv.AN_WIDTH)
    seen = set()
    for run, _t, y, cs, _sig, feat, _aX, _aY, pair in _pivot_states():
        if pair in seen:
            continue
        seen.add(pair)
        k = int(np.flatnonzero(cs != OPEN)[0])
        pv.anchor(pair, k, run.S[k, feat[k]], y, run.P, anc)
        th, om, d = y[2], y[NQ + 2] + 0.3, 1e-6
        for e_th, e_om in ((1.0, 0.0), (0.0, 1.0)):
            hi, lo, err, err3 = y.copy(), y.copy(), np.empty(2 * NQ), np.empty(2 * NQ)
            pv.pivot_state(anc, th + d * e_th, om + d * e_om, hi)
            pv.pivot_state(anc, th - d * e_th, om - d * e_om, lo)
            pv.coordinate_errors(anc, th, om, e_th, e_om, 2.0 * e_th, 2.0 * e_om, err, err3)
            np.testing.assert_allclose(err, (hi - lo)[: 2 * NQ] / (2 * d), rtol=0, atol=1e-8)
            np.testing.assert_allclose(err3, 2.0 * err, rtol=0, atol=1e-15)
    assert seen == {pv.POINT_ON_LINE, pv.LINE_ON_ARC}
