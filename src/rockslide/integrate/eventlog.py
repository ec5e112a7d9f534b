"""A run's events: the :class:`Event` records, and the log a summary reads.

The compiled loop logs its events as rows of numbers (:class:`EventRows`:
columns ``LG_*``, kinds ``KINDS``, both defined here; sites by index); the Python
loop logs :class:`Event` tuples.  Either way a result reads its summary's
times and counts, and a sweep row its events text, from one
:class:`EventLog` of such rows (the Python loop's tuples are written into
rows): the first time and the count of every kind and the impacts' energy
are found in one compiled pass over them, and the events text is written
by another: each row's time as ``repr`` writes it, then the text of its
kind and site.  The ``Event`` tuples
(a Python object per event) are made only when ``Result.events`` is read.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .._jit import njit
from ..contact.impact_kernels import REG_SLIDE
from .floattext import TEXT_WIDTH, write_repr

# the event log: kinds, and the columns of a row (the compiled loop writes it, see loop._log)
KINDS = (
    "seated", "uplift", "sliding", "lift-off", "slip-onset", "impact", "overturn", "static-limit", "rocking",
    "lam_n-negative", "slip-end", "corner", "face",
)  # fmt: skip
(K_SEATED, K_UPLIFT, K_SLIDING, K_LIFT_OFF, K_SLIP_ONSET, K_IMPACT, K_OVERTURN, K_STATIC_LIMIT, K_ROCKING,
 K_LAMN_NEGATIVE, K_SLIP_END, K_CORNER, K_FACE) = range(13)  # fmt: skip
LG_T, LG_KIND, LG_SITE, LG_W_BEFORE, LG_W_AFTER, LG_PN, LG_PT, LG_LOST, LG_REGIME = range(9)
LG_WIDTH = 9


class Event(NamedTuple):
    """One switch of the hybrid motion (an immutable record).

    Impacts carry the angular velocity before and after, the impulse
    ``(P_n, P_t)`` at the impacting site (N s), the kinetic energy removed
    (J) and the regime (``"stick"`` or ``"slide"``).  (A named tuple: a run
    near a threshold may log thousands of impacts, and a tuple is made in a
    third of the time of a frozen class.)
    """

    t: float
    kind: str
    site: str | None = None
    omega_before: float | None = None
    omega_after: float | None = None
    impulse: tuple | None = None
    energy_lost: float | None = None
    regime: str | None = None

    def as_dict(self) -> dict:
        d = {"t": self.t, "kind": self.kind, "site": self.site}
        if self.omega_before is not None:
            d["omega_before"] = self.omega_before
            d["omega_after"] = self.omega_after
        if self.impulse is not None:
            d["impulse_n"], d["impulse_t"] = self.impulse
            d["energy_lost"] = self.energy_lost
            d["regime"] = self.regime
        return d


#: a site index of the rows that is the body (no site)
BODY_SITE = -1
#: the index of each of the compiled loop's kinds
_KIND_INDEX = {k: i for i, k in enumerate(KINDS)}


@njit("i8(f8[:, ::1], i8, f8[::1], i8[::1])", cache=True, _nrt=False)
def _digest(rows, n_sites, out, codes):
    """What a summary reads of the event rows, in one pass over them; returns the index of
    the first row whose kind or site is not one of those named (nothing is read past it), or -1.

    With ``nk = (out.size - 2) // 2`` kinds (``KINDS`` first): ``out[i]``
    the time of the first event of kind ``i`` (meaningless where there is
    none), ``out[nk + i]`` their count, ``out[2 nk]`` the energy removed
    by the impacts, summed in the order they came, and ``out[2 nk + 1]`` 1
    if every time is finite (else 0).  ``codes[i]``: the row's kind and site
    as one index, ``kind (n_sites + 1) + site`` (the body, ``BODY_SITE``, is
    ``n_sites``), the entry of its text in :func:`_tails`.
    """
    nk = (out.shape[0] - 2) // 2
    for i in range(2 * nk):
        out[i] = 0.0
    lost = 0.0
    finite = 1.0
    for r in range(rows.shape[0]):
        t = rows[r, LG_T]
        fk, fs = rows[r, LG_KIND], rows[r, LG_SITE]
        if not (0.0 <= fk < nk and BODY_SITE <= fs < n_sites):  # (and NaN)
            return r
        kind, site = int(fk), int(fs)
        if out[nk + kind] == 0.0:
            out[kind] = t
        out[nk + kind] += 1.0
        if kind == K_IMPACT:
            lost += rows[r, LG_LOST]
        if not math.isfinite(t):
            finite = 0.0
        codes[r] = kind * (n_sites + 1) + (site if site >= 0 else n_sites)
    out[2 * nk] = lost
    out[2 * nk + 1] = finite
    return -1


#: an event's text before its time
_HEAD = np.frombuffer(b'{"t": ', dtype=np.uint8)
_OPEN, _COMMA, _SPACE, _CLOSE = (ord(c) for c in "[, ]")


@lru_cache(maxsize=256)
def _tails(kinds: tuple, sites: tuple) -> tuple[np.ndarray, np.ndarray, int]:
    """Each (kind, site)'s text of an event after its time, at the index of :func:`_digest`'s
    codes: the texts end to end (ASCII: ``json.dumps`` escapes the rest), their offsets and the
    longest (made once per process for a model's sites: ``json.dumps`` of a name costs
    microseconds, and the pairs recur in every run)."""
    texts = [f', "kind": {json.dumps(kind)}, "site": {json.dumps(site)}}}'.encode("ascii") for kind in kinds for site in sites]
    offsets = np.cumsum([0] + [len(t) for t in texts])
    return np.frombuffer(b"".join(texts), dtype=np.uint8).copy(), offsets, max(map(len, texts))


@njit("i8(f8[:, ::1], i8[::1], u1[::1], i8[::1], u1[::1])", cache=True, _nrt=False)
def _events_text(rows, codes, tails, offsets, out):
    """The events text of ``rows`` into ``out``: ``[{"t": time, "kind": ..., "site": ...}, ...]``,
    each time as ``repr`` writes it (:func:`~rockslide.integrate.floattext.write_repr`) and the
    rest its code's tail; returns its length, or -1 if a time is outside what ``write_repr`` writes."""
    out[0] = _OPEN
    pos = 1
    for r in range(rows.shape[0]):
        if r > 0:
            out[pos] = _COMMA
            out[pos + 1] = _SPACE
            pos += 2
        for i in range(_HEAD.shape[0]):
            out[pos + i] = _HEAD[i]
        pos = write_repr(rows[r, LG_T], out, pos + _HEAD.shape[0])
        if pos < 0:
            return -1
        for i in range(offsets[codes[r]], offsets[codes[r] + 1]):
            out[pos] = tails[i]
            pos += 1
    out[pos] = _CLOSE
    return pos + 1


