"""The compiled inner loop: explicit Runge-Kutta steps within one mode.

:func:`advance` steps one mode of the hybrid system with any explicit
Runge-Kutta tableau ``(A, b, c, e, Pd)`` (``e`` the error weights, ``Pd``
the dense-output polynomial coefficients), projects every accepted state
back onto the constraints, samples the event functions inside each step on
the dense output and stops at the first step with a sign change, leaving the
step's data for :func:`locate`.  The mode logic (what happens at an event)
lives in :mod:`rockslide.integrate.hybrid`; the solvers only give tableaus.
"""

import math

import numpy as np
from numba import njit

from ..contact.geometry import base_normal, closest_contact, n_params, profile_eval, rotate
from ..contact.jacobians import constraint_terms, n_rows
from ..dynamics.augmented import accelerations
from ..dynamics.state import NQ, NY, P_I, P_M, SLIP, STICK
from ..excitation import exc_eval
from .events import NEV, bracketed_root, event_values, first_crossing

# codes returned by advance
REACHED_END = 0
EVENT = 1
BUFFER_FULL = 2
STEP_FAILED = 3

# stats slots
ST_MAX_THETA, ST_T_MAX_THETA, ST_SLIP_DIST, ST_RESIDUAL, ST_STEPS, ST_REJECTED = range(6)
NSTATS = 6


@njit(cache=True)
def rhs(mode, pivot, sigma, y, t, P, S, ekind, epar, etab, ydot):
    aX, aY = exc_eval(t, ekind, epar, etab)
    accelerations(mode, S[pivot], sigma, y, aX, aY, P, ydot)


