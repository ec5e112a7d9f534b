"""The shipped impact laws compiled, for the compiled hybrid loop.

Each function here is the compiled twin of a law of
:mod:`rockslide.contact.impact` (same rules, same order of cases; the
docstrings there state them), written on the frame data of
:func:`~rockslide.contact.impact.frame_data`: per site ``fr[k] = (r_x,
r_y, n_x, n_y, gap)``, the contact point relative to G, the base normal
and the gap.  A law is selected by its code (``LAW_*``) and its
parameters ``par``, both given by the law's ``kernel()``; a law written in
Python only (``kernel()`` is ``None``) runs in the Python loop.

Every law writes ``out = (X', Y', theta', P_n, P_t, regime, seated)``:
the velocities after, the impulse at the impacting site, ``regime`` 0 for
stick and 1 for slide, ``seated`` 1 where both sites hold and the body
stops on them.  No law allocates: their work arrays come in an
:class:`ImpactWork` bundle, made once per call of the hybrid loop by
:func:`new_impact_work`.
"""

from __future__ import annotations

import math
from collections import namedtuple

from .._alloc import F8, I8, empty
from .._jit import njit

#: a normal velocity below -V_TOL (m/s) is an approach
V_TOL = 1e-9
#: a site whose gap is below this (m) touches the base
GAP_CLOSE = 1e-9
#: an approach slower than this (m/s) is plastic: its bounce would rise less than 1e-13 m
V_PLASTIC = 1e-6
#: a ratio impact is capped only where it adds more than this fraction of the kinetic energy
#: (a lossless switch between sites at the same distance from G is left to round-off)
RATIO_ROUNDOFF = 1e-12

# law codes
LAW_STICK = 0  # plastic sticking impact about the new site (Housner)
LAW_RATIO = 1  # theta'+ = eta theta'- for a rotational impact
LAW_NEWTON = 2  # Newton's restitution with Coulomb friction on the impulse

# out slots
O_V, O_PN, O_PT, O_REGIME, O_SEATED = 0, 3, 4, 5, 6
N_OUT = 7
REG_STICK, REG_SLIDE = 0.0, 1.0

# The laws' work arrays, ``iw = ImpactWork(mats, vecs, ints)`` (:func:`new_impact_work`):
# 4 x 4 matrices (a 4 x 3 one uses the first three columns), vectors of 4 (a
# 3-vector uses the first three) and integer vectors of 4, named by their rows.
# ``solve_rows``: rows D, generalised impulse directions GEN, a tangent T, the
# system W with RHS; ``least_norm_stop`` shares D, W, RHS and has Z;
# ``sticking_impact`` shares W, RHS and has X; ``plastic_outcome``: NO, PS; the
# velocities of ``stick_law`` and ``ratio_law``: VLAW; the Newton law's rows,
# targets, velocities and impulses: SITES, KINDS, FSITE, NOF, FS, TGT, V, P, NJ,
# TJ, TK.  (Each function's rows are distinct from those of the functions it calls
# while they are in use.)  Three arrays, not one per row: a bundle of many arrays
# passed to every law made their compilation several seconds longer.
IM_D, IM_GEN, IM_W = range(3)
IV_T, IV_RHS, IV_Z, IV_X, IV_NO, IV_PS, IV_VLAW, IV_FS, IV_TGT, IV_V, IV_P, IV_NJ, IV_TJ, IV_TK = range(14)
II_SITES, II_KINDS, II_FSITE, II_NOF = range(4)
ImpactWork = namedtuple("ImpactWork", ["mats", "vecs", "ints"])


@njit(cache=True, inline="always")
def new_impact_work():
    """Work arrays for the laws (:class:`ImpactWork`; see :mod:`rockslide._alloc`)."""
    return ImpactWork(empty((3, 4, 4), F8), empty((14, 4), F8), empty((4, 4), I8))


@njit("void(f8[:, ::1], i8, b1, f8[::1])", cache=True, _nrt=False, python=False)
def contact_row(fr, k, tangential, d):
    """``N_k = (n, r x n)`` (or ``T_k`` with ``t`` = ``n`` turned by -90 degrees) into ``d``."""
    nx, ny = fr[k, 2], fr[k, 3]
    dx, dy = (ny, -nx) if tangential else (nx, ny)
    d[0] = dx
    d[1] = dy
    d[2] = fr[k, 0] * dy - fr[k, 1] * dx


