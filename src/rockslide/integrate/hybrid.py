"""The hybrid loop: integrate a contact state, locate its first event, switch.

States and switches follow MODEL.md section 4.  :func:`simulate` is the
entry point.  The compiled :func:`~rockslide.integrate.kernel.advance`
steps one contact state until an event function changes sign; the root
is located on the dense output, the event is applied (a site opens, a
face ends, a site closes with an impact), and the next contact state is
chosen so that it is consistent (:mod:`rockslide.integrate.modes`).  The
loop doing this is written twice: compiled in :mod:`rockslide.integrate.loop`
(the default), and here in Python (``engine="python"``), the reference the
tests compare it with and the loop for impact laws written in Python.
"""

from __future__ import annotations

import inspect
import math
import time
from functools import cached_property, partial

import numpy as np

from ..contact.geometry import body_point, closest_contact
from ..contact.impact_kernels import V_PLASTIC
from ..dynamics.pivot import AN_WIDTH
from ..dynamics.state import (
    FLIGHT,
    IDI,
    ISLIP,
    MODE_NAMES,
    NQ,
    NSITE,
    NY,
    OPEN,
    P_SIDE0,
    SEATED,
    SLIDING,
    SLIP,
    holds_pull,
    mode_of,
)  # fmt: skip
from ..errors import ParameterError, check_finite, check_positive
from ..excitation import as_excitation
from . import kernel as kn
from . import loop as lp
from .eventlog import KINDS, EventLog, EventRows, _tails, _text_buffer, log_of
from .events import (
    EV_FACE,
    EV_FALL,
    EV_FRIC,
    EV_GAP,
    EV_LAMN,
    EV_OVERTURN,
    EV_ROCKING,
    EV_SEAT_LIFT,
    EV_SEAT_SLIP,
    EV_UPLIFT,
    NEV,
)  # fmt: skip
from .guards import Guard, fixed_steps
from .loop import STALL_COUNT, STALL_DT, ZENO_COUNT, ZENO_WINDOW
from .modes import BELOW_BASE, NONE_CONSISTENT, PEN_TOL, ContactState, Inconsistent, ModeChooser, failure_message
from .result import Event, Result, build_series, summarize
from .solvers import RK4, Dop853, Dopri5, ExplicitRK

BUF_ROWS = 4096
#: the default spacing of saved states of the adaptive methods (s), from the dense output
SAVE_DT_ADAPTIVE = 5e-3
#: a run keeps at most this many saved states (about 200 MB)
MAX_SAVED_ROWS = 1_000_000
#: rows of the compiled loop's event log (a run of a sweep's chunk whose events fill it is gone on
#: with in Python: see _Run.run_chunk; the paper's maps log at most some 2000 events a run)
LOG_ROWS = 2048
#: invariants of a run: a unilateral contact pulling, or friction beyond its
#: cone, by this fraction of M g (an open site below the base: PEN_TOL)
FORCE_TOL = 1e-8
#: a run whose energy balance is off by more than this (relative to the energy exchanged) failed;
#: ordinary runs stay below 2e-6 (the full study's 46,000 runs)
ENERGY_TOL = 1e-3


ENGINES = ("compiled", "python")

# the events a run enables start as a copy of this (a copy is made in a fraction of the time of a new array)
_ALL_EVENTS = np.ones(NEV, dtype=np.bool_)


def _read_only(*arrays):
    for a in arrays:
        a.flags.writeable = False


#: the seated state at rest, whose arrays the compiled loop's start copies (read-only)
_SEATED = ContactState.seated()
_read_only(_SEATED.cs, _SEATED.sig, _SEATED.feat)
#: the saved states of a run that saved none (a sweep's), read-only
_NO_ROWS = np.zeros((0, kn.ROW_WIDTH))
_read_only(_NO_ROWS)


#: the arrays a run's loop writes, by dtype, laid out in one block each (see _written_arrays):
#: (name, shape); the names are the attributes, or the bundles' fields, they become
_WRITTEN = (
    (np.float64, (("y_run", NY), ("sig", NSITE), ("anchor", AN_WIDTH), ("stats", kn.NSTATS), ("rec_pos", 2),
                  ("lg_pos", 1), ("lp", lp.N_LP), ("y_last", NY), ("zt", (NSITE + 1, ZENO_COUNT)), ("fail", 4))),
    (np.bool_, (("enabled", NEV), ("armed", NEV), ("touch_arm", NSITE))),
    (np.int64, (("i_break", 1), ("cs", NSITE), ("feat", NSITE), ("zn", NSITE + 1), ("lg_read", 3))),
)  # fmt: skip


def _layout(fields) -> tuple[int, tuple[tuple[str, int, int, tuple[int, ...] | None], ...]]:
    """A block's size and its views' ``(name, start, end, shape)`` (``None``: one dimension)."""
    out, at = [], 0
    for name, shape in fields:
        n = math.prod(shape) if isinstance(shape, tuple) else shape
        out.append((name, at, at + n, shape if isinstance(shape, tuple) else None))
        at += n
    return at, tuple(out)


_WRITTEN_LAYOUT = tuple((dtype, *_layout(fields)) for dtype, fields in _WRITTEN)


def _written_arrays() -> tuple[tuple[np.ndarray, ...], dict[str, np.ndarray]]:
    """A run's written arrays, zeros: its blocks (one per dtype) and their views by name.

    In three blocks so that what a run's start leaves in them is kept, and
    given again when the run is recycled, in three copies (see
    :meth:`_Run.recycle`); the views are C-contiguous, as the kernels take them.
    """
    blocks, views = [], {}
    for dtype, size, fields in _WRITTEN_LAYOUT:
        block = np.zeros(size, dtype=dtype)
        for name, start, end, shape in fields:
            views[name] = block[start:end] if shape is None else block[start:end].reshape(shape)
        blocks.append(block)
    return tuple(blocks), views


#: where each written array lies in its block: name -> (block, start, end)
_FIELDS = {name: (b, start, end) for b, (_, _, fields) in enumerate(_WRITTEN_LAYOUT) for name, start, end, _ in fields}


def _field(name: str) -> slice:
    """The slice of the written array ``name`` in its block (a view's columns in :class:`loop.Chunk`'s ``f_out``, ``i_out``)."""
    _, start, end = _FIELDS[name]
    return slice(start, end)


#: the event logs a run's chunks keep at most (full ones; see _Run._chunk)
CHUNK_LOGS = 4


#: the event rows of a run that logged none
_NO_EVENT_ROWS = np.zeros((0, lp.LG_WIDTH))
_read_only(_NO_EVENT_ROWS)
#: the arrays of a Log whose rows the loop does not read as it ends (empty; of the types it reads)
_NOT_READ = (np.empty(0), np.empty(0, dtype=np.int64), np.empty(0, dtype=np.uint8), np.empty(0, dtype=np.int64),
             np.empty(0, dtype=np.uint8))  # fmt: skip


def _completed():
    return "The run reached its end time."


def _overturned(t):
    return f"The body overturned at t = {t:.6f} s."


def _step_failed(t, state_name):
    return f"Step size fell below its floor at t = {t:.9g} s in state {state_name}."


def _stalled(t):
    return f"Switches repeat without time advancing at t = {t:.9g} s."


def _unresolved(t):
    return f"Impacts do not resolve at t = {t:.9g} s."


#: the compiled loop's settings kept per model (one per duration, event tolerance, first step, rest speed)
SETTINGS_KEPT = 16


