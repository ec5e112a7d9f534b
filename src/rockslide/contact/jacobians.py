"""Constraint equations of a closed site and their Jacobians (eqs. 6, 17-20).

For a closed site with body profile ``u^w(s1)`` and base profile ``u^r(s2)``

    C(q, s) = [ r^w - r^r ;  t^w . n^r ]                        (eq. 17)

    r^w = r_G + A(theta) u^w(s1),   r^r = u^r(s2),   t^w = A(theta) t'(s1)

with the tangency row present only where both profiles are smooth curves
(a body ``POINT`` has no parameter s1 and no tangency row).  With the
generalised coordinates ``q = (X, Y, theta)`` and ``s = (s1, s2)`` (or
``s = (s2,)`` for a body point):

    Cq = dC/dq,   Cs = dC/ds,   C'' = Cq q'' + Cs s'' - gamma = 0

where ``gamma`` collects the velocity-quadratic terms (``A' = A J``,
``A'' = -A``, ``J`` the +90 degree turn).

Stick (no slide, eq. 7) adds the rolling condition: the body's material
point at the contact has no velocity along the common tangent ``t``,

    B q' = 0,   B = t^T Jc,   Jc = [I2, A J u^w]

differentiated once: ``B q'' = gamma_roll``.
"""

import math

import numpy as np

from .._jit import njit
from ..dynamics.state import NQ, NY
from .geometry import POINT, base_eval, body_eval, has_tangency, n_params, turn


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def n_rows(site):
    """Number of constraint rows: 2 position rows, plus tangency if smooth."""
    return 3 if has_tangency(site) else 2


# columns of a site's block of constraint terms J[k] (3 rows): Cq, Cs, gamma, C
J_Q, J_S, J_G, J_C = 0, 3, 5, 6
J_WIDTH = 7


