"""Choosing a consistent contact state at a switch (MODEL.md section 4).

At every event and at the start, each site that touches the base (gap
zero, not separating) may be open, sticking or sliding either way.  A
choice is *consistent* when

* every closed site pushes (``lam_n > 0``; a bilateral pivot may pull),
* a sticking site needs no more friction than ``mu0 lam_n``,
* a site that starts to slide from rest accelerates in its slip direction
  (the friction opposes it), and does so only where sticking fails,
* an open site that touches does not accelerate into the base,
* the seated body's static conditions hold (no uplift moment, a pushing
  base, and friction enough on both sites together).

With two sites this small complementarity problem is solved by enumeration
in a fixed order: seated; rocking in stick on one site (the previous pivot
first, then A, then B); sliding on both sites; rocking in slip; free
flight.  The first consistent choice is taken.  Where the rigid-body
Coulomb problem has more than one solution (Painleve cases, e.g. with
``mu < mu0`` a block that could both rock in stick and slide), this order
decides: a site that static friction can hold sticks, and more contact
wins over less.  Where none is consistent the run ends ``failed`` with a
message.

Force conditions are strict and acceleration conditions have a small
tolerance, so the state an event has just made inconsistent (a force at
its limit) is never chosen again at the same instant.
"""

from __future__ import annotations

import functools
import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from .._alloc import B1, F8, I8, empty, full, ones, zeros
from .._jit import njit
from ..contact.friction import seated_slide_drive, slip_direction
from ..contact.geometry import (
    CORNER_HI,
    CORNER_LO,
    EXT_HI,
    EXT_LO,
    FACE,
    body_point,
    closest_contact,
    n_params,
)
from ..contact.impact import contact_frames, frame_data
from ..contact.impact_kernels import GAP_CLOSE, V_TOL, contact_row, kinetic
from ..dynamics.rates import accelerations
from ..dynamics.reduced import new_work
from ..dynamics.state import (
    MODE_NAMES,
    NQ,
    NSITE,
    NY,
    OPEN,
    P_G,
    P_I,
    P_M,
    P_MU,
    P_MU0,
    SEATED,
    SLIP,
    STICK,
    holds_pull,
    mode_of,
    s_index,
)  # fmt: skip
from ..excitation import exc_eval
from .events import EV_SEAT_LIFT, EV_SEAT_SLIP, EV_UPLIFT, NEV, event_values, site_kinematics
from .kernel import mass_weighted_removal, project

#: tolerance of the acceleration conditions, as a fraction of g
ACC_TOL = 1e-9
#: an open site this far below the base (m) breaks the model's invariant
PEN_TOL = 1e-8


class Inconsistent(RuntimeError):
    """No contact state is consistent (or impacts do not resolve)."""


# outcomes of choose_state
CHOSEN, BELOW_BASE, NONE_CONSISTENT = 0, 1, 2
#: step of the central difference of the gap rate (s)
FD_TAU = 1e-6


@njit(cache=True, _nrt=False, python="apart")
def approaching_site(S, y, closing):
    """The touching site approaching the base fastest (an impact is due), or -1.

    ``closing``: a site whose gap has just closed impacts at any approach
    speed (-1: none).
    """
    best = -1
    vbest = -V_TOL
    for k in range(NSITE):
        _, gap, vn, _ = site_kinematics(S, k, y, -1)
        if gap <= GAP_CLOSE and (vn < vbest or (k == closing and vn < 0.0 and best < 0)):
            best = k
            vbest = min(vn, vbest)
    return best


@njit(cache=True, inline="always", _nrt=False)
def _shifted_rate(S, k, y, yd, f, z, sgn):
    """The gap rate of site k at ``q + sgn tau q'``, ``q' + sgn tau q''`` (``z``: scratch)."""
    for m in range(NY):
        z[m] = y[m]
    for j in range(3):
        z[j] = y[j] + sgn * FD_TAU * y[NQ + j]
        z[NQ + j] = y[NQ + j] + sgn * FD_TAU * yd[NQ + j]
    return site_kinematics(S, k, z, f)[2]


@njit(cache=True, _nrt=False, python=False)
def _normal_acc(S, k, y, yd, f, z):
    """Second derivative of the gap of site k along the motion ``yd``.

    The gap rate is the normal relative velocity of the nearest points
    (convex profiles); its derivative is taken by a central difference
    along ``q + tau q'``, ``q' + tau q''``, which keeps the curvature
    terms (a corner sliding over a bump curves away from it).
    """
    ahead = _shifted_rate(S, k, y, yd, f, z, 1.0)
    behind = _shifted_rate(S, k, y, yd, f, z, -1.0)
    return (ahead - behind) / (2.0 * FD_TAU)


