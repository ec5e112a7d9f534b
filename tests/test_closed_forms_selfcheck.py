"""Self-check of tests/closed_forms.py against independent numerics.

Nothing here uses the simulator: every reference is recomputed in this file
from the Newton-Euler equations of the block (small NumPy linear systems for
contact forces and impulses, a Darboux-Keller integration of the impact in
impulse space, explicit time stepping for the sliding block and for the free
fall).  Tolerances are stated at each assertion.
"""

from __future__ import annotations

import ast
import math
import sys
from pathlib import Path

import numpy as np
import pytest

_HERE = Path(__file__).resolve().parent
if str(_HERE) not in sys.path:
    sys.path.insert(0, str(_HERE))

import closed_forms as cf  # noqa: E402

G = 9.81

# ---------------------------------------------------------------------------
# independent reference 1: contact-mode enumeration at theta = 0, rest
# ---------------------------------------------------------------------------

_STATES = ("open", "stick", "slip+", "slip-")
_TOL = 1e-12  # consistency tolerance on forces/accelerations (units M = g = 1)


def _enumerate_modes(r, mu0, mu, b, h):
    """All consistent contact hypotheses for a step a_X = r g, a_Y = 0.

    Unknowns z = [Xdd, Ydd, thdd, N_A, F_A, N_B, F_B]; three Newton-Euler
    equations plus two conditions per corner (open: N = F = 0; stick: corner
    acceleration zero; slip s: normal acceleration zero and F = -s mu N).
    Returns a set of labels.
    """
    M, g = 1.0, 1.0
    I = M * (b * b + h * h) / 3.0
    a = r * g
    off = {"A": (b, -h), "B": (-b, -h)}
    col = {"A": (3, 4), "B": (5, 6)}
    found = set()
    for sA in _STATES:
        for sB in _STATES:
            rows, rhs = [], []
            e1 = np.zeros(7)
            e1[0] = M
            e1[4] = -1
            e1[6] = -1
            e2 = np.zeros(7)
            e2[1] = M
            e2[3] = -1
            e2[5] = -1
            e3 = np.zeros(7)
            e3[2] = I
            for k in "AB":
                dx, dy = off[k]
                n, f = col[k]
                e3[n] = -dx
                e3[f] = dy
            rows += [e1, e2, e3]
            rhs += [-M * a, -M * g, 0.0]
            for k, s in (("A", sA), ("B", sB)):
                dx, dy = off[k]
                n, f = col[k]
                tan = np.zeros(7)
                tan[0] = 1
                tan[2] = -dy  # Xdd - thdd dy
                nor = np.zeros(7)
                nor[1] = 1
                nor[2] = dx  # Ydd + thdd dx
                if s == "open":
                    r1 = np.zeros(7)
                    r1[n] = 1
                    r2 = np.zeros(7)
                    r2[f] = 1
                    rows += [r1, r2]
                    rhs += [0.0, 0.0]
                elif s == "stick":
                    rows += [tan, nor]
                    rhs += [0.0, 0.0]
                else:
                    sg = 1.0 if s == "slip+" else -1.0
                    r2 = np.zeros(7)
                    r2[f] = 1
                    r2[n] = sg * mu
                    rows += [nor, r2]
                    rhs += [0.0, 0.0]
            Amat = np.array(rows)
            rv = np.array(rhs)
            z, *_ = np.linalg.lstsq(Amat, rv, rcond=None)
            if np.max(np.abs(Amat @ z - rv)) > 1e-10:
                continue  # no solution for this hypothesis
            xdd, ydd, thdd = z[:3]
            ok = True
            for k, s in (("A", sA), ("B", sB)):
                dx, dy = off[k]
                n, f = col[k]
                at = xdd - thdd * dy
                an = ydd + thdd * dx
                if s == "open":
                    ok &= an > _TOL  # the corner really lifts
                else:
                    ok &= z[n] >= -_TOL
                    if s != "stick":
                        sg = 1.0 if s == "slip+" else -1.0
                        ok &= sg * at > _TOL  # slip starts in its direction
            if sA == "stick" and sB == "stick":
                # only the total friction is determined (any split with
                # |F_k| <= mu0 N_k exists iff the total satisfies the cone)
                ok &= abs(z[4] + z[6]) <= mu0 * (z[3] + z[5]) + _TOL
            else:
                for k, s in (("A", sA), ("B", sB)):
                    n, f = col[k]
                    if s == "stick":
                        ok &= abs(z[f]) <= mu0 * z[n] + _TOL
            if not ok:
                continue
            found.add(_label(sA, sB))
    return found