@njit(cache=True, _nrt=False, python=False)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, _nrt=False, python="apart")
def kinetic(v, Md):
    """``v^T M v / 2`` for the diagonal ``M = diag(Md)``."""
    return 0.5 * (Md[0] * v[0] * v[0] + Md[1] * v[1] * v[1] + Md[2] * v[2] * v[2])


# explicit types here and below: the sizes are constants at the call sites, and
# Numba would otherwise compile these once per constant
@njit("b1(f8[:, ::1], f8[::1], i8, f8[::1])", cache=True, _nrt=False, python=False)
def solve_small(W, rhs, n, x):
    """``W[:n, :n] x = rhs[:n]`` by Gaussian elimination with partial pivoting.

    ``W`` and ``rhs`` are overwritten.  Returns ``False`` where a pivot is
    exactly zero or the solution is not finite (as ``numpy.linalg.solve``
    raising or returning non-finite values).
    """
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(W[r, c]) > abs(W[p, c]):
                p = r
        if W[p, c] == 0.0:
            return False
        if p != c:
            for m in range(n):
                W[c, m], W[p, m] = W[p, m], W[c, m]
            rhs[c], rhs[p] = rhs[p], rhs[c]
        for r in range(c + 1, n):
            f = W[r, c] / W[c, c]
            for m in range(c, n):
                W[r, m] -= f * W[c, m]
            rhs[r] -= f * rhs[c]
    for c in range(n - 1, -1, -1):
        acc = rhs[c]
        for m in range(c + 1, n):
            acc -= W[c, m] * x[m]
        x[c] = acc / W[c, c]
    for c in range(n):
        if not math.isfinite(x[c]):
            return False
    return True


# explicit types: the row count is a constant at most call sites (see solve_small)
@njit(
    "b1(f8[::1], f8[::1], f8[:, ::1], i8[::1], i8[::1], i8, f8[::1], i8[::1], f8[::1], f8, f8[::1], f8[::1], f8[:, :, ::1], f8[:, ::1])",
    cache=True,
    _nrt=False,
    python=False,
)
def solve_rows(qd, Md, fr, sites, kinds, n, target, fsite, fs, mu, v, P, mats, vecs):
    """Impulses on ``n`` rows that give the ``target`` row velocities after.

    Row ``i`` is the normal (``kinds[i] == 0``) or tangential (1) row of
    site ``sites[i]``; a normal row of site ``fsite[f]`` carries a friction
    impulse ``fs[f] mu`` times its own (``fsite[f] < 0``: none).  Writes
    ``v`` (velocities after) and ``P``; ``False`` if singular.  ``mats``, ``vecs``: work
    arrays (:class:`ImpactWork`).
    """
    D, Gen, T = mats[IM_D], mats[IM_GEN], vecs[IV_T]
    for i in range(n):
        contact_row(fr, sites[i], kinds[i] == 1, D[i])
        for m in range(3):
            Gen[i, m] = D[i, m]
        if kinds[i] == 0:
            for f in range(2):
                if fsite[f] == sites[i]:
                    contact_row(fr, sites[i], True, T)
                    for m in range(3):
                        Gen[i, m] += fs[f] * mu * T[m]
    W, rhs = mats[IM_W], vecs[IV_RHS]
    for a in range(n):
        for b in range(n):
            W[a, b] = D[a, 0] * Gen[b, 0] / Md[0] + D[a, 1] * Gen[b, 1] / Md[1] + D[a, 2] * Gen[b, 2] / Md[2]
        rhs[a] = target[a] - _dot3(D[a], qd)
    if not solve_small(W, rhs, n, P):
        return False
    for m in range(3):
        acc = 0.0
        for b in range(n):
            acc += Gen[b, m] * P[b]
        v[m] = qd[m] + acc / Md[m]
    return True