def _settings(run: _Run) -> lp.Settings:
    """The compiled loop's :class:`~rockslide.integrate.loop.Settings` of a run.

    Made once per model and run parameters, and kept on the model (models
    are immutable, and the compiled loop only reads them): a sweep's runs
    differ in their excitation alone.
    """
    model, h_first = run.model, run.solver.first_step()
    cache = model.__dict__.setdefault("_loop_settings", {})
    key = (run.duration, run.xtol, h_first, run.omega_rest)
    settings = cache.get(key)
    if settings is None:
        if len(cache) >= SETTINGS_KEPT:
            cache.clear()  # (a model run with ever new durations, say, keeps a few)
        law, plastic = model.impact.kernel(), model.impact.plastic().kernel()
        mu, mu0 = model.impact_friction
        settings = cache[key] = lp.Settings(
            float(run.duration), float(run.xtol), float(h_first), float(run.omega_rest), bool(run.fall),
            bool(model.slide), float(run.chooser.acc_tol), int(law[0]), np.array(law[1] + (0.0,)), int(plastic[0]),
            np.array(plastic[1] + (0.0,)), float(mu), float(mu0), run.chooser.Mdiag,
        )  # fmt: skip
    return settings


class _Run:
    """Mutable state of one run (kept out of the public API).

    ``engine``: ``"compiled"`` runs the hybrid loop of
    :mod:`rockslide.integrate.loop`; ``"python"`` the loop here, the
    reference (and the one for an impact law written in Python).
    """

    #: the compiled loop's arguments (see _compiled_bundles)
    call_args: tuple

    def __init__(
        self, model, exc, duration, solver, save_dt, rocking_angle, omega_rest, xtol, engine="compiled", exc_pack=None,
        guard: Guard | None = None,
        overturned_start: bool = False,
    ):  # fmt: skip
        self.engine = engine
        #: a tilt beyond the tipping angle is an overturned start (else refused); its pivot site
        self.overturned_start = overturned_start
        self.model = model
        self.site_names = tuple(site.name for site in model.sites)
        self.P, self.S = model.pack(rocking_angle)
        if save_dt > 0.0 and duration / save_dt > MAX_SAVED_ROWS:
            lo = duration / MAX_SAVED_ROWS
            raise ParameterError(
                "save_dt",
                save_dt,
                f"a spacing of at least {lo:.3g} s for {duration:g} s (at most {MAX_SAVED_ROWS} saved states), or < 0 (none)",
            )
        if not solver.adaptive and 0.0 < save_dt < solver.dt * 2.0 / BUF_ROWS:
            # more saved states in one fixed step than the buffer holds
            lo = solver.dt * 2.0 / BUF_ROWS
            raise ParameterError("save_dt", save_dt, f"0 (every step), a spacing of at least {lo:.3g} s, or < 0 (none)")
        self.solver = solver
        self.tab = solver.tableau()
        self.duration = duration
        self.save_dt = save_dt
        self.omega_rest = omega_rest
        self.xtol = xtol
        self.fall = model.overturn == "fall"
        #: the events a run starts with enabled (read-only; each run enables and disables a copy)
        self.enabled0 = _ALL_EVENTS.copy()
        if not model.slide:
            self.enabled0[EV_FRIC : EV_FRIC + NSITE] = False
            self.enabled0[EV_SEAT_SLIP] = False
        if not self.fall:
            self.enabled0[EV_FALL] = False
        _read_only(self.enabled0)
        self.guard = guard if guard is not None else Guard.make(fixed_steps=fixed_steps(duration, solver.dt))
        exc_pack = exc.pack(duration) if exc_pack is None else exc_pack
        self._check_excitation(exc_pack)
        self._excite(exc, exc_pack)
        self.blocks, self.written = _written_arrays()
        w = self.written
        self.i_break = w["i_break"]
        self.frc = kn.Forcing(self.ekind, self.epar, self.etab, self.breaks, self.i_break)
        self.enabled = w["enabled"]
        self.enabled[:] = self.enabled0
        #: per site: arm its gap event at once when a state starts with it touching
        self.touch_arm = w["touch_arm"]
        self.touch_arm[:] = True
        self.stats = w["stats"]
        # a run that saves no states (a sweep's summary-only run) needs no buffer
        # (the compiled loop keeps ROWS_RESERVED rows from advance)
        rows = BUF_ROWS if save_dt >= 0 else 1 + lp.ROWS_RESERVED
        self.rec = kn.Recorder(np.zeros((rows, kn.ROW_WIDTH)), save_dt, self.stats, w["rec_pos"])
        # advance sees the same rows less ROWS_RESERVED, in both loops (the compiled one saves
        # two rows at a switch; with save_dt > 0 the steps depend on the rows)
        self.rec_step = kn.Recorder(self.rec.buf[: rows - lp.ROWS_RESERVED], save_dt, self.stats, self.rec.pos)
        self.stats[kn.ST_PEN] = self.stats[kn.ST_PULL] = self.stats[kn.ST_CONE] = -math.inf
        self.stats[kn.ST_T_PULLED] = math.nan
        self._clear()

    def _check_excitation(self, exc_pack):
        """Refuse an excitation (its ``pack``) that this run's steps cannot resolve."""
        solver, exc_step = self.solver, exc_pack[3]  # (its max_step)
        if not solver.adaptive and solver.dt > exc_step:
            # a fixed step must resolve the excitation as the adaptive one does
            raise ParameterError("dt", solver.dt, f"a fixed step of at most {exc_step:.4g} s (1/16 of the excitation's period)")

    def _excite(self, exc, exc_pack):
        """The run's excitation (``exc_pack``: its ``pack``, checked) and what depends on it: the step control."""
        self.exc = exc
        # (a callable excitation is sampled when packed: simulate packs it once)
        self.exc_pack = exc_pack
        self.ekind, self.epar, self.etab, exc_step, self.breaks = exc_pack
        self.ctl = self.solver.control(exc_step)
        self.ctl.budget[0] = self.guard.step_budget(0.0)

    def _clear(self):
        """The run's records, empty: what its loop logs besides its arrays."""
        self.start_beyond: int | None = None
        self.bilateral_pulled = False
        self.events: list[Event] = []
        #: the compiled loop's event rows (columns ``loop.LG_*``), in the order logged
        self.log_rows: list[np.ndarray] = []
        self.rows: list[np.ndarray] = []
        self.t_first_negative_lam_n: float | None = None
        self.t_static_limit: float | None = None
        self.impact_times: list[float] = []
        self.site_impacts: list[list[float]] = [[] for _ in range(NSITE)]

    def _unrun(self):
        """No outcome yet, and no loop run: as a run is at its start."""
        self.t_now = 0.0
        self.outcome = None
        #: what the run's loop left for finish (see run_loop)
        self._loop_end = None

    def _anew(self) -> None:
        """The Python side of a run made again for its excitation (:meth:`recycle`, :meth:`_take_over`):
        no records, no outcome, no loop run, and the geometry made of the excitation when read."""
        self.__dict__.pop("chooser", None)
        self._clear()
        self._unrun()
        self.y_last = self.y0

    def recyclable(self) -> bool:
        """Whether :meth:`recycle` can run this run again."""
        return "_initial" in self.__dict__

    def recycle(self, exc) -> None:
        """This run once more from its start, under the excitation ``exc`` (its model and options
        as they were): what :meth:`run_chunk` does with an excitation its compiled chunk does not take.

        A compiled run that started inside its tipping angle and was not
        asked to save states (checked: else :class:`ValueError`); its arrays
        get what its start gave them again (kept then, ``_initial``), the
        rest of what depends on the excitation is made anew.  The same results
        as a run prepared for ``exc``.
        """
        if not self.recyclable():
            raise ValueError("recycle: a compiled run that saves no states, started inside its tipping angle (see prepare)")
        initial = self._initial
        # (checked before anything changes: a refused excitation leaves the run as it was)
        exc_pack = exc.pack(self.duration)
        if _adaptive_for(exc_pack.breaks, self.duration) is not _adaptive_for(self.breaks, self.duration):
            # (the default adaptive method depends on the excitation's breakpoints)
            raise ValueError("recycle: an excitation whose default adaptive method differs needs a run of its own (prepare)")
        self._check_excitation(exc_pack)
        try:
            self._excite(exc, exc_pack)
            self.frc = kn.Forcing(self.ekind, self.epar, self.etab, self.breaks, self.i_break)
            for b, b0 in zip(self.blocks, initial, strict=True):
                np.copyto(b, b0)
            self._anew()
            args = self.call_args
            self.call_args = (*args[:4], tuple(self.frc), args[5], tuple(self.ctl), *args[7:])
        except BaseException:
            # half made again: it cannot run, and is not recycled again
            del self._initial
            self.outcome = "failed", "The run could not be made again for its excitation.", 0.0
            raise

    def park(self) -> None:
        """Drop what the run's last life logged (its events, rows, records), as a run kept for
        :meth:`recycle` waits: it holds its arrays and no more."""
        self._clear()

    def fits(self, exc_pack) -> bool:
        """Whether :meth:`run_chunk` runs an excitation (its ``pack``) in this run's arrays: one of
        its kind, with as many parameters and the same table and breakpoints as the run's."""
        return (
            exc_pack.kind == self.ekind
            and exc_pack.par.shape == self.epar.shape
            and _same(exc_pack.tab, self.etab)
            and _same(exc_pack.breaks, self.breaks)
        )

    def run_chunk(self, excitations: list) -> list:
        """Runs of this run's model and options, one for each excitation, each from the run's start:
        what a sweep does with a chunk's runs.  For each, ``(summary, log, seconds)``:
        :func:`summary_of` of the run and its share of the wall time, or the exception that
        ended it (an excitation refused, say), or ``None`` where this run could not take it
        (it can no longer be recycled): the caller prepares a run for it.

        A recyclable run (see :meth:`recycle`).  The excitations that :meth:`fits` are run
        by the compiled :func:`~rockslide.integrate.loop.run_chunk` in this run's arrays, without a
        return to Python between them, and read from what it kept of each; a run it leaves to
        Python (its log is full, its guards are due, an arithmetic error) is gone on with by this
        run's own loop where it stopped (:meth:`_take_over`); an excitation that does not fit
        is run by :meth:`recycle` and this run's own loop.  The same summaries and logs as runs
        prepared for each excitation.
        """
        if not self.recyclable():
            raise ValueError("run_chunk: a compiled run that saves no states, started inside its tipping angle (see prepare)")
        t_start = time.perf_counter()
        out: list = [None] * len(excitations)
        alone: list[int] = []  # run by recycle and the run's loop
        batch: list[tuple[int, object]] = []  # (index, pack) of the runs of the compiled chunk
        for i, exc in enumerate(excitations):
            try:
                pack = exc.pack(self.duration)
                if not self.fits(pack):
                    alone.append(i)
                    continue
                self._check_excitation(pack)
                batch.append((i, pack))
            except Exception as refused:  # (this run's; the others go on)
                out[i] = refused
        t_alone = 0.0
        if batch:
            ch = self._chunk([pack for _, pack in batch])
            ch_t = tuple(ch)
            n, which, weights, read = len(batch), [i for i, _ in batch], {}, 0
            while ch.pos[lp.CH_NEXT] < n:
                error: ArithmeticError | None = None
                try:
                    code = lp.run_chunk(*self.call_args, ch_t)
                except ArithmeticError as breakdown:
                    code, error = lp.END_FAILED, breakdown
                if error is None and code == lp.END_COMPLETED:
                    break  # (all ended)
                if error is None and code == lp.CHUNK_FULL:
                    # the runs ended are read, and their logs' room is the next runs'
                    weights.update(self._read_chunk(ch, which, out, read, int(ch.pos[lp.CH_NEXT])))
                    read = int(ch.pos[lp.CH_NEXT])
                    ch.pos[lp.CH_ROWS] = ch.pos[lp.CH_TEXT] = 0
                    continue
                # run j paused (or broke down): this run's loop goes on with it where it stopped
                j = int(ch.pos[lp.CH_NEXT])
                i, pack = batch[j]
                t0 = time.perf_counter()
                out[i] = self._take_over(excitations[i], pack, float(ch.max_step[j]), code, error)
                t_alone += time.perf_counter() - t0
                ch.pos[lp.CH_NEXT] = j + 1
            weights.update(self._read_chunk(ch, which, out, read, n))
            # the chunk's time (the packs, the compiled runs, their reading) shared by their steps
            seconds = (time.perf_counter() - t_start - t_alone) / max(sum(weights.values()), 1.0)
            for i, w in weights.items():
                summary, log, _ = out[i]
                out[i] = summary, log, seconds * w
        for i in alone:
            out[i] = self._alone(excitations[i])
        return out

    def _chunk(self, packs: list) -> lp.Chunk:
        """The :class:`~rockslide.integrate.loop.Chunk` of runs under the excitations ``packs`` (that :meth:`fits`).

        Its event rows, codes and text go to buffers kept with the run for its next chunks (made
        once, not for each chunk), with room for ``CHUNK_LOGS`` full logs: some 160 runs of the
        paper's maps, whose runs log 50 events on average; a chunk's reading takes copies of
        what it keeps of them.
        """
        n, lg, (fb, bb, ib) = len(packs), self.lg, self.blocks  # (the blocks of _WRITTEN, in its order)
        f0, b0, i0 = self._initial
        kept = self.__dict__.get("_chunk_logs")
        if kept is None:
            logs = max(CHUNK_LOGS, 1)  # (room for one full log at least: else no run would ever start)
            rows = logs * lg.buf.shape[0]
            kept = self._chunk_logs = (
                np.empty((rows, lp.LG_WIDTH)),
                np.empty(rows, dtype=np.int64),
                np.empty(logs * lg.text.shape[0], dtype=np.uint8),
            )
        rows_out, codes_out, text_out = kept
        return lp.Chunk(
            fb, ib, bb, f0, i0, b0, np.array([p.par for p in packs]),
            np.array([self.solver.step_bound(p.max_step) for p in packs]), self.guard.step_budget(0.0),
            np.zeros(3, dtype=np.int64), np.full(n, -1, dtype=np.int64), np.empty((n, fb.shape[0])),
            np.empty((n, ib.shape[0]), dtype=np.int64), rows_out, codes_out, np.zeros(n + 1, dtype=np.int64),
            np.empty((n, lg.found.shape[0])), text_out, np.zeros(n + 1, dtype=np.int64),
        )  # fmt: skip

    def _take_over(self, exc, exc_pack, max_step: float, code: int, error: ArithmeticError | None):
        """A run of the compiled chunk that paused with ``code`` (or broke down with ``error``), gone on
        with by this run's loop where it stopped: ``(summary, log, seconds)`` or the exception that ended
        it.  Its arrays are the run's; the rest is made for its excitation, as :meth:`recycle` makes it."""
        t0 = time.perf_counter()
        try:
            self.exc, self.exc_pack = exc, exc_pack  # (its parameters are in the Forcing's already)
            self.ctl = self.ctl._replace(max_step=max_step)  # (with the budget the loop reads)
            self.call_args = (*self.call_args[:6], tuple(self.ctl), *self.call_args[7:])
            self._anew()
            if error is not None:
                self.outcome = self._breakdown(error)
            else:
                self.guard.start_clock()
                try:
                    self._loop_end = self._loop_compiled(code)
                except ArithmeticError as exc:
                    self.outcome = self._breakdown(exc)
            self.finish()
            summary, log = summary_of(self)
        except Exception as exc:  # (this run's; the others go on)
            return exc
        return summary, log, time.perf_counter() - t0

    def _alone(self, exc):
        """A run of :meth:`run_chunk` in this run by :meth:`recycle` and its own loop: ``(summary, log, seconds)``,
        the exception that ended it, or ``None``: the run cannot be recycled, or not for this
        excitation (another default adaptive method: a run of its own)."""
        if not self.recyclable():
            return None
        t0 = time.perf_counter()
        try:
            if _adaptive_for(exc.pack(self.duration).breaks, self.duration) is not _adaptive_for(self.breaks, self.duration):
                return None
            self.recycle(exc)
            self.run_loop()
            self.finish()
            summary, log = summary_of(self)
        except Exception as error:  # (this run's; the others go on)
            return error
        return summary, log, time.perf_counter() - t0

    def _read_chunk(self, ch: lp.Chunk, which: list[int], out: list, start: int, stop: int) -> dict[int, float]:
        """Read the runs ``start..stop`` the compiled chunk ended into ``out[which[j]]`` (the others
        are read already) as :meth:`finish` and :func:`summary_of` read a run: ``(summary, log, weight)``.
        Returns the weights by index of ``out``: a run's steps (accepted and rejected), and one."""
        model, sites = self.model, (*self.site_names, None)
        codes = ch.code.tolist()
        done = [j for j in range(start, stop) if out[which[j]] is None and codes[j] >= 0]
        stats = ch.f_out[:, _field("stats")].tolist()
        lps = ch.f_out[:, _field("lp")].tolist()
        fails = ch.f_out[:, _field("fail")].tolist()
        slips = ch.f_out[:, _field("y_last")][:, ISLIP].tolist()
        reads = ch.i_out[:, _field("lg_read")].tolist()
        row_at, text_at = ch.row_at.tolist(), ch.text_at.tolist()
        text = ch.text[: ch.pos[lp.CH_TEXT]].tobytes().decode("ascii")
        weights = {}
        for j in done:
            st, lps_j = stats[j], lps[j]
            try:
                status, message, t_end = _end_outcome(model, codes[j], lps_j[lp.LP_T], fails[j])
                if status != "failed":
                    bad = _broken_invariant(st, model)
                    if bad:
                        status, message = "failed", bad
                tn, ts = lps_j[lp.LP_T_NEG_LAMN], lps_j[lp.LP_T_STATIC]
                run_stats = _stats_of(st, None if math.isnan(tn) else tn, None if math.isnan(ts) else ts, slips[j])
                r0, r1 = row_at[j], row_at[j + 1]
                rows = ch.rows[r0:r1].copy() if r1 > r0 else _NO_EVENT_ROWS  # (the buffer is the next chunk's)
                _, bad_row, length = reads[j]
                if bad_row == -1 and length >= 0:
                    codes_j = ch.codes[r0:r1].copy()
                    log = EventLog.read(rows, KINDS, sites, ch.found[j], codes_j, text[text_at[j] : text_at[j + 1]])
                else:
                    log = EventLog(rows, KINDS, sites, text=True)  # (the loop did not read them: see _read_by_loop)
                out[which[j]] = summarize(status, message, t_end, run_stats, log), log, None
                weights[which[j]] = st[kn.ST_STEPS] + st[kn.ST_REJECTED] + 1.0
            except Exception as error:  # (this run's; the others go on)
                out[which[j]] = error
        return weights

    @cached_property
    def anchor(self) -> np.ndarray:
        """The reference loop's pivot anchor, kept from one call of ``advance`` to the next (the compiled
        loop keeps its own in its :class:`~rockslide.integrate.kernel.Contact`; made when first read)."""
        return np.zeros(AN_WIDTH)

    @cached_property
    def chooser(self) -> ModeChooser:
        """The contact geometry at a switch (the Python loop's; a compiled run reads its masses and tolerance once per model)."""
        return ModeChooser(self.model, self.P, self.S, self.exc_pack)

    # --- helpers -----------------------------------------------------------
    def site_name(self, k):
        return self.model.sites[k].name

    def save(self, t, y, st: ContactState | kn.Contact):
        if self.save_dt < 0:
            return
        if self.rec.pos[kn.REC_N] >= self.rec.buf.shape[0]:
            self.flush()
        kn.record_row(self.rec.buf, self.rec.pos, float(t), np.ascontiguousarray(y, dtype=float), st.cs, st.sig, st.feat)

    def flush(self):
        n = int(self.rec.pos[kn.REC_N])
        if n:
            self.rows.append(self.rec.buf[:n].copy())
        self.rec.pos[kn.REC_N] = 0

    def log(self, t, kind, site=None, **extra):
        self.events.append(Event(t, kind, None if site is None else self.site_name(site), **extra))

    def set_enabled(self, st: ContactState):
        """Event switches that depend on the state: a pulled bilateral pivot is logged once."""
        _, pivot = mode_of(st.cs)
        off = pivot >= 0 and holds_pull(self.P, st.cs, st.feat, pivot) and self.bilateral_pulled
        self.enabled[EV_LAMN : EV_LAMN + NSITE] = not off

    # --- transitions ---------------------------------------------------------
    def log_transition(self, t, old: ContactState, new: ContactState):
        """Log what changed between two contact states (one place for all switches)."""
        m_old, _ = mode_of(old.cs)
        m_new, p_new = mode_of(new.cs)
        if m_new == SEATED and m_old != SEATED:
            self.log(t, "seated")
        if p_new >= 0 and m_old in (SEATED, SLIDING):
            self.log(t, "uplift", p_new)
        if m_new == SLIDING and m_old != SLIDING:
            self.log(t, "sliding")
        if m_new == FLIGHT and m_old != FLIGHT:
            _, p_old = mode_of(old.cs)
            self.log(t, "lift-off", p_old if p_old >= 0 else None)
        for k in range(NSITE):
            if new.cs[k] == SLIP and (old.cs[k] != SLIP or old.sig[k] != new.sig[k]):
                self.log(t, "slip-onset", k)

    def impact(self, j, st: ContactState, y, t):
        """Site j closes: apply the impact law; returns the velocities after (in ``y``).

        An approach slower than ``V_PLASTIC``, or one closing a bouncing
        series at the site (``ZENO_COUNT`` impacts within ``ZENO_WINDOW``),
        is plastic: the bounces would never end.
        """
        frames = self.chooser.frames(y)
        _, pivot = mode_of(st.cs)
        qd = y[NQ : NQ + 3].copy()
        at_site = self.site_impacts[j]
        bouncing = len(at_site) >= ZENO_COUNT and t - at_site[-ZENO_COUNT] < ZENO_WINDOW
        law = self.model.impact
        if bouncing or -float(frames[j].N() @ qd) < V_PLASTIC:
            law = law.plastic()
        mu, mu0 = self.model.impact_friction
        out = law.apply(qd, frames, j, pivot if pivot >= 0 else None, self.chooser.Mdiag, mu, mu0)
        at_site.append(t)
        self.impact_times.append(t)
        y = y.copy()
        y[NQ : NQ + 3] = out.v
        lost = out.energy_lost
        zeno = len(self.impact_times) >= ZENO_COUNT and t - self.impact_times[-ZENO_COUNT] < ZENO_WINDOW
        both = all(f.touching for f in frames)
        if both and (out.seated or zeno or abs(out.v[2]) < self.omega_rest):
            # the plastic impact (or the end of a Zeno series) stops the rocking on both
            # sites; after a sliding impact the body may go on sliding on both
            y, rest = self.chooser.rest_on_both(y, keep_slide=out.regime == "slide" and not out.seated)
            lost += rest
        y[IDI] += lost
        self.log(t, "impact", j, omega_before=float(qd[2]), omega_after=float(out.v[2]),
                 impulse=tuple(map(float, out.impulse)), energy_lost=float(lost), regime=out.regime)  # fmt: skip
        return y

    # --- main loop -------------------------------------------------------------
    def run(self, theta0, omega0):
        """Run from ``(theta0, omega0)``: ``(status, message, t_end)`` (:meth:`start`, then :meth:`execute`)."""
        self.start(theta0, omega0)
        return self.execute()

    def start(self, theta0, omega0):
        """The initial state and, for the compiled loop, its bundles: everything of a run before its loop.

        Apart from :meth:`execute` so that a run can be prepared before it is
        run (:func:`prepare`).  A bad ``theta0`` is refused here
        (:class:`~rockslide.errors.ParameterError`).
        """
        self._unrun()
        try:
            y, st = self.initial(theta0, omega0)
            T0, V0 = kn.energy_terms(y, self.P)
            self.stats[kn.ST_E0], self.stats[kn.ST_V0] = T0 + V0, V0
            self.y_last = y
            if self.start_beyond is not None:
                # asked for: a start with G beyond the pivot is overturned at once
                self.save(0.0, y, st)
                self.log(0.0, "overturn", self.start_beyond)
                self.outcome = "overturned", _overturned(0.0) + " It started beyond its tipping angle.", 0.0
                return
            if st is None:
                # seated at rest: the compiled loop takes copies of a state's arrays, the Python loop the arrays
                st = _SEATED if self.engine == "compiled" else ContactState.seated()
            self.y0, self.st0 = y, st
            if self.engine == "compiled":
                self._compiled_bundles(y, st)
        except ArithmeticError as exc:
            self.outcome = self._breakdown(exc)

    def execute(self):
        """The run's loop from its :meth:`start`, then its :meth:`finish`: ``(status, message, t_end)``
        (also kept as ``outcome``)."""
        self.run_loop()
        return self.finish()

    def run_loop(self):
        """The run's loop from its :meth:`start` (once: a second call does nothing); what it leaves
        is read by :meth:`finish`.

        Apart from :meth:`finish` so that the loops of several runs can run one
        after the other, their results read afterwards (the first Python after a
        compiled loop finds the processor's caches taken by it, and its work then
        costs several times as much; a sweep's chunk goes further, see
        :meth:`run_chunk`).
        """
        self.guard.start_clock()
        try:
            if self.outcome is None and self._loop_end is None:
                if self.engine == "compiled":
                    self._loop_end = self._loop_compiled()
                else:
                    self._loop_end = self._run_reference(self.y0, self.st0)
        except ArithmeticError as exc:
            self.outcome = self._breakdown(exc)

    def finish(self):
        """After :meth:`run_loop`: the outcome, with the saved states and events kept and the model's
        invariants checked; ``(status, message, t_end)`` (also kept as ``outcome``)."""
        try:
            if self.outcome is None:
                if self._loop_end is None:
                    raise RuntimeError("finish: the run's loop has not run (run.run_loop(), or run.execute())")
                end = self._loop_end
                # (the compiled loop's end code and guard message; the reference loop's outcome)
                self.outcome = self._compiled_outcome(*end) if self.engine == "compiled" else end
            self.flush()
            if self.outcome[0] != "failed":
                bad = self.broken_invariant()
                if bad:
                    self.outcome = "failed", bad, self.outcome[2]
        except ArithmeticError as exc:
            self.outcome = self._breakdown(exc)
        return self.outcome

    def _breakdown(self, exc):
        """The outcome of a division by zero or an overflow inside a step: the scales are beyond the model's arithmetic."""
        self.flush()
        if self.engine == "compiled" and hasattr(self, "lg"):
            self.t_now = float(self.pr.lp[lp.LP_T])
            self.flush_log()
        t = self.t_now
        return (
            "failed",
            (
                f"Numerical breakdown ({type(exc).__name__}) at t = {t:.9g} s: the masses, lengths or "
                "excitation are outside what the integrator can represent."
            ),
            t,
        )

    # --- the compiled loop -------------------------------------------------------
    def _compiled_bundles(self, y, st: ContactState):
        """The compiled loop's bundles for a start at ``(y, st)``."""
        self.settings = _settings(self)
        w = self.written
        cs, sig, feat = w["cs"], w["sig"], w["feat"]
        cs[:], sig[:], feat[:] = st.cs, st.sig, st.feat
        self.con = kn.Contact(cs, sig, feat, self.enabled, w["armed"], self.touch_arm, w["anchor"])
        # (each row is written whole by _log); a run that saves no states (a sweep's) has its rows
        # read by the loop as it ends (loop.Log)
        read = w["lg_read"]
        read[:] = -1
        if self.save_dt < 0:
            tails, offsets, longest = _tails(KINDS, (*self.site_names, None))
            self.lg = lp.Log(
                np.empty((LOG_ROWS, lp.LG_WIDTH)), w["lg_pos"], np.empty(2 * len(KINDS) + 2),
                np.empty(LOG_ROWS, dtype=np.int64), tails, offsets, _text_buffer(LOG_ROWS, longest), read,
            )  # fmt: skip
        else:
            self.lg = lp.Log(np.empty((LOG_ROWS, lp.LG_WIDTH)), w["lg_pos"], *_NOT_READ, read)
        lps = w["lp"]
        lps[lp.LP_LAST_SWITCH] = -1.0
        lps[lp.LP_T_NEG_LAMN] = lps[lp.LP_T_STATIC] = math.nan
        lps[lp.LP_EVENT_BUDGET] = self.guard.event_budget(0.0)
        self.pr = lp.Progress(lps, w["y_last"], w["zt"], w["zn"], w["fail"])
        self.pr.y_last[:] = y
        self.y_run = w["y_run"]
        self.y_run[:] = y
        # the bundles as plain tuples: Numba's dispatcher reads their types in a third of a
        # named tuple's time (see loop.run_hybrid). They hold the bundles' arrays, so from
        # here on the bundles are changed in place only, never replaced.
        self.call_args = (
            self.y_run, tuple(self.con), self.P, self.S, tuple(self.frc), tuple(self.tab), tuple(self.ctl), tuple(self.rec),
            tuple(self.rec_step), tuple(self.settings), tuple(self.lg), tuple(self.pr),
        )  # fmt: skip
        if self.save_dt < 0:
            # the arrays the loop writes as they are at the start: what recycle gives them again
            # (the buffers are written before they are read)
            self._initial: tuple[np.ndarray, ...] = tuple(b.copy() for b in self.blocks)

    def _loop_compiled(self, code: int | None = None):
        """The compiled loop through its pauses to its end: ``(code, the message of a guard that
        stopped it or None)``, for :meth:`_compiled_outcome`; ``code``: the pause a call of the loop
        made already (see :meth:`run_chunk`)."""
        args, lps = self.call_args, self.pr.lp
        while True:
            if code is None:
                code = lp.run_hybrid(*args)
            if code == lp.PAUSE_LOG:
                self.flush_log()
            elif code == lp.PAUSE_ROWS:
                self.flush()
            elif code == lp.PAUSE_CHECK:
                t = float(lps[lp.LP_T])
                stopped = self.check_guard(lps[lp.LP_EVENTS], t)
                if stopped:
                    self.save(t, self.y_run, self.con)  # the state where it stopped
                    return code, stopped
                lps[lp.LP_EVENT_BUDGET] = self.guard.event_budget(lps[lp.LP_EVENTS])
            else:
                return code, None
            code = None  # (the pause dealt with: the loop goes on)

    def _compiled_outcome(self, code, stopped):
        """The outcome of the compiled loop's end ``code`` (or of the guard message ``stopped``), its events kept."""
        lps = self.pr.lp
        self.t_now = t = float(lps[lp.LP_T])
        self.flush_log()
        self.y_last = self.pr.y_last
        tn, ts = lps[lp.LP_T_NEG_LAMN], lps[lp.LP_T_STATIC]
        self.t_first_negative_lam_n = None if math.isnan(tn) else float(tn)
        self.t_static_limit = None if math.isnan(ts) else float(ts)
        if stopped:
            return "failed", stopped, t
        return _end_outcome(self.model, code, t, self.pr.fail)

    def check_guard(self, events, t):
        """A guard's message if the run has reached one; otherwise the next step budget is set."""
        steps = self.stats[kn.ST_STEPS] + self.stats[kn.ST_REJECTED]
        stopped = self.guard.exceeded(steps, events, t)
        if stopped is None:
            self.ctl.budget[0] = self.guard.step_budget(steps)
        return stopped

    def flush_log(self):
        """Keep the compiled loop's event rows (a copy: the loop writes its log again after a pause)."""
        n = int(self.lg.pos[0])
        if n:
            self.log_rows.append(self.lg.buf[:n].copy())
        self.lg.pos[0] = 0

    def make_events(self):
        """The run's events: the list logged here, or the compiled loop's :class:`EventRows`
        (every event of a compiled run is in its rows; the tuples are made when first read),
        with the log the loop made of them as it ended where it did (``EventRows.read``)."""
        read = self._read_by_loop()
        if self.log_rows:
            rows = self.log_rows[0] if len(self.log_rows) == 1 else np.vstack(self.log_rows)
        elif read is not None:
            rows = _NO_EVENT_ROWS  # (no events: the loop kept no rows)
        else:
            return self.events
        events = EventRows(rows, self.site_names)
        if read is not None:
            events.read = EventLog.read(rows, KINDS, events.sites, *read)
        return events

    def _read_by_loop(self):
        """What the compiled loop read of its event rows as it ended (``loop.Log``): their digest,
        codes and text, or ``None``: a run whose loop did not (it saves states, or stopped
        elsewhere than at an end), whose log was emptied in a pause (the loop then read the
        last rows only), or with a time the text does not take."""
        lg = self.__dict__.get("lg")
        if lg is None or lg.text.shape[0] == 0:
            return None
        n, bad, length = lg.read.tolist()
        if bad != -1 or length < 0 or len(self.log_rows) != (1 if n else 0) or (n and self.log_rows[0].shape[0] != n):
            return None
        return lg.found, lg.codes[:n].copy(), lg.text[:length].tobytes().decode("ascii")

    # --- the reference loop --------------------------------------------------------
    def _contact(self, st: ContactState, armed):
        """The reference loop's bundle of the contact state ``st`` (its arrays, not copies)."""
        return kn.Contact(st.cs, st.sig, st.feat, self.enabled, armed, self.touch_arm, self.anchor)

    def _advance_args(self, y, t, h, con, br, sc):
        return y, t, self.duration, h, con, self.P, self.S, self.frc, self.tab, self.ctl, self.rec_step, br, sc

    def _locate_args(self, br, con, sc, y_e):
        return br, con, self.P, self.S, self.frc, self.xtol, self.stats, sc, y_e

    def stepping_calls(self):
        """The reference loop's calls of ``advance`` and ``locate_first`` as ``(kernel, arguments)``, not made.

        Arguments of the types of every such call (from the seated body at
        rest): on a first compilation the compile helper
        (:mod:`rockslide._compile_helper`) compiles the two kernels for them
        first, and the package's process ``locate_first`` while it waits.
        """
        st = ContactState.seated()
        br, sc = kn.new_bracket(self.tab, self.ctl.n_sub), kn.new_scratch(self.tab, self.ctl.n_sub)
        con = self._contact(st, np.zeros(NEV, dtype=np.bool_))
        y = self.model.rest_state()
        return [
            (kn.advance, self._advance_args(y, 0.0, self.solver.first_step(), con, br, sc)),
            (kn.locate_first, self._locate_args(br, con, sc, np.empty(NY))),
        ]

    def _run_reference(self, y, st: ContactState):
        br = kn.new_bracket(self.tab, self.ctl.n_sub)
        sc = kn.new_scratch(self.tab, self.ctl.n_sub)
        t = 0.0
        status = "completed"
        message = _completed()
        try:
            st, y = self.settle(st, y, t)
        except Inconsistent as exc:
            return "failed", str(exc), t
        h = self.solver.first_step()
        armed = np.zeros(NEV, dtype=np.bool_)  # set by advance from the start of each state
        same_time = 0
        last_switch = -1.0
        events = 0
        event_budget = self.guard.event_budget(0.0)
        self.save(t, y, st)
        if self.solver.adaptive:
            h = -h  # advance takes the first step of a state short enough to see the next switch
        while True:
            if events >= event_budget:
                stopped = self.check_guard(events, t)
                if stopped:
                    self.save(t, y, st)
                    self.y_last = y
                    return "failed", stopped, t
                event_budget = self.guard.event_budget(events)
            self.set_enabled(st)
            con = self._contact(st, armed)
            code, t, h = kn.advance(*self._advance_args(y, t, h, con, br, sc))
            self.t_now = t
            if code == kn.REACHED_END:
                break
            if code == kn.BUFFER_FULL:
                self.flush()
                continue
            if code == kn.PAUSED:
                stopped = self.check_guard(events, t)
                if stopped:
                    self.save(t, y, st)
                    self.y_last = y.copy()
                    return "failed", stopped, t
                continue
            if code == kn.STEP_FAILED:
                status = "failed"
                message = _step_failed(t, st.name)
                break
            # EVENT: the first root in the bracket and the state there
            y_e = np.empty(NY)
            k, t_e = kn.locate_first(*self._locate_args(br, con, sc, y_e))
            events += 1
            self.y_last = y_e
            t = t_e
            if self.save_dt > 0:
                kn.record_until(self.rec, br, t_e, st.cs, st.sig, st.feat, np.empty(NY))
            self.save(t_e, y_e, st)
            # guard against switches that never let time advance
            same_time = same_time + 1 if t_e - last_switch <= STALL_DT else 0
            last_switch = t_e
            if same_time > STALL_COUNT:
                status = "failed"
                message = _stalled(t_e)
                break
            cs_before = st.cs.copy()
            try:
                out = self.switch(k, st, y_e, t_e)
            except Inconsistent as exc:
                status, message = "failed", str(exc)
                break
            if out is None:
                status = "overturned"
                message = _overturned(t_e)
                break
            st, y = out
            if not (EV_GAP <= k < EV_GAP + NSITE):
                self.touch_arm[:] = True
            y = np.ascontiguousarray(y, dtype=float)  # advance checks its energy balance at the start
            self.save(t_e, y, st)
            if self.solver.adaptive:
                h = kn.restart_step(self.solver.first_step(), br.tsub[kn.BR_H_PROPOSED], cs_before, st.cs, y_e, y)
        if code == kn.REACHED_END or code == kn.STEP_FAILED:
            self.y_last = y
        return status, message, t

    def broken_invariant(self):
        """A message if the run broke the model's invariants (else ``None``)."""
        return _broken_invariant(self.stats, self.model)

    def initial(self, theta0, omega0):
        """Initial state: seated at rest, or tilted by ``theta0`` about one site with rate ``omega0``."""
        S = self.S
        y = self.model.rest_state()
        if theta0 == 0.0 and omega0 == 0.0:
            return y, None
        # theta > 0 turns the body counter-clockwise, onto site B (index 1)
        k = 1 if (theta0 > 0.0 or (theta0 == 0.0 and omega0 > 0.0)) else 0
        row = S[k, 0]
        px, py, _, _ = body_point(row, y[0], y[1], 0.0, closest_contact(row, y[0], y[1], 0.0)[1])
        c, s = math.cos(theta0), math.sin(theta0)
        dx, dy = y[0] - px, y[1] - py
        y[0] = px + c * dx - s * dy
        y[1] = py + s * dx + c * dy
        y[2] = theta0
        # down onto the base: on a curved base (or body) the contact point moves with the tilt, and
        # each vertical correction moves it a little again (it converges to round-off in a few steps)
        for _ in range(50):
            gap = closest_contact(row, y[0], y[1], y[2])[0]
            y[1] -= gap
            if abs(gap) < 1e-15:
                break
        _, s1, _, _, _ = closest_contact(row, y[0], y[1], y[2])
        cx, cy, _, _ = body_point(row, y[0], y[1], y[2], s1)
        y[NQ] = -omega0 * (y[1] - cy)
        y[NQ + 1] = omega0 * (y[0] - cx)
        y[NQ + 2] = omega0
        other = 1 - k
        if self.chooser.gap(other, y) < -1e-12:
            raise ParameterError("theta0", theta0, "a tilt that lifts the other site off the base")
        # G beyond the pivot: the body would start overturned
        px, _, _, _ = body_point(row, y[0], y[1], y[2], s1)
        if self.P[P_SIDE0 + k] * (y[0] - px) >= 0.0:
            if not self.overturned_start:
                raise ParameterError(
                    "theta0", theta0, "a tilt inside the tipping angle (G still between the sites), or overturned_start=True"
                )
            self.start_beyond = k
        return y, ContactState.rocking(k)

    def settle(self, st, y, t, closing=None):
        """Apply the impacts that are due, then choose a consistent state.

        ``closing``: the site whose gap event fired; it impacts if it moves
        towards the base at all (a grazing approach below the impact
        tolerance would otherwise close again at once).
        """
        first = closing  # the site that impacts at any approach speed
        if closing is not None:
            vn = self.chooser.site_info(closing, y)[2]
            if 0.0 <= vn < V_PLASTIC:
                # it touches, leaving too slowly ever to clear the base: it rests on it
                # (and its normal velocity, now zero to round-off, is no approach)
                y, lost = self.chooser.stop_normal(y, closing)
                y[IDI] += lost
                first = None
        for i in range(2 * NSITE + 2):
            j = self.chooser.approaching(y, first if i == 0 else None)
            if j is None:
                break
            y = self.impact(j, st, y, t)
        else:
            raise Inconsistent(_unresolved(t))
        new, y = self.chooser.choose(y, t, st)
        self.log_transition(t, st, new)
        return new, y

    def switch(self, k, st: ContactState, y, t):
        """Next ``(state, y)`` after event k; ``None`` if overturned."""
        if k == EV_FALL or (k == EV_OVERTURN and not self.fall):
            _, pivot = mode_of(st.cs)
            self.log(t, "overturn", pivot if pivot >= 0 else None)
            return None
        if k == EV_OVERTURN:
            _, pivot = mode_of(st.cs)
            self.log(t, "static-limit", pivot if pivot >= 0 else None)
            self.t_static_limit = t
            self.enabled[EV_OVERTURN] = False
            return st, y
        if k == EV_ROCKING:
            _, pivot = mode_of(st.cs)
            self.log(t, "rocking", pivot if pivot >= 0 else None)
            self.enabled[EV_ROCKING] = False
            return st, y
        if EV_LAMN <= k < EV_LAMN + NSITE:
            j = k - EV_LAMN
            pulled = holds_pull(self.P, st.cs, st.feat, j)
            new, y = (st, y) if pulled else self.settle(st, y, t)
            if pulled or new.cs[j] == OPEN:
                # lam_n went negative (not merely to zero where a sliding state takes over)
                if self.t_first_negative_lam_n is None:
                    self.t_first_negative_lam_n = t
            if pulled:
                self.log(t, "lam_n-negative", j)
                self.bilateral_pulled = True
            return new, y
        if EV_FRIC <= k < EV_FRIC + NSITE:
            j = k - EV_FRIC
            if st.cs[j] == SLIP:
                self.log(t, "slip-end", j)
            return self.settle(st, y, t)
        if EV_FACE <= k < EV_FACE + NSITE:
            j = k - EV_FACE
            new = st.with_feature(j, self.chooser.next_feature(j, st.feat[j], y))
            self.log(t, "corner" if new.feat[j] != 0 else "face", j)
            return self.settle(new, y, t)
        if EV_UPLIFT <= k < EV_UPLIFT + NSITE or k in (EV_SEAT_LIFT, EV_SEAT_SLIP):
            return self.settle(st, y, t)
        if EV_GAP <= k < EV_GAP + NSITE:
            j = k - EV_GAP
            n_impacts = len(self.impact_times)
            new, y = self.settle(st, y, t, closing=j)
            # touched without approaching (a grazing contact left open): its
            # gap event waits until the gap is seen open again
            self.touch_arm[j] = len(self.impact_times) > n_impacts or new.cs[j] != OPEN
            return new, y
        raise AssertionError(f"unknown event {k}")