@njit("UniTuple(i8, 2)(f8[:, ::1], i8, f8[::1], i8[::1], u1[::1], i8[::1], u1[::1])", cache=True, _nrt=False)
def _digest_text(rows, n_sites, out, codes, tails, offsets, text):
    """:func:`_digest` of ``rows``, then their :func:`_events_text` into ``text`` if every time is
    finite: ``(the digest's bad row or -1, the text's length or -1)`` (one call for a sweep's row)."""
    bad = _digest(rows, n_sites, out, codes)
    if bad >= 0 or out[out.shape[0] - 1] != 1.0:
        return bad, -1
    return bad, _events_text(rows, codes, tails, offsets, text)


def _text_buffer(n_rows: int, longest: int) -> np.ndarray:
    """Room for the events text of ``n_rows`` events whose longest tail is ``longest`` bytes."""
    return np.empty(2 + n_rows * (_HEAD.shape[0] + TEXT_WIDTH + longest + 2), dtype=np.uint8)


class EventLog:
    """The events as rows of numbers (columns ``LG_*``) with the names their kinds and sites index
    (``kinds`` starts with ``KINDS``; ``sites`` ends with ``None``, the body), and what a summary
    reads of them, found in one compiled pass (:func:`_digest`) when the log is made; with ``text``,
    the events text as well (:meth:`json`, in the same call)."""

    def __init__(self, rows: np.ndarray, kinds: tuple, sites: tuple, text: bool = False):
        # (the compiled loop's rows as they are; other arrays as the kernels take them)
        rows = np.ascontiguousarray(rows, dtype=float)
        out = np.empty(2 * len(kinds) + 2)
        codes = np.empty(rows.shape[0], dtype=np.int64)
        events_text = None
        if text:
            tails, offsets, longest = _tails(kinds, sites)
            buf = _text_buffer(rows.shape[0], longest)
            bad, n = _digest_text(rows, len(sites) - 1, out, codes, tails, offsets, buf)
            if n >= 0:
                events_text = buf[:n].tobytes().decode("ascii")
        else:
            bad = _digest(rows, len(sites) - 1, out, codes)
        if bad >= 0:
            kind, site = rows[bad, LG_KIND], rows[bad, LG_SITE]
            raise ValueError(
                f"event row {bad}: kind {kind!r} and site {site!r}, not indices of its {len(kinds)} kinds "
                f"and {len(sites) - 1} sites (a site of {BODY_SITE} is the body)"
            )
        self._set(rows, kinds, sites, out, codes, events_text)

    def _set(self, rows, kinds, sites, found, codes, events_text):
        self.rows, self.kinds, self.sites = rows, kinds, sites
        self._codes = codes
        self._text: str | None = events_text
        self._found = found.tolist()
        self._index = _KIND_INDEX if kinds is KINDS else {k: i for i, k in enumerate(kinds)}

    @classmethod
    def read(cls, rows, kinds: tuple, sites: tuple, found, codes, events_text: str) -> EventLog:
        """The log of ``rows`` (C-contiguous) whose digest ``found`` and ``codes`` and events text
        were made by :func:`_digest_text` already (by the compiled loop as it ended, see
        ``loop.Log``): the same log as ``EventLog(rows, kinds, sites, text=True)``."""
        log = cls.__new__(cls)
        log._set(rows, kinds, sites, found, codes, events_text)
        return log

    @classmethod
    def of(cls, events, text: bool = False) -> EventLog:
        """The log of a list of :class:`Event`: their times as floats, kinds beyond ``KINDS``
        and the sites' names indexed in the order they come, and an impact's energy of ``None``
        as 0 (it adds nothing)."""
        kinds = {k: i for i, k in enumerate(KINDS)}
        sites: dict = {}
        rows = np.full((len(events), LG_WIDTH), math.nan)
        rows[:, LG_T] = [e.t for e in events]
        rows[:, LG_KIND] = [kinds.setdefault(e.kind, len(kinds)) for e in events]
        rows[:, LG_SITE] = [BODY_SITE if e.site is None else sites.setdefault(e.site, len(sites)) for e in events]
        impacts = [r for r, e in enumerate(events) if e.kind == "impact"]
        rows[impacts, LG_LOST] = [0.0 if events[r].energy_lost is None else events[r].energy_lost for r in impacts]
        return cls(rows, tuple(kinds), (*sites, None), text)

    def first(self, kind: str) -> float | None:
        """The time of the first event of ``kind`` (``None``: none)."""
        i = self._index.get(kind)
        return None if i is None or self._found[len(self.kinds) + i] == 0.0 else self._found[i]

    def count(self, kind: str) -> int:
        i = self._index.get(kind)
        return 0 if i is None else int(self._found[len(self.kinds) + i])

    def impact_energy(self) -> float:
        """The kinetic energy removed by all the impacts (J), summed in the order they came."""
        return self._found[2 * len(self.kinds)]

    def as_dicts(self) -> list[dict]:
        """The events as a summary lists them (and a sweep's row holds them, as JSON)."""
        kinds, sites = self.kinds, self.sites
        rows = self.rows[:, (LG_T, LG_KIND, LG_SITE)].tolist()
        return [{"t": t, "kind": kinds[int(k)], "site": sites[int(s)]} for t, k, s in rows]

    def json(self) -> str:
        """``json.dumps(self.as_dicts())``, the same text, compiled (:func:`_events_text`): 0.12 against 0.65 ms for 660 events.

        A sweep writes it for each run, and a run near a threshold logs hundreds
        of events.  A time that is not finite, or outside the range of
        :func:`~rockslide.integrate.floattext.write_repr` (1e-3 to 2^53 s, and
        zero), leaves the text to ``json.dumps``.
        """
        if self._text is not None:
            return self._text
        if self._found[-1] == 1.0:  # (every time finite)
            tails, offsets, longest = _tails(self.kinds, self.sites)
            out = _text_buffer(self.rows.shape[0], longest)
            n = _events_text(self.rows, self._codes, tails, offsets, out)
            if n >= 0:
                return out[:n].tobytes().decode("ascii")
        return json.dumps(self.as_dicts())


