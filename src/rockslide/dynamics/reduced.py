"""The augmented equations solved by elimination: the hot path of the integrator.

:mod:`rockslide.dynamics.augmented` assembles the whole augmented system

    [ M    0    -Cq^T  -B^T ] [ q''   ]   [ F          ]
    [ 0    0    -Cs^T   0   ] [ s''   ] = [ 0          ]
    [ Cq   Cs    0      0   ] [ lam   ]   [ gamma      ]
    [ B    0     0      0   ] [ lam_t ]   [ gamma_roll ]

and solves it densely (up to 15 unknowns).  The same solution follows from
three exact eliminations, which is what the integrator evaluates:

1. The second block row, ``Cs_k^T lam_k = 0``, puts each site's
   multipliers on the null vector ``N_k`` of ``Cs_k^T`` (one vector: a site
   has one row more than it has contact parameters): ``lam_k = N_k lam_n,k``
   with ``N_k`` scaled so that ``n_k . N_k[:2] = 1``.  ``lam_n,k`` is the
   normal force; the tangency multiplier ``N_k[2] lam_n,k`` is zero on the
   constraint manifold.
2. Multiplying the third block row by ``N_k^T`` removes ``s''`` from it:
   ``a_k q'' = N_k^T gamma_k`` with ``a_k = N_k^T Cq_k``.  Friction of a
   sliding site, ``-mu sig_k sn_k lam_n,k`` along ``t_k``, enters the first
   row as the column ``c_k = a_k - mu sig_k sn_k B_k`` of ``lam_n,k``
   (``c_k = a_k`` at a sticking site, which adds the unknown ``lam_t,k``
   with row and column ``B_k``).
3. ``M = diag(M, M, I)`` is inverted in place: with the unknowns ``x``
   (``lam_n`` of each closed site, ``lam_t`` of a sticking one), rows
   ``h_i`` and columns ``c_j``,

       q'' = M^-1 (F + sum_j c_j x_j),
       sum_j (h_i M^-1 c_j) x_j = r_i - h_i M^-1 F,

   a system of at most two unknowns (one site in stick: ``lam_n, lam_t``;
   in slip: ``lam_n``; both sites sliding: ``lam_n,A, lam_n,B``).  Then
   ``Cs_k s''_k = gamma_k - Cq_k q''`` holds exactly and gives ``s''_k``.

No array is allocated: the work arrays travel in a :class:`Work` bundle.
Physical assumptions: those of :mod:`rockslide.dynamics.augmented`; the
full solve stays there as the reference the tests compare this one with.
"""

import math
from collections import namedtuple

import numpy as np

from .._alloc import F8, empty, full
from .._jit import njit
from ..contact.friction import SLIDE_TERMS
from ..contact.geometry import ARC, LINE, POINT, n_params, turn
from ..contact.jacobians import J_G, J_Q, J_S, J_WIDTH, constraint_rows, n_rows
from .state import (
    IDF,
    ISLIP,
    NQ,
    NSITE,
    OPEN,
    P_G,
    P_I,
    P_M,
    P_MU,
    ROCK_SLIP,
    ROCK_STICK,
    SLIP,
    STICK,
    holds_pull,
    mode_of,
    s_index,
)  # fmt: skip

#: work arrays: ``J`` the constraint terms of each site (see
#: :func:`~rockslide.contact.jacobians.constraint_rows`), ``row`` per site its
#: rolling row ``B`` (3), ``h`` two velocity rows (the projection's scratch) and
#: ``seat`` the seated body's pose terms (:func:`~rockslide.integrate.events.seated_terms`,
#: NaN: none yet).  A Work serves one model: the seated terms are kept by pose.
#: (Every array here is passed with each right-hand side: no more than needed.)
Work = namedtuple("Work", ["J", "row", "h", "seat"])
#: the layout of Work.seat (:func:`~rockslide.integrate.events.seated_terms`): the contact
#: points (x, y per site), the slide drive's pose terms, then at ``SEAT_KEY`` the pose
#: (X, Y, theta) and the features they are of
SEAT_KEY = 2 * NSITE + SLIDE_TERMS
SEAT_TERMS = SEAT_KEY + 3 + NSITE
# columns of Work.row
R_B = 0
R_WIDTH = 3