@njit(cache=True, _nrt=False, python=False)
def _tangential_acc(S, k, y, yd, f):
    """Tangential acceleration of the body's material point at site k."""
    _, s1, _, nx, ny = closest_contact(S[k, f], y[0], y[1], y[2])
    px, py, _, _ = body_point(S[k, f], y[0], y[1], y[2], s1)
    rx, ry = px - y[0], py - y[1]
    w, wd = y[NQ + 2], yd[NQ + 2]
    ax = yd[NQ] - wd * ry - w * w * rx
    ay = yd[NQ + 1] + wd * rx - w * w * ry
    return ax * ny - ay * nx


@njit(cache=True, _nrt=False, python=False)
def _consistent(cs, sig, feat, y, aX, aY, P, S, slide, acc_tol, cw):
    """Whether the contact state ``(cs, sig, feat)`` is consistent at ``y`` (module docstring)."""
    touching, rest, wk, yd, lam, g, z = cw.touching, cw.rest, cw.wk, cw.yd, cw.lam, cw.g, cw.z
    mode, _ = mode_of(cs)
    if mode == SEATED:
        enabled = cw.enabled
        enabled[:] = True
        enabled[EV_SEAT_SLIP] = slide
        # (the seated body has no open site: every site's event would be its gap)
        cw.touch_arm[:] = True
        event_values(cs, sig, feat, y, aX, aY, P, S, enabled, cw.touch_arm, g, yd, lam, wk)
        ok = g[EV_UPLIFT] < 0.0 and g[EV_UPLIFT + 1] < 0.0 and g[EV_SEAT_LIFT] < 0.0
        return ok and (not slide or g[EV_SEAT_SLIP] < 0.0)
    accelerations(cs, sig, feat, y, aX, aY, P, S, yd, lam, wk)
    for m in range(2 * NQ):
        if not math.isfinite(yd[m]):
            return False
    for k in range(NSITE):
        if cs[k] == OPEN:
            if touching[k] and _normal_acc(S, k, y, yd, feat[k], z) < -acc_tol:
                return False
            continue
        lam_n = lam[k, 0]
        lam_t = lam[k, 1]
        if not (lam_n > 0.0 or holds_pull(P, cs, feat, k)):
            return False
        if cs[k] == STICK:
            if slide and not abs(lam_t) < P[P_MU0] * abs(lam_n):
                return False
        elif rest[k] and sig[k] * _tangential_acc(S, k, y, yd, feat[k]) < -acc_tol:
            return False
    return True


@njit(cache=True, inline="always", _nrt=False)
def _try(cs, sig, k_cs, s0, s1, ctx):
    """Set the candidate ``k_cs = (cs_A, cs_B)``, ``(s0, s1)`` in ``cs, sig``; whether it is consistent."""
    feat, y, aX, aY, P, S, slide, acc_tol, cw = ctx
    cs[0] = k_cs[0]
    cs[1] = k_cs[1]
    sig[0] = s0
    sig[1] = s1
    return _consistent(cs, sig, feat, y, aX, aY, P, S, slide, acc_tol, cw)


@njit(cache=True, _nrt=False, python=False)
def _rocking(k, state):
    return (state, OPEN) if k == 0 else (OPEN, state)


#: work arrays of a switch (:func:`new_choose_work`): the rates' ``wk``, rates
#: ``yd``, forces ``lam``, event values ``g``, a shifted state ``z``; per site
#: ``touching``, ``rest``, the tangential velocity ``vts``, site states ``cs_tmp``
#: and slip directions ``sig0`` of a trial, event switches ``enabled`` and
#: ``touch_arm``; frame data ``fr`` (at the nearest features ``feat_any``) and
#: velocity rows ``Gm``
ChooseWork = namedtuple(
    "ChooseWork",
    ["wk", "yd", "lam", "g", "z", "touching", "rest", "vts", "cs_tmp", "sig0", "enabled", "touch_arm", "fr", "feat_any",
     "Gm"],
)  # fmt: skip


