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

from numba import njit

from .geometry import POINT, base_normal, body_tangent, has_tangency, profile_eval, rotate


@njit(cache=True)
def n_rows(site):
    """Number of constraint rows: 2 position rows, plus tangency if smooth."""
    return 3 if has_tangency(site) else 2


@njit(cache=True)
def constraint_terms(site, q, s, qd, sd, C, Cq, Cs, gam):
    """Fill ``C`` (nr), ``Cq`` (nr x 3), ``Cs`` (nr x np) and ``gamma`` (nr).

    ``s`` and ``sd`` always hold ``(s1, s2)`` and their rates; for a body
    point ``s1`` is ignored and ``Cs`` has the single column of ``s2``.
    """
    bk = int(site[0])
    rk = int(site[7])
    bp = site[1:7]
    rp = site[8:14]
    th = q[2]
    thd = qd[2]
    s1 = s[0]
    s2 = s[1]
    s1d = sd[0]
    s2d = sd[1]
    ux, uy, dux, duy, ddux, dduy = profile_eval(bk, bp, s1)
    vx, vy, dvx, dvy, ddvx, ddvy = profile_eval(rk, rp, s2)
    Aux, Auy = rotate(th, ux, uy)
    Adux, Aduy = rotate(th, dux, duy)
    Addux, Adduy = rotate(th, ddux, dduy)
    # position rows
    C[0] = q[0] + Aux - vx
    C[1] = q[1] + Auy - vy
    Cq[0, 0] = 1.0
    Cq[0, 1] = 0.0
    Cq[0, 2] = -Auy
    Cq[1, 0] = 0.0
    Cq[1, 1] = 1.0
    Cq[1, 2] = Aux
    smooth = bk != POINT
    if smooth:
        Cs[0, 0] = Adux
        Cs[1, 0] = Aduy
        Cs[0, 1] = -dvx
        Cs[1, 1] = -dvy
    else:
        Cs[0, 0] = -dvx
        Cs[1, 0] = -dvy
    # quadratic terms of r^w'' - r^r'':
    # -thd^2 A u + 2 thd s1d A J du + s1d^2 A ddu - s2d^2 ddv
    qx = -thd * thd * Aux + 2.0 * thd * s1d * (-Aduy) + s1d * s1d * Addux - s2d * s2d * ddvx
    qy = -thd * thd * Auy + 2.0 * thd * s1d * Adux + s1d * s1d * Adduy - s2d * s2d * ddvy
    gam[0] = -qx
    gam[1] = -qy
    if smooth and rk != POINT:
        tx, ty, dtx, dty, ddtx, ddty = body_tangent(bk, bp, s1)
        nx, ny, dnx, dny, ddnx, ddny = base_normal(rk, rp, s2)
        Tx, Ty = rotate(th, tx, ty)  # A t
        TJx, TJy = -Ty, Tx  # A J t
        Tsx, Tsy = rotate(th, dtx, dty)  # A t'
        TsJx, TsJy = -Tsy, Tsx  # A J t'
        Tssx, Tssy = rotate(th, ddtx, ddty)  # A t''
        C[2] = Tx * nx + Ty * ny
        Cq[2, 0] = 0.0
        Cq[2, 1] = 0.0
        Cq[2, 2] = TJx * nx + TJy * ny
        Cs[2, 0] = Tsx * nx + Tsy * ny
        Cs[2, 1] = Tx * dnx + Ty * dny
        quad = (
            -thd * thd * (Tx * nx + Ty * ny)
            + 2.0 * thd * s1d * (TsJx * nx + TsJy * ny)
            + s1d * s1d * (Tssx * nx + Tssy * ny)
            + 2.0 * thd * s2d * (TJx * dnx + TJy * dny)
            + 2.0 * s1d * s2d * (Tsx * dnx + Tsy * dny)
            + s2d * s2d * (Tx * ddnx + Ty * ddny)
        )
        gam[2] = -quad


@njit(cache=True)
def rolling_terms(site, q, s, qd, sd, B):
    """Rolling row ``B`` (3) of a sticking site; returns ``gamma_roll``."""
    bk = int(site[0])
    rk = int(site[7])
    th = q[2]
    thd = qd[2]
    ux, uy, dux, duy, _, _ = profile_eval(bk, site[1:7], s[0])
    Aux, Auy = rotate(th, ux, uy)
    Adux, Aduy = rotate(th, dux, duy)
    if bk == POINT:
        Adux = 0.0
        Aduy = 0.0
    nx, ny, dnx, dny, _, _ = base_normal(rk, site[8:14], s[1])
    tx, ty = ny, -nx
    dtx, dty = dny, -dnx
    B[0] = tx
    B[1] = ty
    B[2] = -tx * Auy + ty * Aux
    vx = qd[0] - thd * Auy
    vy = qd[1] + thd * Aux
    # d/dt of A J u = -thd A u + s1d A J du
    wx = -thd * Aux - sd[0] * Aduy
    wy = -thd * Auy + sd[0] * Adux
    return -((dtx * vx + dty * vy) * sd[1] + (tx * wx + ty * wy) * thd)
