"""Coulomb friction at a closed site: the stick/slip judgments (eqs. 21-23).

Static coefficient ``mu0`` decides stick (``|lam_t| <= mu0 |lam_n|``,
eq. 22); the dynamic coefficient ``mu`` gives the friction of a sliding
site, ``f_T = -mu sigma |lam_n|`` along the common tangent, ``sigma`` the
sign of the slip velocity (eq. 21; folded into the solve, see
:mod:`rockslide.dynamics.augmented`).
"""

from __future__ import annotations

import math

from .._jit import njit
from .geometry import body_point, closest_contact


@njit(cache=True, _nrt=False, python=False)
def slip_direction(lam_t_stick):
    """Sign of the slip that starts when sticking needs ``lam_t_stick``.

    The body slides against the force that would have held it.
    """
    return -math.copysign(1.0, lam_t_stick)


#: the pose terms of :func:`seated_slide_drive` (:func:`seated_slide_terms`): a flag (0: no
#: motion keeps both sites closed), then per sense of the motion (+1, -1) ``SENSE_TERMS``
#: values: the sites' slip directions, the 3 x 3 matrix, three of its minors, its determinant
SENSE_TERMS = 15
SLIDE_TERMS = 1 + 2 * SENSE_TERMS


@njit(cache=True, _nrt=False, python=False)
def seated_slide_drive(S, feat, y, aX, aY, M, I, g, mu0):
    """Tendency of the seated body to slide on both sites at once (> 0: it slides).

    With both sites closed the body keeps one degree of freedom, the motion
    ``u`` along which both normal gaps stay closed (a translation on flat
    ground, a turn about the crossing of the two normals otherwise).  For
    each sense ``sigma`` of ``u`` the friction at each site is put at its
    static limit ``mu0 lam_n`` against its slip, and
    ``M u a + sum_k Jk^T (n_k - mu0 s_k t_k) lam_n_k = F`` is solved for the
    acceleration ``a`` along ``u`` and the normal forces.  The body stays put
    while ``sigma a <= 0`` for both senses; the largest ``sigma a`` is
    returned (rad/s^2 or m/s^2 along ``u``), negative when the sliding mode
    would need a pulling contact, ``-inf`` when no sense has a solution
    (degenerate sites).  Also returns the slip direction of each site along
    its tangent in that sense, ``(drive, sig_A, sig_B)``.
    """
    return slide_drive_of(seated_slide_terms(S, feat, y, M, I, mu0), aX, aY, M, g)


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def seated_slide_terms(S, feat, y, M, I, mu0):
    """The terms of :func:`seated_slide_drive` that depend on the pose alone (``SLIDE_TERMS`` floats).

    The seated body does not move, so they hold for the whole seated state
    while the excitation changes (:func:`slide_drive_of`).
    """
    # per site: contact point relative to G (r), normal n and tangent t = (ny, -nx);
    # the rows of the normal gaps in q: N_k = (n, r x n)
    X, Y, th = y[0], y[1], y[2]
    _, s1a, _, nxa, nya = closest_contact(S[0, feat[0]], X, Y, th)
    pxa, pya, _, _ = body_point(S[0, feat[0]], X, Y, th, s1a)
    _, s1b, _, nxb, nyb = closest_contact(S[1, feat[1]], X, Y, th)
    pxb, pyb, _, _ = body_point(S[1, feat[1]], X, Y, th, s1b)
    rxa, rya, rxb, ryb = pxa - X, pya - Y, pxb - X, pyb - Y
    Na = (nxa, nya, -nxa * rya + nya * rxa)
    Nb = (nxb, nyb, -nxb * ryb + nyb * rxb)
    # the one motion u that keeps both gaps closed
    u0 = Na[1] * Nb[2] - Na[2] * Nb[1]
    u1 = Na[2] * Nb[0] - Na[0] * Nb[2]
    u2 = Na[0] * Nb[1] - Na[1] * Nb[0]
    un = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    if not un > 0.0:
        # the two normal rows coincide: no motion keeps both sites closed
        return (0.0,) + _NO_SENSE + _NO_SENSE
    u0, u1, u2 = u0 / un, u1 / un, u2 / un
    # tangential velocity of each site along u
    da = nya * (u0 - rya * u2) - nxa * (u1 + rxa * u2)
    db = nyb * (u0 - ryb * u2) - nxb * (u1 + rxb * u2)
    geo = (M, I, mu0, u0, u1, u2, da, db, nxa, nya, rxa, rya, nxb, nyb, rxb, ryb)
    return (1.0,) + _sense_terms(1.0, geo) + _sense_terms(-1.0, geo)