def _end_outcome(model, code: int, t: float, fail) -> tuple[str, str, float]:
    """``(status, message, t_end)`` of a compiled loop that ended with ``code`` at ``t``
    (``fail``: its ``Progress.fail`` slots)."""
    if code == lp.END_COMPLETED:
        return "completed", _completed(), t
    if code == lp.END_OVERTURNED:
        return "overturned", _overturned(t), t
    kind, t_fail = int(fail[lp.FL_KIND]), float(fail[lp.FL_T])
    if kind == lp.FAIL_STEP:
        message = _step_failed(t_fail, MODE_NAMES[int(fail[lp.FL_VALUE])])
    elif kind == lp.FAIL_STALL:
        message = _stalled(t_fail)
    elif kind == lp.FAIL_IMPACTS:
        message = _unresolved(t_fail)
    else:
        outcome = BELOW_BASE if kind == lp.FAIL_BELOW_BASE else NONE_CONSISTENT
        message = failure_message(model, outcome, int(fail[lp.FL_SITE]), float(fail[lp.FL_VALUE]), t_fail)
    return "failed", message, t


def _broken_invariant(s, model) -> str | None:
    """A message if a run's statistics slots ``s`` show a broken invariant of the model (else ``None``)."""
    Mg = model.body.M * model.g
    if s[kn.ST_PEN] > PEN_TOL:
        return f"An open site went {s[kn.ST_PEN]:.3g} m below the base at t = {s[kn.ST_T_PEN]:.9g} s."
    if s[kn.ST_PULL] > FORCE_TOL * Mg:
        return f"A unilateral contact pulled with {s[kn.ST_PULL]:.3g} N at t = {s[kn.ST_T_PULL]:.9g} s."
    if s[kn.ST_CONE] > FORCE_TOL * Mg:
        return f"Friction exceeded its static limit by {s[kn.ST_CONE]:.3g} N at t = {s[kn.ST_T_CONE]:.9g} s."
    residual = energy_residual(s)
    if residual > ENERGY_TOL:
        return (
            f"The energy balance is off by {residual:.3g} of the energy exchanged (at most {ENERGY_TOL:g} allowed): "
            "the steps did not resolve the motion (an excitation too fast for the model, or a chatter of impacts)."
        )
    return None


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two arrays hold the same numbers to the bit (of one type and shape)."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _first_time(t, t_stat):
    """The earlier of an event's time (``None``: never) and a statistics slot's (NaN: never)."""
    times = [x for x in (t, None if math.isnan(t_stat) else float(t_stat)) if x is not None]
    return min(times) if times else None


