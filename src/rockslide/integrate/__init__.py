"""Steppers, events, the hybrid loop and results."""

from .hybrid import simulate
from .result import Event, Result
from .solvers import RK4, Dop853, Dopri5, ExplicitRK

__all__ = ["Dop853", "Dopri5", "Event", "ExplicitRK", "RK4", "Result", "simulate"]