_NO_SENSE = (0.0,) * SENSE_TERMS


@njit(cache=True, inline="always", _nrt=False)
def _sense_terms(sigma, geo):
    """The ``SENSE_TERMS`` pose terms of one sense ``sigma`` of the motion ``u``."""
    M, I, mu0, u0, u1, u2, da, db, nxa, nya, rxa, rya, nxb, nyb, rxb, ryb = geo
    sa = 0.0 if abs(da) < 1e-12 else math.copysign(1.0, sigma * da)
    sb = 0.0 if abs(db) < 1e-12 else math.copysign(1.0, sigma * db)
    # columns: M u sigma, and -J_k^T (n_k - mu0 s_k t_k) for the two normal forces
    fxa, fya = nxa - mu0 * sa * nya, nya + mu0 * sa * nxa
    fxb, fyb = nxb - mu0 * sb * nyb, nyb + mu0 * sb * nxb
    a00, a10, a20 = M * u0 * sigma, M * u1 * sigma, I * u2 * sigma
    a01, a11, a21 = -fxa, -fya, -(-rya * fxa + rxa * fya)
    a02, a12, a22 = -fxb, -fyb, -(-ryb * fxb + rxb * fyb)
    c0 = a11 * a22 - a12 * a21
    c1 = a10 * a22 - a12 * a20
    c2 = a10 * a21 - a11 * a20
    det = a00 * c0 - a01 * c1 + a02 * c2
    return (sa, sb, a00, a01, a02, a10, a11, a12, a20, a21, a22, c0, c1, c2, det)


@njit(cache=True, inline="always", _nrt=False)
def slide_drive_of(T, aX, aY, M, g):
    """:func:`seated_slide_drive` from its pose terms ``T`` (:func:`seated_slide_terms`) under ``(aX, aY)``."""
    if T[0] == 0.0:
        return -math.inf, 0.0, 0.0
    F0, F1, F2 = -M * aX, -M * (g + aY), 0.0
    best = -math.inf
    best_a = 0.0
    best_b = 0.0
    for i in range(2):
        o = 1 + i * SENSE_TERMS
        sa, sb, a00, a01, a02, a10, a11, a12, a20, a21, a22, c0, c1, c2, det = (
            T[o], T[o + 1], T[o + 2], T[o + 3], T[o + 4], T[o + 5], T[o + 6], T[o + 7], T[o + 8], T[o + 9],
            T[o + 10], T[o + 11], T[o + 12], T[o + 13], T[o + 14],
        )  # fmt: skip
        if det == 0.0:
            continue  # this sense has no solution with both sites at their friction limit
        # Cramer's rule for the acceleration along sigma u and the two normal forces
        z0 = (F0 * c0 - a01 * (F1 * a22 - a12 * F2) + a02 * (F1 * a21 - a11 * F2)) / det
        z1 = (a00 * (F1 * a22 - a12 * F2) - F0 * c1 + a02 * (a10 * F2 - F1 * a20)) / det
        z2 = (a00 * (a11 * F2 - F1 * a21) - a01 * (a10 * F2 - F1 * a20) + F0 * c2) / det
        drive = z0
        if z1 < 0.0 or z2 < 0.0:
            drive = -abs(drive) - 1.0  # this sliding mode would pull a contact
        if drive > best:
            best = drive
            best_a = sa
            best_b = sb
    return best, best_a, best_b
