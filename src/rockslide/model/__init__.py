"""Bodies, contact profiles, sites and the named presets."""

from .body import Body, Model, Site
from .presets import PRESETS, preset, preset_parameters
from .profiles import Arc, Line, Point

__all__ = ["Arc", "Body", "Line", "Model", "PRESETS", "Point", "Site", "preset", "preset_parameters"]
