"""The hybrid loop compiled: integrate, locate, switch, without Python between events.

:func:`run_hybrid` is the compiled twin of the Python loop of
:mod:`rockslide.integrate.hybrid` (``_Run._run_reference``, kept as the
reference and for impact laws written in Python): it steps a contact
state with :func:`~rockslide.integrate.kernel.advance`, locates the first
event with :func:`~rockslide.integrate.kernel.locate_first`, applies it
(a site opens, a face ends, a site closes with an impact by a compiled
law of :mod:`rockslide.contact.impact_kernels`) and chooses the next
consistent state with :func:`~rockslide.integrate.modes.choose_state`.
The rules and their order are those of the Python loop; the docstrings
there give the reasons.

It returns to Python only at the end of a run or when a buffer is full:
the saved rows (:class:`~rockslide.integrate.kernel.Recorder`) or the
event log (:class:`Log`); the loop's own state lives in
:class:`Progress`, so a call after a pause goes on where it stopped.
"""

import math
from typing import NamedTuple

import numpy as np

from .._alloc import F8, I8, empty
from .._jit import njit
from ..contact.geometry import CORNER_HI, CORNER_LO, EXT_HI, EXT_LO, FACE
from ..contact.impact import frame_data
from ..contact.impact_kernels import (
    GAP_CLOSE,
    O_PN,
    O_PT,
    O_REGIME,
    O_SEATED,
    O_V,
    REG_SLIDE,
    V_PLASTIC,
    apply_law,
    contact_row,
    kinetic,
    new_impact_work,
)  # fmt: skip
from ..dynamics.state import FLIGHT, IDI, NQ, NSITE, OPEN, SEATED, SLIDING, SLIP, holds_pull, mode_of, s_index
from . import kernel as kn
from .eventlog import (  # (the event log's kinds and columns, defined there)
    K_CORNER,
    K_FACE,
    K_IMPACT,
    K_LAMN_NEGATIVE,
    K_LIFT_OFF,
    K_OVERTURN,
    K_ROCKING,
    K_SEATED,
    K_SLIDING,
    K_SLIP_END,
    K_SLIP_ONSET,
    K_STATIC_LIMIT,
    K_UPLIFT,
    LG_KIND,
    LG_LOST,
    LG_PN,
    LG_PT,
    LG_REGIME,
    LG_SITE,
    LG_T,
    LG_W_AFTER,
    LG_W_BEFORE,
    _digest_text,
)
from .eventlog import KINDS as KINDS
from .eventlog import LG_WIDTH as LG_WIDTH
from .events import (
    EV_FACE,
    EV_FALL,
    EV_FRIC,
    EV_GAP,
    EV_LAMN,
    EV_OVERTURN,
    EV_ROCKING,
)  # fmt: skip
from .modes import (
    BELOW_BASE,
    CHOSEN,
    approaching_site,
    choose_state,
    new_choose_work,
    rest_on_both,
    site_kinematics,
    stop_normal,
)  # fmt: skip

#: more than STALL_COUNT switches each within STALL_DT seconds of the last: no progress
STALL_DT = 1e-11
STALL_COUNT = 200
#: impacts closer together than this many seconds are a Zeno series
ZENO_WINDOW = 1e-6
ZENO_COUNT = 20

# what run_hybrid returns: the run ended (completed, overturned, failed), paused on a full
# buffer, or paused on a spent budget of steps (``ctl.budget``) or events (``LP_EVENT_BUDGET``)
END_COMPLETED, END_OVERTURNED, END_FAILED, PAUSE_ROWS, PAUSE_LOG, PAUSE_CHECK = range(6)
# why a run failed (Progress.fail[FL_KIND]), with the time, a site and a value
FAIL_STEP, FAIL_STALL, FAIL_BELOW_BASE, FAIL_NONE_CONSISTENT, FAIL_IMPACTS = range(1, 6)
FL_KIND, FL_T, FL_SITE, FL_VALUE = range(4)
# Progress.lp slots
(LP_T, LP_H, LP_SAME, LP_LAST_SWITCH, LP_T_NEG_LAMN, LP_T_STATIC, LP_PULLED, LP_STARTED, LP_EVENTS,
 LP_EVENT_BUDGET) = range(10)  # fmt: skip
N_LP = 10