@njit(cache=True, inline="always")
def new_choose_work():
    """Work arrays for :func:`choose_state`, :func:`rest_on_both` and :func:`stop_normal`
    (made once per call of the hybrid loop, not per switch; see :mod:`rockslide._alloc`)."""
    return ChooseWork(
        new_work(), empty(NY, F8), empty((NSITE, 2), F8), empty(NEV, F8), empty(NY, F8), zeros(NSITE, B1),
        zeros(NSITE, B1), zeros(NSITE, F8), zeros(NSITE, I8), zeros(NSITE, F8),
        ones(NEV, B1), ones(NSITE, B1), empty((NSITE, 5), F8),
        full(NSITE, -1, I8), empty((2, 3), F8),
    )  # fmt: skip


@njit(cache=True, _nrt=False, python="apart")
def choose_state(y, t, old_cs, old_feat, P, S, kind, par, tab, slide, acc_tol, cs, sig, feat, cw):
    """A consistent contact state for ``(t, y)`` into ``cs, sig, feat``; ``y`` is projected onto it.

    Candidates are tried in the order of the module docstring.  Returns
    ``(outcome, site, gap)``: ``CHOSEN``; ``BELOW_BASE`` with the site and
    its gap; ``NONE_CONSISTENT`` with the touching sites as bits
    (``1 << k``) in place of the site.  ``cw``: work arrays (:func:`new_choose_work`).
    """
    wk, yd, lam = cw.wk, cw.yd, cw.lam
    aX, aY = exc_eval(t, kind, par, tab)
    touching, rest, vts = cw.touching, cw.rest, cw.vts
    touching[:] = False
    rest[:] = False
    vts[:] = 0.0
    for k in range(NSITE):
        keep = old_feat[k] if old_cs[k] != OPEN else -1
        f, gap, vn, vt = site_kinematics(S, k, y, keep)
        if gap < -PEN_TOL:
            return BELOW_BASE, k, gap
        feat[k] = f
        touching[k] = gap <= GAP_CLOSE and vn <= V_TOL
        rest[k] = touching[k] and abs(vt) <= V_TOL
        vts[k] = vt
    for k in range(NSITE):
        if touching[k]:
            row = S[k, feat[k]]
            _, s1, s2, _, _ = closest_contact(row, y[0], y[1], y[2])
            i0 = s_index(k)
            y[i0] = s1 if n_params(row) == 2 else 0.0
            y[i0 + 1] = s2
    both = touching[0] and touching[1]
    all_rest = rest[0] and rest[1]
    # the touching sites' velocities are put exactly on their contact
    if both and all_rest:
        for m in range(NQ, 2 * NQ):
            y[m] = 0.0
    elif touching[0] or touching[1]:
        pre = cw.cs_tmp
        pre[:] = 0
        for k in range(NSITE):
            if touching[k]:
                pre[k] = STICK if rest[k] else SLIP
        project(pre, feat, y, P, S, wk)
    for k in range(NSITE):
        if not touching[k]:
            i0 = s_index(k)
            y[i0] = y[i0 + 1] = 0.0
            y[NQ + i0] = y[NQ + i0 + 1] = 0.0
    _, old_pivot = mode_of(old_cs)
    order = (old_pivot, 1 - old_pivot) if old_pivot >= 0 else (0, 1)
    ctx = (feat, y, aX, aY, P, S, slide, acc_tol, cw)
    # seated
    if both and all_rest and _try(cs, sig, (STICK, STICK), 0.0, 0.0, ctx):
        return CHOSEN, -1, 0.0
    # rocking in stick, the previous pivot first
    for k in order:
        if touching[k] and (rest[k] or not slide) and _try(cs, sig, _rocking(k, STICK), 0.0, 0.0, ctx):
            return CHOSEN, -1, 0.0
    if slide:
        # sliding on both sites
        if both:
            if all_rest:
                # the sense of the one motion left with both sites closed, under dynamic friction
                _, sa, sb = seated_slide_drive(S, feat, y, aX, aY, P[P_M], P[P_I], P[P_G], P[P_MU])
                if sa != 0.0 and sb != 0.0 and _try(cs, sig, (SLIP, SLIP), sa, sb, ctx):
                    return CHOSEN, -1, 0.0
            elif _try(cs, sig, (SLIP, SLIP), math.copysign(1.0, vts[0]), math.copysign(1.0, vts[1]), ctx):
                return CHOSEN, -1, 0.0
        # rocking in slip
        for k in order:
            if not touching[k]:
                continue
            if rest[k]:
                # the slip starts against the force that would have held it
                sc = cw.cs_tmp
                sc[:] = 0
                sc[k] = STICK
                cw.sig0[:] = 0.0
                accelerations(sc, cw.sig0, feat, y, aX, aY, P, S, yd, lam, wk)
                d = slip_direction(lam[k, 1])
            else:
                d = math.copysign(1.0, vts[k])
            if _try(cs, sig, _rocking(k, SLIP), d if k == 0 else 0.0, d if k == 1 else 0.0, ctx):
                return CHOSEN, -1, 0.0
    # free flight
    if _try(cs, sig, (OPEN, OPEN), 0.0, 0.0, ctx):
        return CHOSEN, -1, 0.0
    return NONE_CONSISTENT, int(touching[0]) + 2 * int(touching[1]), 0.0


