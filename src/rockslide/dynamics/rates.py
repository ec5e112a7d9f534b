"""Rates ``y'`` of a contact state: the right-hand side the integrator steps.

One driver serves the integrator (the eliminated solve of
:mod:`rockslide.dynamics.reduced`, no allocation) and the reference path
(the dense augmented solve of :mod:`rockslide.dynamics.augmented`), so the
two differ only in how the augmented system is solved.
"""

import math

import numpy as np

from .._jit import njit
from ..contact.geometry import n_params
from .augmented import L_NS, L_S, NMAX, contact_solve, slip_velocity
from .reduced import pivot_rates, solve_rates, tangential_velocity
from .state import FLIGHT, IDF, IDI, ISLIP, IW, NQ, NSITE, NY, OPEN, P_G, P_M, SEATED, SLIP, mode_of, s_index


@njit(cache=True, python=False)
def _full_solve(cs, sig, feat, y, aX, aY, P, S, ydot, lam):
    """``q''``, ``s''`` and ``lam`` by the dense augmented solve (the reference)."""
    Amat = np.empty((NMAX, NMAX))
    rhs = np.empty(NMAX)
    lay = np.empty((NSITE, 5), dtype=np.int64)
    sn = np.ones(NSITE)
    z = contact_solve(cs, sig, sn, feat, y, aX, aY, P, S, lay, lam, Amat, rhs)
    for j in range(3):
        ydot[NQ + j] = z[j]
    for k in range(NSITE):
        i0 = s_index(k)
        if cs[k] == OPEN:
            continue  # its rates stay as the caller zeroed them
        js = lay[k, L_S]
        if lay[k, L_NS] == 2:
            ydot[NQ + i0] = z[js]
            ydot[NQ + i0 + 1] = z[js + 1]
        else:
            ydot[NQ + i0] = 0.0
            ydot[NQ + i0 + 1] = z[js]


@njit(cache=True, inline="always", _nrt=False)
def dalembert_power(M, aX, aY, vx, vy):
    """The power of the d'Alembert force ``-M (aX, aY)`` on G moving at ``(vx, vy)``: the rate of the work ``W``."""
    return -M * (aX * vx + aY * vy)


@njit(cache=True, inline="always", _nrt=False)
def _start(cs, y, aX, aY, P, ydot, lam):
    """Rates of the positions, and the whole of the seated body and free flight; whether a solve is needed."""
    for i in range(NQ):
        ydot[i] = y[NQ + i]
        ydot[NQ + i] = 0.0
    ydot[IDI] = 0.0
    ydot[IDF] = 0.0
    ydot[ISLIP] = 0.0
    mode, _ = mode_of(cs)
    if mode == SEATED:
        for i in range(NY):
            ydot[i] = 0.0
        for k in range(NSITE):
            lam[k, 0] = math.nan
            lam[k, 1] = math.nan
        return False
    ydot[IW] = dalembert_power(P[P_M], aX, aY, y[NQ], y[NQ + 1])
    if mode == FLIGHT:
        for i in range(3, NQ):
            ydot[i] = 0.0
        ydot[NQ] = -aX
        ydot[NQ + 1] = -(P[P_G] + aY)
        for k in range(NSITE):
            lam[k, 0] = 0.0
            lam[k, 1] = 0.0
        return False
    return True


@njit(cache=True, inline="always", _nrt=False)
def _finish(cs, sig, feat, S, ydot, lam, vt0, vt1):
    """Parameter rates of the sites, and the rates of the friction dissipation and of the slip.

    ``vt0``, ``vt1``: the tangential velocity of the material point at each
    site (read only at a sliding one).
    """
    diss = 0.0
    slip = 0.0
    n_slip = 0
    for k in range(NSITE):
        i0 = s_index(k)
        # an open site's parameters rest; a body point has no s1
        if cs[k] == OPEN:
            ydot[i0] = 0.0
            ydot[i0 + 1] = 0.0
        elif n_params(S[k, feat[k]]) == 1:
            ydot[i0] = 0.0
        if cs[k] == SLIP:
            vt = vt0 if k == 0 else vt1
            diss -= lam[k, 1] * vt
            # along the slip direction: equal to |v_t| while it slides, and smooth
            # through the slip end (the dense output at the event stays exact)
            slip += sig[k] * vt
            n_slip += 1
    ydot[IDF] = diss
    ydot[ISLIP] = slip / n_slip if n_slip else 0.0


@njit(cache=True, inline="always", _nrt=False)
def _slip_velocities(cs, feat, y, S):
    """The tangential velocity of the material point at each sliding site (0 elsewhere)."""
    vt0 = slip_velocity(S[0, feat[0]], y, 0) if cs[0] == SLIP else 0.0
    vt1 = slip_velocity(S[1, feat[1]], y, 1) if cs[1] == SLIP else 0.0
    return vt0, vt1


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def accelerations(cs, sig, feat, y, aX, aY, P, S, ydot, lam, wk):
    """Fill ``ydot`` for the site states ``cs``; ``lam[k] = (lam_n, lam_t)``.

    ``wk``: work arrays from :func:`~rockslide.dynamics.reduced.new_work`.
    For the seated body the contact forces are statically indeterminate
    and NaN is returned in ``lam``.  Also fills the rates of the running
    integrals: the power of the d'Alembert force, the friction dissipation
    ``-sum f_T,k v_t,k`` and the slip speed (the mean over the sliding sites).
    """
    if _start(cs, y, aX, aY, P, ydot, lam) and not pivot_rates(cs, sig, feat, y, aX, aY, P, S, ydot, lam, wk):
        solve_rates(cs, sig, feat, y, aX, aY, P, S, ydot, lam, wk)
        vt0 = tangential_velocity(wk, 0, y) if cs[0] == SLIP else 0.0
        vt1 = tangential_velocity(wk, 1, y) if cs[1] == SLIP else 0.0
        _finish(cs, sig, feat, S, ydot, lam, vt0, vt1)


@njit(cache=True)
def accelerations_full(cs, sig, feat, y, aX, aY, P, S, ydot, lam):
    """:func:`accelerations` by the dense augmented solve (the reference path)."""
    if _start(cs, y, aX, aY, P, ydot, lam):
        _full_solve(cs, sig, feat, y, aX, aY, P, S, ydot, lam)
        vt0, vt1 = _slip_velocities(cs, feat, y, S)
        _finish(cs, sig, feat, S, ydot, lam, vt0, vt1)