def _label(sA, sB):
    if sA == "stick" and sB == "stick":
        return "rest"
    if sA.startswith("slip") and sB.startswith("slip"):
        return "slide" if sA == sB else "slip-opposite"
    if sA == "open" and sB == "open":
        return "flight"
    if sA == "open":
        return "rock" if sB == "stick" else "slide-rock"
    if sB == "open":
        return "rock-on-A" if sA == "stick" else "slide-rock-on-A"
    return "stick-slip"


_STICKING_SITES = {"rest": 2, "rock": 1, "slide": 0, "slide-rock": 0}


def _select(found):
    """Priority rule stated in closed_forms: a site sticks if it can."""
    assert found, "no consistent mode"
    assert found <= set(_STICKING_SITES), found  # only B-pivot modes for a > 0
    best = max(_STICKING_SITES[m] for m in found)
    chosen = [m for m in found if _STICKING_SITES[m] == best]
    assert len(chosen) == 1, found  # slide and slide-rock never both
    return chosen[0]


BETAS = (0.25, 0.5, 1.0, 1.6)
MUS = (0.1, 0.3, 0.6, 1.0, 1.5, 3.0)
REL = 1e-6  # relative offset from a boundary for "either side" points


def _test_points(mu0, mu, b, h):
    bounds = cf.initiation_boundaries(mu0, mu, b, h)
    pts = [0.02, 0.7 * bounds[0]]
    for x in bounds:
        pts += [x * (1 - REL), x * (1 + REL)]
    ext = bounds + [2.0 * bounds[-1] + 1.0]
    pts += [0.5 * (ext[i] + ext[i + 1]) for i in range(len(ext) - 1)]
    pts += [3.0 * ext[-1], 50.0]
    return pts


@pytest.mark.parametrize("beta", BETAS)
def test_initiation_unique_and_matches_enumeration_mu_equal(beta):
    """mu = mu0: exactly one consistent mode at every point, equal to the
    closed form (exact classification, points 1e-6 relative off boundaries)."""
    h = 1.0
    b = beta * h
    for mu in MUS:
        for r in _test_points(mu, mu, b, h):
            found = _enumerate_modes(r, mu, mu, b, h)
            assert len(found) == 1, (beta, mu, r, found)
            assert cf.initiation_mode(r, mu, mu, b, h) == _select(found), (beta, mu, r)
            assert cf.initiation_mode(-r, mu, mu, b, h) == _select(found)


@pytest.mark.parametrize("beta", (0.25, 0.5, 1.0))
def test_initiation_mu_below_mu0_follows_stick_priority(beta):
    """mu < mu0: the closed form is consistent and is the sticking choice;
    the overlaps listed in the docstring really occur."""
    h = 1.0
    b = beta * h
    overlaps = set()
    for mu0 in (0.3, 0.6, 1.2, 2.5):
        for mu in (0.5 * mu0, 0.9 * mu0):
            for r in _test_points(mu0, mu, b, h):
                found = _enumerate_modes(r, mu0, mu, b, h)
                mode = cf.initiation_mode(r, mu0, mu, b, h)
                assert mode in found, (beta, mu0, mu, r, found)
                assert mode == _select(found)
                if len(found) > 1:
                    overlaps.add(frozenset(found))
    assert frozenset({"rock", "slide-rock"}) in overlaps
    assert any("slide" in s and ("rest" in s or "rock" in s) for s in overlaps)


CASES = [  # (mu0, mu, b/h): the reported ones, plus mu < mu0 cases
    (0.3, 0.3, 0.5),
    (0.6, 0.6, 0.5),
    (0.3, 0.3, 0.25),
    (0.6, 0.6, 0.25),
    (0.8, 0.4, 0.5),
    (0.8, 0.7, 0.5),
    (1.0, 1.0, 1.0 / 3.0),
]


