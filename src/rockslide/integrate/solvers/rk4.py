"""Classical fourth-order Runge-Kutta, fixed step: the paper's method."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import check_positive
from .base import ExplicitRK


@dataclass(frozen=True)
class RK4(ExplicitRK):
    """Classical RK4 with fixed step ``dt`` (default 1e-6 s, as in the paper).

    Dense output: the third-order continuous extension of RK4.
    """

    dt: float = 1e-6

    name = "rk4"
    A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
    b = np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6])
    c = np.array([0.0, 0.5, 0.5, 1.0])
    e = np.zeros(4)
    Pd = np.array(
        [
            [1.0, -3 / 2, 2 / 3],
            [0.0, 1.0, -2 / 3],
            [0.0, 1.0, -2 / 3],
            [0.0, -1 / 2, 2 / 3],
        ]
    )
    error_order = 0
    adaptive = False
    #: steps of 1e-6 s are far shorter than any event's time scale: test the ends only
    n_sub = 0

    def __post_init__(self):
        check_positive("dt", self.dt)
