"""Event functions of each state and the pieces of event location.

Every event is written as a function ``g`` that crosses zero *upwards*
(from ``g < 0`` to ``g >= 0``) when the event happens.  An event is armed
only once its ``g`` has been seen strictly negative, so a root that lies
exactly on a step end (or on a switch) is reported once.  A gap event
(``g = -gap``) of a site that starts a state touching the base (gap zero
to round-off, within ``GAP_ARM``) counts as just opened and is armed at
once (:func:`arm_touching`), so a corner that moves down at once is caught
at once.

Per site k (open or closed): ``EV_GAP + k`` (an open site's gap closes,
eqs. 24-27), ``EV_LAMN + k`` (a closed site's ``lam_n`` reaches zero),
``EV_FRIC + k`` (slip onset ``|lam_t| > mu0 lam_n`` at a sticking site,
eq. 22, or slip end ``v_t = 0`` at a sliding one, eq. 23) and ``EV_FACE + k``
(the contact point reaches an end of a finite body face, or comes back onto
it from the corner).  The seated body: uplift on each site, lift-off
(``g + a_Y <= 0``), and slip on both sites.  Global: overturning (the
vertical through G passes the pivot's contact point), the fall angle, and
the rocking angle.

Pure pieces, each tested on its own:

* :func:`crossed` - the sign test between two samples;
* :func:`first_crossing` - the first sub-interval of a step with a sign
  change, and which events change sign there;
* :func:`bracketed_root` - the root of a bracketed event on the dense output
  (Brent, as the reverse-communication steps :func:`brent_start`,
  :func:`brent_propose`, :func:`brent_result`);
* :func:`first_event` - the earliest root among the crossing events.
"""

import math

import numpy as np

from .._jit import njit
from ..contact.friction import SLIDE_TERMS, seated_slide_terms, slide_drive_of
from ..contact.geometry import (
    CORNER_HI,
    EXT_HI,
    EXT_LO,
    FACE,
    LINE,
    body_point,
    closest_contact,
    material_velocity,
    nearest_feature,
)
from ..dynamics.rates import accelerations
from ..dynamics.reduced import SEAT_KEY, lever_x, tangential_velocity
from ..dynamics.state import (
    FLIGHT,
    NQ,
    NSITE,
    OPEN,
    P_FALL_ANGLE,
    P_G,
    P_I,
    P_M,
    P_MU0,
    P_ROCK,
    P_SIDE0,
    P_SLIDE,
    SEATED,
    STICK,
    holds_pull,
    mode_of,
    s_index,
)  # fmt: skip

EV_GAP = 0  # + k: the gap of open site k closes
EV_LAMN = 2  # + k: lam_n of closed site k reaches zero
EV_FRIC = 4  # + k: slip onset (stick) or slip end (slip) at site k
EV_FACE = 6  # + k: the contact point of site k leaves or regains its face
EV_UPLIFT = 8  # + k: seated -> rocking on site k
EV_SEAT_LIFT = 10  # seated -> free flight (g + a_Y <= 0)
EV_SEAT_SLIP = 11  # seated -> sliding on both sites
EV_OVERTURN = 12  # the vertical through G passes the pivot's contact point (static limit)
EV_FALL = 13  # |theta| reaches the fall angle
EV_ROCKING = 14  # |theta| reaches the rocking angle
NEV = 15
INACTIVE = -1.0
#: a site starting a state touching the base (its gap down to -GAP_ARM m, the
#: chooser's touching band) counts as just opened, its gap event value set to -GAP_TOL
GAP_ARM = 1e-9
GAP_TOL = 1e-12


@njit(cache=True, _nrt=False, python="apart")
def crossed(g0, g1):
    """Sign test: an upward crossing from a strictly negative ``g0``."""
    return g0 < 0.0 and g1 >= 0.0