@pytest.mark.parametrize("mu0,mu,beta", CASES)
def test_initiation_boundaries_by_bisection(mu0, mu, beta):
    """Boundaries located by bisection of the enumerated (selected) mode on
    a scan of a/g in (0, 4]; agree with the closed form to 1e-9."""
    b, h = beta, 1.0

    def mode(r):
        found = _enumerate_modes(r, mu0, mu, b, h)
        # within ~_TOL of a boundary the strict checks can reject every mode
        return _select(found) if found else None

    grid = np.linspace(0.01, 4.0, 41)
    modes = [mode(r) for r in grid]
    found = []
    for i in range(len(grid) - 1):
        if modes[i] != modes[i + 1]:
            lo, hi = grid[i], grid[i + 1]
            m_lo = modes[i]
            while hi - lo > 1e-11:
                mid = 0.5 * (lo + hi)
                m_mid = mode(mid)
                if m_mid is None:
                    lo = hi = mid
                elif m_mid == m_lo:
                    lo = mid
                else:
                    hi = mid
            found.append((0.5 * (lo + hi), m_lo, modes[i + 1]))
    expected = [x for x in cf.initiation_boundaries(mu0, mu, b, h) if x <= 4.0]
    assert len(found) == len(expected), (found, expected)
    for (x, _, _), y in zip(found, expected, strict=True):
        assert x == pytest.approx(y, abs=1e-9)
    iv = cf.initiation_intervals(mu0, mu, b, h)
    assert [m for (_, _, m) in iv][: len(found) + 1] == [found[0][1]] + [f[2] for f in found]


def test_initiation_reported_values():
    """Exact fractions of the boundaries quoted in the report (rtol 1e-12)."""
    assert cf.initiation_boundaries(0.3, 0.3, 0.5, 1.0) == pytest.approx([0.3], rel=1e-12)
    assert cf.initiation_boundaries(0.6, 0.6, 0.5, 1.0) == pytest.approx([0.5, 21 / 22], rel=1e-12)
    assert cf.initiation_boundaries(0.3, 0.3, 0.25, 1.0) == pytest.approx([0.25, 75 / 164], rel=1e-12)
    assert cf.initiation_boundaries(0.6, 0.6, 0.25, 1.0) == pytest.approx([0.25, 135 / 64], rel=1e-12)
    # large friction: rock for every a above b/h
    assert cf.initiation_boundaries(2.0, 2.0, 0.5, 1.0) == pytest.approx([0.5])
    assert cf.initiation_mode(1e3, 2.0, 2.0, 0.5, 1.0) == "rock"


def test_rock_friction_required_is_pivot_force_ratio():
    """Shenton's required friction equals F_t/N of the rock-in-stick
    solution solved directly (rtol 1e-12)."""
    b, h = 0.4, 1.0
    I = (b * b + h * h) / 3.0
    for r in (0.41, 0.8, 2.0, 10.0):
        # unknowns Xdd, Ydd, thdd, N, F ; pivot B fixed
        Amat = np.array(
            [
                [1, 0, 0, 0, -1],
                [0, 1, 0, -1, 0],
                [0, 0, I, b, -h],  # I thdd = -b N + h F
                [1, 0, h, 0, 0],  # B tangential accel
                [0, 1, -b, 0, 0],  # B normal accel
            ],
            dtype=float,
        )
        z = np.linalg.solve(Amat, [-r, -1.0, 0.0, 0.0, 0.0])
        assert z[4] / z[3] == pytest.approx(cf.rock_friction_required(r, b / h), rel=1e-12)
        assert z[4] / z[3] < cf.slide_rock_friction_limit(b / h)


# ---------------------------------------------------------------------------
# independent reference 2: Newmark block by explicit time stepping
# ---------------------------------------------------------------------------


