"""Event functions of each mode and the pieces of event location.

Every event is written as a function ``g`` that crosses zero *upwards*
(from ``g < 0`` to ``g >= 0``) when the event happens.  An event is armed
only once its ``g`` has been seen strictly negative, so a root that lies
exactly on a step end (or on a switch) is reported once.

Pure pieces, each tested on its own:

* :func:`crossed` - the sign test between two samples;
* :func:`first_crossing` - the first sub-interval of a step with a sign
  change, and which events change sign there;
* :func:`bracketed_root` - the root of a bracketed event on the dense output;
* :func:`first_event` - the earliest root among the crossing events.
"""

import math

import numpy as np
from numba import njit

from ..contact.friction import seated_slide_drive
from ..contact.geometry import body_point, closest_contact
from ..dynamics.augmented import accelerations, slip_velocity
from ..dynamics.state import (
    FLIGHT,
    P_G,
    P_I,
    P_M,
    P_MU0,
    P_ROCK,
    P_SIDE0,
    SEATED,
    SLIP,
    STICK,
)

EV_UPLIFT0 = 0  # seated -> rocking on site 0 (A)
EV_UPLIFT1 = 1  # seated -> rocking on site 1 (B)
EV_SEAT_LIFT = 2  # seated -> free flight (g + a_Y <= 0)
EV_SLIP_ONSET = 3  # |lam_t| > mu0 |lam_n|  (eq. 22)
EV_SLIP_END = 4  # slip velocity reaches zero (eq. 23)
EV_LAM_N = 5  # lam_n reaches zero: lift-off, or first pull of a bilateral pivot
EV_CONTACT0 = 6  # gap of site 0 closes (eqs. 24-27)
EV_CONTACT1 = 7  # gap of site 1 closes
EV_OVERTURN = 8  # vertical through G passes the pivot's contact point
EV_ROCKING = 9  # |theta| reaches the rocking angle
EV_SEAT_SLIP = 10  # the seated body would slide on both sites (not modelled: logged)
NEV = 11
INACTIVE = -1.0


@njit(cache=True)
def crossed(g0, g1):
    """Sign test: an upward crossing from a strictly negative ``g0``."""
    return g0 < 0.0 and g1 >= 0.0


@njit(cache=True)
def first_crossing(G, armed):
    """First sub-interval ``j`` (samples ``j`` to ``j+1``) with a crossing.

    ``G`` is ``(n_samples, n_events)``; returns ``(j, mask)`` with ``mask``
    the events crossing in it, or ``(-1, mask)`` when none crosses.  An
    event becomes armed at a sample where it is strictly negative.
    """
    ns, ne = G.shape
    arm = armed.copy()
    mask = np.zeros(ne, dtype=np.bool_)
    for j in range(ns - 1):
        hit = False
        for k in range(ne):
            if arm[k] and crossed(G[j, k], G[j + 1, k]):
                mask[k] = True
                hit = True
        if hit:
            return j, mask
        for k in range(ne):
            if G[j + 1, k] < 0.0:
                arm[k] = True
    return -1, mask


