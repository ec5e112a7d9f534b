"""The augmented equations of the body on its closed sites (eqs. 7, 18, 21).

Unknowns ``z = [q'', s''_A, s''_B, lam_A, lam_B, lam_t]`` over the closed
sites only (a site that is open contributes nothing), with
``q = (X, Y, theta)`` and ``s_k`` the contact parameters of closed site k
(``(s1, s2)``, or ``(s2,)`` for a body point).  ``lam_k`` are the
multipliers of the constraint rows ``C_k`` (see
:mod:`rockslide.contact.jacobians`); ``lam_k[:2]`` is the contact force on
the body at the contact point ``r^w_k``, normal to the profiles; ``lam_t``
holds one tangential (friction) force per sticking site.

With ``Cq``, ``Cs``, ``gamma`` stacked over the closed sites and one rolling
row ``B_k`` per sticking site (eq. 7, no slide)::

    [ M    0    -Cq^T  -B^T ] [ q''   ]   [ F          ]
    [ 0    0    -Cs^T   0   ] [ s''   ] = [ 0          ]
    [ Cq   Cs    0      0   ] [ lam   ]   [ gamma      ]
    [ B    0     0      0   ] [ lam_t ]   [ gamma_roll ]

At a sliding site (eqs. 9, 10, 21) the friction is not an unknown but
``f_T,k = -mu sig_k sn_k lam_n,k`` with ``lam_n,k = n_k . lam_k[:2]`` of the
same instant, ``sig_k`` the slip direction and ``sn_k = sign(lam_n,k)``
(+1 unless a bilateral pivot is pulled).  Folded into the solve, it adds
``mu sig_k sn_k B_k^T n_k^T`` to the columns of ``lam_k[:2]`` in the first
block row, and the matrix is no longer symmetric.

``M = diag(M, M, I)``, ``F = (-M a_X, -M (g + a_Y), 0)``: gravity and the
d'Alembert force of the base acceleration, written in the base frame.

This dense solve is the reference; the integrator evaluates the same
solution by elimination (:mod:`rockslide.dynamics.reduced`), and the rates
of a state are filled in :mod:`rockslide.dynamics.rates`.

Physical assumptions made here: rigid body and rigid base; point contact
at each site; Coulomb friction with a static coefficient ``mu0`` for stick
and a dynamic ``mu`` for slip; the tangency multiplier ``lam_k[2]`` vanishes
on the constraint manifold, so ``lam_k[:2]`` and ``lam_t`` are the whole
contact force.  Both sites sticking is the seated body (no motion; its
contact forces are statically indeterminate and reported as NaN).
"""

import numpy as np

from .._jit import njit
from ..contact.geometry import BODY, base_normal, material_velocity, n_params, profile_eval, rotate
from ..contact.jacobians import constraint_terms, n_rows, rolling_terms
from .linalg import solve_small
from .state import NQ, NSITE, OPEN, P_G, P_I, P_M, P_MU, ROCK_SLIP, SLIP, STICK, holds_pull, mode_of, s_index

NMAX = 15
# columns of the layout table filled by assemble: per site
L_S, L_NS, L_LAM, L_NR, L_T = range(5)