#: Log.read[0] of a run whose log was emptied in a pause: its rows are not read as it ends
EMPTIED = -2
#: a switch logs fewer rows than this (impacts, transitions): the loop pauses with less room left
LOG_MARGIN = 24
#: rows of a recorder the loop keeps from advance (the two rows saved at each switch)
ROWS_RESERVED = 2

# what a switch leaves
SW_GO, SW_OVERTURNED, SW_FAILED = range(3)


class Settings(NamedTuple):
    """A run's settings: its end, event tolerance, first step and the impact law.

    ``h_first``: the first step of a state (adaptive: at most this, except
    while rocking on a pivot, see ``advance``, and after a switch that goes on
    with its step, see ``kernel.restart_step``); ``law``/``law_par`` and ``plastic``/``plastic_par``: the
    impact law and its plastic version (codes of
    :mod:`~rockslide.contact.impact_kernels`); ``mu``, ``mu0``: friction of
    an impact (infinite in the no-slide model); ``Md``: ``(M, M, I)``.
    """

    duration: float
    xtol: float
    h_first: float
    omega_rest: float
    fall: bool
    slide: bool
    acc_tol: float
    law: int
    law_par: np.ndarray
    plastic: int
    plastic_par: np.ndarray
    mu: float
    mu0: float
    Md: np.ndarray


class SwitchWork(NamedTuple):
    """Work arrays of the switches, made once per call of :func:`run_hybrid` (no switch allocates):
    ``cw`` those of the state choice (:func:`~rockslide.integrate.modes.new_choose_work`),
    ``iw`` those of the impact laws (:func:`~rockslide.contact.impact_kernels.new_impact_work`),
    the frame data ``fr`` of an impact (at the nearest features, ``cw.feat_any``), the velocities
    ``qd`` before it, a contact row ``Nj``, the law's ``out``, and the state before a switch
    (``old_cs``, ``old_sig``, ``old_feat``; ``before_cs``: the site states before an event's whole switch)."""

    cw: tuple
    iw: tuple
    fr: np.ndarray
    qd: np.ndarray
    Nj: np.ndarray
    out: np.ndarray
    old_cs: np.ndarray
    old_sig: np.ndarray
    old_feat: np.ndarray
    before_cs: np.ndarray


@njit(cache=True, inline="always")
def new_switch_work():
    """The :class:`SwitchWork` of one call of :func:`run_hybrid` (see :mod:`rockslide._alloc`)."""
    return SwitchWork(
        new_choose_work(), new_impact_work(), empty((NSITE, 5), F8), empty(3, F8), empty(3, F8), empty(7, F8),
        empty(NSITE, I8), empty(NSITE, F8), empty(NSITE, I8), empty(NSITE, I8),
    )  # fmt: skip


class Log(NamedTuple):
    """Event rows ``buf`` (columns ``LG_*``) and ``pos[0]``, the rows written; and, for a run
    that saves no states (a sweep's), what the loop reads of them as it ends, while they are
    in the processor's caches (:func:`_ended`): their digest ``found`` and ``codes``
    and their events text ``text`` (:func:`~rockslide.integrate.eventlog._digest_text`, with
    the texts of the kinds and sites ``tails`` at ``offsets``), and in ``read`` the rows read,
    the digest's bad row and the text's length (``text`` empty: nothing is read; nor for a run
    whose log was emptied in a pause, ``read[0] == EMPTIED``: it is read afterwards)."""

    buf: np.ndarray
    pos: np.ndarray
    found: np.ndarray
    codes: np.ndarray
    tails: np.ndarray
    offsets: np.ndarray
    text: np.ndarray
    read: np.ndarray


class Progress(NamedTuple):
    """The loop's state between calls: slots ``lp`` (``LP_*``), the state of the
    last event ``y_last``, the last ``ZENO_COUNT`` impact times per site and in
    all (``zt``, rows ``0..NSITE``, ring buffers with counts ``zn``) and, for a
    failed run, ``fail`` (``FL_*``)."""

    lp: np.ndarray
    y_last: np.ndarray
    zt: np.ndarray
    zn: np.ndarray
    fail: np.ndarray


