"""rockslide: planar rocking, sliding and overturning of a rigid body on a shaking base."""

from ._version import __version__
from .contact.impact import Housner, ImpactLaw, Ratio
from .errors import ParameterError
from .excitation import Callable, Excitation, Record, Sine
from .integrate import RK4, Dopri5, Event, ExplicitRK, Result, simulate
from .dynamics.system import AugmentedSystem, augmented_system
from .model import Arc, Body, Line, Model, Point, Site, preset, preset_parameters

__all__ = [
    "Arc", "AugmentedSystem", "Body", "Callable", "Dopri5", "Event", "Excitation", "ExplicitRK", "Housner", "ImpactLaw",
    "Line", "Model", "ParameterError", "Point", "RK4", "Ratio", "Record", "Result", "Site", "Sine",
    "__version__", "augmented_system", "preset", "preset_parameters", "simulate",
]  # fmt: skip