def _step_newmark(A, t_p, mu, g, n_pulse):
    dt = t_p / n_pulse
    v = x = 0.0
    vmax = 0.0
    sliding = False
    k = 0
    while True:
        aX = A if k < n_pulse else 0.0
        if not sliding:
            if abs(aX) > mu * g:
                sliding = True
            elif k >= n_pulse:
                return x, k * dt, vmax
        if sliding:
            direction = math.copysign(1.0, v) if v != 0.0 else -math.copysign(1.0, aX)
            acc = -aX - mu * g * direction
            v_new = v + acc * dt
            if v != 0.0 and v_new * v <= 0.0 and abs(aX) <= mu * g:
                frac = v / (v - v_new)
                x += v * frac * dt  # explicit Euler on the partial step
                return x, (k + frac) * dt, vmax
            x += v * dt  # explicit (first-order) displacement update
            v = v_new
            vmax = max(vmax, abs(v))
        k += 1


@pytest.mark.parametrize("A_over_mug", (1.5, 3.0))
def test_newmark_against_time_stepping(A_over_mug):
    """Explicit stepper, dt = t_p/20000: slip, stop time and peak velocity
    agree to rtol 5e-4 (first-order scheme)."""
    mu, t_p = 0.2, 0.3
    A = A_over_mug * mu * G
    d, t_stop, vmax = _step_newmark(A, t_p, mu, G, 20000)
    ref = cf.newmark_rectangular_pulse(A, t_p, mu, G)
    assert ref["slip"] == pytest.approx(-d, rel=5e-4)
    assert ref["slip_X"] == pytest.approx(d, rel=5e-4)
    assert ref["t_stop"] == pytest.approx(t_stop, rel=5e-4)
    assert ref["v_peak"] == pytest.approx(vmax, rel=5e-4)
    assert ref["t_peak"] == t_p
    # Newmark's form V^2/(2 mu g)(1 - mu g/A), V = A t_p (rtol 1e-12)
    V = A * t_p
    assert ref["slip"] == pytest.approx(V**2 / (2 * mu * G) * (1 - mu * G / A), rel=1e-12)
    # mirrored pulse
    neg = cf.newmark_rectangular_pulse(-A, t_p, mu, G)
    assert neg["slip_X"] == pytest.approx(-ref["slip_X"], rel=1e-12)


def test_newmark_below_threshold_no_slip():
    ref = cf.newmark_rectangular_pulse(0.9 * 0.2 * G, 0.3, 0.2, G)
    assert ref["slip"] == 0.0 and ref["v_peak"] == 0.0


# ---------------------------------------------------------------------------
# independent reference 3: corner impact (direct impulse solve, and a
# Darboux-Keller integration in normal-impulse space)
# ---------------------------------------------------------------------------


def _impact_setup(b, h, omega):
    M = 1.0
    I = M * (b * b + h * h) / 3.0
    Mm = np.diag([M, M, I])
    rA = np.array([b, -h])
    rB = np.array([-b, -h])
    # rigid-body velocity about B: v_G = omega x (G - B) = omega x (-rB)
    vG = np.array([omega * rB[1], -omega * rB[0]])
    u = np.array([vG[0], vG[1], omega])
    J = np.array([[1.0, 0.0, -rA[1]], [0.0, 1.0, rA[0]]])  # (v_t, v_n) of A
    JB = np.array([[1.0, 0.0, -rB[1]], [0.0, 1.0, rB[0]]])
    return M, I, Mm, J, JB, u


def _impact_direct(b, h, mu, mu0, e, omega=-1.7):
    M, I, Mm, J, JB, u = _impact_setup(b, h, omega)
    Minv = np.linalg.inv(Mm)
    W = J @ Minv @ J.T
    v = J @ u
    P = np.linalg.solve(W, np.array([-v[0], -(1 + e) * v[1]]))
    regime = "stick"
    if abs(P[0]) > mu0 * P[1]:
        regime = "slide"
        sol = None
        for s in (1.0, -1.0):  # try both slip directions, keep the consistent one
            c = W[1, 1] - s * mu * W[1, 0]
            pn = -(1 + e) * v[1] / c
            Pc = np.array([-s * mu * pn, pn])
            vt = (v + W @ Pc)[0]
            if pn > 0 and s * vt > 0:
                assert sol is None
                sol = Pc
        P = sol
    u2 = u + Minv @ J.T @ P
    T1 = 0.5 * u @ Mm @ u
    T2 = 0.5 * u2 @ Mm @ u2
    return dict(
        regime=regime,
        ratio=u2[2] / omega,
        vG=u2[:2] / omega,
        P=P / (M * omega * b),
        loss=1 - T2 / T1,
        vA_minus=v / omega,
        vA=(J @ u2) / omega,
        vB=(JB @ u2) / omega,
    )


