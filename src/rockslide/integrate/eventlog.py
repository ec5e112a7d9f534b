"""A run's events: the :class:`Event` records, and the columns a summary reads.

The compiled loop logs its events as rows of numbers (:class:`EventRows`:
columns ``loop.LG_*``, kinds ``loop.KINDS``, sites by index); the Python
loop logs :class:`Event` tuples.  Either way a result reads its summary's
times and counts, and a sweep row its events text, from one
:class:`EventLog` of four columns: the compiled loop's rows become the
columns with a few list operations, and the ``Event`` tuples (a Python
object per event, most of a sweep's work per event) are made only when
``Result.events`` is read.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from itertools import compress
from typing import NamedTuple

import numpy as np

from ..contact.impact_kernels import REG_SLIDE
from .loop import KINDS, LG_KIND, LG_LOST, LG_SITE, LG_T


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


@lru_cache(maxsize=1024)
def _pattern(pair: tuple) -> str:
    """An event's text with its time left to ``%r``, for a ``(kind, site)`` pair (a run's few pairs recur in every run)."""
    kind, site = pair
    tail = f', "kind": {json.dumps(kind)}, "site": {json.dumps(site)}}}'
    return '{"t": %r' + tail.replace("%", "%%")


class EventLog(NamedTuple):
    """The events as columns (lists, in the order logged): time, kind, site (``None``: the body) and,
    for an impact, the energy it removed (``None`` or NaN elsewhere)."""

    t: list
    kind: list
    site: list
    lost: list

    @classmethod
    def of(cls, events) -> EventLog:
        """The columns of a list of :class:`Event`."""
        return cls([e.t for e in events], [e.kind for e in events], [e.site for e in events], [e.energy_lost for e in events])

    def first(self, kind: str) -> float | None:
        """The time of the first event of ``kind`` (``None``: none)."""
        try:
            return self.t[self.kind.index(kind)]
        except ValueError:
            return None

    def count(self, kind: str) -> int:
        return self.kind.count(kind)

    def impact_energy(self) -> float:
        """The kinetic energy removed by all the impacts (J), summed in the order they came
        (an impact without it adds nothing)."""
        return float(sum(filter(None, compress(self.lost, map("impact".__eq__, self.kind)))))

    def as_dicts(self) -> list[dict]:
        """The events as a summary lists them (and a sweep's row holds them, as JSON)."""
        return [{"t": t, "kind": k, "site": s} for t, k, s in zip(self.t, self.kind, self.site, strict=True)]

    def json(self) -> str:
        """``json.dumps(self.as_dicts())``, the same text, made in two thirds of the time (0.51 against 0.76 ms for 660 events).

        A sweep writes it for each run, and a run near a threshold logs hundreds
        of events: here each is its time formatted by ``%r`` (``repr``, what
        ``json.dumps`` writes for a finite float) into a pattern of the text of
        its kind and site (:func:`_pattern`, made once per pair in a process).
        """
        ts = self.t
        if not (set(map(type, ts)) <= {float} and all(map(math.isfinite, ts))):
            # (NaN, the infinities, or a time that is not a float: as json writes them)
            return json.dumps(self.as_dicts())
        pairs = zip(self.kind, self.site, strict=True)
        return "[" + ", ".join(map(str.__mod__, map(_pattern, pairs), ts)) + "]"


class EventRows:
    """The compiled loop's event rows (columns ``loop.LG_*``) and the names of the sites they index.

    Called, it makes the run's :class:`Event` tuples; :meth:`log` gives the
    columns without them.
    """

    def __init__(self, rows: np.ndarray, names: tuple):
        self.rows = rows
        self.names = names

    def __call__(self) -> list[Event]:
        events: list[Event] = []
        names, kinds, make, append = self.names, KINDS, Event._make, events.append
        # (one conversion to Python floats for all rows: a float() per field costs more
        # than the run's events; the columns in the order of loop.LG_T .. LG_REGIME,
        # the fields in Event's order, without its keywords)
        for t, kind, k, w0, w1, pn, pt, lost, regime in self.rows.tolist():
            kind = kinds[int(kind)]
            site = names[int(k)] if k >= 0 else None
            if kind == "impact":
                append(make((t, kind, site, w0, w1, (pn, pt), lost, "slide" if regime == REG_SLIDE else "stick")))
            else:
                append(make((t, kind, site, None, None, None, None, None)))
        return events

    def log(self) -> EventLog:
        rows = self.rows
        t, kind, site = rows[:, (LG_T, LG_KIND, LG_SITE)].T.tolist()
        # (a site index of -1, the body, reads the None after the names)
        sites = (*self.names, None)
        return EventLog(
            t,
            list(map(KINDS.__getitem__, map(int, kind))),
            list(map(sites.__getitem__, map(int, site))),
            rows[:, LG_LOST].tolist(),
        )
