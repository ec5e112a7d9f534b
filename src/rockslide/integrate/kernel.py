"""The compiled inner loop: explicit Runge-Kutta steps within one contact state.

:func:`advance` steps one contact state of the hybrid system (site states
``cs``, slip directions ``sig``, features ``feat``) with any explicit
Runge-Kutta tableau (:class:`Tableau`: ``e`` and ``e3`` the error weights,
``Pd`` the dense-output polynomial coefficients), projects every accepted
state back onto the constraints of the closed sites, samples the event
functions inside each step on the dense output and stops at the first step
with a sign change, leaving the step's data for :func:`locate_first`.  What
happens at an event lives in :mod:`rockslide.integrate.loop` (and its
Python reference in :mod:`rockslide.integrate.hybrid`); the solvers only
give tableaus.
"""

import math
from typing import NamedTuple

import numpy as np

from .._alloc import B1, F8, empty, zeros
from .._jit import njit
from ..contact.geometry import BODY, base_normal, closest_contact, n_params, profile_eval, rotate
from ..contact.jacobians import J_C, J_Q, J_S, constraint_rows, n_rows
from ..dynamics.pivot import (
    AN_KIND,
    AN_SITE,
    AN_WIDTH,
    PIVOT_NONE,
    anchor,
    coordinate_errors,
    made_from,
    pivot_forces,
    pivot_kind,
    pivot_state,
    tilt_rates,
)  # fmt: skip
from ..dynamics.rates import accelerations
from ..dynamics.reduced import keep_lever, new_work
from ..dynamics.state import (
    ERR_DIM,
    IDF,
    IDI,
    IW,
    NERR,
    NQ,
    NSITE,
    NY,
    OPEN,
    P_G,
    P_I,
    P_M,
    SEATED,
    STICK,
    holds_pull,
    mode_of,
    s_index,
)  # fmt: skip
from ..errors import ParameterError
from ..excitation import exc_eval
from .events import (
    BRENT_MAX_ITER,
    BS_FB,
    EV_GAP,
    EV_LAMN,
    NEV,
    arm_touching,
    brent_init,
    brent_propose,
    brent_result,
    event_values,
    events_of,
    first_crossing_into,
    first_event,
    open_site_event,
)  # fmt: skip

# codes returned by advance
REACHED_END = 0
EVENT = 1
BUFFER_FULL = 2
STEP_FAILED = 3
PAUSED = 4

# stats slots
# (ST_T_PULLED: the first start of a state whose bilateral pivot pulls from its first instant, NaN if none)
(ST_MAX_THETA, ST_T_MAX_THETA, ST_RESIDUAL, ST_STEPS, ST_REJECTED, ST_PEN, ST_T_PEN, ST_PULL, ST_T_PULL,
 ST_CONE, ST_T_CONE, ST_E0, ST_V0, ST_EDEV, ST_ESCALE, ST_T_PULLED) = range(16)  # fmt: skip
NSTATS = 16
#: breakpoints closer than this (s) to the current time are passed
BREAK_TOL = 1e-12
# step-size control: safety factor, bounds of the step's change, the error
# given to a step with non-finite values, and the stretch that takes a step
# that would end just short of t_end or a breakpoint onto it
SAFETY = 0.9
FAC_MIN = 0.2
FAC_MAX = 10.0
ERR_FAILED = 1e10
STEP_STRETCH = 1.01
#: time tolerance (s) of a turning point of the tilt (the largest |theta|)
PEAK_XTOL = 1e-12
# the first step after a switch: this fraction of |theta'| / |theta''|, not below RESTART_H_MIN (s)
RESTART_FRACTION = 0.25
RESTART_H_MIN = 1e-12
#: velocities (relative to 1 + |q'|) a switch that goes on with its step may change by
SMOOTH_SWITCH_DV = 1e-9
#: columns of a tableau's dense-output coefficients ``Pd`` as the kernel takes them (powers theta^1..theta^8)
PD_DEGREE = 8


def pad_dense(Pd: np.ndarray) -> np.ndarray:
    """A tableau's dense-output coefficients as the kernels take them: ``PD_DEGREE`` columns, the higher ones zero."""
    Pd = np.asarray(Pd, dtype=float)
    if Pd.ndim != 2 or Pd.shape[1] > PD_DEGREE:
        raise ParameterError("Pd", f"shape {Pd.shape}", f"dense-output coefficients of at most {PD_DEGREE} columns (degree)")
    out = np.zeros((Pd.shape[0], PD_DEGREE))
    out[:, : Pd.shape[1]] = Pd
    return out


# Recorder.pos slots: rows written, time of the last one
REC_N, REC_LAST = 0, 1
# Bracket.tsub slots: the crossing's sub-interval [TA, TB], the step's start and size, and
# the step the control had proposed (larger where the step was cut at a breakpoint)
BR_TA, BR_TB, BR_T0, BR_H, BR_H_PROPOSED = 0, 1, 2, 3, 4


class Tableau(NamedTuple):
    """An explicit Runge-Kutta tableau (see :class:`~rockslide.integrate.solvers.ExplicitRK`);
    ``n_step``: the stages of a step, the others only for the dense output;
    ``fsal``: stage ``n_step`` is f at the step's end (``c = 1``, its row of ``A`` is ``b``),
    taken from the end's event sample once the step is accepted."""

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    e: np.ndarray
    e3: np.ndarray
    Pd: np.ndarray
    n_step: int
    fsal: bool


class Control(NamedTuple):
    """Step control: adaptive or fixed, tolerances, step bounds, event samples per step;
    ``budget[0]``: the steps (accepted and rejected) after which ``advance`` pauses
    (so that the caller can check its guards: it goes on where it paused)."""

    adaptive: bool
    rtol: float
    atol: float
    max_step: float
    h_min: float
    n_sub: int
    error_order: float
    budget: np.ndarray


class Forcing(NamedTuple):
    """The packed excitation and its breakpoints; ``i_break[0]``: the next one."""

    kind: int
    par: np.ndarray
    tab: np.ndarray
    breaks: np.ndarray
    i_break: np.ndarray


class Contact(NamedTuple):
    """A contact state ``(cs, sig, feat)``, its event switches and, while the body rocks on a
    sticking pivot, its anchor ``anc`` (:mod:`rockslide.dynamics.pivot`; kept with the state, so
    that a run that pauses goes on from it: ``anc[AN_KIND]`` ``PIVOT_NONE`` where there is none)."""

    cs: np.ndarray
    sig: np.ndarray
    feat: np.ndarray
    enabled: np.ndarray
    armed: np.ndarray
    touch_arm: np.ndarray
    anc: np.ndarray


class Recorder(NamedTuple):
    """Saved rows ``buf``, their spacing, the run's statistics and ``pos = [rows, last time]``."""

    buf: np.ndarray
    save_dt: float
    stats: np.ndarray
    pos: np.ndarray