@njit(cache=True, inline="always")
def new_work():
    """Work arrays for :func:`solve_rates` (made once per loop, not per call; see :mod:`rockslide._alloc`)."""
    return Work(empty((NSITE, 3, J_WIDTH), F8), empty((NSITE, R_WIDTH), F8), empty((2, 3), F8), full(SEAT_TERMS, np.nan, F8))


@njit(cache=True, inline="always", _nrt=False)
def _site_rows(site, y, k, fslip, J, row):
    """Rows of closed site k: ``(ok, a, c, B, r, gamma_roll)`` with ``a``, ``c``, ``B`` as 3-tuples.

    ``ok`` is ``False`` if the site has no normal direction.  ``fslip``:
    ``mu sig sn`` at a sliding site, 0 at a sticking one.  The rolling row
    ``B`` is also kept in ``row[k]`` (read by :func:`tangential_velocity`).
    """
    i0 = s_index(k)
    nx, ny, B0, B1, B2, groll = constraint_rows(site, y, i0, J, k)
    nr = n_rows(site)
    ns = n_params(site)
    z3 = (0.0, 0.0, 0.0)
    # null vector of Cs^T
    if nr == 3 and ns == 2:
        N0 = J[k, 1, J_S] * J[k, 2, J_S + 1] - J[k, 2, J_S] * J[k, 1, J_S + 1]
        N1 = J[k, 2, J_S] * J[k, 0, J_S + 1] - J[k, 0, J_S] * J[k, 2, J_S + 1]
        N2 = J[k, 0, J_S] * J[k, 1, J_S + 1] - J[k, 1, J_S] * J[k, 0, J_S + 1]
    elif nr == 2 and ns == 1:
        N0 = J[k, 1, J_S]
        N1 = -J[k, 0, J_S]
        N2 = 0.0
    else:
        return False, z3, z3, z3, 0.0, 0.0
    nn = nx * N0 + ny * N1
    if nn == 0.0:
        return False, z3, z3, z3, 0.0, 0.0
    N0 /= nn
    N1 /= nn
    N2 /= nn
    a0 = N0 * J[k, 0, J_Q] + N1 * J[k, 1, J_Q]
    a1 = N0 * J[k, 0, J_Q + 1] + N1 * J[k, 1, J_Q + 1]
    a2 = N0 * J[k, 0, J_Q + 2] + N1 * J[k, 1, J_Q + 2]
    r = N0 * J[k, 0, J_G] + N1 * J[k, 1, J_G]
    if nr == 3:
        a0 += N2 * J[k, 2, J_Q]
        a1 += N2 * J[k, 2, J_Q + 1]
        a2 += N2 * J[k, 2, J_Q + 2]
        r += N2 * J[k, 2, J_G]
    row[k, R_B] = B0
    row[k, R_B + 1] = B1
    row[k, R_B + 2] = B2
    c = (a0 - fslip * B0, a1 - fslip * B1, a2 - fslip * B2)
    return True, (a0, a1, a2), c, (B0, B1, B2), r, groll


@njit(cache=True, inline="always", _nrt=False)
def _sdd(site, k, qdd0, qdd1, qdd2, J, ydot):
    """``s''`` of closed site k from ``Cs s'' = gamma - Cq q''`` (exact: consistent rows)."""
    i0 = s_index(k)
    nr = n_rows(site)
    if n_params(site) == 1:
        num = 0.0
        den = 0.0
        for r in range(nr):
            v = J[k, r, J_G] - J[k, r, J_Q] * qdd0 - J[k, r, J_Q + 1] * qdd1 - J[k, r, J_Q + 2] * qdd2
            num += J[k, r, J_S] * v
            den += J[k, r, J_S] * J[k, r, J_S]
        ydot[i0] = 0.0
        ydot[NQ + i0] = 0.0
        ydot[NQ + i0 + 1] = num / den
        return
    a00 = a01 = a11 = b0 = b1 = 0.0
    for r in range(nr):
        v = J[k, r, J_G] - J[k, r, J_Q] * qdd0 - J[k, r, J_Q + 1] * qdd1 - J[k, r, J_Q + 2] * qdd2
        c0 = J[k, r, J_S]
        c1 = J[k, r, J_S + 1]
        a00 += c0 * c0
        a01 += c0 * c1
        a11 += c1 * c1
        b0 += c0 * v
        b1 += c1 * v
    det = a00 * a11 - a01 * a01
    ydot[NQ + i0] = (a11 * b0 - a01 * b1) / det
    ydot[NQ + i0 + 1] = (a00 * b1 - a01 * b0) / det