@njit(cache=True, _nrt=False, python=False)
def arm_touching(cs, touch_arm, g, armed):
    """Arm the gap events of open sites that start a state touching the base.

    Their start value (``-gap``, zero to round-off) is taken as just below
    zero, so that a gap that closes in the first step is a crossing.  A
    site in ``touch_arm`` False (it has just touched without approaching)
    is armed only once its gap is seen open.
    """
    for k in range(cs.shape[0]):
        if cs[k] == 0 and touch_arm[k] and 0.0 <= g[EV_GAP + k] <= GAP_ARM:
            g[EV_GAP + k] = -GAP_TOL
            armed[EV_GAP + k] = True


@njit(cache=True, _nrt=False, python=False)
def first_crossing_into(G, armed, arm, mask):
    """:func:`first_crossing` into given arrays: ``arm`` (scratch) and ``mask``; returns ``j``."""
    ns, ne = G.shape
    for k in range(ne):
        arm[k] = armed[k]
        mask[k] = False
    for j in range(ns - 1):
        hit = False
        for k in range(ne):
            if arm[k] and crossed(G[j, k], G[j + 1, k]):
                mask[k] = True
                hit = True
        if hit:
            return j
        for k in range(ne):
            if G[j + 1, k] < 0.0:
                arm[k] = True
    return -1


@njit(cache=True)
def first_crossing(G, armed):
    """First sub-interval ``j`` (samples ``j`` to ``j+1``) with a crossing.

    ``G`` is ``(n_samples, n_events)``; returns ``(j, mask)`` with ``mask``
    the events crossing in it, or ``(-1, mask)`` when none crosses.  An
    event becomes armed at a sample where it is strictly negative.
    """
    arm = np.empty(G.shape[1], dtype=np.bool_)
    mask = np.empty(G.shape[1], dtype=np.bool_)
    j = first_crossing_into(G, armed, arm, mask)
    return j, mask


# slots of the Brent iteration state (see brent_start)
BS_A, BS_FA, BS_B, BS_FB, BS_C, BS_FC, BS_D, BS_E = range(8)
#: iterations of the bracketed root search (Brent converges in far fewer)
BRENT_MAX_ITER = 200


@njit(cache=True, _nrt=False, python=False)
def brent_init(st, ta, tb, ga, gb):
    """Put the iteration state of Brent's method on a bracket ``ga < 0 <= gb`` in ``st`` (8)."""
    st[BS_A], st[BS_FA] = ta, ga
    st[BS_B], st[BS_FB] = tb, gb
    st[BS_C], st[BS_FC] = ta, ga
    st[BS_D] = st[BS_E] = tb - ta


@njit(cache=True)
def brent_start(ta, tb, ga, gb):
    """Iteration state of Brent's method on a bracket ``ga < 0 <= gb`` (a new array)."""
    st = np.empty(8)
    brent_init(st, ta, tb, ga, gb)
    return st


@njit(cache=True, _nrt=False, python="apart")
def brent_propose(st, xtol):
    """One Brent step: ``(True, b)`` when converged, else ``(False, t)`` with the next point.

    The caller evaluates ``g(t)`` and stores it in ``st[BS_FB]`` (reverse
    communication: the search itself never calls ``g``, so the same code
    serves compiled event functions and plain Python ones).
    """
    a, fa, b, fb, c, fc, d, e = st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7]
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
        st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7] = a, fa, b, fb, c, fc, d, e
        return True, b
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
    st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7] = a, fa, b, fb, c, fc, d, e
    return False, b


@njit(cache=True, _nrt=False, python="apart")
def brent_result(st):
    """The located time: the last point, or the bracket's other end, whichever has ``g >= 0``."""
    return st[BS_B] if st[BS_FB] >= 0.0 else st[BS_C]