class Bracket(NamedTuple):
    """The step holding an event: start ``y0``, stages ``K``, dense output ``Pd``,
    event values ``G`` at the ends of the crossing's sub-interval, the crossing
    events ``mask``, ``tsub = [TA, TB, T0, H, H_PROPOSED]`` and the anchor ``anc``
    of a step rocking on a sticking pivot (see :func:`step_state`)."""

    y0: np.ndarray
    K: np.ndarray
    Pd: np.ndarray
    G: np.ndarray
    tsub: np.ndarray
    mask: np.ndarray
    n_sub: int
    anc: np.ndarray


class Scratch(NamedTuple):
    """Work arrays of :func:`advance` and :func:`locate_first`, made once per call of the
    hybrid loop by :func:`new_scratch`: the kernels allocate nothing, so they run without
    reference counting.

    ``K`` the stages; ``ytmp``, ``ynew`` states; ``yd``, ``yd_end``,
    ``k0`` rates; ``lam`` forces; ``g``, ``g_start`` event values and ``G``
    those at a step's samples (``ths``, ``oms``: ``|theta|`` and ``theta'``
    there, ``inv``/``inv_start``: the invariants); ``arm``, ``mask``: the
    sign test's; ``em``, ``em3``: the error estimates; ``roots``: the
    located events; ``bst``: Brent's state; ``wk``: the rates' work arrays;
    ``wsub``: the dense-output weights of the interior samples (row j - 1 at
    ``theta = j / (n_sub + 1)``, from :func:`dense_weights`).
    """

    K: np.ndarray
    ytmp: np.ndarray
    ynew: np.ndarray
    yd: np.ndarray
    yd_end: np.ndarray
    k0: np.ndarray
    lam: np.ndarray
    g: np.ndarray
    g_start: np.ndarray
    G: np.ndarray
    ths: np.ndarray
    oms: np.ndarray
    inv: np.ndarray
    inv_start: np.ndarray
    arm: np.ndarray
    mask: np.ndarray
    em: np.ndarray
    em3: np.ndarray
    roots: np.ndarray
    bst: np.ndarray
    wk: tuple
    wsub: np.ndarray


@njit(cache=True, inline="always")
def new_scratch(tab, n_sub):
    """Work arrays (:class:`Scratch`) for steps of the tableau ``tab`` with ``n_sub`` event samples
    inside (see :mod:`rockslide._alloc`)."""
    n_stages = tab.b.shape[0]
    nsamp = n_sub + 2
    wsub = empty((n_sub, n_stages), F8)
    for j in range(1, n_sub + 1):
        dense_weights(tab.Pd, j / (n_sub + 1.0), wsub[j - 1])
    return Scratch(
        empty((n_stages, NY), F8), empty(NY, F8), empty(NY, F8), empty(NY, F8), empty(NY, F8), empty(NY, F8),
        empty((NSITE, 2), F8), empty(NEV, F8), empty(NEV, F8), empty((nsamp, NEV), F8), empty(nsamp, F8),
        empty(nsamp, F8), empty((nsamp, 3), F8), empty(3, F8), zeros(NEV, B1), zeros(NEV, B1), empty(NERR, F8),
        empty(NERR, F8), empty(NEV, F8), empty(8, F8), new_work(), wsub,
    )  # fmt: skip


@njit(cache=True, inline="always")
def new_bracket(tab, n_sub):
    """An empty :class:`Bracket` for steps of the tableau ``tab`` with ``n_sub`` event samples inside
    (see :mod:`rockslide._alloc`)."""
    return Bracket(
        empty(NY, F8), empty((tab.b.shape[0], NY), F8), tab.Pd, empty((2, NEV), F8), empty(5, F8), zeros(NEV, B1), n_sub,
        empty(AN_WIDTH, F8),
    )  # fmt: skip


# saved rows: [t, y (NY), cs (2), sig (2), feat (2)]
COL_CS = 1 + NY
COL_SIG = COL_CS + NSITE
COL_FEAT = COL_SIG + NSITE
ROW_WIDTH = COL_FEAT + NSITE


# explicit types: a constant argument would compile it once per value
@njit("UniTuple(f8, 5)(f8[::1], f8[::1], i8)", cache=True, _nrt=False, forceinline=True, python=False)
def _normal_row(site, y, k):
    """Gradient of the gap of closed site k in q: ``(n, r x n)``, and ``r`` (from G)."""
    i0 = s_index(k)
    ux, uy, _, _, _, _ = profile_eval(site, BODY, y[i0])
    ax, ay = rotate(y[2], ux, uy)
    nx, ny, _, _, _, _ = base_normal(site, y[i0 + 1])
    return nx, ny, -nx * ay + ny * ax, ax, ay