@njit(cache=True, inline="always", _nrt=False)
def _eliminate(h0, c0, r0, h1, c1, r1, two, P, aX, aY):
    """Step 3 of the module docstring: ``(x0, x1, q'')`` for the unknowns with rows ``h``, columns
    ``c`` and right-hand sides ``r`` (the second only when ``two``; ``M = diag(M, M, I)`` inverted)."""
    M = P[P_M]
    mi0 = 1.0 / M
    mi2 = 1.0 / P[P_I]
    F0 = -M * aX
    F1 = -M * (P[P_G] + aY)
    # W x = r - h Minv F
    W00 = mi0 * (h0[0] * c0[0] + h0[1] * c0[1]) + mi2 * h0[2] * c0[2]
    if not two:
        x0 = (r0 - mi0 * (h0[0] * F0 + h0[1] * F1)) / W00
        return x0, 0.0, mi0 * (F0 + c0[0] * x0), mi0 * (F1 + c0[1] * x0), mi2 * (c0[2] * x0)
    W01 = mi0 * (h0[0] * c1[0] + h0[1] * c1[1]) + mi2 * h0[2] * c1[2]
    W10 = mi0 * (h1[0] * c0[0] + h1[1] * c0[1]) + mi2 * h1[2] * c0[2]
    W11 = mi0 * (h1[0] * c1[0] + h1[1] * c1[1]) + mi2 * h1[2] * c1[2]
    b0 = r0 - mi0 * (h0[0] * F0 + h0[1] * F1)
    b1 = r1 - mi0 * (h1[0] * F0 + h1[1] * F1)
    det = W00 * W11 - W01 * W10
    x0 = (W11 * b0 - W01 * b1) / det
    x1 = (W00 * b1 - W10 * b0) / det
    return (
        x0, x1, mi0 * (F0 + c0[0] * x0 + c1[0] * x1), mi0 * (F1 + c0[1] * x0 + c1[1] * x1), mi2 * (c0[2] * x0 + c1[2] * x1)
    )  # fmt: skip


@njit(cache=True, inline="always", _nrt=False)
def _reduced_solve(cs, sig, sn, feat, y, aX, aY, P, S, lam, wk, ydot):
    """Steps 1-3 of the module docstring for the closed sites; fills ``q''`` in ``ydot`` and ``lam``.

    The unknowns (at most two): ``lam_n`` of the first closed site with its
    row ``a`` and column ``c``, then ``lam_t`` of that site if it sticks (row
    and column ``B``) or ``lam_n`` of the second closed site.  Rows and
    columns stay in registers (tuples), not in arrays.
    """
    k0 = -1
    k1 = -1
    for k in range(NSITE):
        if cs[k] != OPEN:
            if k0 < 0:
                k0 = k
            else:
                k1 = k
    if k0 < 0:
        return False  # no closed site: nothing to solve (free flight is not a solve)
    f0 = P[P_MU] * sig[k0] * sn[k0] if cs[k0] == SLIP else 0.0
    ok, h0, c0, B, r0, groll = _site_rows(S[k0, feat[k0]], y, k0, f0, wk.J, wk.row)
    if not ok:
        return False
    two = True
    if k1 >= 0:
        f1 = P[P_MU] * sig[k1] * sn[k1] if cs[k1] == SLIP else 0.0
        ok, h1, c1, _, r1, _ = _site_rows(S[k1, feat[k1]], y, k1, f1, wk.J, wk.row)
        if not ok:
            return False
    elif cs[k0] == STICK:
        h1 = B
        c1 = B
        r1 = groll
    else:
        two = False
        h1 = c1 = (0.0, 0.0, 0.0)
        r1 = 0.0
    x0, x1, qdd0, qdd1, qdd2 = _eliminate(h0, c0, r0, h1, c1, r1, two, P, aX, aY)
    ydot[NQ] = qdd0
    ydot[NQ + 1] = qdd1
    ydot[NQ + 2] = qdd2
    for k in range(NSITE):
        lam[k, 0] = 0.0
        lam[k, 1] = 0.0
    lam[k0, 0] = x0
    if k1 >= 0:
        lam[k1, 0] = x1
    elif two:
        lam[k0, 1] = x1
    for k in range(NSITE):
        if cs[k] == SLIP:
            lam[k, 1] = -P[P_MU] * sig[k] * sn[k] * lam[k, 0]
    return True


