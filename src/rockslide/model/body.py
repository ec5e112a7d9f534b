"""The rigid body, its contact sites and the assembled model."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..contact.geometry import ARC, EXT_HI, EXT_LO, LINE, NFEAT, POINT, SITE_WIDTH, body_point, closest_contact
from ..contact.impact import ImpactLaw, parse_impact
from ..dynamics import state as st
from ..errors import ParameterError, check_nonnegative, check_positive, check_range
from .profiles import Arc, Line, Point

PIVOTS = ("free-flight", "bilateral")
MOMENTS = ("exact", "paper")
OVERTURNS = ("static", "fall")


@dataclass(frozen=True)
class Body:
    """Rigid body of mass ``M`` (kg) and inertia ``I`` about G (kg m^2)."""

    M: float
    I: float

    def __post_init__(self):
        check_positive("M", self.M)
        check_positive("I", self.I)

    @staticmethod
    def from_outline(points, M=None, I=None, density=None, **model_options) -> Model:
        """A model of a convex polygonal body standing on its two lowest corners on flat ground.

        ``points``: the corners counter-clockwise (any frame: G is the
        polygon's centroid and the corners are shifted to it).  ``M`` and
        ``I`` (about G) come from the outline and ``density`` (kg per m^2 of
        outline, a plate of unit thickness) unless given; with ``M`` alone
        the inertia is that of a uniform plate of that mass.  The two lowest
        corners must be level; they are the contact sites (the model has
        two), so a body turned so far that another corner would reach the
        ground is outside the model.  ``model_options`` go to :class:`Model`
        (``mu``, ``mu0``, ``impact``, ``overturn``, ...).
        """
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3 or not np.all(np.isfinite(pts)):
            raise ParameterError("points", np.shape(points), "at least 3 finite corners (x, y)")
        x, y = pts[:, 0], pts[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        area = 0.5 * float(np.sum(cross))
        if not area > 0.0:
            raise ParameterError("points", "clockwise or degenerate outline", "corners counter-clockwise")
        edges = np.roll(pts, -1, axis=0) - pts
        turn = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        if np.any(turn < -1e-12 * area):
            raise ParameterError("points", "a concave outline", "a convex polygon")
        cx = float(np.sum((x + xn) * cross)) / (6.0 * area)
        cy = float(np.sum((y + yn) * cross)) / (6.0 * area)
        # second moments about the origin, then about the centroid (unit density)
        Jo = float(np.sum(cross * (x * x + x * xn + xn * xn + y * y + y * yn + yn * yn))) / 12.0
        Jg = Jo - area * (cx * cx + cy * cy)
        if M is None:
            if density is None:
                raise ParameterError("M", None, "a mass M or a density to compute it from the outline")
            M = check_positive("density", density) * area
        M = check_positive("M", M)
        if I is None:
            I = M / area * Jg
        pts = pts - np.array([cx, cy])
        size = float(np.max(np.ptp(pts, axis=0)))
        ymin = float(np.min(pts[:, 1]))
        low = pts[pts[:, 1] <= ymin + 1e-9 * size]
        if low.shape[0] < 2:
            raise ParameterError("points", "one lowest corner", "two level lowest corners to stand on")
        # the outermost of the level lowest corners (a corner inside the bottom edge carries nothing)
        right, left = low[np.argmax(low[:, 0])], low[np.argmin(low[:, 0])]
        ground = Line(0.0, 0.0, 1.0, 0.0)
        h = -float(right[1])
        sites = (Site("A", Point(float(right[0]), -h), ground), Site("B", Point(float(left[0]), -h), ground))
        options: dict[str, Any] = {"name": "outline"} | dict(model_options)
        params = {"outline": [tuple(map(float, p)) for p in pts], "area": area}
        return Model(Body(float(M), float(I)), sites, rest=(0.0, h), params=params, **options)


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

    def _row(self, body) -> np.ndarray:
        row = np.zeros(SITE_WIDTH)
        row[0] = body.kind
        row[1:7] = body.pack()
        row[7] = self.base.kind
        row[8:14] = self.base.pack()
        row[EXT_LO], row[EXT_HI] = getattr(body, "lo", -math.inf), getattr(body, "hi", math.inf)
        return row

    def pack(self) -> np.ndarray:
        """Rows of the site's features: the profile, then the corners at its ends.

        A body without finite ends repeats its profile row.
        """
        face = self._row(self.body)
        rows = [face, face.copy(), face.copy()]
        body = self.body
        if isinstance(body, Line):
            for i, s in ((1, body.lo), (2, body.hi)):
                if math.isfinite(s):
                    rows[i] = self._row(body.corner(s))
        return np.array(rows[:NFEAT])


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
    overturn: str = "static"
    fall_angle: float = math.pi / 2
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
        if self.overturn not in OVERTURNS:
            raise ParameterError("overturn", self.overturn, "one of " + ", ".join(OVERTURNS))
        check_range("fall_angle", self.fall_angle, 1e-6, math.pi)
        if not isinstance(self.slide, (bool, np.bool_)):
            raise ParameterError("slide", self.slide, "True or False")
        if self.moment == "paper":
            check_positive("R", self.R)
        if len(self.sites) != 2:
            raise ParameterError("sites", len(self.sites), "exactly 2 contact sites")
        X0, Y0 = self.rest
        sides = []
        for site in self.sites:
            row = site.pack()[0]
            gap, s1, _, _, _ = closest_contact(row, X0, Y0, 0.0)
            scale = max(1.0, abs(X0), abs(Y0))
            if not abs(gap) <= 1e-9 * scale:
                raise ParameterError(f"site {site.name}", f"gap {gap:.6g} m at rest", "a site that touches the base at rest (gap 0)")
            px, py, _, _ = body_point(row, X0, Y0, 0.0, s1)
            if not py < Y0:
                raise ParameterError(f"site {site.name}", f"contact at height {py - Y0:.6g} m relative to G", "a contact point below G")
            sides.append(math.copysign(1.0, px - X0) if px != X0 else 0.0)
        if sides[0] <= 0 or sides[1] >= 0:
            raise ParameterError("sites", "contact points", "site A right of G and site B left of G")

    # --- derived ---------------------------------------------------------
    def with_(self, **changes) -> Model:
        return replace(self, **changes)

    @property
    def impact_friction(self) -> tuple[float, float]:
        """``(mu, mu0)`` of an impact: the no-slide model's contacts never slip, during impacts either."""
        return (self.mu, self.mu0) if self.slide else (math.inf, math.inf)

    @property
    def bilateral(self) -> bool:
        return self.pivot == "bilateral"

    def pack(self, rocking_angle: float = 0.01):
        """``(P, S)`` arrays for the kernels (new arrays; the model is immutable, so they are made once)."""
        cache = self.__dict__.setdefault("_packed", {})
        if rocking_angle not in cache:
            cache[rocking_angle] = self._pack(rocking_angle)
        P, S = cache[rocking_angle]
        return P.copy(), S.copy()

    def _pack(self, rocking_angle: float):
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
        P[st.P_FALL] = 1.0 if self.overturn == "fall" else 0.0
        P[st.P_FALL_ANGLE] = self.fall_angle
        P[st.P_SLIDE] = 1.0 if self.slide else 0.0
        S = np.ascontiguousarray(np.stack([s.pack() for s in self.sites]))
        return P, S

    def outline(self) -> np.ndarray:
        """Corners of the body's outline in the body frame (for pictures), counter-clockwise.

        The outline of an outline body, a rectangle for blocks (``b``, ``h``),
        otherwise the convex hull of the sites' contact features and their
        mirror images above G.
        """
        if "outline" in self.params:
            return np.array(self.params["outline"], dtype=float)
        if "b" in self.params and "h" in self.params:
            b, h = self.params["b"], self.params["h"]
            return np.array([(-b, -h), (b, -h), (b, h), (-b, h)], dtype=float)
        corners: list[tuple[float, float]] = []
        for site in self.sites:
            body = site.body
            if isinstance(body, Line) and math.isfinite(body.lo) and math.isfinite(body.hi):
                corners += [(c.x, c.y) for c in (body.corner(body.lo), body.corner(body.hi))]
            elif isinstance(body, Arc):
                corners += [(body.cx + body.r * math.cos(a), body.cy + body.r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 16)]
            elif isinstance(body, Point):
                corners.append((body.x, body.y))
        corners += [(x, -y) for x, y in corners]
        pts = np.array(corners, dtype=float)
        # convex hull (monotone chain)
        order = sorted(map(tuple, pts))

        def half(points):
            out = []
            for q in points:
                while (
                    len(out) >= 2 and (out[-1][0] - out[-2][0]) * (q[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0]) <= 0
                ):
                    out.pop()
                out.append(q)
            return out

        lower, upper = half(order), half(order[::-1])
        return np.array(lower[:-1] + upper[:-1], dtype=float)

    def rest_state(self) -> np.ndarray:
        y = np.zeros(st.NY)
        y[0], y[1] = self.rest
        return y

    def describe(self) -> dict:
        impact = self.impact
        assert isinstance(impact, ImpactLaw)  # parsed when made
        d = {"preset": self.name, "slide": self.slide, "impact": impact.spec(), "pivot": self.pivot,
             "overturn": self.overturn, "fall_angle": self.fall_angle}  # fmt: skip
        d.update({"M": self.body.M, "I": self.body.I, "mu": self.mu, "mu0": self.mu0, "g": self.g})
        d.update(self.params)
        return d
