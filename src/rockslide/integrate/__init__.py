"""Steppers, events, the hybrid loop and results."""

from .hybrid import simulate
from .result import Event, Result
from .solvers import RK4, Dop853, Dopri5, ExplicitRK

#: the revision of the integrator's numerics: raised by a change that moves results in their last
#: digits (default tolerances, the stages, the step after a switch), so that a stored sweep of
#: another revision is not resumed with it (its runs would mix two integrators; see run_stored)
NUMERICS = 2

__all__ = ["Dop853", "Dopri5", "Event", "ExplicitRK", "RK4", "Result", "simulate"]