@njit(cache=True, inline="always", _nrt=False)
def tangential_velocity(wk, k, y):
    """Tangential velocity of the material point at closed site k: its rolling row ``B q'``.

    Reads the row of the last :func:`solve_rates` (at this ``y``), so no
    rotation or normal is evaluated again.
    """
    row = wk.row
    return row[k, R_B] * y[NQ] + row[k, R_B + 1] * y[NQ + 1] + row[k, R_B + 2] * y[NQ + 2]


@njit(cache=True, inline="always", _nrt=False)
def lever_x(wk, k):
    """Horizontal offset from G of the contact point of closed site k (``(A u)_x``), from the last solve."""
    return wk.J[k, 1, J_Q + 2]


@njit(cache=True, inline="always", _nrt=False)
def keep_lever(wk, k, x):
    """Keep ``x`` as closed site k's lever (:func:`lever_x`), as a solve does."""
    wk.J[k, 1, J_Q + 2] = x


# a call, not inlined: the rocking states take pivot_rates, and inlining this too into the
# rates would cost a first compilation some 3 s for no measurable speed
@njit(cache=True, _nrt=False, python="apart")
def solve_rates(cs, sig, feat, y, aX, aY, P, S, ydot, lam, wk):
    """``q''``, ``s''`` and the contact forces of a state with closed sites (not seated).

    Fills ``ydot[NQ:2 NQ]`` (zeroed by the caller) and ``lam[k] = (lam_n, lam_t)``.  A bilateral
    pivot in slip that is pulled (``lam_n < 0``) has friction
    ``mu |lam_n|``: solved again with ``sn = -1``.  A site without a normal
    direction (a degenerate profile pair) gives NaN.
    """
    mode, _ = mode_of(cs)
    sn0 = 1.0
    sn1 = 1.0
    ok = False
    # (one call site of the solve, inlined here: the call's arguments cost a fifth of a right-hand side)
    for attempt in range(2):
        ok = _reduced_solve(cs, sig, (sn0, sn1), feat, y, aX, aY, P, S, lam, wk, ydot)
        if not ok or attempt == 1 or mode != ROCK_SLIP:
            break
        redo = False
        for k in range(NSITE):
            if cs[k] == SLIP and lam[k, 0] < 0.0 and holds_pull(P, cs, feat, k):
                if k == 0:
                    sn0 = -1.0
                else:
                    sn1 = -1.0
                redo = True
        if not redo:
            break
    if not ok:
        for i in range(NQ, 2 * NQ):
            ydot[i] = math.nan
        for k in range(NSITE):
            lam[k, 0] = math.nan
            lam[k, 1] = math.nan
        return
    for k in range(NSITE):
        if cs[k] == OPEN:
            continue  # its rates stay as the caller zeroed them
        _sdd(S[k, feat[k]], k, ydot[NQ], ydot[NQ + 1], ydot[NQ + 2], wk.J, ydot)


@njit(cache=True, inline="always", _nrt=False)
def _pivot_solve(k, sig_k, sn_k, a0, a1, a2, B0, B1, B2, r, groll, aX, aY, P, ydot, lam):
    """The elimination of :func:`_reduced_solve` for one closed site with its row ``a``, rolling
    row ``B`` and right-hand sides ``r``, ``gamma_roll``: ``q''`` into ``ydot``, the forces into
    ``lam``; returns ``q''``.  ``sig_k = 0``: the site sticks."""
    a = (a0, a1, a2)
    B = (B0, B1, B2)
    if sig_k == 0.0:
        # stick: the unknowns lam_n (row and column a) and lam_t (row and column B)
        x0, x1, qdd0, qdd1, qdd2 = _eliminate(a, a, r, B, B, groll, True, P, aX, aY)
        lam_t = x1
    else:
        # slip: friction -mu sig sn lam_n along t in the column of lam_n
        fslip = P[P_MU] * sig_k * sn_k
        c = (a0 - fslip * B0, a1 - fslip * B1, a2 - fslip * B2)
        x0, _, qdd0, qdd1, qdd2 = _eliminate(a, c, r, a, c, 0.0, False, P, aX, aY)
        lam_t = -P[P_MU] * sig_k * sn_k * x0
    ydot[NQ] = qdd0
    ydot[NQ + 1] = qdd1
    ydot[NQ + 2] = qdd2
    for j in range(NSITE):
        lam[j, 0] = 0.0
        lam[j, 1] = 0.0
    lam[k, 0] = x0
    lam[k, 1] = lam_t
    return qdd0, qdd1, qdd2