def bracketed_root(g, args, ta, tb, ga, gb, xtol):
    """Root of ``g(t, args)`` in ``[ta, tb]`` with ``ga < 0 <= gb`` (Brent).

    Returns a time within ``xtol`` of the root at which ``g >= 0``, so the
    located state lies on the event side of the switch.  A root exactly at
    ``tb`` is returned as ``tb``.  The integrator runs the same iteration
    compiled (:func:`rockslide.integrate.kernel.locate_first`).
    """
    st = brent_start(ta, tb, ga, gb)
    for _ in range(BRENT_MAX_ITER):
        done, t = brent_propose(st, xtol)
        if done:
            break
        st[BS_FB] = g(t, args)
    return brent_result(st)


@njit(cache=True, python="apart")
def first_event(roots, mask):
    """Index of the earliest root among the events in ``mask`` (-1 if none)."""
    best = -1
    tbest = math.inf
    for k in range(roots.shape[0]):
        if mask[k] and roots[k] < tbest:
            tbest = roots[k]
            best = k
    return best


@njit(cache=True, inline="always", _nrt=False)
def _contact_point(site, y):
    """The contact point of a closed site (its nearest point on the body)."""
    _, s1, _, _, _ = closest_contact(site, y[0], y[1], y[2])
    px, py, _, _ = body_point(site, y[0], y[1], y[2], s1)
    return px, py


@njit(cache=True, inline="always", _nrt=False)
def _moment_about(px, py, y, aX, aY, P):
    """Moment about the contact point ``(px, py)`` of gravity and d'Alembert force."""
    fx = -P[P_M] * aX
    fy = -P[P_M] * (P[P_G] + aY)
    return (y[0] - px) * fy - (y[1] - py) * fx


assert SLIDE_TERMS == 31  # the terms _seated_from reads


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def seated_terms(S, feat, y, P, seat):
    """The seated body's event terms that depend on its pose alone, into ``seat`` (``Work.seat``).

    The contact point of each site, then the pose terms of the slide drive
    (:func:`~rockslide.contact.friction.seated_slide_terms`).  The seated
    body does not move: they hold while the excitation changes, for every
    event sample of its steps (:func:`event_values` keeps them in ``wk.seat``).
    """
    for k in range(NSITE):
        seat[2 * k], seat[2 * k + 1] = _contact_point(S[k, feat[k]], y)
    T = seated_slide_terms(S, feat, y, P[P_M], P[P_I], P[P_MU0])
    for i in range(SLIDE_TERMS):
        seat[2 * NSITE + i] = T[i]
    seat[SEAT_KEY] = y[0]
    seat[SEAT_KEY + 1] = y[1]
    seat[SEAT_KEY + 2] = y[2]
    seat[SEAT_KEY + 3] = feat[0]
    seat[SEAT_KEY + 4] = feat[1]


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def _seated_events(pts, T, y, aX, aY, P, g):
    """The seated body's events from its pose terms: contact points ``pts`` and the slide drive's ``T``."""
    load = P[P_G] + aY
    for k in range(NSITE):
        side = P[P_SIDE0 + k]
        # rocking on site k turns the body by -side: uplift when the
        # moment about k's contact point has that sign.  Uplift needs a
        # base that pushes: when the vertical load vanishes both moments
        # vanish with it, and the body leaves the base (EV_SEAT_LIFT).
        m = -side * _moment_about(pts[2 * k], pts[2 * k + 1], y, aX, aY, P)
        g[EV_UPLIFT + k] = m if load > 0.0 else -abs(m) - 1.0
    g[EV_SEAT_LIFT] = -load
    g[EV_SEAT_SLIP] = slide_drive_of(T, aX, aY, P[P_M], P[P_G])[0]


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def face_margin(S, k, feat, y):
    """Event value of the finite face of closed site k (< 0 while it holds).

    On the face: ``max(s1 - hi, lo - s1)`` crosses zero when the contact
    point reaches an end.  On an end corner: the face is back in contact
    when the unbounded line's nearest point comes back within the face.
    """
    row = S[k, FACE]
    if int(row[0]) != LINE:
        return INACTIVE
    lo = row[EXT_LO]
    hi = row[EXT_HI]
    if feat == FACE:
        s1 = y[s_index(k)]
        return max(s1 - hi, lo - s1)
    _, s1u, _, _, _ = closest_contact(row, y[0], y[1], y[2])
    return hi - s1u if feat == CORNER_HI else s1u - lo


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def gap_value(S, k, y):
    """The event value of open site k: minus its gap (its nearest feature's)."""
    _, gap, _, _, _ = nearest_feature(S, k, y[0], y[1], y[2])
    return -gap