def energy_residual(stats) -> float:
    """The largest deviation of ``T + V - W + D_f + D_i`` from its start, relative to the
    largest energy exchanged (1 J where nothing moved)."""
    scale = stats[kn.ST_ESCALE]
    return float(stats[kn.ST_EDEV] / (scale if scale > 0 else 1.0))


#: breakpoints closer than this on average (s) bound the adaptive steps: see _adaptive_for
SAMPLED_SPACING = 0.05


def _adaptive_for(breaks, duration) -> type[Dop853] | type[Dopri5]:
    """The adaptive tableau for an excitation: DOP853 where the excitation is smooth.

    No step spans a breakpoint of the excitation; a record has one per
    sample, and where they come closer than ``SAMPLED_SPACING`` s the steps
    end there whatever their order: Dormand-Prince 5(4), with half the
    stages a step, is then the faster one.
    """
    return Dopri5 if len(breaks) > 1 and duration / len(breaks) < SAMPLED_SPACING else Dop853


#: one default instance per solver class (solvers are frozen: runs may share one)
_DEFAULT_SOLVERS: dict[type, ExplicitRK] = {}


def _default_solver(cls: type[Dop853] | type[Dopri5]) -> ExplicitRK:
    solver = _DEFAULT_SOLVERS.get(cls)
    if solver is None:
        solver = _DEFAULT_SOLVERS[cls] = cls()
    return solver