# explicit types: the kind is a constant at every call site (see kernel.mass_weighted_removal)
@njit("i8(f8[:, ::1], f8[::1], f8, i8, i8)", cache=True, _nrt=False, python=False)
def _log(buf, pos, t, kind, site):
    """Append an event row ``(t, kind, site)`` to the log; returns its index."""
    n = int(pos[0])
    buf[n, :] = math.nan
    buf[n, LG_T] = t
    buf[n, LG_KIND] = kind
    buf[n, LG_SITE] = site
    pos[0] = n + 1
    return n


@njit(cache=True, _nrt=False, python=False)
def _ended(code, lg):
    """``code``, the run's end: its event rows read first (see :class:`Log`), if it asks for that."""
    if lg.text.shape[0] > 0 and lg.read[0] != EMPTIED:
        n = int(lg.pos[0])
        bad, length = _digest_text(lg.buf[:n], NSITE, lg.found, lg.codes[:n], lg.tails, lg.offsets, lg.text)
        lg.read[0] = n
        lg.read[1] = bad
        lg.read[2] = length
    return code


@njit(cache=True, _nrt=False, python="apart")
def _save(rec, t, y, con):
    if rec.save_dt >= 0.0:
        kn.record_row(rec.buf, rec.pos, t, y, con.cs, con.sig, con.feat)


@njit("void(f8[::1], f8[::1])", cache=True, _nrt=False, python=False)
def _copy(a, b):
    """``b[:] = a`` (an element loop: the slice assignment's shape check compiles its error messages, slowly)."""
    for m in range(a.shape[0]):
        b[m] = a[m]


@njit(cache=True, inline="always")
def _fail(pr, kind, t, site, value):
    pr.fail[FL_KIND] = kind
    pr.fail[FL_T] = t
    pr.fail[FL_SITE] = site
    pr.fail[FL_VALUE] = value


@njit(cache=True, inline="always")
def _recent(pr, row, t):
    """Whether the last ``ZENO_COUNT`` impacts of ring ``row`` all lie within ``ZENO_WINDOW`` of ``t``."""
    c = pr.zn[row]
    return c >= ZENO_COUNT and t - pr.zt[row, c % ZENO_COUNT] < ZENO_WINDOW


@njit(cache=True, _nrt=False, python=False)
def _impact(j, cs, y, t, P, S, st, pr, lg, ws):
    """Site j closes: the impact law's velocities after into ``y`` (see ``_Run.impact``); ``ws``: :class:`SwitchWork`."""
    fr, qd, Nj, out = ws.fr, ws.qd, ws.Nj, ws.out
    frame_data(S, y[0], y[1], y[2], ws.cw.feat_any, fr)
    _, pivot = mode_of(cs)
    for m in range(3):
        qd[m] = y[NQ + m]
    contact_row(fr, j, False, Nj)
    vn = Nj[0] * qd[0] + Nj[1] * qd[1] + Nj[2] * qd[2]
    if _recent(pr, j, t) or -vn < V_PLASTIC:
        apply_law(st.plastic, st.plastic_par, qd, st.Md, fr, j, pivot, st.mu, st.mu0, out, ws.iw)
    else:
        apply_law(st.law, st.law_par, qd, st.Md, fr, j, pivot, st.mu, st.mu0, out, ws.iw)
    for row in (j, NSITE):
        pr.zt[row, pr.zn[row] % ZENO_COUNT] = t
        pr.zn[row] += 1
    for m in range(3):
        y[NQ + m] = out[O_V + m]
    lost = kinetic(qd, st.Md) - kinetic(y[NQ : NQ + 3], st.Md)
    seated = out[O_SEATED] > 0.5
    slide = out[O_REGIME] == REG_SLIDE
    both = fr[0, 4] <= GAP_CLOSE and fr[1, 4] <= GAP_CLOSE
    if both and (seated or _recent(pr, NSITE, t) or abs(out[O_V + 2]) < st.omega_rest):
        lost += rest_on_both(S, st.Md, y, slide and not seated, ws.cw)
    y[IDI] += lost
    row = lg.buf[_log(lg.buf, lg.pos, t, K_IMPACT, j)]
    row[LG_W_BEFORE] = qd[2]
    row[LG_W_AFTER] = out[O_V + 2]
    row[LG_PN] = out[O_PN]
    row[LG_PT] = out[O_PT]
    row[LG_LOST] = lost
    row[LG_REGIME] = out[O_REGIME]


