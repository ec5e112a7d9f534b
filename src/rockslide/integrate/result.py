"""The result of a run: status, time series, event log and summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..contact.geometry import base_normal, profile_eval, rotate
from ..dynamics.augmented import accelerations, contact_moment, slip_velocity
from ..dynamics.state import FLIGHT, MODE_NAMES, NQ, NY, P_ARM, SLIP, STICK
from ..excitation import exc_eval


@dataclass(frozen=True)
class Event:
    """One switch of the hybrid motion."""

    t: float
    kind: str
    site: str | None = None
    omega_before: float | None = None
    omega_after: float | None = None

    def as_dict(self) -> dict:
        d = {"t": self.t, "kind": self.kind, "site": self.site}
        if self.omega_before is not None:
            d["omega_before"] = self.omega_before
            d["omega_after"] = self.omega_after
        return d


@njit(cache=True)
def _forces(rows, P, S, ekind, epar, etab, paper, out):
    yd = np.empty(NY)
    for i in range(rows.shape[0]):
        t = rows[i, 0]
        y = rows[i, 1 : 1 + NY]
        mode = int(rows[i, 11])
        pivot = int(rows[i, 12])
        sigma = rows[i, 13]
        aX, aY = exc_eval(t, ekind, epar, etab)
        out[i, 0] = aX
        out[i, 1] = aY
        if mode == STICK or mode == SLIP:
            site = S[pivot]
            lam_n, lam_t = accelerations(mode, site, sigma, y, aX, aY, P, yd)
            out[i, 2] = lam_n
            out[i, 3] = lam_t
            if paper:
                ux, uy, _, _, _, _ = profile_eval(int(site[0]), site[1:7], y[3])
                ax, ay = rotate(y[2], ux, uy)
                nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], y[4])
                arm = ax * (-nx) - ay * ny  # (r x t) with t = (ny, -nx)
                out[i, 4] = P[P_ARM] * lam_t * (1.0 if arm >= 0 else -1.0)
            else:
                out[i, 4] = contact_moment(site, y, lam_n, lam_t)
            out[i, 5] = slip_velocity(site, y)
        else:
            for j in range(2, 6):
                out[i, j] = 0.0 if mode == FLIGHT else math.nan  # seated: indeterminate


@dataclass
class Result:
    """Outcome of :func:`rockslide.simulate`, in the manner of ``solve_ivp``.

    ``status`` is ``"completed"``, ``"overturned"`` or ``"failed"``;
    ``success`` is true unless the integration failed.  Time series are
    arrays in :attr:`series` (and attributes of the same name); the event
    log is :attr:`events`.
    """

    status: str
    message: str
    t_end: float
    series: dict
    events: list
    stats: dict
    model: object = field(repr=False, default=None)
    excitation: object = field(repr=False, default=None)
    solver: object = field(repr=False, default=None)

    @property
    def success(self) -> bool:
        return self.status != "failed"

    def __getattr__(self, name):
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    # --- event queries -------------------------------------------------------
    def first(self, kind: str) -> float | None:
        for e in self.events:
            if e.kind == kind:
                return e.t
        return None

    @property
    def t_overturn(self) -> float | None:
        return self.first("overturn")

    @property
    def t_rock(self) -> float | None:
        return self.first("rocking")

    @property
    def t_first_slip(self) -> float | None:
        return self.first("slip-onset")

    def summary(self) -> dict:
        """Plain-type dict of the outcome (JSON-ready)."""
        impacts = [e for e in self.events if e.kind == "impact"]
        t_rock = self.t_rock
        t_ov = self.t_overturn
        return {
            "status": self.status,
            "message": self.message,
            "t_end": float(self.t_end),
            "rocked": t_rock is not None,
            "t_rock": t_rock,
            "overturned": t_ov is not None,
            "t_overturn": t_ov,
            "max_abs_theta": float(self.stats["max_abs_theta"]),
            "t_max_abs_theta": float(self.stats["t_max_abs_theta"]),
            "slipped": self.t_first_slip is not None,
            "t_first_slip": self.t_first_slip,
            "n_impacts": len(impacts),
            "slip_distance": float(self.stats["slip_distance"]),
            "max_constraint_residual": float(self.stats["max_constraint_residual"]),
            "t_first_negative_lam_n": self.stats.get("t_first_negative_lam_n"),
            "t_seated_slip_limit": self.first("seated-slip-limit"),
            "n_steps": int(self.stats["n_steps"]),
            "n_rejected": int(self.stats["n_rejected"]),
            "events": [{"t": e.t, "kind": e.kind, "site": e.site} for e in self.events],
        }

    def to_dataframe(self):
        """Time series as a pandas DataFrame (one row per saved state)."""
        import pandas as pd

        return pd.DataFrame({k: v for k, v in self.series.items()})

    def to_csv(self, path) -> None:
        self.to_dataframe().to_csv(path, index=False)

    def events_dataframe(self):
        import pandas as pd

        return pd.DataFrame([e.as_dict() for e in self.events], columns=["t", "kind", "site", "omega_before", "omega_after"])


SERIES_COLUMNS = (
    "t", "X", "Y", "theta", "Xd", "Yd", "thetad", "state", "pivot", "s1", "s2",
    "lam_n", "lam_t", "moment", "slip_velocity", "aX", "aY",
)  # fmt: skip


def build_series(rows: np.ndarray, model, P, S, exc_pack) -> dict:
    """Named time series from the saved rows ``[t, y, mode, pivot, sigma]``."""
    n = rows.shape[0]
    ekind, epar, etab, _ = exc_pack
    out = np.zeros((n, 6))
    if n:
        _forces(rows, P, S, ekind, epar, etab, model.moment == "paper", out)
    modes = rows[:, 11].astype(int)
    pivots = rows[:, 12].astype(int)
    closed = (modes == STICK) | (modes == SLIP)
    names = np.array([s.name for s in model.sites])
    pivot_name = np.where(closed, names[np.clip(pivots, 0, 1)], "")
    mode_names = np.array(MODE_NAMES)[modes]
    s1 = np.where(closed, rows[:, 4], np.nan)
    s2 = np.where(closed, rows[:, 5], np.nan)
    return {
        "t": rows[:, 0].copy(),
        "X": rows[:, 1].copy(),
        "Y": rows[:, 2].copy(),
        "theta": rows[:, 3].copy(),
        "Xd": rows[:, 1 + NQ].copy(),
        "Yd": rows[:, 2 + NQ].copy(),
        "thetad": rows[:, 3 + NQ].copy(),
        "state": mode_names,
        "pivot": pivot_name,
        "s1": s1,
        "s2": s2,
        "lam_n": out[:, 2],
        "lam_t": out[:, 3],
        "moment": out[:, 4],
        "slip_velocity": out[:, 5],
        "aX": out[:, 0],
        "aY": out[:, 1],
    }