@dataclass(frozen=True)
class ContactState:
    """Site states ``cs``, slip directions ``sig`` and features ``feat``."""

    cs: np.ndarray
    sig: np.ndarray
    feat: np.ndarray

    @classmethod
    def make(cls, cs, sig=(0.0, 0.0), feat=(0, 0)):
        return cls(np.array(cs, dtype=np.int64), np.array(sig, dtype=float), np.array(feat, dtype=np.int64))

    @classmethod
    def seated(cls, feat=(0, 0)):
        return cls.make((STICK, STICK), feat=feat)

    @classmethod
    def rocking(cls, k, slip=0.0, feat=(0, 0)):
        cs = [OPEN, OPEN]
        sig = [0.0, 0.0]
        cs[k] = SLIP if slip else STICK
        sig[k] = slip
        return cls.make(cs, sig, feat)

    @property
    def name(self) -> str:
        return MODE_NAMES[mode_of(self.cs)[0]]

    def with_feature(self, k, f):
        feat = self.feat.copy()
        feat[k] = f
        return ContactState(self.cs.copy(), self.sig.copy(), feat)


# explicit types: the sites are constants at the call sites (see kernel.mass_weighted_removal)
@njit("void(f8[:, :, ::1], f8[::1], f8[::1], i8, i8, f8[:, ::1], i8[::1], f8[:, ::1])", cache=True, _nrt=False, python=False)
def _remove_normal(S, Md, y, k0, k1, fr, feat_any, Gm):
    """Remove the normal velocity of site ``k0`` (and ``k1`` if >= 0) at their nearest features
    (mass-weighted, in place; ``fr``, ``feat_any``, ``Gm``: see :class:`ChooseWork`)."""
    frame_data(S, y[0], y[1], y[2], feat_any, fr)
    n = 1 if k1 < 0 else 2
    contact_row(fr, k0, False, Gm[0])
    if n > 1:
        contact_row(fr, k1, False, Gm[1])
    v0 = Gm[0, 0] * y[NQ] + Gm[0, 1] * y[NQ + 1] + Gm[0, 2] * y[NQ + 2]
    v1 = Gm[1, 0] * y[NQ] + Gm[1, 1] * y[NQ + 1] + Gm[1, 2] * y[NQ + 2] if n > 1 else 0.0
    mass_weighted_removal(Gm, n, v0, v1, 1.0 / Md[0], 1.0 / Md[2], y, NQ)


@njit(cache=True, _nrt=False, python="apart")
def rest_on_both(S, Md, y, keep_slide, cw):
    """Put the body on both sites (in place): velocities to zero, or with
    ``keep_slide`` to the part that keeps both gaps closed (the sliding
    motion, mass-weighted projection); returns the energy removed.
    ``cw``: work arrays (:func:`new_choose_work`)."""
    T0 = kinetic(y[NQ : NQ + 3], Md)
    if keep_slide:
        _remove_normal(S, Md, y, 0, 1, cw.fr, cw.feat_any, cw.Gm)
        for m in range(NQ + 3, 2 * NQ):
            y[m] = 0.0
    else:
        for m in range(NQ, 2 * NQ):
            y[m] = 0.0
    return T0 - kinetic(y[NQ : NQ + 3], Md)


@njit(cache=True, _nrt=False, python="apart")
def stop_normal(S, Md, y, k, cw):
    """Remove the normal velocity of site k (mass-weighted, in place); returns the energy removed.
    ``cw``: work arrays (:func:`new_choose_work`)."""
    T0 = kinetic(y[NQ : NQ + 3], Md)
    _remove_normal(S, Md, y, k, -1, cw.fr, cw.feat_any, cw.Gm)
    return T0 - kinetic(y[NQ : NQ + 3], Md)