@njit(cache=True, _nrt=False, python=False)
def _log_transition(lg, t, old_cs, old_sig, cs, sig):
    """Log what changed between two contact states."""
    m_old, p_old = mode_of(old_cs)
    m_new, p_new = mode_of(cs)
    if m_new == SEATED and m_old != SEATED:
        _log(lg.buf, lg.pos, t, K_SEATED, -1)
    if p_new >= 0 and (m_old == SEATED or m_old == SLIDING):
        _log(lg.buf, lg.pos, t, K_UPLIFT, p_new)
    if m_new == SLIDING and m_old != SLIDING:
        _log(lg.buf, lg.pos, t, K_SLIDING, -1)
    if m_new == FLIGHT and m_old != FLIGHT:
        _log(lg.buf, lg.pos, t, K_LIFT_OFF, p_old)
    for k in range(NSITE):
        if cs[k] == SLIP and (old_cs[k] != SLIP or old_sig[k] != sig[k]):
            _log(lg.buf, lg.pos, t, K_SLIP_ONSET, k)


@njit(cache=True, inline="always")
def settle(con, y, t, closing, P, S, frc, st, pr, lg, ws):
    """Apply the impacts that are due, then choose a consistent state (in ``con``).

    ``closing``: the site whose gap event fired (-1: none).  Returns
    ``False`` (with ``pr.fail`` set) where no state is consistent.
    ``ws``: work arrays (:class:`SwitchWork`).
    """
    first = closing  # the site that impacts at any approach speed
    if closing >= 0:
        vn = site_kinematics(S, closing, y, -1)[2]
        if 0.0 <= vn < V_PLASTIC:
            # it touches, leaving too slowly ever to clear the base: it rests on it
            # (and its normal velocity, now zero to round-off, is no approach)
            y[IDI] += stop_normal(S, st.Md, y, closing, ws.cw)
            first = -1
    old_cs, old_sig, old_feat = ws.old_cs, ws.old_sig, ws.old_feat
    for k in range(NSITE):
        old_cs[k] = con.cs[k]
        old_sig[k] = con.sig[k]
        old_feat[k] = con.feat[k]
    resolved = False
    for i in range(2 * NSITE + 2):
        j = approaching_site(S, y, first if i == 0 else -1)
        if j < 0:
            resolved = True
            break
        _impact(j, old_cs, y, t, P, S, st, pr, lg, ws)
    if not resolved:
        _fail(pr, FAIL_IMPACTS, t, -1, 0.0)
        return False
    outcome, k, gap = choose_state(
        y, t, old_cs, old_feat, P, S, frc.kind, frc.par, frc.tab, st.slide, st.acc_tol, con.cs, con.sig, con.feat, ws.cw
    )
    if outcome != CHOSEN:
        _fail(pr, FAIL_BELOW_BASE if outcome == BELOW_BASE else FAIL_NONE_CONSISTENT, t, k, gap)
        return False
    _log_transition(lg, t, old_cs, old_sig, con.cs, con.sig)
    return True


@njit(cache=True, _nrt=False, python=False)
def _next_feature(S, k, f, y):
    """Feature after a face event: from the face to the end corner reached, or back."""
    if f != FACE:
        return FACE
    row = S[k, FACE]
    return CORNER_HI if y[s_index(k)] > 0.5 * (row[EXT_LO] + row[EXT_HI]) else CORNER_LO


