"""rockslide: planar rocking, sliding and overturning of a rigid body on a shaking base."""

import gc as _gc

# Importing the package imports NumPy, Numba and the package's modules: some
# 7-8 x 10^4 objects, kept for the life of the process.  The cyclic collector
# would walk them again and again while they are made (its collections took
# about 0.1 s of a 1-s command), so it is paused for the import and then left
# as it was.
_collecting = _gc.isenabled()
_gc.disable()
try:
    from ._cache import ensure_fresh_cache

    ensure_fresh_cache()  # before any compiled kernel is imported

    from ._version import __version__
    from .contact.impact import Housner, ImpactLaw, ImpactOutcome, Newton, Ratio, impact
    from .dynamics.system import AugmentedSystem, augmented_system
    from .errors import ParameterError
    from .excitation import Callable, Excitation, Pulse, Record, Sine
    from .integrate import RK4, Dop853, Dopri5, Event, ExplicitRK, Result, simulate
    from .model import Arc, Body, Line, Model, Point, Site, preset, preset_parameters
finally:
    if _collecting:
        _gc.enable()
    del _collecting
del _gc

__all__ = [
    "Arc", "AugmentedSystem", "Body", "Callable", "Dop853", "Dopri5", "Event", "Excitation", "ExplicitRK", "Housner", "ImpactLaw",
    "ImpactOutcome", "Line", "Model", "Newton", "ParameterError", "Point", "Pulse", "RK4", "Ratio", "Record", "Result", "Site",
    "Sine", "__version__", "augmented_system", "impact", "preset", "preset_parameters", "simulate",
]  # fmt: skip