@njit(cache=True, _nrt=False, python=False)
def least_norm_stop(qd, Md, fr, j, P, iw):
    """Least-norm impulses ``(P_n, P_t)`` at j, then at the other site, that stop the body.

    ``D^T P = -M qd`` with the rows ``D = (N_j, T_j, N_o, T_o)``: ``P = D (D^T D)^-1 b``.
    """
    D = iw.mats[IM_D]
    o = 1 - j
    contact_row(fr, j, False, D[0])
    contact_row(fr, j, True, D[1])
    contact_row(fr, o, False, D[2])
    contact_row(fr, o, True, D[3])
    A, b, z = iw.mats[IM_W], iw.vecs[IV_RHS], iw.vecs[IV_Z]
    z[:] = 0.0
    for a in range(3):
        for c in range(3):
            A[a, c] = D[0, a] * D[0, c] + D[1, a] * D[1, c] + D[2, a] * D[2, c] + D[3, a] * D[3, c]
        b[a] = -Md[a] * qd[a]
    if not solve_small(A, b, 3, z):
        z[:] = 0.0
    for i in range(4):
        P[i] = D[i, 0] * z[0] + D[i, 1] * z[1] + D[i, 2] * z[2]


@njit(cache=True, _nrt=False, python="apart")
def sticking_impact(qd, rx, ry, Md, v, iw):
    """Plastic sticking impact at the contact point ``r`` (rel. G): ``M dv = Jc^T P``, ``Jc v = 0``."""
    mi0 = 1.0 / Md[0]
    mi2 = 1.0 / Md[2]
    W, rhs, P = iw.mats[IM_W], iw.vecs[IV_RHS], iw.vecs[IV_X]
    W[0, 0] = mi0 + mi2 * ry * ry
    W[0, 1] = -mi2 * ry * rx
    W[1, 0] = W[0, 1]
    W[1, 1] = mi0 + mi2 * rx * rx
    rhs[0] = -(qd[0] - ry * qd[2])
    rhs[1] = -(qd[1] + rx * qd[2])
    solve_small(W, rhs, 2, P)
    v[0] = qd[0] + mi0 * P[0]
    v[1] = qd[1] + mi0 * P[1]
    v[2] = qd[2] + mi2 * (-ry * P[0] + rx * P[1])


@njit(cache=True, _nrt=False, python=False)
def plastic_outcome(qd, Md, fr, j, v_after, out, iw):
    """A plastic sticking law's outcome with velocities ``v_after``; both sites hold if the other is pushed in."""
    o = 1 - j
    No = iw.vecs[IV_NO]
    contact_row(fr, o, False, No)
    out[O_REGIME] = REG_STICK
    if fr[o, 4] <= GAP_CLOSE and _dot3(No, v_after) < -V_TOL:
        P = iw.vecs[IV_PS]
        least_norm_stop(qd, Md, fr, j, P, iw)
        for m in range(3):
            out[O_V + m] = 0.0
        out[O_PN] = P[0]
        out[O_PT] = P[1]
        out[O_SEATED] = 1.0
        return
    dvx = Md[0] * (v_after[0] - qd[0])
    dvy = Md[1] * (v_after[1] - qd[1])
    nx, ny = fr[j, 2], fr[j, 3]
    for m in range(3):
        out[O_V + m] = v_after[m]
    out[O_PN] = nx * dvx + ny * dvy
    out[O_PT] = ny * dvx - nx * dvy
    out[O_SEATED] = 0.0


@njit(cache=True, _nrt=False, python=False)
def stick_law(qd, Md, fr, j, out, iw):
    """Housner: plastic sticking impact, angular momentum about the new pivot conserved."""
    v = iw.vecs[IV_VLAW]
    sticking_impact(qd, fr[j, 0], fr[j, 1], Md, v, iw)
    plastic_outcome(qd, Md, fr, j, v, out, iw)