@njit(cache=True, inline="always")
def switch(k, con, y, t, P, S, frc, st, pr, lg, ws):
    """Apply event k at ``(t, y)``: the next state in ``con`` and ``y``; ``SW_*`` (``ws``: :class:`SwitchWork`)."""
    _, pivot = mode_of(con.cs)
    if k == EV_FALL or (k == EV_OVERTURN and not st.fall):
        _log(lg.buf, lg.pos, t, K_OVERTURN, pivot)
        return SW_OVERTURNED
    if k == EV_OVERTURN:
        _log(lg.buf, lg.pos, t, K_STATIC_LIMIT, pivot)
        pr.lp[LP_T_STATIC] = t
        con.enabled[EV_OVERTURN] = False
        return SW_GO
    if k == EV_ROCKING:
        _log(lg.buf, lg.pos, t, K_ROCKING, pivot)
        con.enabled[EV_ROCKING] = False
        return SW_GO
    # every other event settles the state, at one call site (one compilation of settle)
    closing = -1
    j = k % NSITE
    if EV_LAMN <= k < EV_LAMN + NSITE:
        if holds_pull(P, con.cs, con.feat, j):
            # the bilateral pivot pulls: logged once, the state goes on
            pr.lp[LP_PULLED] = 1.0
            _log(lg.buf, lg.pos, t, K_LAMN_NEGATIVE, j)
            if math.isnan(pr.lp[LP_T_NEG_LAMN]):
                pr.lp[LP_T_NEG_LAMN] = t
            return SW_GO
    elif EV_FRIC <= k < EV_FRIC + NSITE:
        if con.cs[j] == SLIP:
            _log(lg.buf, lg.pos, t, K_SLIP_END, j)
    elif EV_FACE <= k < EV_FACE + NSITE:
        con.feat[j] = _next_feature(S, j, con.feat[j], y)
        _log(lg.buf, lg.pos, t, K_CORNER if con.feat[j] != FACE else K_FACE, j)
    elif EV_GAP <= k < EV_GAP + NSITE:
        closing = j
    n_impacts = pr.zn[NSITE]
    if not settle(con, y, t, closing, P, S, frc, st, pr, lg, ws):
        return SW_FAILED
    if EV_LAMN <= k < EV_LAMN + NSITE and con.cs[j] == OPEN:
        # lam_n went negative (not merely to zero where a sliding state takes over)
        if math.isnan(pr.lp[LP_T_NEG_LAMN]):
            pr.lp[LP_T_NEG_LAMN] = t
    if closing >= 0:
        # touched without approaching (a grazing contact left open): its
        # gap event waits until the gap is seen open again
        con.touch_arm[j] = pr.zn[NSITE] > n_impacts or con.cs[j] != OPEN
    return SW_GO


@njit(cache=True, _nrt=False, python=False)
def _set_enabled(con, P, pulled):
    """A pulled bilateral pivot is logged once: its lam_n events are then off."""
    _, pivot = mode_of(con.cs)
    off = pivot >= 0 and holds_pull(P, con.cs, con.feat, pivot) and pulled
    for k in range(NSITE):
        con.enabled[EV_LAMN + k] = not off


