"""The augmented equations of the body on one closed site (eqs. 7, 18, 21).

Unknowns ``z = [q'', s'', lam, lam_t]`` with ``q = (X, Y, theta)`` and
``s`` the contact parameters of the closed site (``(s1, s2)``, or ``(s2,)``
for a body point).  ``lam`` are the multipliers of the constraint rows
``C`` (see :mod:`rockslide.contact.jacobians`); ``lam[:2]`` is the contact
force on the body, acting at the contact point ``r^w``, and is normal to the
profiles; ``lam_t`` is the tangential (friction) force along ``t``.

Stick (rolling, no slide; eq. 7 with the rolling row ``B``)::

    [ M    0    -Cq^T  -B^T ] [ q''   ]   [ F          ]
    [ 0    0    -Cs^T   0   ] [ s''   ] = [ 0          ]
    [ Cq   Cs    0      0   ] [ lam   ]   [ gamma      ]
    [ B    0     0      0   ] [ lam_t ]   [ gamma_roll ]

Slip (eq. 18 with Coulomb friction, eqs. 9, 10, 21): ``lam_t`` is not an
unknown but ``f_T = -mu * sigma * |lam_n|`` with ``lam_n = n . lam[:2]`` of
the same instant and ``sigma`` the sign of the slip velocity.  Folding it
into the solve gives the (no longer symmetric) system::

    [ M + 0   0    -Cq^T + mu sigma sn B^T n^T ] [ q'' ]   [ F     ]
    [ 0       0    -Cs^T                       ] [ s'' ] = [ 0     ]
    [ Cq      Cs    0                          ] [ lam ]   [ gamma ]

where ``n^T`` acts on the force part ``lam[:2]`` and ``sn = sign(lam_n)``
(+1 unless a bilateral pivot is pulled).

``M = diag(M, M, I)``, ``F = (-M a_X, -M (g + a_Y), 0)``: gravity and the
d'Alembert force of the base acceleration, written in the base frame.

Physical assumptions made here: rigid body and rigid base; point contact;
Coulomb friction with a static coefficient ``mu0`` for stick and a dynamic
``mu`` for slip; the tangency multiplier ``lam[2]`` vanishes on the
constraint manifold, so ``lam[:2]`` and ``lam_t`` are the whole contact force.
"""

import math

import numpy as np
from numba import njit

from ..contact.geometry import base_normal, material_velocity, n_params, profile_eval, rotate
from ..contact.jacobians import constraint_terms, n_rows, rolling_terms
from .linalg import solve_small
from .state import FLIGHT, NQ, P_BILATERAL, P_G, P_I, P_M, P_MU, SEATED, STICK

NMAX = 9


@njit(cache=True)
def assemble(mode, site, sigma, sn, y, aX, aY, P, Amat, rhs):
    """Fill the augmented matrix ``Amat`` and right-hand side ``rhs``.

    Returns ``(n, n_s, n_r)``: the system size and the numbers of contact
    parameters and constraint rows.
    """
    n_s = n_params(site)
    n_r = n_rows(site)
    n = 3 + n_s + n_r + (1 if mode == STICK else 0)
    for i in range(n):
        rhs[i] = 0.0
        for j in range(n):
            Amat[i, j] = 0.0
    q = y[0:3]
    s = y[3:5]
    qd = y[NQ : NQ + 3]
    sd = y[NQ + 3 : NQ + 5]
    C = np.empty(3)
    Cq = np.empty((3, 3))
    Cs = np.empty((3, 2))
    gam = np.empty(3)
    constraint_terms(site, q, s, qd, sd, C, Cq, Cs, gam)
    B = np.empty(3)
    groll = rolling_terms(site, q, s, qd, sd, B)
    M = P[P_M]
    Amat[0, 0] = M
    Amat[1, 1] = M
    Amat[2, 2] = P[P_I]
    rhs[0] = -M * aX
    rhs[1] = -M * (P[P_G] + aY)
    il = 3 + n_s  # first multiplier column
    for r in range(n_r):
        for j in range(3):
            Amat[j, il + r] = -Cq[r, j]
            Amat[il + r, j] = Cq[r, j]
        for j in range(n_s):
            Amat[3 + j, il + r] = -Cs[r, j]
            Amat[il + r, 3 + j] = Cs[r, j]
        rhs[il + r] = gam[r]
    if mode == STICK:
        it = il + n_r
        for j in range(3):
            Amat[j, it] = -B[j]
            Amat[it, j] = B[j]
        rhs[it] = groll
    else:
        nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], s[1])
        f = P[P_MU] * sigma * sn
        for j in range(3):
            Amat[j, il] += f * B[j] * nx
            Amat[j, il + 1] += f * B[j] * ny
    return n, n_s, n_r


@njit(cache=True)
def accelerations(mode, site, sigma, y, aX, aY, P, ydot):
    """Fill ``ydot`` for a mode; return the contact force ``(lam_n, lam_t)``.

    ``site`` is the packed pivot site (ignored when none is closed).  For the
    seated body the contact forces are statically indeterminate and NaN is
    returned.
    """
    for i in range(NQ):
        ydot[i] = y[NQ + i]
        ydot[NQ + i] = 0.0
    if mode == SEATED:
        for i in range(10):
            ydot[i] = 0.0
        return math.nan, math.nan
    if mode == FLIGHT:
        ydot[3] = 0.0
        ydot[4] = 0.0
        ydot[NQ] = -aX
        ydot[NQ + 1] = -(P[P_G] + aY)
        ydot[NQ + 2] = 0.0
        return 0.0, 0.0
    Amat = np.empty((NMAX, NMAX))
    rhs = np.empty(NMAX)
    sn = 1.0
    n, n_s, n_r = assemble(mode, site, sigma, sn, y, aX, aY, P, Amat, rhs)
    z = solve_small(Amat, rhs, n)
    il = 3 + n_s
    nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], y[4])
    lam_n = nx * z[il] + ny * z[il + 1]
    if mode != STICK and P[P_BILATERAL] > 0.5 and lam_n < 0.0:
        # a pulled bilateral pivot: friction follows |lam_n|
        sn = -1.0
        n, n_s, n_r = assemble(mode, site, sigma, sn, y, aX, aY, P, Amat, rhs)
        z = solve_small(Amat, rhs, n)
        lam_n = nx * z[il] + ny * z[il + 1]
    if mode == STICK:
        lam_t = z[il + n_r]
    else:
        lam_t = -P[P_MU] * sigma * abs(lam_n)
    for j in range(3):
        ydot[NQ + j] = z[j]
    if n_s == 2:
        ydot[NQ + 3] = z[3]
        ydot[NQ + 4] = z[4]
    else:
        ydot[3] = 0.0
        ydot[NQ + 3] = 0.0
        ydot[NQ + 4] = z[3]
    return lam_n, lam_t


@njit(cache=True)
def slip_velocity(site, y):
    """Tangential velocity of the body's material point at the contact."""
    vx, vy = material_velocity(site, y[0], y[1], y[2], y[3], y[NQ], y[NQ + 1], y[NQ + 2])
    nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], y[4])
    return vx * ny - vy * nx


@njit(cache=True)
def contact_moment(site, y, lam_n, lam_t):
    """Moment about G of the contact force, ``(r^w - r_G) x F_contact``."""
    ux, uy, _, _, _, _ = profile_eval(int(site[0]), site[1:7], y[3])
    ax, ay = rotate(y[2], ux, uy)
    nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], y[4])
    fx = lam_n * nx + lam_t * ny
    fy = lam_n * ny - lam_t * nx
    return ax * fy - ay * fx
