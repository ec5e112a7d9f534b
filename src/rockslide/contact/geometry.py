"""Profile geometry, contact points, gaps and normals (compiled kernels).

A contact site pairs a profile on the body (body frame G-xy) with a profile
on the base (base frame O-XY).  Profiles are packed as ``(kind, par[6])``:

=========  ==========================  =====================================
kind       ``par``                     point at parameter ``s``
=========  ==========================  =====================================
``POINT``  ``px, py``                  ``(px, py)``  (no parameter)
``LINE``   ``px, py, tx, ty``          ``(px, py) + s (tx, ty)``, s = arc length
``ARC``    ``cx, cy, R``               ``(cx, cy) + R (cos s, sin s)``, s = angle
=========  ==========================  =====================================

Sign conventions (MODEL.md section 2):

* the normal of a ``LINE`` is its tangent turned by +90 degrees; for a body
  line it must point into the body, for a base line out of the base;
* a body ``ARC`` is convex (a rounded corner): its inward normal is
  ``-(cos s, sin s)``; a base ``ARC`` is convex (a bump): its outward normal
  is ``(cos s, sin s)``;
* the common tangent ``t`` is the base normal ``n`` turned by -90 degrees, so
  that ``n`` is ``t`` turned by +90 degrees; ``lam_t`` is measured along it.

All functions return tuples of floats so that the hot loop allocates nothing.
"""

import math

from .._jit import njit

POINT = 0
LINE = 1
ARC = 2

# Layout of one packed site row: [body kind, body par x6, base kind, base par x6,
# body face extent lo, hi] (the extent bounds s1 of a body LINE; +-inf otherwise).
SITE_WIDTH = 16
#: offsets of the body's and the base's profile parameters in a site row
BODY, BASE = 1, 8
EXT_LO, EXT_HI = 14, 15
# features of a site (packed as S[k, feature]): the profile, its low and high end corner
FACE, CORNER_LO, CORNER_HI = 0, 1, 2
NFEAT = 3


@njit(cache=True, _nrt=False, python=False)
def rotate(theta, x, y):
    """``A(theta) (x, y)``: body-frame vector expressed in the base frame."""
    return turn(math.cos(theta), math.sin(theta), x, y)


@njit(cache=True, inline="always", _nrt=False)
def turn(c, s, x, y):
    """``A (x, y)`` for ``A`` given by ``c = cos(theta)``, ``s = sin(theta)`` (one angle, many vectors)."""
    return c * x - s * y, s * x + c * y


# explicit types: a constant argument would compile it once per value
@njit("UniTuple(f8, 6)(f8[::1], i8, f8)", cache=True, _nrt=False)
def profile_eval(site, off, s):
    """Point, first and second derivative of a profile at parameter ``s``.

    ``off``: ``BODY`` or ``BASE``, the offset of the profile's parameters in
    the packed site row (its kind is at ``off - 1``).  The row is indexed,
    never sliced: the hot loop then creates no array views.
    """
    kind = int(site[off - 1])
    if kind == POINT:
        return site[off], site[off + 1], 0.0, 0.0, 0.0, 0.0
    if kind == LINE:
        tx = site[off + 2]
        ty = site[off + 3]
        return site[off] + s * tx, site[off + 1] + s * ty, tx, ty, 0.0, 0.0
    c = math.cos(s)
    sn = math.sin(s)
    r = site[off + 2]
    return site[off] + r * c, site[off + 1] + r * sn, -r * sn, r * c, -r * c, -r * sn


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def body_tangent(site, s):
    """Unit tangent of the body profile (body frame) and its two derivatives."""
    if int(site[0]) == LINE:
        return site[BODY + 2], site[BODY + 3], 0.0, 0.0, 0.0, 0.0
    # ARC: tangent turned +90 deg gives the inward normal -(cos s, sin s)
    c = math.cos(s)
    sn = math.sin(s)
    return -sn, c, -c, -sn, sn, -c


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def base_normal(site, s):
    """Outward unit normal of the base profile (base frame) and its derivatives."""
    if int(site[BASE - 1]) == LINE:
        return -site[BASE + 3], site[BASE + 2], 0.0, 0.0, 0.0, 0.0
    c = math.cos(s)
    sn = math.sin(s)
    return c, sn, -sn, c, -c, -sn


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def base_eval(site, s):
    """:func:`profile_eval` of the base and :func:`base_normal` at ``s``, from one evaluation of the angle.

    Returns ``(v, v', v'', n, n', n'')`` as 12 floats.
    """
    if int(site[BASE - 1]) != ARC:
        vx, vy, dvx, dvy, ddvx, ddvy = profile_eval(site, BASE, s)
        nx, ny, dnx, dny, ddnx, ddny = base_normal(site, s)
        return vx, vy, dvx, dvy, ddvx, ddvy, nx, ny, dnx, dny, ddnx, ddny
    c = math.cos(s)
    sn = math.sin(s)
    r = site[BASE + 2]
    return site[BASE] + r * c, site[BASE + 1] + r * sn, -r * sn, r * c, -r * c, -r * sn, c, sn, -sn, c, -c, -sn


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def body_eval(site, s):
    """:func:`profile_eval` of the body and :func:`body_tangent` at ``s``, from one evaluation of the angle.

    Returns ``(u, u', u'', t, t', t'')`` as 12 floats (the tangent terms
    are zero for a body ``POINT``, which has none).
    """
    kind = int(site[0])
    if kind != ARC:
        ux, uy, dux, duy, ddux, dduy = profile_eval(site, BODY, s)
        if kind == POINT:
            return ux, uy, dux, duy, ddux, dduy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        tx, ty, dtx, dty, ddtx, ddty = body_tangent(site, s)
        return ux, uy, dux, duy, ddux, dduy, tx, ty, dtx, dty, ddtx, ddty
    c = math.cos(s)
    sn = math.sin(s)
    r = site[BODY + 2]
    return site[BODY] + r * c, site[BODY + 1] + r * sn, -r * sn, r * c, -r * c, -r * sn, -sn, c, -c, -sn, sn, -c


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def n_params(site):
    """Number of contact parameters of a site: 1 (body POINT) or 2."""
    return 1 if int(site[0]) == POINT else 2


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def has_tangency(site):
    """The tangency row exists only where both profiles are smooth curves."""
    return int(site[0]) != POINT and int(site[7]) != POINT