# explicit types: a constant argument would compile it once per value
@njit("UniTuple(f8, 4)(f8[::1], f8[::1], i8)", cache=True, _nrt=False, forceinline=True, python=False)
def _site_params(site, y, k):
    """Contact parameters of closed site k from the closed-form nearest points.

    Returns the gap and its gradient in q, ``(n, r x n)``.
    """
    gap, s1, s2, nx, ny = closest_contact(site, y[0], y[1], y[2])
    i0 = s_index(k)
    if n_params(site) == 2:
        y[i0] = s1
    y[i0 + 1] = s2
    ux, uy, _, _, _, _ = profile_eval(site, BODY, y[i0])
    ax, ay = rotate(y[2], ux, uy)
    return gap, nx, ny, -nx * ay + ny * ax


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def project(cs, feat, y, P, S, wk):
    """Put a state back on ``C = 0`` and ``C' = 0`` of its closed sites; return the residual.

    Position: ``s`` from the closed-form nearest points, then the smallest
    mass-weighted change of ``q`` that closes the gaps.  Velocity: the
    smallest mass-weighted change of ``q'`` that zeroes the normal (and, in
    stick, the tangential) material velocity at each closed site, then
    ``s'`` from ``Cq q' + Cs s' = 0`` by least squares.  The seated body and
    free flight have nothing to project.  ``wk``: work arrays
    (:func:`~rockslide.dynamics.reduced.new_work`).
    """
    c0 = -1
    c1 = -1
    nc = 0
    for k in range(NSITE):
        if cs[k] != OPEN:
            if nc == 0:
                c0 = k
            else:
                c1 = k
            nc += 1
    if nc == 0:
        return 0.0
    if nc == 2 and cs[0] == STICK and cs[1] == STICK:
        return 0.0
    mi0 = 1.0 / P[P_M]
    mi2 = 1.0 / P[P_I]
    Gm = wk.h
    for _ in range(3):
        gap0, Gm[0, 0], Gm[0, 1], Gm[0, 2] = _site_params(S[c0, feat[c0]], y, c0)
        gap1 = 0.0
        if nc == 2:
            gap1, Gm[1, 0], Gm[1, 1], Gm[1, 2] = _site_params(S[c1, feat[c1]], y, c1)
        if abs(gap0) < 1e-16 and abs(gap1) < 1e-16:
            break
        mass_weighted_removal(Gm, nc, gap0, gap1, mi0, mi2, y, 0)
    # velocity rows G q' = 0: normal at each closed site, tangential in stick
    # (with two closed sites: their normal rows only)
    nrow = 0
    tangential = False
    for i in range(nc):
        k = c0 if i == 0 else c1
        nx, ny, g2, ax, ay = _normal_row(S[k, feat[k]], y, k)
        Gm[nrow, 0], Gm[nrow, 1], Gm[nrow, 2] = nx, ny, g2
        nrow += 1
        if cs[k] == STICK and nc == 1:
            tx, ty = ny, -nx
            Gm[nrow, 0], Gm[nrow, 1], Gm[nrow, 2] = tx, ty, -tx * ay + ty * ax
            tangential = True
            nrow += 1
    v0 = Gm[0, 0] * y[NQ] + Gm[0, 1] * y[NQ + 1] + Gm[0, 2] * y[NQ + 2]
    v1 = Gm[1, 0] * y[NQ] + Gm[1, 1] * y[NQ + 1] + Gm[1, 2] * y[NQ + 2] if nrow == 2 else 0.0
    mass_weighted_removal(Gm, nrow, v0, v1, mi0, mi2, y, NQ)
    # s' from the velocity constraints of each closed site; the residual
    worst = 0.0
    J = wk.J
    for i in range(nc):
        k = c0 if i == 0 else c1
        site = S[k, feat[k]]
        i0 = s_index(k)
        constraint_rows(site, y, i0, J, k)
        nr = n_rows(site)
        ns = n_params(site)
        # rv_r = (Cq q')_r
        rv0 = J[k, 0, J_Q] * y[NQ] + J[k, 0, J_Q + 1] * y[NQ + 1] + J[k, 0, J_Q + 2] * y[NQ + 2]
        rv1 = J[k, 1, J_Q] * y[NQ] + J[k, 1, J_Q + 1] * y[NQ + 1] + J[k, 1, J_Q + 2] * y[NQ + 2]
        rv2 = 0.0
        if nr == 3:
            rv2 = J[k, 2, J_Q] * y[NQ] + J[k, 2, J_Q + 1] * y[NQ + 1] + J[k, 2, J_Q + 2] * y[NQ + 2]
        if ns == 1:
            num = J[k, 0, J_S] * rv0 + J[k, 1, J_S] * rv1
            den = J[k, 0, J_S] * J[k, 0, J_S] + J[k, 1, J_S] * J[k, 1, J_S]
            if nr == 3:
                num += J[k, 2, J_S] * rv2
                den += J[k, 2, J_S] * J[k, 2, J_S]
            y[NQ + i0] = 0.0
            y[NQ + i0 + 1] = -num / den
        else:
            a00 = a01 = a11 = b0 = b1 = 0.0
            for r in range(nr):
                vr = rv0 if r == 0 else (rv1 if r == 1 else rv2)
                c0s = J[k, r, J_S]
                c1s = J[k, r, J_S + 1]
                a00 += c0s * c0s
                a01 += c0s * c1s
                a11 += c1s * c1s
                b0 -= c0s * vr
                b1 -= c1s * vr
            det = a00 * a11 - a01 * a01
            y[NQ + i0] = (a11 * b0 - a01 * b1) / det
            y[NQ + i0 + 1] = (a00 * b1 - a01 * b0) / det
        for r in range(nr):
            vr = rv0 if r == 0 else (rv1 if r == 1 else rv2)
            if ns == 1:
                vr += J[k, r, J_S] * y[NQ + i0 + 1]
            else:
                vr += J[k, r, J_S] * y[NQ + i0] + J[k, r, J_S + 1] * y[NQ + i0 + 1]
            worst = max(worst, abs(J[k, r, J_C]), abs(vr))
    if tangential:
        worst = max(worst, abs(Gm[1, 0] * y[NQ] + Gm[1, 1] * y[NQ + 1] + Gm[1, 2] * y[NQ + 2]))
    return worst


# explicit types: the row count and offset are constants at most call sites,
# and Numba would otherwise compile this once per constant
@njit("void(f8[:, ::1], i8, f8, f8, f8, f8, f8[::1], i8)", cache=True, _nrt=False, python=False)
def mass_weighted_removal(Gm, nrow, v0, v1, mi0, mi2, y, off):
    """``y[off:off+3] -= Minv G^T (G Minv G^T)^-1 v`` for the first ``nrow`` (1 or 2) rows of ``G``.

    ``Minv = diag(mi0, mi0, mi2)``: the smallest mass-weighted change of
    ``q`` (``off = 0``) or ``q'`` (``off = NQ``) that takes ``G x`` to
    ``G x - v``.  With ``v = G q'`` it removes the velocity along the rows
    (a contact's normal velocity, say), with ``v`` the gaps it closes them.
    """
    W00 = mi0 * (Gm[0, 0] * Gm[0, 0] + Gm[0, 1] * Gm[0, 1]) + mi2 * Gm[0, 2] * Gm[0, 2]
    if nrow == 1:
        m0 = v0 / W00
        m1 = 0.0
    else:
        W01 = mi0 * (Gm[0, 0] * Gm[1, 0] + Gm[0, 1] * Gm[1, 1]) + mi2 * Gm[0, 2] * Gm[1, 2]
        W11 = mi0 * (Gm[1, 0] * Gm[1, 0] + Gm[1, 1] * Gm[1, 1]) + mi2 * Gm[1, 2] * Gm[1, 2]
        det = W00 * W11 - W01 * W01
        m0 = (W11 * v0 - W01 * v1) / det
        m1 = (W00 * v1 - W01 * v0) / det
    y[off] -= mi0 * Gm[0, 0] * m0
    y[off + 1] -= mi0 * Gm[0, 1] * m0
    y[off + 2] -= mi2 * Gm[0, 2] * m0
    if nrow == 2:
        y[off] -= mi0 * Gm[1, 0] * m1
        y[off + 1] -= mi0 * Gm[1, 1] * m1
        y[off + 2] -= mi2 * Gm[1, 2] * m1


@njit(cache=True, inline="always", _nrt=False)
def _powers(theta):
    """``theta^1 .. theta^PD_DEGREE``, each from the one before."""
    p1 = theta
    p2 = p1 * theta
    p3 = p2 * theta
    p4 = p3 * theta
    p5 = p4 * theta
    p6 = p5 * theta
    p7 = p6 * theta
    return p1, p2, p3, p4, p5, p6, p7, p7 * theta