@njit(cache=True, inline="always", _nrt=False)
def _keep_rows(k, Aux, B0, B1, B2, wk):
    """What the callers read of a solve: the lever (:func:`lever_x`) and the rolling row (:func:`tangential_velocity`)."""
    wk.J[k, 1, J_Q + 2] = Aux
    wk.row[k, R_B] = B0
    wk.row[k, R_B + 1] = B1
    wk.row[k, R_B + 2] = B2


@njit(cache=True, inline="always", _nrt=False)
def _point_on_line(k, sig_k, sn_k, site, y, aX, aY, P, wk, ydot, lam):
    """A body point on a base line (a corner on flat ground): False without a normal direction."""
    i0 = s_index(k)
    thd = y[NQ + 2]
    Aux, Auy = turn(math.cos(y[2]), math.sin(y[2]), site[1], site[2])
    tx = site[10]
    ty = site[11]
    nx = -ty
    ny = tx
    B0, B1 = ny, -nx
    B2 = -B0 * Auy + B1 * Aux
    _keep_rows(k, Aux, B0, B1, B2, wk)
    G0 = -(-thd * thd * Aux)
    G1 = -(-thd * thd * Auy)
    # null vector of Cs^T = -(tx, ty): the normal, scaled to n . N = 1
    N0 = -ty
    N1 = tx
    nn = nx * N0 + ny * N1
    if nn == 0.0:
        return False
    N0 /= nn
    N1 /= nn
    groll = -((B0 * (-thd * Aux) + B1 * (-thd * Auy)) * thd)
    qdd0, qdd1, qdd2 = _pivot_solve(
        k, sig_k, sn_k, N0, N1, N0 * -Auy + N1 * Aux, B0, B1, B2, N0 * G0 + N1 * G1, groll, aX, aY, P, ydot, lam
    )
    # s2'' from Cs s'' = gamma - Cq q'' (the least-squares form of _sdd)
    v0 = G0 - qdd0 - -Auy * qdd2
    v1 = G1 - qdd1 - Aux * qdd2
    ydot[i0] = 0.0
    ydot[NQ + i0] = 0.0
    ydot[NQ + i0 + 1] = (-tx * v0 + -ty * v1) / (-tx * -tx + -ty * -ty)
    return True