def _impact_darboux_keller(b, h, mu, mu0, e, omega=-1.7, n=4000):
    """Integrate du/dP_n with the friction law in increments; stick while
    the cone holds, otherwise slip against the current (or incipient) slip.
    Stops when v_n = -e v_n- (linear interpolation in the last increment)."""
    M, I, Mm, J, JB, u = _impact_setup(b, h, omega)
    Minv = np.linalg.inv(Mm)
    W = (J @ Minv @ J.T).tolist()
    Wtt, Wtn, Wnt, Wnn = W[0][0], W[0][1], W[1][0], W[1][1]
    vt, vn = (J @ u).tolist()
    vn0 = vn
    target = -e * vn0
    dpn = (1 + e) * abs(vn0) / Wnn / n * 2.0  # generous upper estimate / n
    Pt = Pn = 0.0
    scale = abs(vn0)
    while vn < target:
        if abs(vt) <= 1e-13 * scale:
            q = -Wtn / Wtt  # tangential increment per dP_n that keeps v_t = 0
            if abs(q) <= mu0:
                dpt = q * dpn
            else:
                s = math.copysign(1.0, Wtn)  # slip direction under normal impulse
                dpt = -s * mu * dpn
        else:
            dpt = -math.copysign(1.0, vt) * mu * dpn
        dvn = Wnt * dpt + Wnn * dpn
        if vn + dvn >= target:
            frac = (target - vn) / dvn
            dpn *= frac
            dpt *= frac
        vt += Wtt * dpt + Wtn * dpn
        vn += Wnt * dpt + Wnn * dpn
        Pt += dpt
        Pn += dpn
    u2 = u + Minv @ J.T @ np.array([Pt, Pn])
    return dict(ratio=u2[2] / omega, P=np.array([Pt, Pn]) / (M * omega * b), stuck=abs(vt) <= 1e-12 * scale)


IMPACT_CASES = [(0.5, m, e) for m in (0.0, 0.05, 0.2, 0.35, 0.36, 1.0) for e in (0.0, 0.5, 1.0)]
IMPACT_CASES += [(0.25, 0.1, 0.0), (0.25, 0.5, 0.3), (1.0, 0.3, 0.0), (1.0, 0.7, 0.0), (2.0, 0.2, 0.0)]


@pytest.mark.parametrize("beta,mu,e", IMPACT_CASES)
def test_corner_impact_against_direct_solve(beta, mu, e):
    """Closed form vs NumPy solve of the impulse equations (atol 1e-12)."""
    b, h = beta * 0.4, 0.4
    cfr = cf.corner_impact(b, h, mu, mu, e)
    ref = _impact_direct(b, h, mu, mu, e)
    assert cfr["regime"] == ref["regime"]
    assert cfr["ratio"] == pytest.approx(ref["ratio"], abs=1e-12)
    assert np.allclose(cfr["vG_over_omega"], ref["vG"], atol=1e-12)
    assert cfr["Pt_over_M_omega_b"] == pytest.approx(ref["P"][0], abs=1e-12)
    assert cfr["Pn_over_M_omega_b"] == pytest.approx(ref["P"][1], abs=1e-12)
    assert cfr["energy_loss"] == pytest.approx(ref["loss"], abs=1e-12)
    assert np.allclose(cfr["vA_minus_over_omega"], ref["vA_minus"], atol=1e-12)
    assert np.allclose(cfr["vB_plus_over_omega"], ref["vB"], atol=1e-12)
    # A moves straight down before impact (omega- < 0: v/omega has +2b)
    assert ref["vA_minus"][0] == pytest.approx(0.0, abs=1e-15)
    assert ref["vA_minus"][1] == pytest.approx(2 * b)
    # friction impulse points left (P_t < 0, i.e. P_t/(M omega b) > 0)
    assert cfr["Pt_over_M_omega_b"] >= 0.0
    # energy never increases (tol 1e-12)
    assert -1e-12 <= cfr["energy_loss"] <= 1.0