@njit("Tuple((i8, f8, f8, f8))(f8[:, :, ::1], i8, f8[::1], i8)", cache=True, _nrt=False, forceinline=True)
def site_kinematics(S, k, y, f):
    """``(feature, gap, v_n, v_t)`` of site k at its nearest feature (``f < 0``) or at feature ``f``."""
    if f < 0:
        f, gap, s1, nx, ny = nearest_feature(S, k, y[0], y[1], y[2])
    else:
        gap, s1, _, nx, ny = closest_contact(S[k, f], y[0], y[1], y[2])
    vx, vy = material_velocity(S[k, f], y[0], y[1], y[2], s1, y[NQ], y[NQ + 1], y[NQ + 2])
    return f, gap, vx * nx + vy * ny, vx * ny - vy * nx


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def open_site_event(S, k, y, touch_arm):
    """``(-gap, event value)`` of open site k.

    A site in ``touch_arm`` (the usual case): the event is its gap
    (:func:`gap_value`).  One that has just touched without approaching:
    while it still touches (gap within ``GAP_ARM``) its gap is round-off and
    says nothing, so the event is its approach, ``-v_n``, which crosses zero
    when the body turns back into the base; once it is clear, the gap again.
    """
    if touch_arm:
        g = gap_value(S, k, y)
        return g, g
    _, gap, vn, _ = site_kinematics(S, k, y, -1)
    return -gap, (-vn if gap <= GAP_ARM else -gap)


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def event_values(cs, sig, feat, y, aX, aY, P, S, enabled, touch_arm, g, ydot, lam, wk):
    """Fill ``g`` (NEV) for the state ``y``; ``ydot`` and ``lam`` get its rates and forces.

    ``touch_arm``: per site, whether an open site's event is its gap (see
    :func:`open_site_event`).

    ``wk``: work arrays (:func:`~rockslide.dynamics.reduced.new_work`) of
    this model; they keep the seated body's pose terms (:func:`seated_terms`)
    for the samples that follow at the same pose.

    Events not defined in the state (or not enabled) get ``INACTIVE``.
    Returns the invariants of the state: ``(penetration, pull, cone)``, the
    deepest open site below the base (m), the largest pull of a unilateral
    closed site and the largest excess of a sticking site's friction over
    its static limit (N); each <= 0 when the state is admissible.
    """
    return _events_from(cs, sig, feat, y, aX, aY, P, S, enabled, touch_arm, g, lam, wk, ydot)


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def events_of(cs, sig, feat, y, aX, aY, P, S, enabled, touch_arm, g, lam, wk):
    """:func:`event_values` from the state's contact forces ``lam`` and what ``wk`` keeps of the solve
    that made them (the pivot's lever, :func:`~rockslide.dynamics.reduced.lever_x`, and a sliding
    site's rolling row); returns the invariants."""
    return _events_from(cs, sig, feat, y, aX, aY, P, S, enabled, touch_arm, g, lam, wk, None)


