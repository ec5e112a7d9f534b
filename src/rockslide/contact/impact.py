"""Impact laws at recontact (MODEL.md section 4; the paper gives none).

An impact law maps the velocities just before a site closes to those just
after.  Both laws here make the new site stick (a plastic impact) and
release the old one; :func:`rockslide.integrate.hybrid` then checks that the
released site really separates and otherwise seats the body on both sites.

Physical assumptions: the impact is instantaneous, the body rigid, no
friction limit is applied to the impulse (the new site sticks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_range


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def sticking_impact(qd: np.ndarray, r: np.ndarray, Mdiag: np.ndarray) -> np.ndarray:
    """Velocities after a plastic, sticking impact at a contact point.

    ``r`` is the contact point relative to G.  Solves
    ``M (qd+ - qd-) = Jc^T P``, ``Jc qd+ = 0``: the body then turns about the
    contact point, and its angular momentum about that point is conserved.
    """
    Jc = np.array([[1.0, 0.0, -r[1]], [0.0, 1.0, r[0]]])
    Minv = 1.0 / Mdiag
    W = (Jc * Minv) @ Jc.T
    P = np.linalg.solve(W, -(Jc @ qd))
    return qd + Minv * (Jc.T @ P)


class ImpactLaw:
    """Base of the impact laws: ``apply`` returns the velocities after."""

    name = "impact"

    def apply(self, qd, r_new, r_old, Mdiag, rotational: bool) -> np.ndarray:
        """Velocities after the impact at the new contact point ``r_new``.

        ``r_new``, ``r_old``: contact points relative to G of the closing and
        the old pivot site; ``rotational``: the rotation itself brings the
        open site down (not the sliding translation).
        """
        return sticking_impact(qd, r_new, Mdiag)

    def spec(self) -> str:
        return self.name


@dataclass(frozen=True)
class Housner(ImpactLaw):
    """Plastic sticking impact, angular momentum about the new pivot conserved.

    For a uniform rectangular block: ``theta'+ = (1 - 1.5 sin^2 alpha) theta'-``.
    """

    name = "housner"


@dataclass(frozen=True)
class Ratio(ImpactLaw):
    """``theta'+ = eta theta'-`` for a rotational impact, new site sticking.

    The velocity of G follows from rotation about the new contact point.  An
    impact caused by the sliding translation, or one from free flight, has
    no such ratio and follows :class:`Housner`.
    """

    eta: float = 1.0
    name = "ratio"

    def __post_init__(self):
        check_range("eta", self.eta, 0.0, 1.0)

    def apply(self, qd, r_new, r_old, Mdiag, rotational):
        if not rotational:
            return sticking_impact(qd, r_new, Mdiag)
        w = self.eta * qd[2]
        # v_G = w k x (r_G - r_c) = w k x (-r_new)
        return np.array([w * r_new[1], -w * r_new[0], w])

    def spec(self) -> str:
        return f"ratio:{self.eta:g}"


def parse_impact(value) -> ImpactLaw:
    """``"housner"``, ``"ratio:ETA"`` or an :class:`ImpactLaw`."""
    if isinstance(value, ImpactLaw):
        return value
    if isinstance(value, str):
        v = value.strip().lower()
        if v == "housner":
            return Housner()
        if v.startswith("ratio"):
            _, _, eta = v.partition(":")
            try:
                return Ratio(float(eta) if eta else 1.0)
            except ValueError:
                raise ParameterError("impact", value, "'housner' or 'ratio:ETA' with ETA in [0, 1]") from None
    raise ParameterError("impact", value, "'housner' or 'ratio:ETA' with ETA in [0, 1]")