@njit(cache=True, inline="always", _nrt=False)
def _dense_weight(Pd, i, p):
    """Row i's weight ``sum_j Pd_ij theta^(j+1)`` from the powers ``p`` of theta (unrolled)."""
    w = Pd[i, 0] * p[0]
    w += Pd[i, 1] * p[1]
    w += Pd[i, 2] * p[2]
    w += Pd[i, 3] * p[3]
    w += Pd[i, 4] * p[4]
    w += Pd[i, 5] * p[5]
    w += Pd[i, 6] * p[6]
    w += Pd[i, 7] * p[7]
    return w


@njit(cache=True, inline="always", _nrt=False)
def _add_stage(out, K, i, h, w):
    """``out += h w K_i`` (rows of zero weight skipped)."""
    if w != 0.0:
        hw = h * w
        for m in range(NY):
            out[m] += hw * K[i, m]


@njit(cache=True, _nrt=False, python="apart")
def dense_eval(y0, K, Pd, h, theta, out):
    """Dense output ``y(t0 + theta h) = y0 + h sum_i K_i sum_j Pd_ij theta^(j+1)``.

    ``Pd`` has ``PD_DEGREE`` columns (:func:`pad_dense`): the powers of
    ``theta`` are computed once and each row is summed unrolled.
    """
    ns = Pd.shape[0]
    for m in range(NY):
        out[m] = y0[m]
    p = _powers(theta)
    for i in range(ns):
        _add_stage(out, K, i, h, _dense_weight(Pd, i, p))


@njit(cache=True, _nrt=False, python=False)
def dense_weights(Pd, theta, w):
    """The stages' weights ``w_i = sum_j Pd_ij theta^(j+1)`` of the dense output at ``theta`` (those of :func:`dense_eval`)."""
    p = _powers(theta)
    for i in range(Pd.shape[0]):
        w[i] = _dense_weight(Pd, i, p)


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def dense_at(y0, K, w, h, out):
    """:func:`dense_eval` of the positions and rates with the weights ``w`` of its ``theta`` made
    beforehand (:func:`dense_weights`): the same sums.  The running integrals keep ``y0``'s
    values (an event sample reads the positions and rates alone)."""
    for m in range(NY):
        out[m] = y0[m]
    for i in range(w.shape[0]):
        wi = w[i]
        if wi != 0.0:
            hw = h * wi
            for m in range(2 * NQ):
                out[m] += hw * K[i, m]


@njit(cache=True, _nrt=False, python="apart")
def dense_tilt(y0, K, Pd, h, theta):
    """The tilt and its rate ``(theta, theta')`` of :func:`dense_eval` alone (the same sums,
    for the running maxima, which read nothing else)."""
    ns = Pd.shape[0]
    th = y0[2]
    om = y0[NQ + 2]
    p = _powers(theta)
    for i in range(ns):
        w = _dense_weight(Pd, i, p)
        if w != 0.0:
            hw = h * w
            th += hw * K[i, 2]
            om += hw * K[i, NQ + 2]
    return th, om


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def step_state(y0, K, Pd, h, theta, anc, out):
    """The state at ``t0 + theta h`` of a step (into ``out``): :func:`dense_eval`, or for a step rocking
    on a sticking pivot (``anc``, see :func:`_pivot_stages`) the tilt, its rate and the work on the
    dense output (the same sums) and every other coordinate made from them, on the constraints."""
    if anc[AN_KIND] == PIVOT_NONE:
        dense_eval(y0, K, Pd, h, theta, out)
        return
    for m in range(NY):
        out[m] = y0[m]
    th = y0[2]
    om = y0[NQ + 2]
    p = _powers(theta)
    for i in range(Pd.shape[0]):
        w = _dense_weight(Pd, i, p)
        if w != 0.0:
            hw = h * w
            th += hw * K[i, 2]
            om += hw * K[i, NQ + 2]
            out[IW] += hw * K[i, IW]
    pivot_state(anc, th, om, out)


@njit(cache=True, _nrt=False, python=False)
def _event_value(k, t, br, con, P, S, frc, wk, y, g, yd, lam):
    """Event ``k`` at time ``t`` of the bracketed step, on its dense output."""
    h = br.tsub[BR_H]
    step_state(br.y0, br.K, br.Pd, h, (t - br.tsub[BR_T0]) / h, br.anc, y)
    if EV_GAP <= k < EV_GAP + NSITE and con.cs[k - EV_GAP] == OPEN:
        # an impact's gap is geometry alone: no contact forces to solve
        return open_site_event(S, k - EV_GAP, y, con.touch_arm[k - EV_GAP])[1]
    aX, aY = exc_eval(t, frc.kind, frc.par, frc.tab)
    event_values(con.cs, con.sig, con.feat, y, aX, aY, P, S, con.enabled, con.touch_arm, g, yd, lam, wk)
    return g[k]


@njit(cache=True, _nrt=False, python="apart")
def locate_first(br, con, P, S, frc, xtol, stats, sc, y_e):
    """The first event of a bracketed step and the state there (into ``y_e``): ``(k, t_e)``.

    Each crossing event of ``br.mask`` is located by Brent's method on the
    dense output (:func:`~rockslide.integrate.events.brent_propose`); the
    earliest root wins (:func:`~rockslide.integrate.events.first_event`).
    The state at the root is projected onto the constraints; the energy
    check and the running maxima take in the part of the step before it.
    ``sc``: work arrays (:class:`Scratch`).
    """
    roots, bst = sc.roots, sc.bst
    for k in range(NEV):
        roots[k] = math.inf
        if not br.mask[k]:
            continue
        brent_init(bst, br.tsub[BR_TA], br.tsub[BR_TB], br.G[0, k], br.G[1, k])
        for _ in range(BRENT_MAX_ITER):
            done, tk = brent_propose(bst, xtol)
            if done:
                break
            bst[BS_FB] = _event_value(k, tk, br, con, P, S, frc, sc.wk, sc.ytmp, sc.g, sc.yd, sc.lam)
        roots[k] = brent_result(bst)
    k = first_event(roots, br.mask)
    t_e = roots[k]
    t0 = br.tsub[BR_T0]
    h = br.tsub[BR_H]
    step_state(br.y0, br.K, br.Pd, h, (t_e - t0) / h, br.anc, y_e)
    project(con.cs, con.feat, y_e, P, S, sc.wk)
    energy_check(y_e, P, stats)
    partial_step_stats(t0, h, br.y0, br.K, br.Pd, t_e, br.n_sub, stats, bst)
    return k, t_e


@njit(cache=True, _nrt=False, python=False)
def _track_theta(stats, th, t):
    if th > stats[ST_MAX_THETA]:
        stats[ST_MAX_THETA] = th
        stats[ST_T_MAX_THETA] = t