@njit(cache=True, _nrt=False)
def run_hybrid(y, con_t, P, S, frc_t, tab_t, ctl_t, rec_t, rec_step_t, st_t, lg_t, pr_t):
    """Run (or go on with) the hybrid motion from ``(lp[LP_T], y)`` in state ``con``.

    The bundles ``con``, ``frc``, ``tab``, ``ctl``, ``rec``, ``rec_step``,
    ``st`` (:class:`Settings`), ``lg`` and ``pr`` come as plain tuples of
    their fields (``tuple(bundle)``) and are made named tuples again here:
    Numba's dispatcher reads the types of a plain tuple in a third of a
    named tuple's time: a call takes some 6 microseconds against 17.
    ``rec_step``: the recorder ``advance`` writes to, the same rows as
    ``rec`` less ``ROWS_RESERVED``.  Returns ``END_*`` or ``PAUSE_*``;
    after a pause, empty the buffer (or check the guards and raise the
    budgets) and call again with the same arguments.  Compiled without
    reference counting: its calls pass the bundles of arrays as they are.
    """
    con, frc, tab, ctl = kn.Contact(*con_t), kn.Forcing(*frc_t), kn.Tableau(*tab_t), kn.Control(*ctl_t)
    rec, rec_step, st = kn.Recorder(*rec_t), kn.Recorder(*rec_step_t), Settings(*st_t)
    lg, pr = Log(*lg_t), Progress(*pr_t)
    # the work arrays (of the steps, the event bracket and the switches), made here on this
    # call's stack (rockslide._alloc), not passed in, which keeps a call short; nothing the
    # loop calls allocates
    br = kn.new_bracket(tab, ctl.n_sub)
    sc = kn.new_scratch(tab, ctl.n_sub)
    ws = new_switch_work()
    lp = pr.lp
    t = lp[LP_T]
    h = lp[LP_H]
    if lp[LP_STARTED] == 0.0:
        # (np.int64: a literal -1 would compile settle a second time)
        if not settle(con, y, t, np.int64(-1), P, S, frc, st, pr, lg, ws):
            return _ended(END_FAILED, lg)
        h = -st.h_first if ctl.adaptive else st.h_first
        _save(rec, t, y, con)
        lp[LP_STARTED] = 1.0
    while True:
        if lg.pos[0] + LOG_MARGIN > lg.buf.shape[0]:
            lp[LP_T] = t
            lp[LP_H] = h
            lg.read[0] = EMPTIED  # (the rows read at the end would be the last ones only)
            return PAUSE_LOG
        if lp[LP_EVENTS] >= lp[LP_EVENT_BUDGET]:
            _copy(y, pr.y_last)
            lp[LP_T] = t
            lp[LP_H] = h
            return PAUSE_CHECK
        _set_enabled(con, P, lp[LP_PULLED] > 0.5)
        code, t, h = kn.advance(y, t, st.duration, h, con, P, S, frc, tab, ctl, rec_step, br, sc)
        lp[LP_T] = t
        lp[LP_H] = h
        if code == kn.REACHED_END:
            _copy(y, pr.y_last)
            return _ended(END_COMPLETED, lg)
        if code == kn.BUFFER_FULL:
            return PAUSE_ROWS
        if code == kn.PAUSED:
            _copy(y, pr.y_last)
            return PAUSE_CHECK
        if code == kn.STEP_FAILED:
            _copy(y, pr.y_last)
            mode, _ = mode_of(con.cs)
            _fail(pr, FAIL_STEP, t, -1, mode)
            return _ended(END_FAILED, lg)
        y_e = pr.y_last
        k, t_e = kn.locate_first(br, con, P, S, frc, st.xtol, rec.stats, sc, y_e)
        lp[LP_EVENTS] += 1.0
        t = t_e
        lp[LP_T] = t
        kn.record_until(rec, br, t_e, con.cs, con.sig, con.feat, y)
        _save(rec, t_e, y_e, con)
        # guard against switches that never let time advance
        lp[LP_SAME] = lp[LP_SAME] + 1.0 if t_e - lp[LP_LAST_SWITCH] <= STALL_DT else 0.0
        lp[LP_LAST_SWITCH] = t_e
        if lp[LP_SAME] > STALL_COUNT:
            _fail(pr, FAIL_STALL, t_e, -1, 0.0)
            return _ended(END_FAILED, lg)
        _copy(y_e, y)
        for j in range(NSITE):
            ws.before_cs[j] = con.cs[j]
        sw = switch(k, con, y, t_e, P, S, frc, st, pr, lg, ws)
        if sw == SW_OVERTURNED:
            return _ended(END_OVERTURNED, lg)
        if sw == SW_FAILED:
            return _ended(END_FAILED, lg)
        if not (EV_GAP <= k < EV_GAP + NSITE):
            con.touch_arm[:] = True
        _save(rec, t_e, y, con)
        if ctl.adaptive:
            h = kn.restart_step(st.h_first, br.tsub[kn.BR_H_PROPOSED], ws.before_cs, con.cs, y_e, y)
        lp[LP_H] = h


class Chunk(NamedTuple):
    """A chunk of runs of one model and options, run by :func:`run_chunk` in the arrays of one run.

    The run's written arrays are three blocks ``fb``, ``ib``, ``bb`` (float, integer and
    boolean: see ``hybrid._WRITTEN``), and ``f0``, ``i0``, ``b0`` what its start left in
    them.  Run ``i`` has the excitation parameters ``par[i]`` (its ``Forcing.par``), the
    largest step ``max_step[i]`` (its ``Control.max_step``) and, as every run, the step
    budget ``budget`` at its start.  ``pos``: the next run (``CH_NEXT``), the event rows
    and text bytes kept (``CH_ROWS``, ``CH_TEXT``) in the buffers ``rows``, ``codes`` and
    ``text`` (which a few runs' full logs fill: see ``CHUNK_FULL``).  What a run that ended leaves:
    its end ``code[i]``; its blocks as they ended, ``f_out[i]`` and ``i_out[i]``; its
    event rows ``rows[row_at[i]:row_at[i + 1]]`` with their ``codes``, their digest
    ``found[i]`` and their events text ``text[text_at[i]:text_at[i + 1]]`` (see :class:`Log`;
    ``row_at`` and ``text_at`` have a slot more than the runs).
    """

    fb: np.ndarray
    ib: np.ndarray
    bb: np.ndarray
    f0: np.ndarray
    i0: np.ndarray
    b0: np.ndarray
    par: np.ndarray
    max_step: np.ndarray
    budget: float
    pos: np.ndarray
    code: np.ndarray
    f_out: np.ndarray
    i_out: np.ndarray
    rows: np.ndarray
    codes: np.ndarray
    row_at: np.ndarray
    found: np.ndarray
    text: np.ndarray
    text_at: np.ndarray