@njit(cache=True, _nrt=False)
def closest_contact(site, X, Y, theta):
    """Gap and contact parameters of a site for body pose ``(X, Y, theta)``.

    Returns ``(gap, s1, s2, nx, ny)``: the signed distance between the two
    profiles along the base's outward normal ``n`` (positive when apart), the
    parameters of the nearest points on the body (s1) and on the base (s2).
    Profiles are convex, so the nearest points are found in closed form.
    """
    return _closest(site, X, Y, theta, True)


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def _closest(site, X, Y, theta, with_s2):
    """:func:`closest_contact`; ``with_s2`` False: no s2 on a base arc (NaN; it needs an arctangent)."""
    bk = int(site[0])
    rk = int(site[7])
    c = math.cos(theta)
    sn = math.sin(theta)
    if bk == POINT:
        px, py = turn(c, sn, site[1], site[2])
        px += X
        py += Y
        if rk == LINE:
            nx, ny = -site[11], site[10]
            dx = px - site[8]
            dy = py - site[9]
            return dx * nx + dy * ny, 0.0, dx * site[10] + dy * site[11], nx, ny
        dx = px - site[8]
        dy = py - site[9]
        d = math.hypot(dx, dy)
        return d - site[10], 0.0, math.atan2(dy, dx) if with_s2 else math.nan, dx / d, dy / d
    if bk == LINE:
        # body line on base arc: the nearest arc point is where the arc's
        # outward normal equals the line's inward normal
        tx, ty = turn(c, sn, site[3], site[4])
        nx, ny = -ty, tx
        px, py = turn(c, sn, site[1], site[2])
        px += X
        py += Y
        bx = site[8] + site[10] * nx
        by = site[9] + site[10] * ny
        gap = (px - bx) * nx + (py - by) * ny
        s1 = (bx - px) * tx + (by - py) * ty
        return gap, s1, math.atan2(ny, nx) if with_s2 else math.nan, nx, ny
    # body arc (rounded corner) of radius R centred at cw
    cx, cy = turn(c, sn, site[1], site[2])
    cx += X
    cy += Y
    R = site[3]
    if rk == LINE:
        nx, ny = -site[11], site[10]
        dx = cx - site[8]
        dy = cy - site[9]
        gap = dx * nx + dy * ny - R
        # body point = cw - R n; in the body frame its direction is -A^T n
        ux, uy = turn(c, -sn, -nx, -ny)
        s2 = (cx - R * nx - site[8]) * site[10] + (cy - R * ny - site[9]) * site[11]
        return gap, math.atan2(uy, ux), s2, nx, ny
    dx = cx - site[8]
    dy = cy - site[9]
    d = math.hypot(dx, dy)
    nx = dx / d
    ny = dy / d
    ux, uy = turn(c, -sn, -nx, -ny)
    return d - R - site[10], math.atan2(uy, ux), math.atan2(ny, nx) if with_s2 else math.nan, nx, ny


@njit(cache=True, _nrt=False)
def body_point(site, X, Y, theta, s1):
    """Body contact point ``r^w = r_G + A (rho' + u^w(s1))`` and ``A u``."""
    ux, uy, _, _, _, _ = profile_eval(site, BODY, s1)
    ax, ay = rotate(theta, ux, uy)
    return X + ax, Y + ay, ax, ay


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def material_velocity(site, X, Y, theta, s1, Xd, Yd, thetad):
    """Velocity of the body's material point at the contact, ``Jc q'``."""
    _, _, ax, ay = body_point(site, X, Y, theta, s1)
    return Xd - thetad * ay, Yd + thetad * ax


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def nearest_feature(S, k, X, Y, theta):
    """Feature of site k nearest the base, with its ``closest_contact``.

    A body line is a finite face: where the nearest point of the unbounded
    line lies beyond an end of the face, the end corner is the nearest
    point of the body.  Returns ``(feature, gap, s1, nx, ny)`` (the base's
    parameter s2 is left to :func:`closest_contact` of that feature: on a
    base arc it costs an arctangent no caller of this needs).
    """
    row = S[k, FACE]
    gap, s1, _, nx, ny = _closest(row, X, Y, theta, False)
    if int(row[0]) != LINE or (row[EXT_LO] <= s1 <= row[EXT_HI]):
        return FACE, gap, s1, nx, ny
    f = CORNER_LO if s1 < row[EXT_LO] else CORNER_HI
    line_gap = gap
    gap, s1, _, nx, ny = _closest(S[k, f], X, Y, theta, False)
    if int(row[7]) == ARC and line_gap + row[10] < 0.0:
        # the arc's centre is behind the face's line: the body continues past
        # its corner there, and the gap is negative (continuous with the face's)
        gap = -(gap + row[10]) - row[10]
    return f, gap, s1, nx, ny