@njit(cache=True, _nrt=False, python=False)
def tilt_peak(t0, h, y0, K, Pd, ta, tb, wa, wb, bst):
    """``(|theta|, t)`` at the turning point (``theta' = 0``) between ``ta`` and ``tb``; ``(-inf, nan)`` if none.

    ``wa``, ``wb``: ``theta'`` at the ends; where it changes sign the turning
    point is located on the dense output (Brent, state in ``bst``), so that
    the largest tilt is the peak itself, not the nearest sample.
    """
    if not (wa * wb < 0.0):
        return -math.inf, math.nan
    # the root of s * theta' with s making the values cross upwards
    sg = 1.0 if wa < 0.0 else -1.0
    brent_init(bst, ta, tb, sg * wa, sg * wb)
    for _ in range(BRENT_MAX_ITER):
        done, tk = brent_propose(bst, PEAK_XTOL)
        if done:
            break
        bst[BS_FB] = sg * dense_tilt(y0, K, Pd, h, (tk - t0) / h)[1]
    tp = brent_result(bst)
    return abs(dense_tilt(y0, K, Pd, h, (tp - t0) / h)[0]), tp


@njit(cache=True, _nrt=False, python="apart")
def track_tilt(t0, h, y0, K, Pd, ta, tb, wa, wb, bst, stats):
    """Add the tilt at a turning point between ``ta`` and ``tb`` (:func:`tilt_peak`) to the running maximum."""
    peak, tp = tilt_peak(t0, h, y0, K, Pd, ta, tb, wa, wb, bst)
    _track_theta(stats, peak, tp)


@njit(cache=True, _nrt=False, python=False)
def partial_step_stats(t0, h, y0, K, Pd, t_e, n_sub, stats, bst):
    """Add the part ``[t0, t_e]`` of an event's step to the running maxima (tilt, with its turning points).

    ``bst`` (8): scratch.
    """
    ta = t0
    wa = y0[NQ + 2]
    for j in range(1, n_sub + 2):
        ts = t0 + (t_e - t0) * j / (n_sub + 1.0)
        th, wb = dense_tilt(y0, K, Pd, h, (ts - t0) / h)
        _track_theta(stats, abs(th), ts)
        track_tilt(t0, h, y0, K, Pd, ta, ts, wa, wb, bst, stats)
        ta = ts
        wa = wb


@njit(cache=True, _nrt=False)
def energy_terms(y, P):
    """Kinetic and potential energy of a state (base frame)."""
    T = 0.5 * P[P_M] * (y[NQ] * y[NQ] + y[NQ + 1] * y[NQ + 1]) + 0.5 * P[P_I] * y[NQ + 2] * y[NQ + 2]
    return T, P[P_M] * P[P_G] * y[1]


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def energy_check(y, P, stats):
    """Track the energy balance ``T + V - W + D_f + D_i = E_0`` (MODEL.md section 8)."""
    T, V = energy_terms(y, P)
    dev = abs(T + V - y[IW] + y[IDF] + y[IDI] - stats[ST_E0])
    stats[ST_EDEV] = max(stats[ST_EDEV], dev)
    stats[ST_ESCALE] = max(stats[ST_ESCALE], T, abs(V - stats[ST_V0]), abs(y[IW]))


# explicit types: a constant argument would compile it once per value
@njit("void(f8[::1], i8, f8, f8)", cache=True, _nrt=False, python=False)
def _track(stats, slot, value, t):
    if value > stats[slot]:
        stats[slot] = value
        stats[slot + 1] = t


@njit(cache=True, _nrt=False, python="apart")
def record_row(buf, pos, t, y, cs, sig, feat):
    """Append the row ``[t, y, cs, sig, feat]`` to the recorder's buffer."""
    n = int(pos[REC_N])
    buf[n, 0] = t
    for m in range(NY):
        buf[n, 1 + m] = y[m]
    for k in range(NSITE):
        buf[n, COL_CS + k] = cs[k]
        buf[n, COL_SIG + k] = sig[k]
        buf[n, COL_FEAT + k] = feat[k]
    pos[REC_N] = n + 1
    pos[REC_LAST] = t


@njit(cache=True, _nrt=False, python="apart")
def record_until(rec, br, t_e, cs, sig, feat, y):
    """The save times before the event at ``t_e`` in the bracketed step, on its dense output (``y``: scratch)."""
    if rec.save_dt <= 0.0:
        return
    t0 = br.tsub[BR_T0]
    h = br.tsub[BR_H]
    ts = rec.pos[REC_LAST] + rec.save_dt
    while ts < t_e:
        step_state(br.y0, br.K, br.Pd, h, (ts - t0) / h, br.anc, y)
        record_row(rec.buf, rec.pos, ts, y, cs, sig, feat)
        ts = rec.pos[REC_LAST] + rec.save_dt


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def _stages(i0, i1, t, h, y, K, A, c, cs, sig, feat, P, S, frc, ytmp, yd, lam, wk):
    """Stages ``i0 .. i1 - 1`` of a step from ``(t, y)`` into ``K``."""
    for i in range(i0, i1):
        # stage by stage over the contiguous rows of K (the sums per component keep their
        # order); the running integrals (after the positions and rates) enter no rate, so
        # their stage values are not formed
        for m in range(2 * NQ):
            ytmp[m] = y[m]
        for j in range(i):
            a = h * A[i, j]
            if a != 0.0:
                for m in range(2 * NQ):
                    ytmp[m] += a * K[j, m]
        aX, aY = exc_eval(t + c[i] * h, frc.kind, frc.par, frc.tab)
        accelerations(cs, sig, feat, ytmp, aX, aY, P, S, yd, lam, wk)
        for m in range(NY):
            K[i, m] = yd[m]


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def error_norm(K, e, e3, n_step, y, ynew, h, atol, rtol, em, em3):
    """The scaled error of a step from ``y`` to ``ynew`` (accepted at 1 or less).

    RMS of the estimate ``h sum_i e_i K_i`` scaled by ``atol + rtol max(|y|, |ynew|)``;
    with a second estimate ``e3`` (not all zero), DOP853's combination
    ``err5^2 / sqrt(err5^2 + 0.01 err3^2)`` (equal to err5 without it).
    ``em``, ``em3``: scratch.
    """
    for m in range(NERR):
        em[m] = 0.0
        em3[m] = 0.0
    for i in range(n_step):
        ei = e[i]
        e3i = e3[i]
        for m in range(NERR):
            em[m] += ei * K[i, m]
            em3[m] += e3i * K[i, m]
    return _scaled_norm(em, em3, y, ynew, h, atol, rtol)