# Chunk.pos slots
CH_NEXT, CH_ROWS, CH_TEXT = range(3)
#: what run_chunk returns when its buffers may not hold the next run's log: read the runs ended
#: (``pos[CH_NEXT]`` on), empty the buffers (``pos[CH_ROWS] = pos[CH_TEXT] = 0``), call again
CHUNK_FULL = 6


@njit(cache=True, inline="always")
def _put(src, dst):
    """``dst[:] = src`` for 1-D arrays of one length (an element loop, as :func:`_copy`)."""
    for m in range(src.shape[0]):
        dst[m] = src[m]


@njit(cache=True, _nrt=False)
def run_chunk(y, con_t, P, S, frc_t, tab_t, ctl_t, rec_t, rec_step_t, st_t, lg_t, pr_t, ch_t):
    """Run the runs ``pos[CH_NEXT]..`` of a chunk (:class:`Chunk`) one after the other, each from
    the run's start, with its own excitation, in the arrays of one run (its bundles as
    :func:`run_hybrid` takes them); returns ``END_COMPLETED`` when all have ended, the code of
    the run ``pos[CH_NEXT]`` that paused (its rows, log or guards need Python: the caller's
    loop goes on with it where it stopped, then the caller with the next run), or
    ``CHUNK_FULL`` before a run whose log the buffers may not hold.

    A run starts as the run's own start does after ``_Run.recycle``: the blocks as its start
    left them, the excitation's parameters and largest step, the step budget; the same
    results to the bit, without a return to Python between the runs.  The chunk keeps what
    a run's row is read from (``code``, ``f_out``, ``i_out``, its event rows, digest and text).
    """
    ch, lg, ctl = Chunk(*ch_t), Log(*lg_t), kn.Control(*ctl_t)
    par = frc_t[1]
    n_runs = ch.code.shape[0]
    for i in range(int(ch.pos[CH_NEXT]), n_runs):
        ch.pos[CH_NEXT] = i
        if ch.pos[CH_ROWS] + lg.buf.shape[0] > ch.rows.shape[0] or ch.pos[CH_TEXT] + lg.text.shape[0] > ch.text.shape[0]:
            return CHUNK_FULL
        ch.row_at[i] = ch.pos[CH_ROWS]
        ch.text_at[i] = ch.pos[CH_TEXT]
        _put(ch.f0, ch.fb)
        _put(ch.i0, ch.ib)
        _put(ch.b0, ch.bb)
        for m in range(par.shape[0]):
            par[m] = ch.par[i, m]
        ctl.budget[0] = ch.budget
        ctl_i = (ctl.adaptive, ctl.rtol, ctl.atol, ch.max_step[i], ctl.h_min, ctl.n_sub, ctl.error_order, ctl.budget)
        code = run_hybrid(y, con_t, P, S, frc_t, tab_t, ctl_i, rec_t, rec_step_t, st_t, lg_t, pr_t)
        if code >= PAUSE_ROWS:
            return code
        ch.code[i] = code
        _put(ch.fb, ch.f_out[i])
        _put(ch.ib, ch.i_out[i])
        n, at = int(lg.pos[0]), int(ch.pos[CH_ROWS])
        for r in range(n):
            ch.codes[at + r] = lg.codes[r]
            for c in range(LG_WIDTH):
                ch.rows[at + r, c] = lg.buf[r, c]
        ch.pos[CH_ROWS] = at + n
        ch.row_at[i + 1] = at + n
        _put(lg.found, ch.found[i])
        length, at = int(lg.read[2]), int(ch.pos[CH_TEXT])
        for b in range(max(length, 0)):
            ch.text[at + b] = lg.text[b]
        ch.pos[CH_TEXT] = at + max(length, 0)
        ch.text_at[i + 1] = ch.pos[CH_TEXT]
    ch.pos[CH_NEXT] = n_runs
    return END_COMPLETED