# (inlined in both: event_values, at every sample of every step, makes no second call, and solves
# where it always did: a call of the solve before the first lines here made its seated steps a
# fifth slower)
@njit(cache=True, inline="always", _nrt=False)
def _events_from(cs, sig, feat, y, aX, aY, P, S, enabled, touch_arm, g, lam, wk, ydot):
    """The body of :func:`event_values` (``ydot``: its rates, solved here) and of :func:`events_of` (``None``)."""
    for k in range(NEV):
        g[k] = INACTIVE
    pen = -math.inf
    pull = -math.inf
    cone = -math.inf
    mode, pivot = mode_of(cs)
    if ydot is not None:
        accelerations(cs, sig, feat, y, aX, aY, P, S, ydot, lam, wk)
    if mode == SEATED:
        seat = wk.seat
        # the seated body does not move: its pose terms are made once for the pose (and
        # features) and serve every event sample of its steps
        if not (seat[SEAT_KEY] == y[0] and seat[SEAT_KEY + 1] == y[1] and seat[SEAT_KEY + 2] == y[2]
                and seat[SEAT_KEY + 3] == feat[0] and seat[SEAT_KEY + 4] == feat[1]):  # fmt: skip
            seated_terms(S, feat, y, P, seat)
        _seated_from(seat, y, aX, aY, P, g)
    else:
        for k in range(NSITE):
            if cs[k] == OPEN:
                minus_gap, g[EV_GAP + k] = open_site_event(S, k, y, touch_arm[k])
                pen = max(pen, minus_gap)
                continue
            lam_n = lam[k, 0]
            lam_t = lam[k, 1]
            g[EV_LAMN + k] = -lam_n
            if not holds_pull(P, cs, feat, k):
                pull = max(pull, -lam_n)
            if cs[k] == STICK:
                g[EV_FRIC + k] = abs(lam_t) - P[P_MU0] * abs(lam_n)
                if P[P_SLIDE] > 0.5:  # the no-slide model has no friction limit
                    cone = max(cone, g[EV_FRIC + k])
            else:
                g[EV_FRIC + k] = -sig[k] * tangential_velocity(wk, k, y)
            g[EV_FACE + k] = face_margin(S, k, feat[k], y)
        if mode == FLIGHT:
            # G beyond the point of a site that last touched (its contact parameter rests
            # while the site is open): the nearest point of a face would wander along
            # an inclined face as the body rises, and say nothing of where it lands
            worst = -math.inf
            for k in range(NSITE):
                px, _, _, _ = body_point(S[k, feat[k]], y[0], y[1], y[2], y[s_index(k)])
                worst = max(worst, P[P_SIDE0 + k] * (y[0] - px))
            g[EV_OVERTURN] = worst
        elif pivot >= 0:
            # G beyond the pivot's contact point (its offset from the solve just made)
            g[EV_OVERTURN] = -P[P_SIDE0 + pivot] * lever_x(wk, pivot)
        g[EV_FALL] = abs(y[2]) - P[P_FALL_ANGLE]
        g[EV_ROCKING] = abs(y[2]) - P[P_ROCK]
    for k in range(NEV):
        if not enabled[k]:
            g[k] = INACTIVE
    return pen, pull, cone


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def _seated_from(seat, y, aX, aY, P, g):
    """The seated body's events from its pose terms ``seat`` (:func:`seated_terms`)."""
    o = 2 * NSITE
    T = (
        seat[o], seat[o + 1], seat[o + 2], seat[o + 3], seat[o + 4], seat[o + 5], seat[o + 6], seat[o + 7],
        seat[o + 8], seat[o + 9], seat[o + 10], seat[o + 11], seat[o + 12], seat[o + 13], seat[o + 14],
        seat[o + 15], seat[o + 16], seat[o + 17], seat[o + 18], seat[o + 19], seat[o + 20], seat[o + 21],
        seat[o + 22], seat[o + 23], seat[o + 24], seat[o + 25], seat[o + 26], seat[o + 27], seat[o + 28],
        seat[o + 29], seat[o + 30],
    )  # fmt: skip
    _seated_events((seat[0], seat[1], seat[2], seat[3]), T, y, aX, aY, P, g)