@njit(cache=True)
def assemble(cs, sig, sn, feat, y, aX, aY, P, S, Amat, rhs, lay):
    """Fill the augmented matrix ``Amat`` and right-hand side ``rhs``.

    ``lay[k]`` receives the layout of site k in ``z``: offset and number of
    its ``s''``, offset and number of its multipliers, offset of its
    ``lam_t`` (-1 unless sticking).  Returns the system size.
    """
    n_s_tot = 0
    n_r_tot = 0
    for k in range(NSITE):
        if cs[k] != OPEN:
            site = S[k, feat[k]]
            lay[k, L_NS] = n_params(site)
            lay[k, L_NR] = n_rows(site)
            n_s_tot += lay[k, L_NS]
            n_r_tot += lay[k, L_NR]
    off_s = 3
    off_l = 3 + n_s_tot
    off_t = 3 + n_s_tot + n_r_tot
    for k in range(NSITE):
        if cs[k] == OPEN:
            lay[k, L_S] = -1
            lay[k, L_NS] = 0
            lay[k, L_LAM] = -1
            lay[k, L_NR] = 0
            lay[k, L_T] = -1
            continue
        lay[k, L_S] = off_s
        lay[k, L_LAM] = off_l
        off_s += lay[k, L_NS]
        off_l += lay[k, L_NR]
        if cs[k] == STICK:
            lay[k, L_T] = off_t
            off_t += 1
        else:
            lay[k, L_T] = -1
    n = off_t
    for i in range(n):
        rhs[i] = 0.0
        for j in range(n):
            Amat[i, j] = 0.0
    M = P[P_M]
    Amat[0, 0] = M
    Amat[1, 1] = M
    Amat[2, 2] = P[P_I]
    rhs[0] = -M * aX
    rhs[1] = -M * (P[P_G] + aY)
    q = y[0:3]
    qd = y[NQ : NQ + 3]
    C = np.empty(3)
    Cq = np.empty((3, 3))
    Cs = np.empty((3, 2))
    gam = np.empty(3)
    B = np.empty(3)
    for k in range(NSITE):
        if cs[k] == OPEN:
            continue
        site = S[k, feat[k]]
        i0 = s_index(k)
        s = y[i0 : i0 + 2]
        sd = y[NQ + i0 : NQ + i0 + 2]
        constraint_terms(site, q, s, qd, sd, C, Cq, Cs, gam)
        groll = rolling_terms(site, q, s, qd, sd, B)
        js = lay[k, L_S]
        il = lay[k, L_LAM]
        for r in range(lay[k, L_NR]):
            for j in range(3):
                Amat[j, il + r] = -Cq[r, j]
                Amat[il + r, j] = Cq[r, j]
            for j in range(lay[k, L_NS]):
                Amat[js + j, il + r] = -Cs[r, j]
                Amat[il + r, js + j] = Cs[r, j]
            rhs[il + r] = gam[r]
        if cs[k] == STICK:
            it = lay[k, L_T]
            for j in range(3):
                Amat[j, it] = -B[j]
                Amat[it, j] = B[j]
            rhs[it] = groll
        else:
            nx, ny, _, _, _, _ = base_normal(site, s[1])
            f = P[P_MU] * sig[k] * sn[k]
            for j in range(3):
                Amat[j, il] += f * B[j] * nx
                Amat[j, il + 1] += f * B[j] * ny
    return n


@njit(cache=True, _nrt=False)
def slip_velocity(site, y, k):
    """Tangential velocity of the body's material point at closed site k."""
    i0 = s_index(k)
    vx, vy = material_velocity(site, y[0], y[1], y[2], y[i0], y[NQ], y[NQ + 1], y[NQ + 2])
    nx, ny, _, _, _, _ = base_normal(site, y[i0 + 1])
    return vx * ny - vy * nx


@njit(cache=True, python=False)
def _solve_into(cs, sig, sn, feat, y, aX, aY, P, S, lay, lam, Amat, rhs):
    n = assemble(cs, sig, sn, feat, y, aX, aY, P, S, Amat, rhs, lay)
    z = solve_small(Amat, rhs, n)
    for k in range(NSITE):
        if cs[k] == OPEN:
            lam[k, 0] = 0.0
            lam[k, 1] = 0.0
            continue
        site = S[k, feat[k]]
        il = lay[k, L_LAM]
        nx, ny, _, _, _, _ = base_normal(site, y[s_index(k) + 1])
        lam[k, 0] = nx * z[il] + ny * z[il + 1]
        if cs[k] == STICK:
            lam[k, 1] = z[lay[k, L_T]]
        else:
            lam[k, 1] = -P[P_MU] * sig[k] * sn[k] * lam[k, 0]
    return z


@njit(cache=True)
def contact_solve(cs, sig, sn, feat, y, aX, aY, P, S, lay, lam, Amat, rhs):
    """Solve the augmented system of a state with closed sites; returns ``z``.

    A bilateral pivot in slip that is pulled (``lam_n < 0``) has friction
    ``mu |lam_n|``: the system is solved again with ``sn = -1`` at that site
    (``sn`` is updated).  The one solve behind the integrator and
    :func:`rockslide.augmented_system`.
    """
    z = _solve_into(cs, sig, sn, feat, y, aX, aY, P, S, lay, lam, Amat, rhs)
    mode, _ = mode_of(cs)
    if mode == ROCK_SLIP:
        redo = False
        for k in range(NSITE):
            if cs[k] == SLIP and lam[k, 0] < 0.0 and holds_pull(P, cs, feat, k):
                sn[k] = -1.0
                redo = True
        if redo:
            z = _solve_into(cs, sig, sn, feat, y, aX, aY, P, S, lay, lam, Amat, rhs)
    return z


@njit(cache=True)
def contact_moment(site, y, k, lam_n, lam_t):
    """Moment about G of the contact force at site k, ``(r^w - r_G) x F_contact``."""
    i0 = s_index(k)
    ux, uy, _, _, _, _ = profile_eval(site, BODY, y[i0])
    ax, ay = rotate(y[2], ux, uy)
    nx, ny, _, _, _, _ = base_normal(site, y[i0 + 1])
    fx = lam_n * nx + lam_t * ny
    fy = lam_n * ny - lam_t * nx
    return ax * fy - ay * fx