def bracketed_root(g, args, ta, tb, ga, gb, xtol):
    """Root of ``g(t, args)`` in ``[ta, tb]`` with ``ga < 0 <= gb`` (Brent).

    Plain Python over a compiled ``g``: it runs once per located event, and
    a compiled function taking a compiled function cannot be cached.

    Returns a time within ``xtol`` of the root at which ``g >= 0``, so the
    located state lies on the event side of the switch.  A root exactly at
    ``tb`` is returned as ``tb``.
    """
    a, fa = ta, ga
    b, fb = tb, gb
    c, fc = a, fa
    d = e = b - a
    for _ in range(200):
        if (fb >= 0.0) == (fc >= 0.0):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):
            a, fa = b, fb
            b, fb = c, fc
            c, fc = a, fa
        tol = 4.4e-16 * abs(b) + 0.5 * xtol
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            break
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:
                p = 2.0 * m * s
                qq = 1.0 - s
            else:
                qq = fa / fc
                r = fb / fc
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0))
                qq = (qq - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                qq = -qq
            else:
                p = -p
            if 2.0 * p < min(3.0 * m * qq - abs(tol * qq), abs(e * qq)):
                e = d
                d = p / qq
            else:
                d = m
                e = m
        else:
            d = m
            e = m
        a, fa = b, fb
        if abs(d) > tol:
            b += d
        else:
            b += tol if m > 0.0 else -tol
        fb = g(b, args)
    return b if fb >= 0.0 else c


@njit(cache=True)
def first_event(roots, mask):
    """Index of the earliest root among the events in ``mask`` (-1 if none)."""
    best = -1
    tbest = math.inf
    for k in range(roots.shape[0]):
        if mask[k] and roots[k] < tbest:
            tbest = roots[k]
            best = k
    return best


@njit(cache=True)
def seated_moment(site, y, aX, aY, P):
    """Moment about the site's contact point of gravity and d'Alembert force."""
    _, s1, _, _, _ = closest_contact(site, y[0], y[1], y[2])
    px, py, _, _ = body_point(site, y[0], y[1], y[2], s1)
    fx = -P[P_M] * aX
    fy = -P[P_M] * (P[P_G] + aY)
    return (y[0] - px) * fy - (y[1] - py) * fx


@njit(cache=True)
def event_values(mode, pivot, sigma, y, aX, aY, P, S, enabled, g, ydot):
    """Fill ``g`` (NEV) for the state ``y``; returns ``(lam_n, lam_t, v_t)``.

    Events not defined in ``mode`` (or not enabled) get ``INACTIVE``.
    ``ydot`` receives the rates of the mode at ``y``.
    """
    for k in range(NEV):
        g[k] = INACTIVE
    lam_n = math.nan
    lam_t = math.nan
    v_t = 0.0
    if mode == SEATED:
        for i in range(10):
            ydot[i] = 0.0
        load = P[P_G] + aY
        for k in range(2):
            side = P[P_SIDE0 + k]
            # rocking on site k turns the body by -side: uplift when the
            # moment about k's contact point has that sign.  Uplift needs a
            # base that pushes: when the vertical load vanishes both moments
            # vanish with it, and the body leaves the base (EV_SEAT_LIFT).
            m = -side * seated_moment(S[k], y, aX, aY, P)
            g[EV_UPLIFT0 + k] = m if load > 0.0 else -abs(m) - 1.0
        g[EV_SEAT_LIFT] = -load
        g[EV_SEAT_SLIP] = seated_slide_drive(S, y, aX, aY, P[P_M], P[P_I], P[P_G], P[P_MU0])
    elif mode == FLIGHT:
        accelerations(mode, S[0], sigma, y, aX, aY, P, ydot)
        lam_n = 0.0
        lam_t = 0.0
        worst = -math.inf
        for k in range(2):
            gap, s1, _, _, _ = closest_contact(S[k], y[0], y[1], y[2])
            g[EV_CONTACT0 + k] = -gap
            px, _, _, _ = body_point(S[k], y[0], y[1], y[2], s1)
            worst = max(worst, P[P_SIDE0 + k] * (y[0] - px))
        g[EV_OVERTURN] = worst
    else:
        site = S[pivot]
        lam_n, lam_t = accelerations(mode, site, sigma, y, aX, aY, P, ydot)
        v_t = slip_velocity(site, y)
        if mode == STICK:
            g[EV_SLIP_ONSET] = abs(lam_t) - P[P_MU0] * abs(lam_n)
        elif mode == SLIP:
            g[EV_SLIP_END] = -sigma * v_t
        g[EV_LAM_N] = -lam_n
        other = 1 - pivot
        gap, _, _, _, _ = closest_contact(S[other], y[0], y[1], y[2])
        g[EV_CONTACT0 + other] = -gap
        px, _, _, _ = body_point(site, y[0], y[1], y[2], y[3])
        g[EV_OVERTURN] = P[P_SIDE0 + pivot] * (y[0] - px)
    if mode != SEATED:
        g[EV_ROCKING] = abs(y[2]) - P[P_ROCK]
    for k in range(NEV):
        if not enabled[k]:
            g[k] = INACTIVE
    return lam_n, lam_t, v_t
