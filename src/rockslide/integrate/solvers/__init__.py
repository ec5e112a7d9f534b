"""Explicit Runge-Kutta solvers: each is a tableau with a default setting."""

from .base import ExplicitRK
from .dop853 import Dop853
from .dopri5 import Dopri5
from .rk4 import RK4

__all__ = ["ExplicitRK", "Dop853", "Dopri5", "RK4"]
