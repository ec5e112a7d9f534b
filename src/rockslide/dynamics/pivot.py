"""A body rocking on one sticking site, in its one degree of freedom.

While the body rocks on a site that sticks, the site's constraints (two
position rows, tangency where both profiles are smooth, and rolling) leave
one degree of freedom, the tilt ``theta``: every coordinate is a function of
it, ``q = q(theta)``, ``s = s(theta)``.  With ``Jq = dq/dtheta`` (the column
of the motion the constraints allow) the augmented system of
:mod:`rockslide.dynamics.augmented` projects onto that column, where the
contact forces do no work (the material point at the contact does not move),

    (Jq^T M Jq) theta'' = Jq^T (F - M Jq' theta'^2),      M = diag(M, M, I),
    F = (-M a_X, -M (g + a_Y), 0),   Jq' = d Jq / d theta,

and the coordinates, their rates and the contact force follow from
``theta``, ``theta'`` and ``theta''`` by the same geometry.  For the two
pairs of profiles that the model's presets rock on this is a handful of
operations (one angle, no solve), against the elimination of
:mod:`rockslide.dynamics.reduced`; both are the same equations, which the
tests check on each other.

* A body point on a base line (a corner on flat ground), ``u`` the point in
  the body frame, ``p`` its fixed place on the base:
  ``(X, Y) = p - A u``, ``Jq = ((A u)_y, -(A u)_x, 1)``,
  ``Jq^T M Jq = I + M |u|^2`` and ``Jq^T M Jq' = 0``.
* A body line ``w(s1) = p + s1 t`` rolling on a base arc of centre ``C`` and
  radius ``R`` (a face on a rounded support): the arc's normal at the
  contact is the face's normal ``A J t``, so ``s2 = theta + const``; rolling
  without slip gives ``s1' = -R theta'``;
  ``(X, Y) = C + R A J t - A w``, ``Jq = ((A w)_y, -(A w)_x, 1)``,
  ``Jq^T M Jq = I + M |w|^2`` and ``Jq^T M Jq' = -M R (w . t)``.

Physical assumptions: those of the model (a rigid body, rigid profiles, the
site closed and sticking; whether it may pull is the events' concern, not
the motion's).  The anchor ``anc`` holds what stays fixed while the site
sticks (its layout: the ``AN_*`` slots), taken from a state on the
constraints (:func:`anchor`).
"""

import math

from .._jit import njit
from ..contact.geometry import ARC, LINE, POINT, turn
from .rates import dalembert_power
from .state import NQ, P_G, P_I, P_M, ROCK_STICK, mode_of, s_index

# the pairs of profiles handled here (0: none, the general solve)
PIVOT_NONE, POINT_ON_LINE, LINE_ON_ARC = 0, 1, 2
# anchor slots: the pair, the site, the body profile (x, y and, for a line, its
# tangent), the base point that stays (point on line: the pivot; line on arc: the
# arc's centre, then its radius), theta and s1, s2 at the anchor, M / (I + M |u|^2) of
# a point (its pivot arm is fixed), M, I, g and the normal of a base line
(AN_KIND, AN_SITE, AN_UX, AN_UY, AN_TX, AN_TY, AN_PX, AN_PY, AN_R, AN_TH0, AN_S10, AN_S20, AN_MI, AN_M, AN_I,
 AN_G, AN_NX, AN_NY) = range(18)  # fmt: skip
AN_WIDTH = 18


@njit(cache=True, _nrt=False, python="apart")
def pivot_kind(cs, feat, S):
    """The pair a body rocking on one sticking site rocks on (``POINT_ON_LINE``, ``LINE_ON_ARC``), else ``PIVOT_NONE``."""
    mode, k = mode_of(cs)
    if mode != ROCK_STICK:
        return PIVOT_NONE
    site = S[k, feat[k]]
    bk = int(site[0])
    rk = int(site[7])
    if bk == POINT and rk == LINE:
        return POINT_ON_LINE
    if bk == LINE and rk == ARC:
        return LINE_ON_ARC
    return PIVOT_NONE