class ModeChooser:
    """Contact geometry at a switch and the enumeration of consistent states."""

    def __init__(self, model, P, S, exc_pack):
        self.model = model
        self.P, self.S = P, S
        self.exc_pack = exc_pack
        self.Mdiag = np.array([model.body.M, model.body.M, model.body.I])
        self.acc_tol = ACC_TOL * model.g

    # work arrays, made when first needed (the compiled loop makes its own)
    @functools.cached_property
    def wk(self):
        return new_work()

    @functools.cached_property
    def cw(self):
        return new_choose_work()

    def acc(self, t):
        kind, par, tab, _, _ = self.exc_pack
        return exc_eval(t, kind, par, tab)

    # --- geometry ------------------------------------------------------------
    def site_info(self, k, y, feat=None):
        """``(feature, gap, v_n, v_t)`` of site k at its nearest (or given) feature."""
        return site_kinematics(self.S, k, y, -1 if feat is None else int(feat))

    def gap(self, k, y):
        return self.site_info(k, y)[1]

    def frames(self, y, feat=None):
        return contact_frames(self.model, self.S, y[:3], feat)

    def approaching(self, y, closing=None):
        """The touching site approaching the base fastest (an impact is due), or ``None``.

        ``closing``: a site whose gap has just closed impacts at any approach speed.
        """
        k = approaching_site(self.S, y, -1 if closing is None else closing)
        return None if k < 0 else int(k)

    def rest_on_both(self, y, keep_slide=False):
        """Put the body on both sites (see :func:`rest_on_both`); returns the state and the energy removed."""
        y = np.array(y, dtype=float)
        return y, rest_on_both(self.S, self.Mdiag, y, bool(keep_slide), self.cw)

    def stop_normal(self, y, k):
        """Remove the normal velocity of site k (see :func:`stop_normal`); returns the state and the energy removed."""
        y = np.array(y, dtype=float)
        return y, stop_normal(self.S, self.Mdiag, y, int(k), self.cw)

    def next_feature(self, k, f, y):
        """Feature after a face event: from the face to the end corner reached, or back."""
        if f != FACE:
            return FACE
        row = self.S[k, FACE]
        return CORNER_HI if y[s_index(k)] > 0.5 * (row[EXT_LO] + row[EXT_HI]) else CORNER_LO

    # --- kernel views --------------------------------------------------------
    def forces(self, st, y, t):
        """Rates ``ydot`` and contact forces ``lam`` of a state."""
        aX, aY = self.acc(t)
        yd = np.empty(NY)
        lam = np.empty((NSITE, 2))
        accelerations(st.cs, st.sig, st.feat, y, aX, aY, self.P, self.S, yd, lam, self.wk)
        return yd, lam

    # --- the enumeration -----------------------------------------------------
    def choose(self, y, t, old: ContactState):
        """A consistent contact state for ``(t, y)`` and the state projected onto it."""
        kind, par, tab, _, _ = self.exc_pack
        y = np.array(y, dtype=float)
        cs = np.empty(NSITE, dtype=np.int64)
        sig = np.empty(NSITE)
        feat = np.empty(NSITE, dtype=np.int64)
        outcome, k, gap = choose_state(
            y, t, old.cs, old.feat, self.P, self.S, kind, par, tab, self.model.slide, self.acc_tol, cs, sig, feat, self.cw
        )
        if outcome == CHOSEN:
            return ContactState(cs, sig, feat), y
        raise Inconsistent(failure_message(self.model, outcome, k, gap, t))


def failure_message(model, outcome, k, gap, t) -> str:
    """Why :func:`choose_state` found no state: its ``(outcome, site, gap)`` at time ``t``."""
    if outcome == BELOW_BASE:
        return f"Site {model.sites[k].name} is {-gap:.3g} m below the base at t = {t:.9g} s."
    touching = [model.sites[i].name for i in range(NSITE) if k & (1 << i)]
    why = (
        "the rolling pivot of the no-slide model needs a tangential force as its normal force vanishes"
        if not model.slide
        else "the rigid-body Coulomb problem has no solution here (Painleve)"
    )
    return f"No consistent contact state at t = {t:.9g} s (touching: {', '.join(touching)}): {why}."