@pytest.mark.parametrize("beta,mu,e", IMPACT_CASES)
def test_corner_impact_against_darboux_keller(beta, mu, e):
    """Impulse-space integration (4000 increments, exact within a phase):
    ratio and impulses to atol 1e-9, same stick/slide outcome."""
    b, h = beta * 0.4, 0.4
    cfr = cf.corner_impact(b, h, mu, mu, e)
    dk = _impact_darboux_keller(b, h, mu, mu, e)
    assert dk["stuck"] == (cfr["regime"] == "stick")
    assert cfr["ratio"] == pytest.approx(dk["ratio"], abs=1e-9)
    assert cfr["Pt_over_M_omega_b"] == pytest.approx(dk["P"][0], abs=1e-9)
    assert cfr["Pn_over_M_omega_b"] == pytest.approx(dk["P"][1], abs=1e-9)


@pytest.mark.parametrize("beta", (0.2, 0.5, 1.0))
def test_housner_limit_and_angular_momentum(beta):
    """E = 0, large mu0: ratio = 1 - 1.5 sin^2 alpha = 1 - M R^2 (1 - cos 2a)/I_O
    = angular momentum about A conserved (rtol 1e-12)."""
    b, h = beta, 1.0
    M, I, Mm, J, JB, u = _impact_setup(b, h, -1.0)
    alpha = math.atan2(b, h)
    R2 = b * b + h * h
    IO = I + M * R2
    rGA = np.array([-b, h])  # G - A
    HA = I * u[2] + M * (rGA[0] * u[1] - rGA[1] * u[0])
    ratio = cf.corner_impact(b, h, 10.0, 10.0, 0.0)["ratio"]
    assert ratio == pytest.approx(1 - 1.5 * math.sin(alpha) ** 2, rel=1e-12)
    assert ratio == pytest.approx(1 - M * R2 * (1 - math.cos(2 * alpha)) / IO, rel=1e-12)
    assert ratio == pytest.approx(HA / (IO * u[2]), rel=1e-12)
    assert cf.corner_impact(b, h, 10.0, 10.0, 0.0)["energy_loss"] == pytest.approx(1 - ratio**2, rel=1e-12)


def test_corner_impact_friction_limit_and_energy():
    """mu -> 0 limit, continuity at the stick threshold, monotonicity in mu,
    e = 1 energy conservation for mu = 0 and for stick (atol 1e-12)."""
    b, h = 0.5, 1.0
    beta = b / h
    r0 = cf.corner_impact(b, h, 0.0, 0.0, 0.0)
    assert r0["ratio"] == pytest.approx((1 - 2 * beta**2) / (1 + 4 * beta**2), abs=1e-12)
    assert r0["Pt_over_M_omega_b"] == 0.0  # purely vertical impulse
    mus = cf.corner_impact_stick_threshold(b, h)
    assert mus == pytest.approx(3 * beta / (4 + beta**2), rel=1e-12)
    below = cf.corner_impact(b, h, mus * (1 - 1e-9), mus * (1 - 1e-9), 0.0)
    at = cf.corner_impact(b, h, mus, mus, 0.0)
    assert below["regime"] == "slide" and at["regime"] == "stick"
    assert below["ratio"] == pytest.approx(at["ratio"], abs=1e-8)
    ratios = [cf.corner_impact(b, h, m, m, 0.0)["ratio"] for m in np.linspace(0, mus, 20)]
    assert np.all(np.diff(ratios) > 0)
    assert cf.corner_impact(b, h, 0.0, 0.0, 1.0)["energy_loss"] == pytest.approx(0.0, abs=1e-12)
    assert cf.corner_impact(b, h, 5.0, 5.0, 1.0)["energy_loss"] == pytest.approx(0.0, abs=1e-12)
    assert cf.corner_impact(b, h, 0.2, 0.2, 1.0)["energy_loss"] > 1e-3  # slip dissipates
    # mu < mu0 with mu0 above threshold: sticks, mu irrelevant
    assert cf.corner_impact(b, h, 0.01, 0.5, 0.0)["ratio"] == pytest.approx(at["ratio"], abs=1e-12)