@njit(cache=True, _nrt=False, python=False)
def ratio_law(eta, qd, Md, fr, j, pivot, out, iw):
    """``theta'+ = eta theta'-`` for a rotational impact, else Housner's."""
    rx, ry = fr[j, 0], fr[j, 1]
    rotational = False
    if pivot >= 0:
        dx = rx - fr[pivot, 0]
        dy = ry - fr[pivot, 1]
        rotational = qd[2] * (-dy * fr[j, 2] + dx * fr[j, 3]) < 0.0
    if not rotational:
        stick_law(qd, Md, fr, j, out, iw)
        return
    w = eta * qd[2]
    v = iw.vecs[IV_VLAW]
    v[0] = w * ry
    v[1] = -w * rx
    v[2] = w
    T_before, T_after = kinetic(qd, Md), kinetic(v, Md)
    if T_after > T_before * (1.0 + RATIO_ROUNDOFF):
        # impacts never add energy: the ratio capped (see impact.Ratio)
        c = math.sqrt(T_before / T_after)
        for m in range(3):
            v[m] *= c
    plastic_outcome(qd, Md, fr, j, v, out, iw)


@njit(cache=True, _nrt=False, python=False)
def _newton_single(E, qd, Md, fr, j, mu, mu0, out, iw):
    """Newton at site j alone: ``(regime, v, P_n, P_t)`` into ``out``."""
    sites, kinds, nof, fs, tgt = iw.ints[II_SITES], iw.ints[II_KINDS], iw.ints[II_NOF], iw.vecs[IV_FS], iw.vecs[IV_TGT]
    v, P, Nj, Tj = iw.vecs[IV_V], iw.vecs[IV_P], iw.vecs[IV_NJ], iw.vecs[IV_TJ]
    sites[0] = sites[1] = j
    kinds[0] = 0
    kinds[1] = 1
    nof[0] = nof[1] = -1
    fs[:] = 0.0
    tgt[:] = 0.0
    contact_row(fr, j, False, Nj)
    contact_row(fr, j, True, Tj)
    if solve_rows(qd, Md, fr, sites, kinds, 2, tgt, nof, fs, mu, v, P, iw.mats, iw.vecs):
        pn, pt = P[0], P[1]
        # (unlimited friction, as in the no-slide model, always sticks)
        if (pn >= 0.0 and abs(pt) <= mu0 * pn * (1 + 1e-12)) or not math.isfinite(mu0):
            pn *= 1.0 + E
            pt *= 1.0 + E
            for m in range(3):
                out[O_V + m] = qd[m] + (Nj[m] * pn + Tj[m] * pt) / Md[m]
            out[O_PN], out[O_PT], out[O_REGIME] = pn, pt, REG_STICK
            return
        s = 1.0 if pt >= 0.0 else -1.0
    else:
        s = -1.0 if _dot3(Tj, qd) > 0.0 else 1.0
    fsite = iw.ints[II_FSITE]
    fsite[0] = j
    fsite[1] = -1
    fs[0] = s
    tgt[0] = -E * _dot3(Nj, qd)
    if not solve_rows(qd, Md, fr, sites, kinds, 1, tgt, fsite, fs, mu, v, P, iw.mats, iw.vecs):
        # a degenerate sliding impulse: the plastic sticking one
        sticking_impact(qd, fr[j, 0], fr[j, 1], Md, v, iw)
        dvx = Md[0] * (v[0] - qd[0])
        dvy = Md[1] * (v[1] - qd[1])
        nx, ny = fr[j, 2], fr[j, 3]
        for m in range(3):
            out[O_V + m] = v[m]
        out[O_PN], out[O_PT], out[O_REGIME] = nx * dvx + ny * dvy, ny * dvx - nx * dvy, REG_STICK
        return
    if kinetic(v, Md) > kinetic(qd, Md) * (1.0 + 1e-9):
        # Newton's rule with a sliding impulse can make energy: that impact is taken plastic
        tgt[0] = 0.0
        solve_rows(qd, Md, fr, sites, kinds, 1, tgt, fsite, fs, mu, v, P, iw.mats, iw.vecs)
    for m in range(3):
        out[O_V + m] = v[m]
    out[O_PN], out[O_PT], out[O_REGIME] = P[0], s * mu * P[0], REG_SLIDE