def _solver_from(method, rtol, dt, solver, breaks, duration) -> ExplicitRK:
    if solver is not None:
        if not isinstance(solver, ExplicitRK):
            raise ParameterError("solver", repr(solver), "an ExplicitRK solver such as Dop853(), Dopri5() or RK4()")
        return solver
    if method == "adaptive":
        if dt is not None:
            raise ParameterError("dt", dt, "no fixed step with method='adaptive' (use rtol)")
        cls = _adaptive_for(breaks, duration)
        return _default_solver(cls) if rtol is None else cls(rtol=check_positive("rtol", rtol))
    if method == "rk4":
        return RK4() if dt is None else RK4(dt=check_positive("dt", dt))
    raise ParameterError("method", method, "'adaptive' or 'rk4'")


def _make_run(
    model, excitation, duration, method, rtol, dt, solver, save_dt, rocking_angle, omega_rest, xtol, engine,
    max_steps, max_events, max_wall, overturned_start,
) -> _Run:  # fmt: skip
    """The run :func:`simulate` makes of its arguments (checked here), not yet run."""
    duration = check_positive("duration", duration)
    exc = as_excitation(excitation)
    check_positive("rocking_angle", rocking_angle)
    check_positive("xtol", xtol)
    exc_pack = exc.pack(duration)
    solver = _solver_from(method, rtol, dt, solver, exc_pack.breaks, duration)
    n_fixed = fixed_steps(duration, solver.dt)
    guard = Guard.make(max_steps, max_events, max_wall, n_fixed)
    if n_fixed > guard.max_steps:
        # refused at once rather than stopped by the guard after hours
        raise ParameterError(
            "dt", solver.dt, f"a step that covers {duration:g} s in at most max_steps = {guard.max_steps:,} steps "
            f"(this one takes {n_fixed:.3g}; pass a larger max_steps to run it)",
        )  # fmt: skip
    if save_dt is None:
        save_dt = SAVE_DT_ADAPTIVE if solver.adaptive else max(1e-4, solver.dt)
    save_dt = float(save_dt)
    compiled = model.impact.kernel() is not None
    if engine is None:
        engine = "compiled" if compiled else "python"
    elif engine not in ENGINES:
        raise ParameterError("engine", engine, "'compiled' or 'python'")
    elif engine == "compiled" and not compiled:
        raise ParameterError("engine", engine, f"'python' for the impact law {model.impact.spec()!r} (it has no compiled twin)")
    run = _Run(model, exc, duration, solver, save_dt, rocking_angle, omega_rest, xtol, engine, exc_pack, guard, bool(overturned_start))
    return run


