"""rockslide: planar rocking, sliding and overturning of a rigid body on a shaking base."""

from ._cache import ensure_fresh_cache

ensure_fresh_cache()  # before any compiled kernel is imported

from ._version import __version__  # noqa: E402
from .contact.impact import Housner, ImpactLaw, ImpactOutcome, Newton, Ratio, impact  # noqa: E402
from .dynamics.system import AugmentedSystem, augmented_system  # noqa: E402
from .errors import ParameterError  # noqa: E402
from .excitation import Callable, Excitation, Pulse, Record, Sine  # noqa: E402
from .integrate import RK4, Dop853, Dopri5, Event, ExplicitRK, Result, simulate  # noqa: E402
from .model import Arc, Body, Line, Model, Point, Site, preset, preset_parameters  # noqa: E402

__all__ = [
    "Arc", "AugmentedSystem", "Body", "Callable", "Dop853", "Dopri5", "Event", "Excitation", "ExplicitRK", "Housner", "ImpactLaw",
    "ImpactOutcome", "Line", "Model", "Newton", "ParameterError", "Point", "Pulse", "RK4", "Ratio", "Record", "Result", "Site",
    "Sine", "__version__", "augmented_system", "impact", "preset", "preset_parameters", "simulate",
]  # fmt: skip