def test_corner_impact_B_separation():
    """B lifts after the impact for slender blocks; wide blocks (stick,
    b/h > sqrt 2) and frictionless b/h > 1/sqrt 2 would push B down."""
    for beta, mu, sep in ((0.5, 1.0, True), (1.3, 5.0, True), (1.5, 5.0, False), (0.6, 0.0, True), (0.8, 0.0, False)):
        res = cf.corner_impact(beta, 1.0, mu, mu, 0.0)
        ref = _impact_direct(beta, 1.0, mu, mu, 0.0)
        up = bool(ref["vB"][1] < 0.0)  # omega- < 0: upward velocity has v/omega < 0
        assert res["B_separates"] is up is sep, (beta, mu)
        assert res["B_penetrates"] is (not sep)


def test_corner_impact_reported_values():
    """b/h = 0.5, E = 0 (rtol 1e-12): 23/77, 8/17, 0.7."""
    assert cf.corner_impact(0.5, 1.0, 0.05, 0.05)["ratio"] == pytest.approx(23 / 77, rel=1e-12)
    assert cf.corner_impact(0.5, 1.0, 0.2, 0.2)["ratio"] == pytest.approx(8 / 17, rel=1e-12)
    assert cf.corner_impact(0.5, 1.0, 1.0, 1.0)["ratio"] == pytest.approx(0.7, rel=1e-12)


# ---------------------------------------------------------------------------
# 4 and 5: uplift time, free fall
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("A_over_thr", (1.01, 1.5, 4.0, -2.0))
def test_uplift_time_by_sampling(A_over_thr):
    """First sample where |A sin| > g b/h on a grid of 400001 points over a
    period: within one grid step of the closed form."""
    b, h, f = 0.2, 0.8, 1.3
    thr = G * b / h
    A = A_over_thr * thr
    t = np.linspace(0.0, 1.0 / f, 400001)
    idx = np.argmax(np.abs(A * np.sin(2 * np.pi * f * t)) > thr)
    tu = cf.uplift_time_sine(A, f, b, h, G)
    assert abs(tu - t[idx]) <= (t[1] - t[0])


def test_uplift_time_none():
    assert cf.uplift_time_sine(0.99 * G * 0.25, 2.0, 0.25, 1.0, G) is None
    assert cf.uplift_time_sine(G * 0.25, 2.0, 0.25, 1.0, G) is None


def test_free_fall_by_stepping():
    """Unilateral contact, semi-implicit Euler with dt = 1e-4 over 0.5 s:
    gap agrees to rtol 1e-3; a_Y >= -g keeps the block seated."""
    for aY, lifts in ((-1.5 * G, True), (-G, False), (-0.5 * G, False), (0.3 * G, False)):
        dt, n = 1e-4, 5000
        y = v = 0.0
        for _ in range(n):
            acc = -(G + aY)  # relative acceleration of the free body
            if y <= 0.0 and v <= 0.0 and acc <= 0.0:
                y, v = 0.0, 0.0  # seated: contact force M (g + a_Y) >= 0
                continue
            v += acc * dt
            y += v * dt
        res = cf.flight_time_free_fall(aY, G)
        assert res["lifts_off"] is lifts
        gap = float(res["gap"](n * dt))
        if lifts:
            assert res["t_liftoff"] == 0.0
            assert gap == pytest.approx(y, rel=1e-3)
            assert gap == pytest.approx(0.5 * 0.5 * G * (n * dt) ** 2, rel=1e-12)
        else:
            assert res["t_liftoff"] is None and gap == 0.0 and y == 0.0


def test_module_is_independent_of_rockslide():
    """closed_forms imports only the standard library and NumPy."""
    tree = ast.parse((_HERE / "closed_forms.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[0])
    assert names <= {"__future__", "math", "numpy"}, names