def simulate(
    model,
    excitation,
    duration: float = 10.0,
    *,
    method: str = "adaptive",
    rtol: float | None = None,
    dt: float | None = None,
    solver: ExplicitRK | None = None,
    theta0: float = 0.0,
    omega0: float = 0.0,
    save_dt: float | None = None,
    rocking_angle: float = 0.01,
    omega_rest: float = 1e-6,
    xtol: float = 1e-12,
    engine: str | None = None,
    max_steps: int | None = None,
    max_events: int | None = None,
    max_wall: float | None = None,
    overturned_start: bool = False,
) -> Result:
    """Simulate the body on its shaking base for ``duration`` seconds.

    ``method``: ``"adaptive"`` (default: Dormand-Prince 8(5,3), or 5(4) under
    a sampled record, see ``_adaptive_for``) or ``"rk4"`` (fixed step
    ``dt``, default 1e-6 s), or pass a ``solver`` object.
    ``theta0``/``omega0``: initial tilt (rad) and rate (rad/s) for free
    rocking.  ``save_dt``: spacing of saved states, taken from the dense
    output (0: every step's end, negative: none but events; default 5 ms
    for adaptive, 1e-4 s or the step for fixed steps); the states at every event
    are saved as well.
    ``rocking_angle``: |theta| that counts as rocking (paper: 0.01 rad);
    ``omega_rest``: impacts leaving less angular velocity seat the body.
    ``xtol``: time tolerance of event location (s).
    ``engine``: ``"compiled"`` (the default for the shipped impact laws) runs
    the whole hybrid loop compiled; ``"python"`` runs the switches in
    Python (the reference, and the only engine for an impact law written in
    Python, which it selects by default).
    ``max_steps``, ``max_events``, ``max_wall``: guards that end the run
    ``failed`` when it takes more steps (accepted and rejected), events or
    seconds of wall time (defaults in :mod:`rockslide.integrate.guards`,
    far beyond an ordinary run).
    ``overturned_start``: a ``theta0`` beyond the tipping angle is a run
    overturned at t = 0 (by default it is refused).
    """
    run = prepare(
        model, excitation, duration, method=method, rtol=rtol, dt=dt, solver=solver, theta0=theta0, omega0=omega0,
        save_dt=save_dt, rocking_angle=rocking_angle, omega_rest=omega_rest, xtol=xtol, engine=engine,
        max_steps=max_steps, max_events=max_events, max_wall=max_wall, overturned_start=overturned_start,
    )  # fmt: skip
    run.execute()
    return result_of(run)