class EventRows:
    """The compiled loop's event rows (columns ``LG_*``) and the names of the sites they index.

    Called, it makes the run's :class:`Event` tuples; :meth:`log` gives the
    :class:`EventLog` of the rows without them: the one the compiled loop made of them as it
    ended (``read``, with their text), where it did.
    """

    def __init__(self, rows: np.ndarray, names: tuple):
        self.rows = rows
        self.names = names
        #: the names a row's site indexes (``BODY_SITE``, -1, reads the ``None`` after them, as in :class:`EventLog`)
        self.sites = (*names, None)
        #: the log the compiled loop made of these rows as it ended (``loop.Log``), or None
        self.read: EventLog | None = None

    def __call__(self) -> list[Event]:
        events: list[Event] = []
        sites, kinds, make, append = self.sites, KINDS, Event._make, events.append
        # (one conversion to Python floats for all rows: a float() per field costs more
        # than the run's events; the columns in the order of LG_T .. LG_REGIME,
        # the fields in Event's order, without its keywords)
        for t, kind, k, w0, w1, pn, pt, lost, regime in self.rows.tolist():
            kind = kinds[int(kind)]
            site = sites[int(k)]
            if kind == "impact":
                append(make((t, kind, site, w0, w1, (pn, pt), lost, "slide" if regime == REG_SLIDE else "stick")))
            else:
                append(make((t, kind, site, None, None, None, None, None)))
        return events

    def log(self, text: bool = False) -> EventLog:
        return self.read if self.read is not None else EventLog(self.rows, KINDS, self.sites, text)


def log_of(events, text: bool = False) -> EventLog:
    """The :class:`EventLog` of a run's events: the compiled loop's :class:`EventRows` as they
    are, or a list of :class:`Event` written into rows (``text``: with the events text)."""
    return events.log(text) if isinstance(events, EventRows) else EventLog.of(events, text)