@njit(cache=True, inline="always", _nrt=False)
def _scaled_norm(em, em3, y, ynew, h, atol, rtol):
    """:func:`error_norm` from the estimates ``em``, ``em3`` (per unit step) of the positions and rates."""
    err5 = 0.0
    err3 = 0.0
    for m in range(NERR):
        scale = atol + rtol * max(abs(y[m]), abs(ynew[m]))
        r = h * em[m] / scale
        r3 = h * em3[m] / scale
        err5 += r * r
        err3 += r3 * r3
    if err3 == 0.0:
        return math.sqrt(err5 / ERR_DIM)
    return err5 / math.sqrt((err5 + 0.01 * err3) * ERR_DIM)


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def pivot_error_norm(K, e, e3, n_step, y, ynew, h, atol, rtol, anc, em, em3):
    """:func:`error_norm` of a step rocking on a sticking pivot (:func:`_pivot_stages`): the estimates
    of the tilt and its rate, and those they make of the other coordinates, functions of the tilt
    (:func:`~rockslide.dynamics.pivot.coordinate_errors`)."""
    e_th = e_om = e3_th = e3_om = 0.0
    for i in range(n_step):
        e_th += e[i] * K[i, 2]
        e_om += e[i] * K[i, NQ + 2]
        e3_th += e3[i] * K[i, 2]
        e3_om += e3[i] * K[i, NQ + 2]
    coordinate_errors(anc, ynew[2], ynew[NQ + 2], e_th, e_om, e3_th, e3_om, em, em3)
    return _scaled_norm(em, em3, y, ynew, h, atol, rtol)


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def _pivot_stages(i0, i1, t, h, y, K, A, c, anc, frc):
    """Stages ``i0 .. i1 - 1`` of a step rocking on a sticking pivot (:mod:`rockslide.dynamics.pivot`).

    Only the tilt and its rate are summed, as :func:`_stages` sums them:
    every other coordinate is a function of the tilt (``anc``: what stays
    while the pivot sticks), made where a state is needed (:func:`step_state`,
    :func:`_pivot_dense`).  Each stage's ``theta'``, ``theta''`` and work rate
    go into ``K``; nothing else of its row is read.
    """
    for i in range(i0, i1):
        th = y[2]
        om = y[NQ + 2]
        for j in range(i):
            a = h * A[i, j]
            if a != 0.0:
                th += a * K[j, 2]
                om += a * K[j, NQ + 2]
        aX, aY = exc_eval(t + c[i] * h, frc.kind, frc.par, frc.tab)
        thdd, w_rate = tilt_rates(anc, th, om, aX, aY)
        K[i, 2] = om
        K[i, NQ + 2] = thdd
        K[i, IW] = w_rate


@njit(cache=True, _nrt=False, forceinline=True, python=False)
def _pivot_dense(y, K, w, h, anc, out):
    """:func:`dense_at` of a pivot step: the tilt and its rate summed as there, the rest from them."""
    for m in range(NY):
        out[m] = y[m]
    th = y[2]
    om = y[NQ + 2]
    for i in range(w.shape[0]):
        wi = w[i]
        if wi != 0.0:
            hw = h * wi
            th += hw * K[i, 2]
            om += hw * K[i, NQ + 2]
    pivot_state(anc, th, om, out)


@njit(cache=True, _nrt=False, python="apart")
def restart_step(h_first, h_event, cs_before, cs_after, y_event, y):
    """The step to give :func:`advance` after a switch at an event in a step the control proposed as ``h_event``.

    A switch that keeps the body rocking on the same pivot and leaves its
    velocities as they were (a slip onset or end, the pivot passing from
    its face to a corner or back, the rocking and static-limit marks, a
    pull logged) changes no time scale of the motion:
    it goes on with the step it had.  Any other (an impact, an uplift, a
    landing, free flight) starts a new state with ``-h_first`` (see
    :func:`advance`).  ``y_event``, ``y``: the state before and after the switch.
    """
    pivot = mode_of(cs_before)[1]
    if pivot < 0 or mode_of(cs_after)[1] != pivot:
        return -h_first
    for m in range(NQ, NQ + 3):
        # (the new state's projection moves them by round-off; an impact changes them)
        if abs(y[m] - y_event[m]) > SMOOTH_SWITCH_DV * (1.0 + abs(y_event[m])):
            return -h_first
    return h_event


@njit(cache=True, inline="always", _nrt=False)
def _events_at(ts, ys, cs, sig, feat, P, S, frc, con, sc):
    """:func:`~rockslide.integrate.events.event_values` at ``(ts, ys)`` into ``sc.g`` (rates in ``sc.yd``,
    forces in ``sc.lam``); returns the invariants.  Rocking on a sticking pivot (``con.anc``) the rates
    and the force are those of :mod:`rockslide.dynamics.pivot`, and of the rates only the parts a
    pivot step reads (the tilt's, the work's)."""
    aX, aY = exc_eval(ts, frc.kind, frc.par, frc.tab)
    anc = con.anc
    if anc[AN_KIND] == PIVOT_NONE:
        return event_values(cs, sig, feat, ys, aX, aY, P, S, con.enabled, con.touch_arm, sc.g, sc.yd, sc.lam, sc.wk)
    thdd, w_rate, lam_n, lam_t, lever = pivot_forces(anc, ys[2], ys[NQ + 2], aX, aY)
    k = int(anc[AN_SITE])
    lam = sc.lam
    lam[0, 0] = lam[0, 1] = lam[1, 0] = lam[1, 1] = 0.0
    lam[k, 0] = lam_n
    lam[k, 1] = lam_t
    keep_lever(sc.wk, k, lever)
    sc.yd[2] = ys[NQ + 2]
    sc.yd[NQ + 2] = thdd
    sc.yd[IW] = w_rate
    return events_of(cs, sig, feat, ys, aX, aY, P, S, con.enabled, con.touch_arm, sc.g, lam, sc.wk)


@njit(cache=True, inline="always", _nrt=False)
def _sample(j, ts, ys, cs, sig, feat, P, S, frc, con, sc):
    """Event sample ``j`` of a step, at ``(ts, ys)``: the event values in ``sc.G[j]``, ``|theta|``,
    ``theta'`` and the invariants in ``sc.ths``, ``sc.oms``, ``sc.inv``; the rates there in ``sc.yd``."""
    g = sc.g
    pen, pull, cone = _events_at(ts, ys, cs, sig, feat, P, S, frc, con, sc)
    sc.ths[j] = abs(ys[2])
    sc.oms[j] = ys[NQ + 2]
    sc.inv[j, 0] = pen
    sc.inv[j, 1] = pull
    sc.inv[j, 2] = cone
    for k in range(NEV):
        sc.G[j, k] = g[k]