@njit(cache=True)
def project(mode, pivot, y, P, S):
    """Put a pivot state back on ``C = 0`` and ``C' = 0``; return the residual.

    Position: ``s`` from the closed-form nearest points, then the smallest
    mass-weighted change of ``q`` that closes the gap.  Velocity: the smallest
    mass-weighted change of ``q'`` that zeroes the normal (and, in stick, the
    tangential) material velocity at the contact, then ``s'`` from
    ``Cq q' + Cs s' = 0`` by least squares.
    """
    if mode != STICK and mode != SLIP:
        return 0.0
    site = S[pivot]
    mi0 = 1.0 / P[P_M]
    mi2 = 1.0 / P[P_I]
    point = n_params(site) == 1
    for _ in range(3):
        gap, s1, s2, nx, ny = closest_contact(site, y[0], y[1], y[2])
        if not point:
            y[3] = s1
        y[4] = s2
        ux, uy, _, _, _, _ = profile_eval(int(site[0]), site[1:7], y[3])
        ax, ay = rotate(y[2], ux, uy)
        g0, g1, g2 = nx, ny, -nx * ay + ny * ax
        den = mi0 * (g0 * g0 + g1 * g1) + mi2 * g2 * g2
        if abs(gap) < 1e-16:
            break
        y[0] -= gap * mi0 * g0 / den
        y[1] -= gap * mi0 * g1 / den
        y[2] -= gap * mi2 * g2 / den
    # velocity rows G q' = 0: normal, and tangential in stick
    ux, uy, _, _, _, _ = profile_eval(int(site[0]), site[1:7], y[3])
    ax, ay = rotate(y[2], ux, uy)
    nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], y[4])
    tx, ty = ny, -nx
    Gm = np.empty((2, 3))
    Gm[0, 0], Gm[0, 1], Gm[0, 2] = nx, ny, -nx * ay + ny * ax
    Gm[1, 0], Gm[1, 1], Gm[1, 2] = tx, ty, -tx * ay + ty * ax
    nrow = 2 if mode == STICK else 1
    mi = np.array([mi0, mi0, mi2])
    v = np.empty(2)
    W = np.zeros((2, 2))
    for i in range(nrow):
        v[i] = Gm[i, 0] * y[NQ] + Gm[i, 1] * y[NQ + 1] + Gm[i, 2] * y[NQ + 2]
        for j in range(nrow):
            W[i, j] = Gm[i, 0] * mi[0] * Gm[j, 0] + Gm[i, 1] * mi[1] * Gm[j, 1] + Gm[i, 2] * mi[2] * Gm[j, 2]
    if nrow == 1:
        mu0 = v[0] / W[0, 0]
        mu1 = 0.0
    else:
        det = W[0, 0] * W[1, 1] - W[0, 1] * W[1, 0]
        mu0 = (W[1, 1] * v[0] - W[0, 1] * v[1]) / det
        mu1 = (W[0, 0] * v[1] - W[1, 0] * v[0]) / det
    for j in range(3):
        y[NQ + j] -= mi[j] * (Gm[0, j] * mu0 + Gm[1, j] * mu1)
    # s' from the velocity constraints
    C = np.empty(3)
    Cq = np.empty((3, 3))
    Cs = np.empty((3, 2))
    gam = np.empty(3)
    constraint_terms(site, y[0:3], y[3:5], y[NQ : NQ + 3], y[NQ + 3 : NQ + 5], C, Cq, Cs, gam)
    nr = n_rows(site)
    ns = n_params(site)
    rv = np.empty(3)
    for r in range(nr):
        rv[r] = Cq[r, 0] * y[NQ] + Cq[r, 1] * y[NQ + 1] + Cq[r, 2] * y[NQ + 2]
    if ns == 1:
        num = 0.0
        den = 0.0
        for r in range(nr):
            num += Cs[r, 0] * rv[r]
            den += Cs[r, 0] * Cs[r, 0]
        y[NQ + 3] = 0.0
        y[NQ + 4] = -num / den
    else:
        a00 = a01 = a11 = b0 = b1 = 0.0
        for r in range(nr):
            a00 += Cs[r, 0] * Cs[r, 0]
            a01 += Cs[r, 0] * Cs[r, 1]
            a11 += Cs[r, 1] * Cs[r, 1]
            b0 -= Cs[r, 0] * rv[r]
            b1 -= Cs[r, 1] * rv[r]
        det = a00 * a11 - a01 * a01
        y[NQ + 3] = (a11 * b0 - a01 * b1) / det
        y[NQ + 4] = (a00 * b1 - a01 * b0) / det
    # residual of what the step leaves: C, Cq q' + Cs s' and, in stick, B q'
    worst = 0.0
    for r in range(nr):
        vr = rv[r] + (Cs[r, 0] * y[NQ + 4] if ns == 1 else Cs[r, 0] * y[NQ + 3] + Cs[r, 1] * y[NQ + 4])
        worst = max(worst, abs(C[r]), abs(vr))
    if mode == STICK:
        worst = max(worst, abs(Gm[1, 0] * y[NQ] + Gm[1, 1] * y[NQ + 1] + Gm[1, 2] * y[NQ + 2]))
    return worst


@njit(cache=True)
def dense_eval(y0, K, Pd, h, theta, out):
    """Dense output ``y(t0 + theta h) = y0 + h sum_i K_i sum_j Pd_ij theta^(j+1)``."""
    ns, nd = Pd.shape
    for m in range(NY):
        out[m] = y0[m]
    for i in range(ns):
        w = 0.0
        p = theta
        for j in range(nd):
            w += Pd[i, j] * p
            p *= theta
        if w != 0.0:
            for m in range(NY):
                out[m] += h * w * K[i, m]


@njit(cache=True)
def _event_at(t, args):
    k, t0, h, y0, K, Pd, mode, pivot, sigma, P, S, ekind, epar, etab, enabled = args
    y = np.empty(NY)
    dense_eval(y0, K, Pd, h, (t - t0) / h, y)
    aX, aY = exc_eval(t, ekind, epar, etab)
    g = np.empty(NEV)
    yd = np.empty(NY)
    event_values(mode, pivot, sigma, y, aX, aY, P, S, enabled, g, yd)
    return g[k]


