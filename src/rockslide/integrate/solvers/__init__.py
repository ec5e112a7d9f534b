"""Explicit Runge-Kutta solvers: each is a tableau with a default setting."""

from .base import ExplicitRK
from .dopri5 import Dopri5
from .rk4 import RK4

__all__ = ["ExplicitRK", "Dopri5", "RK4"]