@njit(cache=True, _nrt=False, python="apart")
def anchor(kind, k, site, y, P, anc):
    """Fill ``anc`` for rocking on site ``k`` (profiles ``site``, pair ``kind``) from the state ``y`` on its constraints."""
    anc[AN_KIND] = kind
    anc[AN_SITE] = k
    anc[AN_UX] = site[1]
    anc[AN_UY] = site[2]
    anc[AN_M] = P[P_M]
    anc[AN_I] = P[P_I]
    anc[AN_G] = P[P_G]
    i0 = s_index(k)
    anc[AN_TH0] = y[2]
    anc[AN_S10] = y[i0]
    anc[AN_S20] = y[i0 + 1]
    if kind == POINT_ON_LINE:
        Aux, Auy = turn(math.cos(y[2]), math.sin(y[2]), site[1], site[2])
        anc[AN_PX] = y[0] + Aux
        anc[AN_PY] = y[1] + Auy
        anc[AN_MI] = P[P_M] / (P[P_I] + P[P_M] * (site[1] * site[1] + site[2] * site[2]))
        anc[AN_TX] = anc[AN_TY] = anc[AN_R] = 0.0
        # (a base line's normal is its tangent turned by +90 degrees)
        anc[AN_NX] = -site[11]
        anc[AN_NY] = site[10]
    else:
        anc[AN_TX] = site[3]
        anc[AN_TY] = site[4]
        anc[AN_PX] = site[8]
        anc[AN_PY] = site[9]
        anc[AN_R] = site[10]
        anc[AN_MI] = 0.0
        anc[AN_NX] = anc[AN_NY] = 0.0


@njit(cache=True, inline="always", _nrt=False)
def _arm(anc, th):
    """``cos theta``, ``sin theta``, the contact point ``w`` in the body frame (from G) and ``A w``, its
    offset from G in the base frame (a corner's is fixed; a rolling face's moves by ``s1 = s1_0 - R (theta - theta_0)``)."""
    c = math.cos(th)
    sn = math.sin(th)
    if anc[AN_KIND] == POINT_ON_LINE:
        wx = anc[AN_UX]
        wy = anc[AN_UY]
    else:
        s1 = anc[AN_S10] - anc[AN_R] * (th - anc[AN_TH0])
        wx = anc[AN_UX] + s1 * anc[AN_TX]
        wy = anc[AN_UY] + s1 * anc[AN_TY]
    Awx, Awy = turn(c, sn, wx, wy)
    return c, sn, wx, wy, Awx, Awy


@njit(cache=True, inline="always", _nrt=False)
def _tilt_acc(anc, wx, wy, Awx, Awy, om, aX, aY):
    """theta'' from the arm (:func:`_arm`): the tilt's equation of the module docstring."""
    drive = (anc[AN_G] + aY) * Awx - aX * Awy
    if anc[AN_KIND] == POINT_ON_LINE:
        return anc[AN_MI] * drive
    M = anc[AN_M]
    wt = wx * anc[AN_TX] + wy * anc[AN_TY]
    return M * (drive + anc[AN_R] * wt * (om * om)) / (anc[AN_I] + M * (wx * wx + wy * wy))


@njit(cache=True, inline="always", _nrt=False)
def tilt_rates(anc, th, om, aX, aY):
    """``(theta'', W')`` at the tilt ``th`` and its rate ``om`` under the base acceleration ``(aX, aY)``:
    the tilt's acceleration and the power of the d'Alembert force (the rate of the work ``W``)."""
    c, sn, wx, wy, Awx, Awy = _arm(anc, th)
    return _tilt_acc(anc, wx, wy, Awx, Awy, om, aX, aY), _power(anc, Awx, Awy, om, aX, aY)


@njit(cache=True, inline="always", _nrt=False)
def _power(anc, Awx, Awy, om, aX, aY):
    """The work's rate (:func:`~rockslide.dynamics.rates.dalembert_power`): G moves at ``theta' ((A w)_y, -(A w)_x)``."""
    return dalembert_power(anc[AN_M], aX, aY, Awy * om, -Awx * om)


@njit(cache=True, _nrt=False, python=False)
def made_from(anc, y, tmp):
    """Whether the anchor ``anc`` makes the positions and rates of ``y`` from its tilt, to the bit
    (``tmp``: scratch): ``y`` is a state of the anchor's steps (where a run paused), not a new one."""
    for m in range(y.shape[0]):
        tmp[m] = y[m]
    pivot_state(anc, y[2], y[NQ + 2], tmp)
    for m in range(2 * NQ):
        if tmp[m] != y[m]:
            return False
    return True


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def pivot_forces(anc, th, om, aX, aY):
    """``(theta'', W', lam_n, lam_t, lever)`` at the tilt ``th`` and its rate ``om``: :func:`tilt_rates`,
    the contact force along the base normal ``n`` and the common tangent ``t`` (``n`` turned by -90
    degrees), from ``M (X'' + a_X, Y'' + g + a_Y)``, and the contact point's offset from G along X."""
    c, sn, wx, wy, Awx, Awy = _arm(anc, th)
    M = anc[AN_M]
    om2 = om * om
    thdd = _tilt_acc(anc, wx, wy, Awx, Awy, om, aX, aY)
    if anc[AN_KIND] == POINT_ON_LINE:
        Xdd = Awy * thdd + Awx * om2
        Ydd = -Awx * thdd + Awy * om2
        nx = anc[AN_NX]
        ny = anc[AN_NY]
    else:
        R = anc[AN_R]
        Atx, Aty = turn(c, sn, anc[AN_TX], anc[AN_TY])
        Xdd = Awy * thdd + (Awx - R * Aty) * om2
        Ydd = -Awx * thdd + (Awy + R * Atx) * om2
        nx = -Aty
        ny = Atx
    fx = M * (Xdd + aX)
    fy = M * (Ydd + anc[AN_G] + aY)
    # (the contact point is A w from G)
    return thdd, _power(anc, Awx, Awy, om, aX, aY), fx * nx + fy * ny, fx * ny - fy * nx, Awx