@njit(cache=True, _nrt=False, python="apart")
def advance(y, t, t_end, h, con, P, S, frc, tab, ctl, rec, br, sc):
    """Step the contact state ``con`` from ``(t, y)`` towards ``t_end``.

    Bundles: ``con`` the contact state and its event switches
    (:class:`Contact`), ``frc`` the excitation (:class:`Forcing`), ``tab``
    the tableau (:class:`Tableau`), ``ctl`` the step control
    (:class:`Control`), ``rec`` the recorder (:class:`Recorder`), ``br``
    the event bracket filled on an event (:class:`Bracket`), ``sc`` its work
    arrays (:class:`Scratch`).

    Accepted steps end with a projected state; one row ``[t, y, cs, sig,
    feat]`` is written to ``rec.buf`` per accepted step at most every
    ``rec.save_dt`` (``save_dt < 0``: none).  ``h < 0`` asks for the first
    step after a switch: at most ``-h``, and short enough to see the next
    switch (see the code).  Returns ``(code, t, h)``;
    ``code == PAUSED``: the step budget ``ctl.budget[0]`` is spent (call again to go on);
    with ``code == EVENT`` the step in ``br`` holds a crossing between its
    samples ``br.tsub[BR_TA]`` and ``br.tsub[BR_TB]``.  ``y`` is updated and
    ``con.armed`` set: an event is armed where its value at the start is
    negative, and later once a sample of it is; ``con.touch_arm``: see
    :func:`~rockslide.integrate.events.arm_touching`.  No step spans a time
    of ``frc.breaks`` (where the excitation is not smooth);
    ``frc.i_break[0]`` is the index of the next one.
    """
    A, b, c, e, e3, Pd, n_step = tab.A, tab.b, tab.c, tab.e, tab.e3, tab.Pd, tab.n_step
    cs, sig, feat, enabled, armed = con.cs, con.sig, con.feat, con.enabled, con.armed
    buf, stats, pos = rec.buf, rec.stats, rec.pos
    breaks, i_break = frc.breaks, frc.i_break
    n_sub = ctl.n_sub
    expo = 1.0 / (ctl.error_order + 1.0)
    ns = b.shape[0]
    K, ytmp, ynew, yd, yd_end, lam, g = sc.K, sc.ytmp, sc.ynew, sc.yd, sc.yd_end, sc.lam, sc.g
    G, ths, oms, inv, bst, wk = sc.G, sc.ths, sc.oms, sc.inv, sc.bst, sc.wk
    arm_scratch, mask, g_start, inv_start, k0, em, em3 = sc.arm, sc.mask, sc.g_start, sc.inv_start, sc.k0, sc.em, sc.em3
    nsamp = n_sub + 2
    # rocking on a sticking pivot of the usual pairs: one degree of freedom (dynamics.pivot),
    # anchored at the state's start (on its constraints: every step's state is made from it);
    # a run that paused goes on from its anchor, so that a pause changes nothing
    pair = pivot_kind(cs, feat, S)
    anc = con.anc
    if pair != PIVOT_NONE:
        kp = mode_of(cs)[1]
        if not (anc[AN_KIND] == pair and anc[AN_SITE] == kp and made_from(anc, y, ytmp)):
            anchor(pair, kp, S[kp, feat[kp]], y, P, anc)
    anc[AN_KIND] = pair
    # the energy balance and the event values at the start (the state after a switch), by the
    # general solve, as the switch that chose this state judged it (an event it found not yet
    # due is armed again); a pivot's steps take the rates of its own equation from the start
    energy_check(y, P, stats)
    aX, aY = exc_eval(t, frc.kind, frc.par, frc.tab)
    pen, pull, cone = event_values(cs, sig, feat, y, aX, aY, P, S, enabled, con.touch_arm, g, yd, lam, wk)
    if pair != PIVOT_NONE:
        yd[NQ + 2], yd[IW] = tilt_rates(anc, y[2], y[NQ + 2], aX, aY)
    # a bilateral pivot pulling from the state's first instant: its lam_n event never
    # crosses, so the start is noted here
    if math.isnan(stats[ST_T_PULLED]):
        for k in range(NSITE):
            if cs[k] != OPEN and g[EV_LAMN + k] > 0.0 and holds_pull(P, cs, feat, k):
                stats[ST_T_PULLED] = t
    # an event is armed once its value is seen strictly negative: here at the start
    for k in range(NEV):
        armed[k] = enabled[k] and g[k] < 0.0
    arm_touching(cs, con.touch_arm, g, armed)
    for k in range(NEV):
        g_start[k] = g[k]
    inv_start[0] = pen
    inv_start[1] = pull
    inv_start[2] = cone
    # the event functions need the rates of the state they test: those at a
    # step's end are the first stage of the next step (explicit RK: c[0] = 0)
    for m in range(NY):
        k0[m] = yd[m]
    # the seated body rests on the base: its rates are zero (accelerations), and so are
    # the stages; a step is its event samples alone, with the same values as the sums give
    seated = mode_of(cs)[0] == SEATED
    if seated:
        for i in range(ns):
            for m in range(NY):
                K[i, m] = 0.0
    if h < 0.0:
        # the first step after a switch.  Rocking on a pivot: after an impact the
        # released site comes down again within about 2 |theta'| / |theta''|; a
        # step of a quarter of that lets the sign test see the gap open before it
        # closes, and is the step the motion's own time scale allows (the error
        # control shortens it if not).  Otherwise (seated, sliding, free flight,
        # a pivot at rest) at most -h, the solver's first step.
        h = -h
        _, pivot = mode_of(cs)
        w = abs(y[NQ + 2])
        a = abs(yd[NQ + 2])
        if pivot >= 0 and w > 0.0 and a > 0.0:
            h = max(RESTART_FRACTION * w / a, RESTART_H_MIN)
    while True:
        if t >= t_end:
            return REACHED_END, t, h
        if stats[ST_STEPS] + stats[ST_REJECTED] >= ctl.budget[0]:
            return PAUSED, t, h
        h = min(h, ctl.max_step)
        if ctl.adaptive and rec.save_dt > 0.0:
            # a step (stretched onto an end at most) spans no more save times than the buffer holds
            h = min(h, (buf.shape[0] - 3) * rec.save_dt / STEP_STRETCH)
        last = False
        h_free = -1.0  # the proposed step, kept when a step is cut at a breakpoint
        nb = breaks.shape[0]
        while i_break[0] < nb and breaks[i_break[0]] <= t + BREAK_TOL:
            i_break[0] += 1
        if t + STEP_STRETCH * h >= t_end:
            h = t_end - t
            last = True
        elif i_break[0] < nb and t + STEP_STRETCH * h >= breaks[i_break[0]]:
            h_free = h
            h = breaks[i_break[0]] - t
        # room for the rows of this step: its end, and with save_dt > 0 one per save time in it
        room = 1.0 if rec.save_dt <= 0.0 else 2.0 + math.ceil(h / rec.save_dt)
        if pos[REC_N] + room > buf.shape[0]:
            return BUFFER_FULL, t, max(h, h_free)
        if seated:
            for m in range(NY):
                ynew[m] = y[m]
            fac = FAC_MAX if ctl.adaptive else 1.0
        else:
            # stages
            for m in range(NY):
                K[0, m] = k0[m]
            # (np.int64: a literal 1 would compile _stages a second time)
            if pair != PIVOT_NONE:
                _pivot_stages(np.int64(1), n_step, t, h, y, K, A, c, anc, frc)
                for m in range(NY):
                    ynew[m] = y[m]
                th = y[2]
                om = y[NQ + 2]
                for i in range(n_step):
                    hb = h * b[i]
                    th += hb * K[i, 2]
                    om += hb * K[i, NQ + 2]
                    ynew[IW] += hb * K[i, IW]
                pivot_state(anc, th, om, ynew)
            else:
                _stages(np.int64(1), n_step, t, h, y, K, A, c, cs, sig, feat, P, S, frc, ytmp, yd, lam, wk)
                for m in range(NY):
                    ynew[m] = y[m]
                for i in range(n_step):
                    hb = h * b[i]
                    for m in range(NY):
                        ynew[m] += hb * K[i, m]
            ok = True
            for m in range(NY):
                if not math.isfinite(ynew[m]):
                    ok = False
            if ctl.adaptive:
                if pair != PIVOT_NONE:
                    err = pivot_error_norm(K, e, e3, n_step, y, ynew, h, ctl.atol, ctl.rtol, anc, em, em3)
                else:
                    err = error_norm(K, e, e3, n_step, y, ynew, h, ctl.atol, ctl.rtol, em, em3)
                if not ok or not math.isfinite(err):
                    err = ERR_FAILED
                if err > 1.0:
                    stats[ST_REJECTED] += 1.0
                    h *= max(FAC_MIN, SAFETY * err ** (-expo))
                    if h < ctl.h_min:
                        return STEP_FAILED, t, h
                    continue
                fac = FAC_MAX if err == 0.0 else min(FAC_MAX, max(FAC_MIN, SAFETY * err ** (-expo)))
            else:
                if not ok:
                    return STEP_FAILED, t, h
                fac = 1.0
        tn = t + h
        # (a pivot step's state is made on the constraints: nothing to project)
        res = project(cs, feat, ynew, P, S, wk) if pair == PIVOT_NONE else 0.0
        # event samples: start, n_sub interior points on the dense output, end.  The end's
        # first: its rates (at the projected state) are the next step's first stage and, with
        # tab.fsal, the dense output's stage at the end, which the other dense stages read
        for k in range(NEV):
            G[0, k] = g_start[k]
        ths[0] = abs(y[2])
        oms[0] = y[NQ + 2]
        for j in range(3):
            inv[0, j] = inv_start[j]
        _sample(nsamp - 1, tn, ynew, cs, sig, feat, P, S, frc, con, sc)
        for m in range(NY):
            yd_end[m] = yd[m]
        if not seated:
            i_dense = n_step
            if tab.fsal:
                for m in range(NY):
                    K[n_step, m] = yd_end[m]
                i_dense = n_step + 1
            if pair != PIVOT_NONE:
                _pivot_stages(i_dense, ns, t, h, y, K, A, c, anc, frc)
            else:
                _stages(i_dense, ns, t, h, y, K, A, c, cs, sig, feat, P, S, frc, ytmp, yd, lam, wk)
        for j in range(1, nsamp - 1):
            th = j / (n_sub + 1.0)
            if seated:
                for m in range(NY):
                    ytmp[m] = y[m]
            elif pair != PIVOT_NONE:
                _pivot_dense(y, K, sc.wsub[j - 1], h, anc, ytmp)
            else:
                dense_at(y, K, sc.wsub[j - 1], h, ytmp)
            _sample(j, t + th * h, ytmp, cs, sig, feat, P, S, frc, con, sc)
        jc = first_crossing_into(G, armed, arm_scratch, mask)
        if jc >= 0:
            for m in range(NY):
                br.y0[m] = y[m]
            for i in range(ns):
                for m in range(NY):
                    br.K[i, m] = K[i, m]
            for k in range(NEV):
                br.mask[k] = mask[k]
                br.G[0, k] = G[jc, k]
                br.G[1, k] = G[jc + 1, k]
            for m in range(AN_WIDTH):
                br.anc[m] = anc[m]
            br.tsub[BR_TA] = t + h * jc / (n_sub + 1.0)
            br.tsub[BR_TB] = tn if jc + 1 == nsamp - 1 else t + h * (jc + 1.0) / (n_sub + 1.0)
            br.tsub[BR_T0] = t
            br.tsub[BR_H] = h
            br.tsub[BR_H_PROPOSED] = max(h, h_free)
            return EVENT, t, h
        # commit the step
        for j in range(1, nsamp):
            for k in range(NEV):
                if G[j, k] < 0.0:
                    armed[k] = True
        # the running maxima: each one's largest value over the step's samples (and, for the
        # tilt, its turning points), taken in time order so that it keeps the first time the
        # value is reached, as one update per step would by sample
        b_th = b_pen = b_pull = b_cone = -math.inf
        t_th = t_pen = t_pull = t_cone = t
        for j in range(nsamp):
            ts = t + h * j / (n_sub + 1.0)
            if ths[j] > b_th:
                b_th, t_th = ths[j], ts
            if j > 0 and oms[j - 1] * oms[j] < 0.0:
                peak, tp = tilt_peak(t, h, y, K, Pd, t + h * (j - 1) / (n_sub + 1.0), ts, oms[j - 1], oms[j], bst)
                if peak > b_th:
                    b_th, t_th = peak, tp
            if inv[j, 0] > b_pen:
                b_pen, t_pen = inv[j, 0], ts
            if inv[j, 1] > b_pull:
                b_pull, t_pull = inv[j, 1], ts
            if inv[j, 2] > b_cone:
                b_cone, t_cone = inv[j, 2], ts
        _track_theta(stats, b_th, t_th)
        _track(stats, ST_PEN, b_pen, t_pen)
        _track(stats, ST_PULL, b_pull, t_pull)
        _track(stats, ST_CONE, b_cone, t_cone)
        stats[ST_RESIDUAL] = max(stats[ST_RESIDUAL], res)
        stats[ST_STEPS] += 1.0
        if rec.save_dt > 0.0:
            # the save times within the step, on its dense output
            ts = pos[REC_LAST] + rec.save_dt
            while ts < tn:
                step_state(y, K, Pd, h, (ts - t) / h, anc, ytmp)
                record_row(buf, pos, ts, ytmp, cs, sig, feat)
                ts = pos[REC_LAST] + rec.save_dt
        for m in range(NY):
            y[m] = ynew[m]
        energy_check(y, P, stats)
        for k in range(NEV):
            g_start[k] = G[nsamp - 1, k]
        for j in range(3):
            inv_start[j] = inv[nsamp - 1, j]
        for m in range(NY):
            k0[m] = yd_end[m]
        t = tn
        if rec.save_dt >= 0.0 and (t - pos[REC_LAST] >= rec.save_dt or last):
            record_row(buf, pos, t, y, cs, sig, feat)
        if last:
            t = t_end
        if ctl.adaptive:
            h = max(h * fac, h_free)
        elif h_free > 0.0:
            # a fixed step cut at a breakpoint: the next one is the full step again
            h = h_free
