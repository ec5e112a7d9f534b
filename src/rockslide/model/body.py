"""The rigid body, its contact sites and the assembled model."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..contact.geometry import ARC, LINE, POINT, SITE_WIDTH, body_point, closest_contact
from ..contact.impact import ImpactLaw, parse_impact
from ..dynamics import state as st
from ..errors import ParameterError, check_nonnegative, check_positive
from .profiles import Arc, Line, Point

PIVOTS = ("free-flight", "bilateral")
MOMENTS = ("exact", "paper")


@dataclass(frozen=True)
class Body:
    """Rigid body of mass ``M`` (kg) and inertia ``I`` about G (kg m^2)."""

    M: float
    I: float

    def __post_init__(self):
        check_positive("M", self.M)
        check_positive("I", self.I)


@dataclass(frozen=True)
class Site:
    """A contact site: a profile on the body and one on the base."""

    name: str
    body: Point | Line | Arc
    base: Line | Arc

    def __post_init__(self):
        bk, rk = self.body.kind, self.base.kind
        allowed = {(POINT, LINE), (POINT, ARC), (LINE, ARC), (ARC, LINE), (ARC, ARC)}
        if (bk, rk) not in allowed:
            raise ParameterError(
                f"site {self.name}",
                f"{type(self.body).__name__} on {type(self.base).__name__}",
                "Point on Line/Arc, Line on Arc, or Arc on Line/Arc (point contact)",
            )

    def pack(self) -> np.ndarray:
        row = np.zeros(SITE_WIDTH)
        row[0] = self.body.kind
        row[1:7] = self.body.pack()
        row[7] = self.base.kind
        row[8:14] = self.base.pack()
        return row


@dataclass(frozen=True)
class Model:
    """A body on two contact sites (A on the right, B on the left).

    ``rest``: position of G in the base frame in the seated pose
    (theta = 0, both sites touching).  ``slide=False`` is the no-slide model
    (the pivot always rolls).  ``moment="paper"`` reports the moment about G
    as the paper's ``R f_T`` (eq. 10) with effort arm ``R``.
    """

    body: Body
    sites: tuple[Site, Site]
    rest: tuple[float, float]
    mu: float = 0.3
    mu0: float = 0.7
    g: float = 9.81
    impact: ImpactLaw | str = "housner"
    pivot: str = "free-flight"
    slide: bool = True
    moment: str = "exact"
    R: float = math.nan
    name: str = "custom"
    params: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        check_nonnegative("mu", self.mu)
        check_nonnegative("mu0", self.mu0)
        check_positive("g", self.g)
        object.__setattr__(self, "impact", parse_impact(self.impact))
        if self.pivot not in PIVOTS:
            raise ParameterError("pivot", self.pivot, "one of " + ", ".join(PIVOTS))
        if self.moment not in MOMENTS:
            raise ParameterError("moment", self.moment, "one of " + ", ".join(MOMENTS))
        if self.moment == "paper":
            check_positive("R", self.R)
        if len(self.sites) != 2:
            raise ParameterError("sites", len(self.sites), "exactly 2 contact sites")
        X0, Y0 = self.rest
        sides = []
        for site in self.sites:
            row = site.pack()
            gap, s1, _, _, _ = closest_contact(row, X0, Y0, 0.0)
            scale = max(1.0, abs(X0), abs(Y0))
            if not abs(gap) <= 1e-9 * scale:
                raise ParameterError(
                    f"site {site.name}", f"gap {gap:.6g} m at rest", "a site that touches the base at rest (gap 0)"
                )
            px, py, _, _ = body_point(row, X0, Y0, 0.0, s1)
            if not py < Y0:
                raise ParameterError(
                    f"site {site.name}", f"contact at height {py - Y0:.6g} m relative to G", "a contact point below G"
                )
            sides.append(math.copysign(1.0, px - X0) if px != X0 else 0.0)
        if sides[0] <= 0 or sides[1] >= 0:
            raise ParameterError("sites", "contact points", "site A right of G and site B left of G")

    # --- derived ---------------------------------------------------------
    def with_(self, **changes) -> "Model":
        return replace(self, **changes)

    @property
    def bilateral(self) -> bool:
        return self.pivot == "bilateral"

    def pack(self, rocking_angle: float = 0.01):
        """``(P, S)`` arrays for the kernels."""
        P = np.zeros(st.NP)
        P[st.P_M] = self.body.M
        P[st.P_I] = self.body.I
        P[st.P_G] = self.g
        P[st.P_MU] = self.mu
        P[st.P_MU0] = self.mu0
        P[st.P_BILATERAL] = 1.0 if self.bilateral else 0.0
        P[st.P_ROCK] = rocking_angle
        P[st.P_SIDE0] = 1.0
        P[st.P_SIDE0 + 1] = -1.0
        P[st.P_ARM] = self.R
        S = np.vstack([s.pack() for s in self.sites])
        return P, S

    def rest_state(self) -> np.ndarray:
        y = np.zeros(st.NY)
        y[0], y[1] = self.rest
        return y

    def describe(self) -> dict:
        d = {"preset": self.name, "slide": self.slide, "impact": self.impact.spec(), "pivot": self.pivot}
        d.update({"M": self.body.M, "I": self.body.I, "mu": self.mu, "mu0": self.mu0, "g": self.g})
        d.update(self.params)
        return d
