"""Coulomb friction at a closed site: the stick/slip judgments (eqs. 21-23).

Static coefficient ``mu0`` decides stick (``|lam_t| <= mu0 |lam_n|``,
eq. 22); the dynamic coefficient ``mu`` gives the friction of a sliding
site, ``f_T = -mu sigma |lam_n|`` along the common tangent, ``sigma`` the
sign of the slip velocity (eq. 21; folded into the solve, see
:mod:`rockslide.dynamics.augmented`).
"""

from __future__ import annotations

import math


def sticks(lam_n: float, lam_t: float, mu0: float) -> bool:
    """Whether the sticking solution respects the static friction cone."""
    return abs(lam_t) <= mu0 * abs(lam_n)


def slip_direction(lam_t_stick: float) -> float:
    """Sign of the slip that starts when sticking needs ``lam_t_stick``.

    The body slides against the force that would have held it.
    """
    return -math.copysign(1.0, lam_t_stick)