@njit(cache=True, _nrt=False, python=False)
def _newton_two_sites(E, qd, Md, fr, j, mu, mu0, out, iw):
    """Newton with the other site pushed in: the regimes per site enumerated, sticking first."""
    o = 1 - j
    Nj = iw.vecs[IV_NJ]
    contact_row(fr, j, False, Nj)
    vn_j = _dot3(Nj, qd)
    regs = (0.0, 1.0, -1.0)  # 0: stick, +-1: slide with the friction impulse along +-t
    sites, kinds, tgt, fsite, fs = iw.ints[II_SITES], iw.ints[II_KINDS], iw.vecs[IV_TGT], iw.ints[II_FSITE], iw.vecs[IV_FS]
    v, P, Tk = iw.vecs[IV_V], iw.vecs[IV_P], iw.vecs[IV_TK]
    for a in range(3):
        for b in range(3):
            n = 0
            nf = 0
            fsite[0] = fsite[1] = -1
            for i in range(2):
                k = j if i == 0 else o
                rk = regs[a] if i == 0 else regs[b]
                sites[n] = k
                kinds[n] = 0
                tgt[n] = -E * vn_j if k == j else 0.0
                n += 1
                if rk == 0.0:
                    sites[n] = k
                    kinds[n] = 1
                    tgt[n] = 0.0
                    n += 1
                else:
                    fsite[nf] = k
                    fs[nf] = rk
                    nf += 1
            if n > 3:
                if E != 0.0:
                    continue
                # both sticking with E = 0: the body stops; least-norm impulses
                least_norm_stop(qd, Md, fr, j, P, iw)
                v[:] = 0.0
            elif not solve_rows(qd, Md, fr, sites, kinds, n, tgt, fsite, fs, mu, v, P, iw.mats, iw.vecs):
                continue
            ok = True
            i = 0
            pn_j = pt_j = 0.0
            for s in range(2):
                k = j if s == 0 else o
                rk = regs[a] if s == 0 else regs[b]
                pn = P[i]
                i += 1
                if rk == 0.0:
                    pt = P[i]
                    i += 1
                    ok = ok and pn >= -1e-12 and abs(pt) <= mu0 * pn * (1 + 1e-12) + 1e-12
                else:
                    pt = rk * mu * pn
                    contact_row(fr, k, True, Tk)
                    ok = ok and pn >= -1e-12 and rk * _dot3(Tk, v) <= V_TOL
                if s == 0:
                    pn_j, pt_j = pn, pt
            if not ok:
                continue
            for m in range(3):
                out[O_V + m] = v[m]
            out[O_PN], out[O_PT] = pn_j, pt_j
            out[O_REGIME] = REG_STICK if regs[a] == 0.0 else REG_SLIDE
            # numpy.allclose(v, 0): every |v| within 1e-8
            out[O_SEATED] = 1.0 if abs(v[0]) <= 1e-8 and abs(v[1]) <= 1e-8 and abs(v[2]) <= 1e-8 else 0.0
            return
    # no consistent two-site impulse: the plastic limit, both sites hold
    stick_law(qd, Md, fr, j, out, iw)


@njit(cache=True, _nrt=False, python=False)
def newton_law(E, qd, Md, fr, j, mu, mu0, out, iw):
    """Newton's restitution ``E`` with Coulomb friction; the other site takes an impulse if pushed in."""
    out[O_SEATED] = 0.0
    _newton_single(E, qd, Md, fr, j, mu, mu0, out, iw)
    o = 1 - j
    No = iw.vecs[IV_NO]
    contact_row(fr, o, False, No)
    if not (fr[o, 4] <= GAP_CLOSE and No[0] * out[O_V] + No[1] * out[O_V + 1] + No[2] * out[O_V + 2] < -V_TOL):
        return
    _newton_two_sites(E, qd, Md, fr, j, mu, mu0, out, iw)


@njit(cache=True, _nrt=False, python="apart")
def apply_law(code, par, qd, Md, fr, j, pivot, mu, mu0, out, iw):
    """The law ``code`` with parameters ``par`` at site j (``pivot``: the site rocked on before, or -1);
    ``iw``: work arrays (:func:`new_impact_work`)."""
    if code == LAW_RATIO:
        ratio_law(par[0], qd, Md, fr, j, pivot, out, iw)
    elif code == LAW_NEWTON:
        newton_law(par[0], qd, Md, fr, j, mu, mu0, out, iw)
    else:
        stick_law(qd, Md, fr, j, out, iw)