@njit(cache=True, _nrt=False, python="apart")
def pivot_state(anc, th, om, y):
    """Set the positions, rates and contact parameters of ``y`` to those of the tilt ``th`` and its rate ``om``
    (the running integrals and the other site's parameters are left as they are)."""
    c, sn, wx, wy, Awx, Awy = _arm(anc, th)
    i0 = s_index(int(anc[AN_SITE]))
    y[2] = th
    y[NQ + 2] = om
    y[NQ] = Awy * om
    y[NQ + 1] = -Awx * om
    if anc[AN_KIND] == POINT_ON_LINE:
        y[0] = anc[AN_PX] - Awx
        y[1] = anc[AN_PY] - Awy
        y[i0 + 1] = anc[AN_S20]
        y[NQ + i0] = 0.0
        y[NQ + i0 + 1] = 0.0
    else:
        R = anc[AN_R]
        Atx, Aty = turn(c, sn, anc[AN_TX], anc[AN_TY])
        # the contact point: the arc's point whose normal is the face's, A J t
        y[0] = anc[AN_PX] - R * Aty - Awx
        y[1] = anc[AN_PY] + R * Atx - Awy
        y[i0] = anc[AN_S10] - R * (th - anc[AN_TH0])
        y[i0 + 1] = anc[AN_S20] + (th - anc[AN_TH0])
        y[NQ + i0] = -R * om
        y[NQ + i0 + 1] = om


@njit(cache=True, _nrt=False, python="apart")
def coordinate_errors(anc, th, om, e_th, e_om, e3_th, e3_om, em, em3):
    """The errors of the positions and rates (into ``em`` and ``em3``, ``2 NQ`` each) that the two
    estimates ``(e_th, e_om)``, ``(e3_th, e3_om)`` of the tilt's and its rate's error make at
    ``(th, om)``: the coordinates are functions of the tilt, ``q = q(theta)``, so ``dq = Jq dtheta``
    and ``dq' = Jq dtheta' + Jq' theta' dtheta`` (the other site's are zero)."""
    c, sn, wx, wy, Awx, Awy = _arm(anc, th)
    # the columns Jq and Jq' theta' (body and pivot site), then each estimate through them
    j0, j1 = Awy, -Awx
    if anc[AN_KIND] == POINT_ON_LINE:
        d0, d1 = Awx * om, Awy * om
        R = 0.0
    else:
        R = anc[AN_R]
        Atx, Aty = turn(c, sn, anc[AN_TX], anc[AN_TY])
        d0, d1 = (Awx - R * Aty) * om, (Awy + R * Atx) * om
    i0 = s_index(int(anc[AN_SITE]))
    line = anc[AN_KIND] == LINE_ON_ARC
    _errors_of(em, e_th, e_om, j0, j1, d0, d1, R, i0, line)
    _errors_of(em3, e3_th, e3_om, j0, j1, d0, d1, R, i0, line)


@njit(cache=True, inline="always", _nrt=False)
def _errors_of(out, a, b, j0, j1, d0, d1, R, i0, line):
    """One estimate ``(a, b)`` of the tilt's and its rate's error through the columns of :func:`coordinate_errors`."""
    for m in range(2 * NQ):
        out[m] = 0.0
    out[0] = j0 * a
    out[1] = j1 * a
    out[2] = a
    out[NQ] = j0 * b + d0 * a
    out[NQ + 1] = j1 * b + d1 * a
    out[NQ + 2] = b
    if line:
        out[i0] = -R * a
        out[i0 + 1] = a
        out[NQ + i0] = -R * b
        out[NQ + i0 + 1] = b