def prepare(model, excitation, duration, **options) -> _Run:
    """:func:`simulate`'s run of the same arguments (its defaults where not given), checked and
    started but not run: ``run.execute()``, then :func:`result_of`.

    (A sweep prepares a run for a chunk's first task, then runs the chunk's
    other tasks in it: see :meth:`_Run.run_chunk`.)
    """
    unknown = options.keys() - _OPTIONS.keys()
    if unknown:
        raise TypeError(f"prepare() got unexpected keyword arguments {sorted(unknown)}")
    o = {**_OPTIONS, **options}
    theta0 = check_finite("theta0", o["theta0"])
    omega0 = check_finite("omega0", o["omega0"])
    run = _make_run(
        model, excitation, duration, o["method"], o["rtol"], o["dt"], o["solver"], o["save_dt"], o["rocking_angle"],
        o["omega_rest"], o["xtol"], o["engine"], o["max_steps"], o["max_events"], o["max_wall"], o["overturned_start"],
    )  # fmt: skip
    run.start(theta0, omega0)
    return run


#: :func:`simulate`'s keyword arguments and their defaults (the one place they are given)
_OPTIONS = {name: p.default for name, p in inspect.signature(simulate).parameters.items() if p.kind is p.KEYWORD_ONLY}


def _outcome(run: _Run, who: str) -> tuple[str, str, float]:
    """An executed run's ``(status, message, t_end)``; refused before it has run."""
    if run.outcome is None:
        raise RuntimeError(f"{who}: the run has not been executed (run.execute(), or run.run_loop() then run.finish())")
    return run.outcome