@njit(cache=True, inline="always", _nrt=False)
def _line_on_arc(k, sig_k, sn_k, site, y, aX, aY, P, wk, ydot, lam):
    """A body line rolling on a base arc (a face on a rounded support): False without a normal direction."""
    i0 = s_index(k)
    thd = y[NQ + 2]
    s1 = y[i0]
    s1d = y[NQ + i0]
    s2d = y[NQ + i0 + 1]
    c = math.cos(y[2])
    sn = math.sin(y[2])
    Aux, Auy = turn(c, sn, site[1] + s1 * site[3], site[2] + s1 * site[4])
    Adux, Aduy = turn(c, sn, site[3], site[4])  # also A t, the face's tangent
    R = site[10]
    nx = math.cos(y[i0 + 1])
    ny = math.sin(y[i0 + 1])
    dvx = -R * ny
    dvy = R * nx
    ddvx = -R * nx
    ddvy = -R * ny
    dnx, dny = -ny, nx
    ddnx, ddny = -nx, -ny
    TJx, TJy = -Aduy, Adux
    Q22 = TJx * nx + TJy * ny
    S21 = Adux * dnx + Aduy * dny
    G0 = -(-thd * thd * Aux + 2.0 * thd * s1d * (-Aduy) - s2d * s2d * ddvx)
    G1 = -(-thd * thd * Auy + 2.0 * thd * s1d * Adux - s2d * s2d * ddvy)
    G2 = -(-thd * thd * (Adux * nx + Aduy * ny) + 2.0 * thd * s2d * (TJx * dnx + TJy * dny) + s2d * s2d * (Adux * ddnx + Aduy * ddny))
    B0, B1 = ny, -nx
    B2 = -B0 * Auy + B1 * Aux
    _keep_rows(k, Aux, B0, B1, B2, wk)
    wx = -thd * Aux - s1d * Aduy
    wy = -thd * Auy + s1d * Adux
    groll = -((dny * (y[NQ] - thd * Auy) + -dnx * (y[NQ + 1] + thd * Aux)) * s2d + (B0 * wx + B1 * wy) * thd)
    # null vector of Cs^T (the tangency row has no s1 column: t' = 0 on a line)
    N0 = Aduy * S21
    N1 = -(Adux * S21)
    N2 = Adux * -dvy - Aduy * -dvx
    nn = nx * N0 + ny * N1
    if nn == 0.0:
        return False
    N0 /= nn
    N1 /= nn
    N2 /= nn
    a2 = N0 * -Auy + N1 * Aux + N2 * Q22
    r = N0 * G0 + N1 * G1 + N2 * G2
    qdd0, qdd1, qdd2 = _pivot_solve(k, sig_k, sn_k, N0, N1, a2, B0, B1, B2, r, groll, aX, aY, P, ydot, lam)
    # s'' from Cs s'' = gamma - Cq q'' (the least-squares form of _sdd)
    v0 = G0 - qdd0 - -Auy * qdd2
    v1 = G1 - qdd1 - Aux * qdd2
    v2 = G2 - Q22 * qdd2
    a00 = Adux * Adux + Aduy * Aduy
    a01 = Adux * -dvx + Aduy * -dvy
    a11 = -dvx * -dvx + -dvy * -dvy + S21 * S21
    b0 = Adux * v0 + Aduy * v1
    b1 = -dvx * v0 + -dvy * v1 + S21 * v2
    det = a00 * a11 - a01 * a01
    ydot[NQ + i0] = (a11 * b0 - a01 * b1) / det
    ydot[NQ + i0 + 1] = (a00 * b1 - a01 * b0) / det
    return True


@njit(cache=True, inline="always", _nrt=False)
def pivot_rates(cs, sig, feat, y, aX, aY, P, S, ydot, lam, wk):
    """The rates of a body rocking on one site in closed form, for the usual pairs of profiles.

    A body point on a base line (a corner on flat ground) and a body line on
    a base arc (a face on a rounded support): the general elimination with
    the factors that are exactly 0 or 1 for the pair left out and every
    other product in the same order, so the same values to the bit at about
    two thirds of the work.  Returns ``False`` for any other state or pair,
    or a pulled bilateral pivot in slip (the general :func:`solve_rates`
    decides those).  Fills what :func:`solve_rates` and the dissipation and
    slip rates of :func:`~rockslide.dynamics.rates.accelerations` fill.
    """
    mode, k = mode_of(cs)
    if mode != ROCK_STICK and mode != ROCK_SLIP:
        return False
    site = S[k, feat[k]]
    bk = int(site[0])
    rk = int(site[7])
    sig_k = sig[k] if mode == ROCK_SLIP else 0.0
    if bk == POINT and rk == LINE:
        if not _point_on_line(k, sig_k, 1.0, site, y, aX, aY, P, wk, ydot, lam):
            return False
    elif bk == LINE and rk == ARC:
        if not _line_on_arc(k, sig_k, 1.0, site, y, aX, aY, P, wk, ydot, lam):
            return False
    else:
        return False
    if mode == ROCK_SLIP and lam[k, 0] < 0.0 and holds_pull(P, cs, feat, k):
        return False
    o = s_index(1 - k)
    ydot[o] = 0.0
    ydot[o + 1] = 0.0
    if mode == ROCK_SLIP:
        vt = wk.row[k, R_B] * y[NQ] + wk.row[k, R_B + 1] * y[NQ + 1] + wk.row[k, R_B + 2] * y[NQ + 2]
        ydot[IDF] = 0.0 - lam[k, 1] * vt
        ydot[ISLIP] = (0.0 + sig[k] * vt) / 1
    else:
        ydot[IDF] = 0.0
        ydot[ISLIP] = 0.0
    return True
