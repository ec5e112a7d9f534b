"""Contact profiles: ``Point``, ``Line`` and ``Arc`` (MODEL.md section 2).

Coordinates are in the body frame G-xy for a body profile and in the base
frame O-XY for a base profile.  The normal of a ``Line`` is its unit tangent
turned by +90 degrees: it must point into the body for a body line, out of
the base for a base line.  Arcs are convex (a rounded corner on the body, a
bump on the base).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..contact.geometry import ARC, LINE, POINT
from ..errors import ParameterError, check_finite, check_positive


@dataclass(frozen=True)
class Point:
    """A corner at ``(x, y)``; it has no contact parameter."""

    x: float
    y: float

    kind = POINT

    def __post_init__(self):
        check_finite("point x", self.x)
        check_finite("point y", self.y)

    def pack(self) -> np.ndarray:
        return np.array([self.x, self.y, 0.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Line:
    """A straight profile through ``(x, y)`` with tangent ``(tx, ty)``.

    The tangent is normalised; the parameter ``s`` is the arc length from
    ``(x, y)``.  On the body a line is a finite face from ``s = lo`` to
    ``s = hi`` (its end corners); on the base it is unbounded.
    """

    x: float
    y: float
    tx: float
    ty: float
    lo: float = -math.inf
    hi: float = math.inf

    kind = LINE

    def __post_init__(self):
        for name in ("x", "y", "tx", "ty"):
            check_finite(f"line {name}", getattr(self, name))
        n = math.hypot(self.tx, self.ty)
        if n == 0.0:
            raise ParameterError("line tangent", (self.tx, self.ty), "a non-zero vector")
        object.__setattr__(self, "tx", self.tx / n)
        object.__setattr__(self, "ty", self.ty / n)
        if not (self.lo < self.hi) or math.isnan(self.lo) or math.isnan(self.hi):
            raise ParameterError("line extent", (self.lo, self.hi), "lo < hi (arc lengths of the face ends)")

    @property
    def normal(self):
        return -self.ty, self.tx

    def corner(self, s: float) -> Point:
        """The end corner of the face at arc length ``s``."""
        return Point(self.x + s * self.tx, self.y + s * self.ty)

    def pack(self) -> np.ndarray:
        return np.array([self.x, self.y, self.tx, self.ty, 0.0, 0.0])


@dataclass(frozen=True)
class Arc:
    """A circular profile of centre ``(cx, cy)`` and radius ``r``.

    The parameter ``s`` is the angle of the point seen from the centre.
    """

    cx: float
    cy: float
    r: float

    kind = ARC

    def __post_init__(self):
        check_finite("arc cx", self.cx)
        check_finite("arc cy", self.cy)
        check_positive("r", self.r)

    def pack(self) -> np.ndarray:
        return np.array([self.cx, self.cy, self.r, 0.0, 0.0, 0.0])