def run_stats(run: _Run) -> dict:
    """The ``stats`` of an executed run's :class:`Result`: what its statistics slots and its loop recorded."""
    # (the slots as Python floats, read once)
    return _stats_of(run.stats.tolist(), run.t_first_negative_lam_n, run.t_static_limit, float(run.y_last[ISLIP]))


def _stats_of(st: list, t_negative_lam_n: float | None, t_static_limit: float | None, slip: float) -> dict:
    """:func:`run_stats` of a run's statistics slots ``st`` (a list), the times its loop noted and its slip at the end."""
    return {
        "max_abs_theta": st[kn.ST_MAX_THETA],
        "t_max_abs_theta": st[kn.ST_T_MAX_THETA],
        "max_constraint_residual": st[kn.ST_RESIDUAL],
        "n_steps": st[kn.ST_STEPS],
        "n_rejected": st[kn.ST_REJECTED],
        "t_first_negative_lam_n": _first_time(t_negative_lam_n, st[kn.ST_T_PULLED]),
        "t_static_limit": t_static_limit,
        "max_penetration": max(0.0, st[kn.ST_PEN]),
        "slip_distance": slip,
        "energy_residual": energy_residual(st),
    }


def result_of(run: _Run) -> Result:
    """The :class:`Result` of an executed run."""
    status, message, t_end = _outcome(run, "result_of")
    model = run.model
    rows = np.vstack(run.rows) if run.rows else _NO_ROWS
    series = partial(build_series, rows, model, run.P, run.S, run.exc_pack)
    return Result(status, message, t_end, series, run.make_events(), run_stats(run), model, run.exc, run.solver)


def summary_of(run: _Run) -> tuple[dict, EventLog]:
    """An executed run's summary (``result_of(run).summary(events=False)``) and its events' log
    with their text, without its :class:`Result`: what a sweep's row is read from."""
    status, message, t_end = _outcome(run, "summary_of")
    log = log_of(run.make_events(), text=True)
    return summarize(status, message, t_end, run_stats(run), log), log
