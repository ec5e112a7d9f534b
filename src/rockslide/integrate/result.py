"""The result of a run: status, time series, event log and summary."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, partial

import numpy as np

from .._jit import njit
from ..contact.geometry import BODY, base_normal, profile_eval, rotate
from ..dynamics.augmented import contact_moment, slip_velocity
from ..dynamics.rates import accelerations
from ..dynamics.reduced import new_work
from ..dynamics.state import (
    FLIGHT,
    IDF,
    IDI,
    ISLIP,
    IW,
    MODE_NAMES,
    NQ,
    NSITE,
    NY,
    OPEN,
    P_ARM,
    SEATED,
    SLIP,
    mode_of,
    s_index,
)  # fmt: skip
from ..excitation import exc_eval
from .eventlog import Event as Event  # (re-exported: the records of Result.events)
from .eventlog import EventLog, EventRows, log_of
from .kernel import COL_CS, COL_FEAT, COL_SIG, energy_terms


@njit(cache=True)
def _forces(rows, P, S, ekind, epar, etab, paper, out):
    """Per saved row: excitation, forces per site, moment, slip velocity, energies."""
    yd = np.empty(NY)
    lam = np.empty((NSITE, 2))
    cs = np.empty(NSITE, dtype=np.int64)
    sig = np.empty(NSITE)
    feat = np.empty(NSITE, dtype=np.int64)
    wk = new_work()
    for i in range(rows.shape[0]):
        t = rows[i, 0]
        y = rows[i, 1 : 1 + NY]
        for k in range(NSITE):
            cs[k] = int(rows[i, COL_CS + k])
            sig[k] = rows[i, COL_SIG + k]
            feat[k] = int(rows[i, COL_FEAT + k])
        aX, aY = exc_eval(t, ekind, epar, etab)
        out[i, 0] = aX
        out[i, 1] = aY
        accelerations(cs, sig, feat, y, aX, aY, P, S, yd, lam, wk)
        mode, _ = mode_of(cs)
        moment = 0.0
        vslip = 0.0
        for k in range(NSITE):
            out[i, 6 + 2 * k] = lam[k, 0]
            out[i, 7 + 2 * k] = lam[k, 1]
            if cs[k] == OPEN or mode == SEATED:
                continue
            site = S[k, feat[k]]
            if paper:
                i0 = s_index(k)
                ux, uy, _, _, _, _ = profile_eval(site, BODY, y[i0])
                ax, ay = rotate(y[2], ux, uy)
                nx, ny, _, _, _, _ = base_normal(site, y[i0 + 1])
                arm = ax * (-nx) - ay * ny  # (r x t) with t = (ny, -nx)
                moment += P[P_ARM] * lam[k, 1] * (1.0 if arm >= 0 else -1.0)
            else:
                moment += contact_moment(site, y, k, lam[k, 0], lam[k, 1])
            vslip = slip_velocity(site, y, k)
        if mode == SEATED:
            out[i, 2] = math.nan
            out[i, 3] = math.nan
            out[i, 4] = math.nan
            out[i, 5] = math.nan
        else:
            out[i, 2] = lam[0, 0] + lam[1, 0]
            out[i, 3] = lam[0, 1] + lam[1, 1]
            out[i, 4] = moment
            out[i, 5] = vslip if mode != FLIGHT else 0.0
        T, V = energy_terms(y, P)
        out[i, 10] = T
        out[i, 11] = V


@dataclass
class Result:
    """Outcome of :func:`rockslide.simulate`, in the manner of ``solve_ivp``.

    ``status`` is ``"completed"``, ``"overturned"`` or ``"failed"``;
    ``success`` is true unless the integration failed.  Time series are
    arrays in :attr:`series` (and attributes of the same name), made from
    the saved states when first read (``make_series``: most runs of a
    sweep or a summary never read them, and they cost about a third of a
    run); the event log is :attr:`events`, a list of :class:`Event` made
    when first read as well (``make_events``: the list itself, a callable
    that makes it, or the compiled loop's :class:`EventRows`).  A summary
    and the events text read :attr:`event_log`: the compiled loop's rows
    as they are, without the tuples.
    """

    status: str
    message: str
    t_end: float
    make_series: Callable[[], dict] = field(repr=False)
    make_events: Callable[[], list] = field(repr=False)
    stats: dict
    model: object = field(repr=False, default=None)
    excitation: object = field(repr=False, default=None)
    solver: object = field(repr=False, default=None)

    @property
    def success(self) -> bool:
        return self.status != "failed"

    def __post_init__(self):
        if isinstance(self.make_series, dict):
            # series given as made: kept as they are (and made the same way again after pickling)
            self.__dict__["series"] = self.make_series
            self.make_series = partial(dict, self.make_series)
        elif not callable(self.make_series):
            raise TypeError(f"make_series: a callable that returns the series, or a dict of them, not {self.make_series!r}")
        if isinstance(self.make_events, list):
            self.__dict__["events"] = self.make_events
        elif not callable(self.make_events):
            raise TypeError(f"make_events: a callable that returns the events, or a list of them, not {self.make_events!r}")

    @staticmethod
    def _made(what: str, make: Callable):
        try:
            return make()
        except AttributeError as exc:
            # (an AttributeError inside a cached property would send Python to __getattr__ for its name)
            raise RuntimeError(f"the {what} could not be made: {exc}") from exc

    @cached_property
    def events(self) -> list:
        return self._made("events", self.make_events)

    @cached_property
    def event_log(self) -> EventLog:
        """The events as rows of numbers, with the first time and count of each kind and the impacts' energy (what a summary reads)."""
        return log_of(self.make_events if isinstance(self.make_events, EventRows) else self.events)

    @cached_property
    def series(self) -> dict:
        return self._made("series", self.make_series)

    def __getattr__(self, name):
        # only the names of series, once there is something to make them from (not while unpickling)
        if (
            name.startswith("_")
            or name in ("series", "make_series", "events", "make_events", "event_log")
            or "make_series" not in self.__dict__
        ):
            raise AttributeError(name)
        series = self.series
        if name in series:
            return series[name]
        raise AttributeError(name)

    # --- event queries -------------------------------------------------------
    def first(self, kind: str) -> float | None:
        return self.event_log.first(kind)

    @property
    def t_overturn(self) -> float | None:
        return self.first("overturn")

    @property
    def t_rock(self) -> float | None:
        return self.first("rocking")

    @property
    def t_first_slip(self) -> float | None:
        return self.first("slip-onset")

    def summary(self, events: bool = True) -> dict:
        """Plain-type dict of the outcome (JSON-ready); keys :data:`SUMMARY_KEYS` and ``events``
        (left out with ``events=False``: a sweep's row keeps them as :meth:`events_json`)."""
        log = self.event_log
        out = summarize(self.status, self.message, self.t_end, self.stats, log)
        if events:
            out["events"] = log.as_dicts()
        return out

    def events_json(self) -> str:
        """``json.dumps(self.summary()["events"])``, the same text (see :meth:`EventLog.json`)."""
        return self.event_log.json()

    def plot(self, path=None, title=None):
        """theta(t) with the excitation, s1(t), lam_n and lam_t; returns the figure (written to ``path`` if given)."""
        from ..plot import plot_run

        return plot_run(self, path, title=title)

    def animate(self, path=None, fps=25, speed=1.0):
        """The motion as a matplotlib animation (``.gif`` or ``.mp4`` written to ``path`` if given)."""
        from ..plot import animate_run

        return animate_run(self, path, fps=fps, speed=speed)

    def to_dataframe(self):
        """Time series as a pandas DataFrame (one row per saved state)."""
        import pandas as pd

        return pd.DataFrame({k: v for k, v in self.series.items()})

    def to_csv(self, path) -> None:
        self.to_dataframe().to_csv(path, index=False)

    def events_dataframe(self):
        import pandas as pd

        columns = ["t", "kind", "site", "omega_before", "omega_after", "impulse_n", "impulse_t", "energy_lost", "regime"]
        return pd.DataFrame([e.as_dict() for e in self.events], columns=columns)


def summarize(status: str, message: str, t_end: float, stats: dict, log: EventLog) -> dict:
    """The scalar part of :meth:`Result.summary` (keys :data:`SUMMARY_KEYS`): of a run's outcome,
    its statistics (the ``stats`` of a :class:`Result`) and its events' log.

    Also what a sweep's row holds, read without a :class:`Result` (see
    :func:`rockslide.integrate.hybrid.summary_of`).
    """
    first = log.first
    t_rock, t_ov, t_slip = first("rocking"), first("overturn"), first("slip-onset")
    out = {
        "status": status,
        "message": message,
        "t_end": float(t_end),
        "rocked": t_rock is not None,
        "t_rock": t_rock,
        "overturned": t_ov is not None,
        "t_overturn": t_ov,
        "t_static_limit": stats.get("t_static_limit"),
        "max_abs_theta": float(stats["max_abs_theta"]),
        "t_max_abs_theta": float(stats["t_max_abs_theta"]),
        "slipped": t_slip is not None,
        "t_first_slip": t_slip,
        "slid_on_both": first("sliding") is not None,
        "slip_distance": float(stats["slip_distance"]),
        "n_impacts": log.count("impact"),
        "energy_lost_impacts": log.impact_energy(),
        "energy_residual": float(stats["energy_residual"]),
        "max_constraint_residual": float(stats["max_constraint_residual"]),
        "max_penetration": float(stats["max_penetration"]),
        "t_first_negative_lam_n": stats.get("t_first_negative_lam_n"),
        "n_steps": int(stats["n_steps"]),
        "n_rejected": int(stats["n_rejected"]),
    }
    assert tuple(out) == SUMMARY_KEYS
    return out


#: the scalar keys of :meth:`Result.summary` (also the columns of a sweep's rows)
SUMMARY_KEYS = (
    "status", "message", "t_end", "rocked", "t_rock", "overturned", "t_overturn", "t_static_limit", "max_abs_theta",
    "t_max_abs_theta", "slipped", "t_first_slip", "slid_on_both", "slip_distance", "n_impacts",
    "energy_lost_impacts", "energy_residual", "max_constraint_residual", "max_penetration",
    "t_first_negative_lam_n", "n_steps", "n_rejected",
)  # fmt: skip

SERIES_COLUMNS = (
    "t", "X", "Y", "theta", "Xd", "Yd", "thetad", "state", "pivot", "s1", "s2",
    "lam_n", "lam_t", "lam_n_A", "lam_t_A", "lam_n_B", "lam_t_B", "moment", "slip_velocity", "aX", "aY",
    "T", "V", "W_base", "D_friction", "D_impact", "slip",
)  # fmt: skip


def build_series(rows: np.ndarray, model, P, S, exc_pack) -> dict:
    """Named time series from the saved rows ``[t, y, cs, sig, feat]`` (made when a result's series are first read).

    ``lam_n``/``lam_t`` are the contact force of the pivot (the sum over
    both sites while sliding on both); ``lam_n_A`` ... per site.  ``pivot``
    names the closed site while rocking (``"A+B"`` sliding on both);
    ``s1``/``s2`` are its contact parameters.
    """
    n = rows.shape[0]
    ekind, epar, etab, _, _ = exc_pack
    out = np.zeros((n, 12))
    if n:
        _forces(rows, P, S, ekind, epar, etab, model.moment == "paper", out)
    cs = rows[:, COL_CS : COL_CS + NSITE].astype(int)
    closed = cs != OPEN
    n_closed = closed.sum(axis=1)
    both_slip = (cs == SLIP).all(axis=1)
    modes = np.full(n, 3)
    modes[n_closed == 2] = 0
    modes[both_slip] = 4
    one = n_closed == 1
    pivot = np.where(closed[:, 0], 0, 1)
    modes[one] = np.where(cs[one, :][np.arange(one.sum()), pivot[one]] == SLIP, 2, 1)
    names = np.array([s.name for s in model.sites])
    pivot_name = np.where(one, names[pivot], np.where(both_slip, "A+B", ""))
    i0 = 1 + 3 + 2 * pivot
    s1 = np.where(one, rows[np.arange(n), i0], np.nan)
    s2 = np.where(one, rows[np.arange(n), i0 + 1], np.nan)
    sites = [s.name for s in model.sites]
    series = {
        "t": rows[:, 0].copy(),
        "X": rows[:, 1].copy(),
        "Y": rows[:, 2].copy(),
        "theta": rows[:, 3].copy(),
        "Xd": rows[:, 1 + NQ].copy(),
        "Yd": rows[:, 2 + NQ].copy(),
        "thetad": rows[:, 3 + NQ].copy(),
        "state": np.array(MODE_NAMES)[modes] if n else np.array([], dtype=str),
        "pivot": pivot_name,
        "s1": s1,
        "s2": s2,
        "lam_n": out[:, 2],
        "lam_t": out[:, 3],
    }
    for k, name in enumerate(sites):
        series[f"lam_n_{name}"] = np.where(modes == 0, np.nan, out[:, 6 + 2 * k])
        series[f"lam_t_{name}"] = np.where(modes == 0, np.nan, out[:, 7 + 2 * k])
    series.update({
        "moment": out[:, 4],
        "slip_velocity": out[:, 5],
        "aX": out[:, 0],
        "aY": out[:, 1],
        "T": out[:, 10],
        "V": out[:, 11],
        "W_base": rows[:, 1 + IW].copy(),
        "D_friction": rows[:, 1 + IDF].copy(),
        "D_impact": rows[:, 1 + IDI].copy(),
        "slip": rows[:, 1 + ISLIP].copy(),
    })  # fmt: skip
    return series