# explicit types: a constant argument would compile it once per value
@njit("UniTuple(f8, 6)(f8[::1], f8[::1], i8, f8[:, :, ::1], i8)", cache=True, _nrt=False, forceinline=True, python=False)
def constraint_rows(site, y, i0, J, k):
    """Fill ``J[k]`` with ``Cq`` (nr x 3), ``Cs`` (nr x np), ``gamma`` and ``C`` of a closed site.

    The pose, the contact parameters ``(s1, s2)`` (at ``y[i0]``) and their
    rates are read from the state ``y``; for a body point ``s1`` is ignored
    and ``Cs`` has the single column of ``s2``.  Returns ``(nx, ny, B0, B1,
    B2, gamma_roll)``: the base normal at the contact and the rolling row of
    stick with its right-hand side (the same rotation and profile values
    serve both).  Nothing is sliced or allocated (the hot loop calls this at
    every right-hand side).
    """
    bk = int(site[0])
    rk = int(site[7])
    th = y[2]
    thd = y[NQ + 2]
    s1 = y[i0]
    s2 = y[i0 + 1]
    s1d = y[NQ + i0]
    s2d = y[NQ + i0 + 1]
    c = math.cos(th)
    sn = math.sin(th)
    ux, uy, dux, duy, ddux, dduy, tx, ty, dtx, dty, ddtx, ddty = body_eval(site, s1)
    vx, vy, dvx, dvy, ddvx, ddvy, nx, ny, dnx, dny, ddnx, ddny = base_eval(site, s2)
    Aux, Auy = turn(c, sn, ux, uy)
    Adux, Aduy = turn(c, sn, dux, duy)
    Addux, Adduy = turn(c, sn, ddux, dduy)
    # position rows
    J[k, 0, J_C] = y[0] + Aux - vx
    J[k, 1, J_C] = y[1] + Auy - vy
    J[k, 0, J_Q] = 1.0
    J[k, 0, J_Q + 1] = 0.0
    J[k, 0, J_Q + 2] = -Auy
    J[k, 1, J_Q] = 0.0
    J[k, 1, J_Q + 1] = 1.0
    J[k, 1, J_Q + 2] = Aux
    smooth = bk != POINT
    if smooth:
        J[k, 0, J_S] = Adux
        J[k, 1, J_S] = Aduy
        J[k, 0, J_S + 1] = -dvx
        J[k, 1, J_S + 1] = -dvy
    else:
        J[k, 0, J_S] = -dvx
        J[k, 1, J_S] = -dvy
    # quadratic terms of r^w'' - r^r'':
    # -thd^2 A u + 2 thd s1d A J du + s1d^2 A ddu - s2d^2 ddv
    qx = -thd * thd * Aux + 2.0 * thd * s1d * (-Aduy) + s1d * s1d * Addux - s2d * s2d * ddvx
    qy = -thd * thd * Auy + 2.0 * thd * s1d * Adux + s1d * s1d * Adduy - s2d * s2d * ddvy
    J[k, 0, J_G] = -qx
    J[k, 1, J_G] = -qy
    if smooth and rk != POINT:
        Tx, Ty = turn(c, sn, tx, ty)  # A t
        TJx, TJy = -Ty, Tx  # A J t
        Tsx, Tsy = turn(c, sn, dtx, dty)  # A t'
        TsJx, TsJy = -Tsy, Tsx  # A J t'
        Tssx, Tssy = turn(c, sn, ddtx, ddty)  # A t''
        J[k, 2, J_C] = Tx * nx + Ty * ny
        J[k, 2, J_Q] = 0.0
        J[k, 2, J_Q + 1] = 0.0
        J[k, 2, J_Q + 2] = TJx * nx + TJy * ny
        J[k, 2, J_S] = Tsx * nx + Tsy * ny
        J[k, 2, J_S + 1] = Tx * dnx + Ty * dny
        quad = (
            -thd * thd * (Tx * nx + Ty * ny)
            + 2.0 * thd * s1d * (TsJx * nx + TsJy * ny)
            + s1d * s1d * (Tssx * nx + Tssy * ny)
            + 2.0 * thd * s2d * (TJx * dnx + TJy * dny)
            + 2.0 * s1d * s2d * (Tsx * dnx + Tsy * dny)
            + s2d * s2d * (Tx * ddnx + Ty * ddny)
        )
        J[k, 2, J_G] = -quad
    # the rolling row of stick: the common tangent t (n turned by -90 degrees) and its rate
    if not smooth:
        Adux = 0.0
        Aduy = 0.0
    rtx, rty = ny, -nx
    drtx, drty = dny, -dnx
    wvx = y[NQ] - thd * Auy
    wvy = y[NQ + 1] + thd * Aux
    # d/dt of A J u = -thd A u + s1d A J du
    wx = -thd * Aux - s1d * Aduy
    wy = -thd * Auy + s1d * Adux
    groll = -((drtx * wvx + drty * wvy) * s2d + (rtx * wx + rty * wy) * thd)
    return nx, ny, rtx, rty, -rtx * Auy + rty * Aux, groll


@njit(cache=True, python=False)
def _as_state(q, s, qd, sd):
    y = np.zeros(NY)
    for j in range(3):
        y[j] = q[j]
        y[NQ + j] = qd[j]
    for j in range(2):
        y[3 + j] = s[j]
        y[NQ + 3 + j] = sd[j]
    return y


@njit(cache=True)
def constraint_terms(site, q, s, qd, sd, C, Cq, Cs, gam):
    """Fill ``C`` (nr), ``Cq`` (nr x 3), ``Cs`` (nr x np) and ``gamma`` (nr) (see :func:`constraint_rows`).

    ``s`` and ``sd`` always hold ``(s1, s2)`` and their rates.
    """
    J = np.empty((1, 3, J_WIDTH))
    constraint_rows(site, _as_state(q, s, qd, sd), 3, J, 0)
    nr = n_rows(site)
    for r in range(nr):
        C[r] = J[0, r, J_C]
        gam[r] = J[0, r, J_G]
        for j in range(3):
            Cq[r, j] = J[0, r, J_Q + j]
        for j in range(n_params(site)):
            Cs[r, j] = J[0, r, J_S + j]


@njit(cache=True)
def rolling_terms(site, q, s, qd, sd, B):
    """Rolling row ``B`` (3) of a sticking site; returns ``gamma_roll`` (see :func:`constraint_rows`)."""
    J = np.empty((1, 3, J_WIDTH))
    _, _, B[0], B[1], B[2], groll = constraint_rows(site, _as_state(q, s, qd, sd), 3, J, 0)
    return groll