def locate(k, ta, tb, ga, gb, t0, h, y0, K, Pd, mode, pivot, sigma, P, S, ekind, epar, etab, enabled, xtol):
    """Time of the crossing of event ``k`` bracketed in ``[ta, tb]``.

    """
    args = (k, t0, h, y0, K, Pd, mode, pivot, sigma, P, S, ekind, epar, etab, enabled)
    return bracketed_root(_event_at, args, ta, tb, ga, gb, xtol)


@njit(cache=True)
def state_at(t, t0, h, y0, K, Pd, mode, pivot, P, S):
    """Dense-output state at ``t``, projected onto the constraints."""
    y = np.empty(NY)
    dense_eval(y0, K, Pd, h, (t - t0) / h, y)
    project(mode, pivot, y, P, S)
    return y


@njit(cache=True)
def advance(
    y, t, t_end, h, mode, pivot, sigma, enabled, armed,
    P, S, ekind, epar, etab,
    A, b, c, e, Pd, ctl,
    buf, n_buf, save_dt, last_save, stats,
    y0_out, K_out, G_out, tsub_out, mask_out,
):  # fmt: skip
    """Step ``mode`` from ``(t, y)`` towards ``t_end``.

    ``ctl = [adaptive, rtol, atol, max_step, h_min, n_sub, error_order]``.
    Accepted steps end with a projected state; one row ``[t, y, mode,
    pivot, sigma]`` is written to ``buf`` per accepted step at most every
    ``save_dt`` (``save_dt < 0``: none).  Returns ``(code, t, h, n_buf,
    last_save, j)``; with ``code == EVENT`` the step from ``y0_out`` with
    stages ``K_out`` holds a crossing in its sub-interval ``j`` (samples
    ``tsub_out``, event values ``G_out``, crossing events ``mask_out``).  ``y`` and ``armed`` are updated.
    """
    adaptive = ctl[0] > 0.5
    rtol = ctl[1]
    atol = ctl[2]
    max_step = ctl[3]
    h_min = ctl[4]
    n_sub = int(ctl[5])
    expo = 1.0 / (ctl[6] + 1.0)
    ns = b.shape[0]
    K = np.empty((ns, NY))
    ytmp = np.empty(NY)
    ynew = np.empty(NY)
    yd = np.empty(NY)
    g = np.empty(NEV)
    nsamp = n_sub + 2
    G = np.empty((nsamp, NEV))
    vts = np.empty(nsamp)
    ths = np.empty(nsamp)
    # event values at the start
    aX, aY = exc_eval(t, ekind, epar, etab)
    _, _, vt_start = event_values(mode, pivot, sigma, y, aX, aY, P, S, enabled, g, yd)
    g_start = g.copy()
    # the event functions need the rates of the state they test: those at a
    # step's end are the first stage of the next step (explicit RK: c[0] = 0)
    k0 = yd.copy()
    while True:
        if t >= t_end:
            return REACHED_END, t, h, n_buf, last_save, -1
        if n_buf >= buf.shape[0]:
            return BUFFER_FULL, t, h, n_buf, last_save, -1
        h = min(h, max_step)
        last = False
        if t + 1.01 * h >= t_end:
            h = t_end - t
            last = True
        # stages
        for m in range(NY):
            K[0, m] = k0[m]
        for i in range(1, ns):
            for m in range(NY):
                acc = y[m]
                for j in range(i):
                    if A[i, j] != 0.0:
                        acc += h * A[i, j] * K[j, m]
                ytmp[m] = acc
            rhs(mode, pivot, sigma, ytmp, t + c[i] * h, P, S, ekind, epar, etab, yd)
            for m in range(NY):
                K[i, m] = yd[m]
        for m in range(NY):
            acc = y[m]
            for i in range(ns):
                acc += h * b[i] * K[i, m]
            ynew[m] = acc
        ok = True
        for m in range(NY):
            if not math.isfinite(ynew[m]):
                ok = False
        if adaptive:
            err = 0.0
            for m in range(NY):
                em = 0.0
                for i in range(ns):
                    em += e[i] * K[i, m]
                sc = atol + rtol * max(abs(y[m]), abs(ynew[m]))
                r = h * em / sc
                err += r * r
            err = math.sqrt(err / NY)
            if not ok or not math.isfinite(err):
                err = 1e10
            if err > 1.0:
                stats[ST_REJECTED] += 1.0
                h *= max(0.2, 0.9 * err ** (-expo))
                if h < h_min:
                    return STEP_FAILED, t, h, n_buf, last_save, -1
                continue
            fac = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err ** (-expo)))
        else:
            if not ok:
                return STEP_FAILED, t, h, n_buf, last_save, -1
            fac = 1.0
        tn = t + h
        res = project(mode, pivot, ynew, P, S)
        # event samples: start, n_sub interior points on the dense output, end
        for k in range(NEV):
            G[0, k] = g_start[k]
        ths[0] = abs(y[2])
        vts[0] = vt_start
        for j in range(1, nsamp):
            if j < nsamp - 1:
                th = j / (n_sub + 1.0)
                dense_eval(y, K, Pd, h, th, ytmp)
                ts = t + th * h
                aX, aY = exc_eval(ts, ekind, epar, etab)
                _, _, vt = event_values(mode, pivot, sigma, ytmp, aX, aY, P, S, enabled, g, yd)
                ths[j] = abs(ytmp[2])
            else:
                aX, aY = exc_eval(tn, ekind, epar, etab)
                _, _, vt = event_values(mode, pivot, sigma, ynew, aX, aY, P, S, enabled, g, yd)
                ths[j] = abs(ynew[2])
                yd_end = yd.copy()
            vts[j] = vt
            for k in range(NEV):
                G[j, k] = g[k]
        jc, mask = first_crossing(G, armed)
        if jc >= 0:
            for m in range(NY):
                y0_out[m] = y[m]
            for i in range(ns):
                for m in range(NY):
                    K_out[i, m] = K[i, m]
            for k in range(NEV):
                mask_out[k] = mask[k]
                G_out[0, k] = G[jc, k]
                G_out[1, k] = G[jc + 1, k]
            tsub_out[0] = t + h * jc / (n_sub + 1.0)
            tsub_out[1] = t + h * (jc + 1.0) / (n_sub + 1.0)
            if jc + 1 == nsamp - 1:
                tsub_out[1] = tn
            tsub_out[2] = t
            tsub_out[3] = h
            return EVENT, t, h, n_buf, last_save, jc
        # commit the step
        for j in range(1, nsamp):
            for k in range(NEV):
                if G[j, k] < 0.0:
                    armed[k] = True
        for j in range(nsamp):
            if ths[j] > stats[ST_MAX_THETA]:
                stats[ST_MAX_THETA] = ths[j]
                stats[ST_T_MAX_THETA] = t + h * j / (n_sub + 1.0)
        if mode == SLIP:
            dt_s = h / (n_sub + 1.0)
            for j in range(nsamp - 1):
                stats[ST_SLIP_DIST] += 0.5 * dt_s * (abs(vts[j]) + abs(vts[j + 1]))
        stats[ST_RESIDUAL] = max(stats[ST_RESIDUAL], res)
        stats[ST_STEPS] += 1.0
        for m in range(NY):
            y[m] = ynew[m]
        for k in range(NEV):
            g_start[k] = G[nsamp - 1, k]
        vt_start = vts[nsamp - 1]
        for m in range(NY):
            k0[m] = yd_end[m]
        t = tn
        if save_dt >= 0.0 and (t - last_save >= save_dt or last):
            buf[n_buf, 0] = t
            for m in range(NY):
                buf[n_buf, 1 + m] = y[m]
            buf[n_buf, 11] = mode
            buf[n_buf, 12] = pivot
            buf[n_buf, 13] = sigma
            n_buf += 1
            last_save = t
        if last:
            t = t_end
        if adaptive:
            h *= fac
